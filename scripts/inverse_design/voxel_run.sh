#!/usr/bin/env bash
# Voxel-beam inverse design end to end (docs/inverse-design.md, "Voxel beams"):
# generate -> train (conv vs MLP) -> invert (genetic + softmax gradient, FE-verified at the
# dataset's preset, each target's chosen design re-run at the reference preset: the
# reported error) -> direct FE search (cost ratio) -> active learning.
#
#   scripts/inverse_design/voxel_run.sh [--quick] [--out DIR] [--bin MORPHGEN] [--threads N]
#                                       [--dataset DIR] [--inks-dataset DIR]
#
#   full:    configs/voxel_beam.toml (16 × 4 voxels {x, y, p}, 10 000 designs) for the
#            held-out, arc, S, hook, hand-drawn and unreachable targets, the direct search
#            and active learning; configs/voxel_beam_inks.toml (LTNI/HTNI inks, 3 000 designs)
#            for the two-temperature target
#   --quick: configs/voxel_inverse_quick.toml (8 × 2 voxels with inks, 320 designs, draft)
#            for everything, small searches (CI: tests/voxel_inverse_design.rs)
#   --dataset / --inks-dataset: use these generated datasets as they are (no generate;
#            e.g. a partly generated one: its complete shards)
#
# The binary is --bin, else $MORPHGEN, else target/release/morphgen. Python:
# $MORPHGEN_PYTHON (default python3) with numpy, pyarrow, jax, equinox and optax
# (scripts/requirements.txt). Writes DIR/{dataset,model,invert,direct,active} (and
# DIR/inks/{dataset,model,invert} in the full run) and DIR/report.json with every stage's
# report and wall time. An existing DIR/dataset is resumed (`generate --resume`).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
threads=2
dataset=""
inks_dataset=""
own_option() {
  case "$1" in
    --dataset) dataset="$2" ;;
    --inks-dataset) inks_dataset="$2" ;;
    *) return 1 ;;
  esac
}
. "$here/run_args.sh"
parse_run_args 2,23 "$@"
export PYTHONUNBUFFERED=1
if [ "$quick" = 1 ]; then
  out="${out:-$root/out/voxel_inverse_quick}"
  campaign="$root/configs/voxel_inverse_quick.toml"
  train_args=(--steps 1200 --batch 64)
  invert_args=(--targets reachable,arc,s,hook,drawn,two,loop --reachable 3 --pop 128 --gens 40 --starts 16
    --steps 150 --verify-top 2 --rounds 2 --refine-steps 300)
  direct_args=(--target arc --pop 16 --max-evals 384)
  active_args=(--start 40 --add 40 --rounds 2 --members 2 --steps 300)
else
  out="${out:-$root/out/voxel_inverse}"
  campaign="$root/configs/voxel_beam.toml"
  train_args=(--steps 3000 --batch 128)
  invert_args=(--targets reachable,arc,s,hook,drawn,loop --reachable 3 --pop 192 --gens 50 --starts 16
    --steps 200 --verify-top 2 --rounds 2 --refine-steps 400)
  direct_args=(--target arc --pop 24 --max-evals 480)
  active_args=(--start 100 --add 100 --rounds 3 --members 2 --steps 800 --seeds 3)
fi
mkdir -p "$out"
now() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.2f", b - a }'; }
declare -A wall

# The dataset in variable $1: as given, or campaign $2 generated (or resumed) into $3;
# the stage's wall time goes to wall[$4].
use_or_generate() {  # variable campaign default-dir name
  local t
  if [ -n "${!1}" ]; then
    echo "== using dataset ${!1} as it is"
    wall[$4]=0
    return
  fi
  printf -v "$1" '%s' "$3"
  t=$(now)
  echo "== generate $(basename "$2") -> $3"
  "$bin" generate "$2" --out "$3" --quiet --resume --threads "$threads"
  wall[$4]=$(since "$t")
}

use_or_generate dataset "$campaign" "$out/dataset" generate
t=$(now); echo "== train (conv, mlp)"
"$py" -m inverse_design.voxel_train --dataset "$dataset" --out "$out/model" "${train_args[@]}"
wall[train]=$(since "$t")
t=$(now); echo "== invert + verify"
"$py" -m inverse_design.voxel_invert --dataset "$dataset" --model "$out/model" --bin "$bin" --out "$out/invert" \
  --threads "$threads" "${invert_args[@]}"
wall[invert]=$(since "$t")

# The surrogate pipeline's cost for the direct comparison: its FE samples (dataset rows +
# verified designs) and wall time (generation as measured here; for a given dataset, the
# sum of its rows' wall times over the threads, an estimate of generating it here).
read -r gen_s fe_n <<<"$("$py" - "$dataset" "$out/invert/report.json" "$threads" "${wall[generate]}" <<'EOF'
import json, sys
import pyarrow.dataset as ds
t = ds.dataset(sys.argv[1] + "/shards", format="parquet").to_table(columns=["wall_time_s"])
inv = json.load(open(sys.argv[2]))
measured = float(sys.argv[4])
gen = measured if measured > 0 else float(sum(t.column("wall_time_s").to_pylist())) / float(sys.argv[3])
print(gen, t.num_rows + inv["verified_designs"])
EOF
)"
pipeline_s=$(awk -v a="$gen_s" -v b="${wall[train]}" -v c="${wall[invert]}" 'BEGIN { printf "%.2f", a + b + c }')
t=$(now); echo "== direct FE search (budget $pipeline_s s)"
"$py" -m inverse_design.voxel_direct --dataset "$dataset" --bin "$bin" --out "$out/direct" --threads "$threads" \
  --surrogate-report "$out/invert/report.json" --pipeline-seconds "$pipeline_s" --pipeline-fe-samples "$fe_n" \
  "${direct_args[@]}"
