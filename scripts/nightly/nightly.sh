#!/usr/bin/env bash
# One unattended night of a growing dataset:
#   1. grow DATASET by PER_NIGHT rows (`generate --extend-to`; the first night generates
#      it, a night after a killed one first finishes it with `--resume`),
#   2. `validate` it (checksums, schema, completeness, summaries),
#   3. drift guard: `spot-check --random K` re-runs K rows spread over the whole dataset
#      with this build and fails when a row differs beyond the tolerance,
#   4. print the run history (and draw it: DATASET/history.png) and where the card and
#      croissant.json are.
# Any failing step stops the night with its exit status (1: failure, 2: bad input), so the
# scheduler (systemd, cron, Slurm) marks the night failed and mails or logs it.
#
# Usage: scripts/nightly/nightly.sh CAMPAIGN DATASET [PER_NIGHT]
#   PER_NIGHT  rows added per night (default: the campaign's `samples`)
# Environment:
#   MORPHGEN                    the binary (default: morphgen on PATH)
#   MORPHGEN_THREADS            worker threads (default: all cores)
#   MORPHGEN_NIGHTLY_CHECK_ROWS K of the drift guard (default 16)
#   MORPHGEN_NIGHTLY_TOLERANCE  largest relative difference accepted (default 0: bit-identical)
set -euo pipefail
if [ $# -lt 2 ] || [ $# -gt 3 ]; then
  echo "usage: $0 CAMPAIGN DATASET [PER_NIGHT]" >&2
  exit 2
fi
campaign="$1"; out="$2"
bin="${MORPHGEN:-morphgen}"
k="${MORPHGEN_NIGHTLY_CHECK_ROWS:-16}"
tol="${MORPHGEN_NIGHTLY_TOLERANCE:-0}"
threads=()
[ -n "${MORPHGEN_THREADS:-}" ] && threads=(--threads "$MORPHGEN_THREADS")
[ -f "$campaign" ] || { echo "nightly: campaign $campaign: no such file" >&2; exit 2; }
per_night="${3:-$(sed -n 's/^[[:space:]]*samples[[:space:]]*=[[:space:]]*\([0-9][0-9]*\).*/\1/p' "$campaign" | head -n1)}"
case "$per_night" in
  ''|*[!0-9]*|0) echo "nightly: PER_NIGHT \"$per_night\" is not a positive whole number" >&2; exit 2 ;;
esac
step() { echo "nightly $(date -u +%Y-%m-%dT%H:%M:%SZ): $*" >&2; }
manifest_field() { sed -n "s/^  \"$1\": *\([^,]*\),*$/\1/p" "$out/manifest.json" | head -n1; }

if [ ! -f "$out/manifest.json" ]; then
  step "generate $campaign -> $out (first night)"
  "$bin" generate "$campaign" --out "$out" --quiet "${threads[@]}"
else
  if [ "$(manifest_field complete)" != "true" ]; then
    step "finish the interrupted run in $out (--resume)"
    "$bin" generate "$campaign" --out "$out" --resume --quiet "${threads[@]}"
  fi
  have="$(manifest_field samples)"
  want=$((have + per_night))
  step "extend $out from $have to $want samples"
  "$bin" generate "$campaign" --out "$out" --extend-to "$want" --quiet "${threads[@]}"
fi
step "validate $out"
"$bin" validate "$out"
step "drift guard: re-run $k rows of $out, relative tolerance $tol"
"$bin" spot-check "$out" --random "$k" --tolerance "$tol" "${threads[@]}"
step "history of $out"
"$bin" inspect "$out" --history --out "$out"
step "done: card $out/README.md, Croissant $out/croissant.json, history $out/history.png"
