#!/usr/bin/env bash
# Target F–δ design end to end: generate program -> F–δ curves, train the surrogate, invert
# it for the prescribed curves and the energy-optimal program, verify each by `morphgen run`
# (docs/photopolymerization.md, "Target F–δ design").
#
#   scripts/inverse_design/fdelta_run.sh [--quick] [--out DIR] [--bin MORPHGEN] [--threads N]
#
#   full:    configs/photo_program_cantilever.toml (256 samples), 4000 training steps
#   --quick: the same campaign with 64 samples, 1500 steps, 8 starts (CI: tests/fdelta_design.rs)
#
# The binary is --bin, else $MORPHGEN, else target/release/morphgen. Python: $MORPHGEN_PYTHON
# (default python3) with numpy, pyarrow, jax, equinox and optax (scripts/requirements.txt).
# Writes DIR/dataset and DIR/design/report.json; an existing DIR/dataset is resumed.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
quick=0
out=""
bin="${MORPHGEN:-$root/target/release/morphgen}"
threads=""
while [ $# -gt 0 ]; do
  case "$1" in
    --quick) quick=1 ;;
    --out) out="$2"; shift ;;
    --bin) bin="$2"; shift ;;
    --threads) threads="$2"; shift ;;
    -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
    *) echo "unknown argument: $1" >&2; exit 2 ;;
  esac
  shift
done
py="${MORPHGEN_PYTHON:-python3}"
export PYTHONDONTWRITEBYTECODE=1
[ -x "$bin" ] || { echo "morphgen binary not found: $bin (build with cargo build --release, or --bin)" >&2; exit 2; }
campaign="$root/configs/photo_program_cantilever.toml"
if [ "$quick" = 1 ]; then
  out="${out:-$root/out/fdelta_design_quick}"
  mkdir -p "$out"
  # The shipped campaign with fewer samples (same seed, box and fixed parameters).
  sed -e 's/^samples = .*/samples = 64/' -e 's/^name = .*/name = "photo_program_cantilever_quick"/' \
    -e 's/^shard_rows = .*/shard_rows = 32/' -e 's/^row_group_rows = .*/row_group_rows = 32/' \
    "$campaign" > "$out/campaign.toml"
  campaign="$out/campaign.toml"
  design_args=(--steps 1500 --starts 8 --invert-steps 300)
else
  out="${out:-$root/out/fdelta_design}"
  mkdir -p "$out"
  design_args=(--steps 4000 --starts 32 --invert-steps 400)
fi
gen_args=(generate "$campaign" --out "$out/dataset" --quiet --resume)
[ -n "$threads" ] && gen_args+=(--threads "$threads")
t0=$(date +%s.%N)
echo "== generate ($(basename "$campaign"))"
"$bin" "${gen_args[@]}"
t1=$(date +%s.%N)
echo "== train, invert, verify"
"$py" "$here/fdelta_design.py" --dataset "$out/dataset" --out "$out/design" --bin "$bin" "${design_args[@]}"
t2=$(date +%s.%N)
awk -v a="$t0" -v b="$t1" -v c="$t2" -v o="$out" 'BEGIN { printf "generate %.1f s, design %.1f s -> %s/design/report.json\n", b - a, c - b, o }'