wall[direct]=$(since "$t")
t=$(now); echo "== active learning"
"$py" -m inverse_design.voxel_active --dataset "$dataset" --bin "$bin" --out "$out/active" --threads "$threads" \
  "${active_args[@]}"
wall[active]=$(since "$t")

# The two-ink part last: the longest generation, and independent of the stages above.
if [ "$quick" = 0 ]; then
  use_or_generate inks_dataset "$root/configs/voxel_beam_inks.toml" "$out/inks/dataset" inks_generate
  t=$(now); echo "== inks: train + invert the two-temperature target"
  "$py" -m inverse_design.voxel_train --dataset "$inks_dataset" --out "$out/inks/model" --models conv "${train_args[@]}"
  "$py" -m inverse_design.voxel_invert --dataset "$inks_dataset" --model "$out/inks/model" --bin "$bin" \
    --out "$out/inks/invert" --threads "$threads" "${invert_args[@]}" --targets two,reachable --reachable 1
  wall[inks]=$(since "$t")
fi

walls="{"
for k in "${!wall[@]}"; do walls+="\"$k\": ${wall[$k]}, "; done
walls="${walls%, }}"
"$py" - "$out" "$quick" "$walls" "$gen_s" <<'EOF'
import json, os, sys
out, quick, walls, gen_s = sys.argv[1], sys.argv[2] == "1", json.loads(sys.argv[3]), float(sys.argv[4])
rd = lambda p: json.load(open(os.path.join(out, p)))  # noqa: E731
train, inv, direct, active = rd("model/report.json"), rd("invert/report.json"), rd("direct/report.json"), rd("active/report.json")
for m in train["models"].values():
    m.pop("history", None)
keys = ("name", "kind", "about", "verified_pct_L", "verified_fidelity", "search_fidelity", "search_fidelity_pct_L",
        "model_error_exploited_pct_L", "verified_fidelity_error_pct_L", "verified_method", "search_fidelity_round_1_pct_L",
        "search_fidelity_by_method_pct_L", "closest_training", "beats_closest_training",
        "beats_closest_training_at_search_fidelity", "true_design_resimulated_pct_L", "true_design_verified_pct_L",
        "picture")
targets = [{k: t.get(k) for k in keys} for t in inv["targets"]]
report = {"mode": "quick" if quick else "full", "rows": train["rows"], "surrogates": train["models"],
          "baseline_mean_shape": train["baseline_mean_shape"], "targets": targets,
          "search_fidelity": inv["search_fidelity"], "verified_fidelity": inv["verified_fidelity"],
          "leak_check": {"main": inv["leak_check"]},
          "direct": direct, "active": active, "wall_time_s": walls, "generation_seconds_used": gen_s}
if os.path.exists(os.path.join(out, "inks/invert/report.json")):
    ink = rd("inks/invert/report.json")
    report["inks_surrogate"] = rd("inks/model/report.json")["models"]
    for m in report["inks_surrogate"].values():
        m.pop("history", None)
    report["inks_targets"] = [{k: t.get(k) for k in keys} for t in ink["targets"]]
    report["leak_check"]["inks"] = ink["leak_check"]
with open(os.path.join(out, "report.json"), "w") as fh:
    json.dump(report, fh, indent=2)
f2 = lambda v: "—" if v is None else f"{v:.2f}"  # noqa: E731
vf = inv["verified_fidelity"]
vlabel = vf["preset"] + (f" ({vf['mesh']['cells_x']} x {vf['mesh']['cells_y']} cells per voxel)" if vf.get("mesh") else "")
print(f"== done: {sum(walls.values()):.0f} s")
print(f"   held-out surrogate error, mean / p95 (% L) at " + ", ".join(f"{e['temperature_C']:g} °C" for e in report["baseline_mean_shape"]))
for name, m in list(train["models"].items()) + [("mean training shape", {"held_out": train["baseline_mean_shape"]})]:
    print(f"   {name}: " + ", ".join(f"{e['mean_pct_L']:.2f} / {e['p95_pct_L']:.2f}" for e in m["held_out"]))
print(f"   searched at {inv['search_fidelity']}, verified at {vlabel}; no held-out target in any training set: "
      f"{all(c['clean'] for c in report['leak_check'].values())}")
for t in targets + report.get("inks_targets", []):
    ct = t["closest_training"]
    print(f"   {t['name']}: verified FE {f2(t['verified_pct_L'])} % L at {vf['preset']} ({t['verified_method']}; "
          f"own error at most {f2(t['verified_fidelity_error_pct_L'])}), "
          f"{f2(t['search_fidelity_pct_L'])} at {t['search_fidelity']} (model error exploited "
          f"{f2(t['model_error_exploited_pct_L'])}); closest training design {f2(ct.get('verified_pct_L'))} at "
          f"{vf['preset']}, {f2(ct['fe_error_pct_L'])} at {t['search_fidelity']}")
d = direct["direct"]
print(f"   direct FE search on {direct['target']}: {d['best_pct_L']:.2f} % L at {direct['search_fidelity']} after "
      f"{d['fe_evals']} FE runs, {f2(d.get('best_verified_pct_L'))} at {vf['preset']}")
print(f"-> {out}/report.json")
EOF
