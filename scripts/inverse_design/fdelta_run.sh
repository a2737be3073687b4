#!/usr/bin/env bash
# Target F–δ design end to end (docs/photopolymerization.md, "Target F–δ design"):
#   cantilever: configs/photo_program_cantilever.toml -> surrogate -> a linear and a
#               stiffening target curve and the least-Γ 3-layer program of a stiffness;
#   tension:    configs/photo_program_tension.toml -> surrogate -> a softening target;
#   energy:     configs/photo_energy_tension.toml -> surrogate of δ' -> photo_optimize's
#               problem (Eq. 5.22), against `morphgen run configs/photo_optimize.toml`.
# Every proposal is verified by `morphgen run`.
#
#   scripts/inverse_design/fdelta_run.sh [--quick] [--out DIR] [--bin MORPHGEN] [--threads N]
#
#   full:    256 + 256 + 64 samples, the optimizer as shipped
#   --quick: 64 + 64 + 32 samples, fewer steps and starts, the optimizer for a = 1 only
#            without its map (CI: tests/fdelta_design.rs)
#
# The binary is --bin, else $MORPHGEN, else target/release/morphgen. Python: $MORPHGEN_PYTHON
# (default python3) with numpy, pyarrow, jax, equinox and optax (scripts/requirements.txt).
# Writes DIR/dataset and DIR/design/report.json; an existing DIR/dataset is resumed.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
threads=""
. "$here/run_args.sh"
parse_run_args 2,19 "$@"
# The campaign $1 written to $out/$2.toml with $3 samples (same seed, box and fixed parameters).
resized() {
  sed -e "s/^samples = .*/samples = $3/" -e "s/^name = .*/name = \"$2\"/" \
    -e 's/^shard_rows = .*/shard_rows = 32/' -e 's/^row_group_rows = .*/row_group_rows = 32/' \
    "$root/configs/$1.toml" > "$out/$2.toml"
  echo "$out/$2.toml"
}
if [ "$quick" = 1 ]; then
  out="${out:-$root/out/fdelta_design_quick}"
  mkdir -p "$out"
  cantilever=$(resized photo_program_cantilever cantilever 64)
  tension=$(resized photo_program_tension tension 64)
  energy=$(resized photo_energy_tension energy 32)
  design_args=(--steps 1500 --starts 8 --invert-steps 300)
  energy_args=(--steps 1500)
  optimize_args=(--set 'optimize.weights=[1.0]' --set map.points=2 --set output.fields=false)
else
  out="${out:-$root/out/fdelta_design}"
  mkdir -p "$out"
  cantilever="$root/configs/photo_program_cantilever.toml"
  tension="$root/configs/photo_program_tension.toml"
  energy="$root/configs/photo_energy_tension.toml"
  design_args=(--steps 4000 --starts 32 --invert-steps 400)
  energy_args=(--steps 3000)
  optimize_args=(--set output.fields=false)
fi
th=()
[ -n "$threads" ] && th=(--threads "$threads")
now() { date +%s.%N; }
lap() { awk -v a="$1" -v b="$(now)" -v w="$2" 'BEGIN { printf "   %s: %.1f s\n", w, b - a }'; }
for c in cantilever tension energy; do
  t=$(now)
  echo "== generate $c"
  "$bin" generate "${!c}" --out "$out/$c/dataset" --quiet --resume "${th[@]}"
  lap "$t" "generate $c"
done
t=$(now)
echo "== cantilever: linear and stiffening targets, least-Γ program"
"$py" -m inverse_design.fdelta_design --dataset "$out/cantilever/dataset" --out "$out/cantilever/design" --bin "$bin" \
  --targets linear,power:0.99 --energy "${design_args[@]}"
lap "$t" "cantilever design"
t=$(now)
echo "== tension: softening target"
"$py" -m inverse_design.fdelta_design --dataset "$out/tension/dataset" --out "$out/tension/design" --bin "$bin" \
  --targets power:1.055 "${design_args[@]}"
lap "$t" "tension design"
t=$(now)
echo "== photo_optimize (the reference search)"
"$bin" run "$root/configs/photo_optimize.toml" --out "$out/energy/photo_optimize" "${optimize_args[@]}" > /dev/null
lap "$t" "photo_optimize"
t=$(now)
echo "== energy-optimal process through the surrogate"
"$py" -m inverse_design.fdelta_energy --dataset "$out/energy/dataset" --optimize "$out/energy/photo_optimize" \
  --out "$out/energy/design" --bin "$bin" "${energy_args[@]}"
lap "$t" "energy design"
echo "-> $out/{cantilever,tension}/design/report.json, $out/energy/design/report.json"
