#!/usr/bin/env bash
# Inverse design end to end: generate -> train -> invert -> verify (docs/inverse-design.md).
#
#   scripts/inverse_design/run_all.sh [--quick] [--out DIR] [--bin MORPHGEN] [--threads N]
#
#   full:    configs/inverse_hinge.toml (512 samples), 8000 Adam steps, 5 targets
#            (2 held-out test curves, 3 designed), top 3 distinct designs simulated each
#   --quick: configs/inverse_hinge_quick.toml (64 samples), 3000 steps, 1 held-out target
#            (CI: tests/inverse_design.rs)
#
# The binary is --bin, else $MORPHGEN, else target/release/morphgen. Python: $PYTHON or
# $MORPHGEN_PYTHON (default python3) with numpy, pyarrow and jax (scripts/requirements.txt;
# scripts/test makes .venv with them). Writes DIR/dataset,
# DIR/model (surrogate + training report), DIR/invert (designs, configs, simulations) and
# DIR/report.json (training + inversion reports and the wall time of every stage).
# An existing DIR/dataset is resumed (`generate --resume`), so a rerun only retrains and
# re-inverts.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
threads=""
. "$here/run_args.sh"
parse_run_args 2,16 "$@"
if [ "$quick" = 1 ]; then
  campaign="$root/configs/inverse_hinge_quick.toml"
  out="${out:-$root/out/inverse_design_quick}"
  train_args=(--steps 3000 --eval-every 100)
  invert_args=(--heldout 1 --starts 16 --warm 2 --steps 300 --verify-top 1)
else
  campaign="$root/configs/inverse_hinge.toml"
  out="${out:-$root/out/inverse_design}"
  train_args=(--steps 8000 --eval-every 100)
  invert_args=(--heldout 2 --starts 64 --warm 4 --steps 400 --verify-top 3
    --spec "60 deg at 70 degC=70:60"
    --spec "45 deg at 45 degC, 100 deg at 60 degC, 160 deg at 90 degC=45:45,60:100,90:160"
    --spec "late and steep (outside the box)=45:5,75:90,110:150")
fi
mkdir -p "$out"
gen_args=(generate "$campaign" --out "$out/dataset" --quiet --resume)
[ -n "$threads" ] && gen_args+=(--threads "$threads")

now() { date +%s.%N; }
t0=$(now)
echo "== generate ($(basename "$campaign"))"
"$bin" "${gen_args[@]}"
t1=$(now)
echo "== train"
"$py" -m inverse_design.train --dataset "$out/dataset" --out "$out/model" "${train_args[@]}"
t2=$(now)
echo "== invert + verify"
"$py" -m inverse_design.invert --dataset "$out/dataset" --model "$out/model" --bin "$bin" --out "$out/invert" \
  "${invert_args[@]}"
t3=$(now)

"$py" - "$out" "$quick" "$t0" "$t1" "$t2" "$t3" <<'EOF'
import json, os, sys
out, quick, t0, t1, t2, t3 = sys.argv[1], sys.argv[2] == "1", *map(float, sys.argv[3:])
train = json.load(open(os.path.join(out, "model", "report.json")))
inv = json.load(open(os.path.join(out, "invert", "report.json")))
train.pop("history", None)
report = {
    "mode": "quick" if quick else "full",
    "surrogate": train,
    "inversion": inv,
    "held_out_rmse_deg": train["test_rmse_deg"],
    "held_out_relative_rmse": train["test_relative_rmse"],
    "targets": [{"name": t["name"], "kind": t["kind"],
                 "design": t["proposed"]["design_written"],
                 "surrogate_rmse_deg": t["proposed"]["surrogate_rmse_deg"],
                 "simulated_rmse_deg": t["proposed"]["simulated_rmse_deg"],
                 "baseline_mean_curve_rmse_deg": t["baseline_mean_curve_rmse_deg"],
                 "baseline_best_train_row_rmse_deg": t["baseline_best_train_row"]["rmse_deg"]}
                for t in inv["targets"]],
    "wall_time_s": {"generate": t1 - t0, "train": t2 - t1, "invert_verify": t3 - t2, "total": t3 - t0},
}
with open(os.path.join(out, "report.json"), "w") as fh:
    json.dump(report, fh, indent=2)
w = report["wall_time_s"]
print(f"== done in {w['total']:.1f} s (generate {w['generate']:.1f}, train {w['train']:.1f}, "
      f"invert+verify {w['invert_verify']:.1f}); held-out RMSE {train['test_rmse_deg']:.3f} deg")
for t in report["targets"]:
    print(f"   {t['name']}: surrogate {t['surrogate_rmse_deg']:.3f} deg, simulated {t['simulated_rmse_deg']:.3f} deg "
          f"(mean-curve baseline {t['baseline_mean_curve_rmse_deg']:.2f} deg)")
print(f"-> {out}/report.json")
EOF
