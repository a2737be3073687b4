#!/usr/bin/env bash
# One unattended night of a growing dataset:
#   1. grow DATASET by PER_NIGHT rows (`generate --extend-to`; the first night generates
#      it, a night after a killed one first finishes it with `--resume`, the first night
#      included: killed before its first manifest, it is resumed, not refused),
#   2. `validate` it (checksums, schema, completeness, summaries),
#   3. drift guard: `spot-check --random K` re-runs K rows spread over the whole dataset
#      with this build and fails when a row differs beyond the tolerance,
#   4. print the run history (and draw it: DATASET/history.png) and where the card and
#      croissant.json are.
# Any failing step stops the night with its exit status (1: failure, 2: bad input), so the
# scheduler (systemd, cron, Slurm) marks the night failed and mails or logs it. PER_NIGHT,
# K and the tolerance are checked before any work, so a bad setting never grows the dataset.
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
# The most samples a campaign may hold (MAX_SAMPLES of src/dataset/campaign.rs); checked
# on the digits first, so the shell's 64-bit arithmetic never wraps.
max_samples=100000000
whole_in_range() { # NAME VALUE MAX: VALUE a whole number in [1, MAX], or exit 2
  local v="$2"
  if [[ ! "$v" =~ ^[0-9]+$ ]] || [ "${#v}" -gt 18 ] || [ "$((10#$v))" -lt 1 ] || [ "$((10#$v))" -gt "$3" ]; then
    echo "nightly: $1 \"$v\" is out of range; allowed a whole number from 1 to $3" >&2
    exit 2
  fi
}
whole_in_range PER_NIGHT "$per_night" "$max_samples"
per_night=$((10#$per_night))
whole_in_range MORPHGEN_NIGHTLY_CHECK_ROWS "$k" "$max_samples"
k=$((10#$k))
# Digits bounded, so the number is finite as morphgen reads it (1e999 would be infinite).
if [[ ! "$tol" =~ ^([0-9]{1,30}([.][0-9]{0,30})?|[.][0-9]{1,30})([eE][-+]?[0-9]{1,2})?$ ]]; then
  echo "nightly: MORPHGEN_NIGHTLY_TOLERANCE \"$tol\" is out of range; allowed a number in [0, ∞) (relative, e.g. 0 or 1e-9)" >&2
  exit 2
fi
step() { echo "nightly $(date -u +%Y-%m-%dT%H:%M:%SZ): $*" >&2; }
manifest_field() { sed -n "s/^  \"$1\": *\([^,]*\),*$/\1/p" "$out/manifest.json" | head -n1; }

if [ ! -f "$out/manifest.json" ]; then
  if [ -d "$out" ] && [ -n "$(ls -A "$out")" ]; then
    # A first night killed before its first manifest: morphgen resumes a folder holding
    # only that run's own first files and refuses anything else.
    step "generate $campaign -> $out (first night, resuming a killed start)"
    "$bin" generate "$campaign" --out "$out" --resume --quiet "${threads[@]}"
  else
    step "generate $campaign -> $out (first night)"
    "$bin" generate "$campaign" --out "$out" --quiet "${threads[@]}"
  fi
else
  if [ "$(manifest_field complete)" != "true" ]; then
    step "finish the interrupted run in $out (--resume)"
    "$bin" generate "$campaign" --out "$out" --resume --quiet "${threads[@]}"
  fi
  have="$(manifest_field samples)"
  [[ "$have" =~ ^[0-9]{1,18}$ ]] || { echo "nightly: $out/manifest.json: samples \"$have\" is not a sample count" >&2; exit 2; }
  want=$((10#$have + per_night))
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
