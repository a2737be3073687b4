#!/usr/bin/env bash
# Runs every fidelity study behind docs/fidelity.md, one after the other (wall times are
# compared within each study, so nothing else should run meanwhile).
#   scripts/fidelity_all.sh [path/to/morphgen] [out folder]
set -euo pipefail
cd "$(dirname "$0")/.."
B="${1:-target/release/morphgen}"
O="${2:-out/fidelity}"
mkdir -p "$O"
run() { local name=$1; shift; "$B" fidelity "$@" --out "$O/$name" > "$O/$name.log" 2>&1; echo "$name done"; }
run lce_strip configs/lce_strip.toml
run lce_strip_crosslink configs/lce_strip_crosslink.toml
run lce_hinge configs/quickstart.toml --samples 4 --sweep 'mesh.cells_x=4,16' \
  --sweep 'solver.max_step="2.5 K","10 K"' --sweep 'heating.mode="uniform"'
for s in lce_beam lce_crosslink_beam; do
  run $s configs/fidelity/$s.toml --samples 4 --sweep 'model.beam="reissner"' \
    --sweep 'heating.mode="uniform"' --sweep 'mesh.order="linear"'
done
run photo_point configs/photo_point.toml --sweep 'kinetics.integrator="implicit","explicit"' \
  --sweep 'kinetics.tolerance=1e-3,1e-5'
run photo_cure configs/fidelity/photo_cure.toml --samples 4 --sweep 'kinetics.integrator="implicit"' \
  --sweep 'time.steps_per_spot=8' --sweep 'light.solver="fe"'
run photo_cantilever configs/fidelity/photo_cantilever.toml --samples 4 --sweep 'mesh.cells_x=30' \
  --sweep 'mesh.cells_y=10' --sweep 'kinetics.integrator="implicit"'
run photo_tension configs/fidelity/photo_tension.toml --samples 4 --sweep 'mesh.cells_x=30,60' \
  --sweep 'mesh.cells_y=5' --sweep 'kinetics.integrator="implicit"'

run photo_optimize configs/photo_optimize.toml
# The voxel-beam presets over the inverse-design campaigns' own designs (single and two
# inks, docs/fidelity.md "lce_voxel_beam over the design campaigns").
"${MORPHGEN_PYTHON:-python3}" scripts/fidelity_voxel_designs.py --bin "$B" --out "$O/voxel_designs" \
  > "$O/voxel_designs.log" 2>&1
echo "voxel_designs done"
