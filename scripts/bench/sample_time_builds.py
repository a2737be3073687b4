#!/usr/bin/env python3
"""Whole-sample time of two morphgen builds on the same settings, interleaved run by run.

    python3 scripts/bench/sample_time_two_builds.py --before A/morphgen --after B/morphgen [--repeats 3]

For each setting (the cross-link beam of configs/bench/crosslink_beam_uniform.toml on Q2
meshes from 24 x (1+1) to 112 x (3+3), the voxel beam and the hinge at their configs),
both builds run `morphgen run` alternately, `--repeats` times each, and the median of the
runs' `wall_time_s` (the sample inside the process) is printed with the Newton
iterations, the largest linear residual and the largest relative difference between the
two builds' scalar results. Standard library only.
"""

import argparse
import json
import shutil
import statistics
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

SETTINGS = [
    ("cross-link beam Q2 24×(1+1)", "configs/bench/crosslink_beam_uniform.toml", ["mesh.cells_x=24", "mesh.cells_y=1"]),
    ("cross-link beam Q2 64×(2+2)", "configs/bench/crosslink_beam_uniform.toml", ["mesh.cells_x=64", "mesh.cells_y=2"]),
    ("cross-link beam Q2 96×(2+2)", "configs/bench/crosslink_beam_uniform.toml", ["mesh.cells_x=96", "mesh.cells_y=2"]),
    ("cross-link beam Q2 112×(3+3)", "configs/bench/crosslink_beam_uniform.toml", ["mesh.cells_x=112", "mesh.cells_y=3"]),
    ("voxel beam (configs/lce_voxel_beam.toml)", "configs/lce_voxel_beam.toml", ["output.fields=false"]),
    ("hinge (configs/lce_hinge.toml)", "configs/lce_hinge.toml", ["output.fields=false"]),
]


def run(binary, config, sets):
    out = Path(tempfile.mkdtemp(prefix="morphgen_two_builds_"))
    cmd = [str(binary), "run", str(ROOT / config), "--out", str(out)]
    for s in sets:
        cmd += ["--set", s]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)}: {p.stderr}")
        return json.loads((out / "summary.json").read_text())
    finally:
        shutil.rmtree(out, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--before", type=Path, required=True)
    ap.add_argument("--after", type=Path, required=True)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    print("| setting | before (s) | after (s) | speed-up | Newton its before / after | max linear residual before / after | max rel. difference of scalars |")
    print("|---|---:|---:|---:|---|---|---:|")
    for label, config, sets in SETTINGS:
        runs = {"before": [], "after": []}
        for _ in range(a.repeats):
            for which in ("before", "after"):
                runs[which].append(run(getattr(a, which), config, sets))
        t = {k: statistics.median(r["wall_time_s"] for r in v) for k, v in runs.items()}
        sb, sa = runs["before"][0], runs["after"][0]
        diff = 0.0
        for k, vb in sb["scalars"].items():
            va = sa["scalars"].get(k)
            if isinstance(vb, (int, float)) and isinstance(va, (int, float)) and vb != 0:
                diff = max(diff, abs(va - vb) / abs(vb))
        print(f"| {label} | {t['before']:.4f} | {t['after']:.4f} | {t['before'] / t['after']:.2f}× | "
              f"{sb['solve']['newton_iterations']} / {sa['solve']['newton_iterations']} | "
              f"{sb['solve']['max_linear_residual']:.1e} / {sa['solve']['max_linear_residual']:.1e} | {diff:.1e} |",
              flush=True)


if __name__ == "__main__":
    main()
