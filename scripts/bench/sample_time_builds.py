#!/usr/bin/env python3
"""Whole-sample time of several morphgen builds on the same settings, interleaved run by run.

    python3 scripts/bench/sample_time_builds.py --build base=A/morphgen --build lever=B/morphgen ... [--repeats 3]

The builds are given in order, each usually one lever more than the one before (the
levers' before/after of docs/performance.md). For each setting (the cross-link beam of
configs/bench/crosslink_beam_uniform.toml on Q2 meshes from 24 x (1+1) to 112 x (3+3) and
Q3 meshes, the voxel beam and the hinge at their configs), every build runs `morphgen run`
in turn, `--repeats` rounds, and the median of the runs' `wall_time_s` (the sample inside
the process) is printed with the Newton iterations and each build's speed-up over the one
before and over the first; the largest relative difference of any build's scalar results
from the first build's checks that the levers change no answer beyond the Newton
tolerance. A build that refuses a setting (an older one without Q3) shows "—".
Standard library only.
"""

import argparse
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from morphgen_runs import morphgen_run  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]

SETTINGS = [
    ("cross-link beam Q2 24×(1+1)", "configs/bench/crosslink_beam_uniform.toml", ["mesh.cells_x=24", "mesh.cells_y=1"]),
    ("cross-link beam Q2 64×(2+2)", "configs/bench/crosslink_beam_uniform.toml", ["mesh.cells_x=64", "mesh.cells_y=2"]),
    ("cross-link beam Q2 96×(2+2)", "configs/bench/crosslink_beam_uniform.toml", ["mesh.cells_x=96", "mesh.cells_y=2"]),
    ("cross-link beam Q2 112×(3+3)", "configs/bench/crosslink_beam_uniform.toml", ["mesh.cells_x=112", "mesh.cells_y=3"]),
    ("cross-link beam Q3 16×(1+1)", "configs/bench/crosslink_beam_uniform.toml",
     ['mesh.order="cubic"', "mesh.cells_x=16", "mesh.cells_y=1"]),
    ("cross-link beam Q3 32×(1+1)", "configs/bench/crosslink_beam_uniform.toml",
     ['mesh.order="cubic"', "mesh.cells_x=32", "mesh.cells_y=1"]),
    ("voxel beam (configs/lce_voxel_beam.toml)", "configs/lce_voxel_beam.toml", ["output.fields=false"]),
    ("hinge (configs/lce_hinge.toml)", "configs/lce_hinge.toml", ["output.fields=false"]),
]


def run(binary, config, sets):
    with morphgen_run(binary, ROOT / config, sets) as (_, summary, _):
        return summary


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", action="append", required=True, metavar="NAME=PATH",
                    help="a build, in order (repeat; at least two)")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    builds = []
    for b in a.build:
        name, sep, path = b.partition("=")
        if not sep or not Path(path).is_file():
            raise SystemExit(f"--build {b!r}: expected NAME=PATH to a morphgen binary")
        builds.append((name, Path(path)))
    if len(builds) < 2:
        raise SystemExit("--build: give at least two builds")
    names = [n for n, _ in builds]
    print("| setting | " + " | ".join(f"{n} (s, its)" for n in names) + " | " +
          " | ".join(f"{n} / {p}" for p, n in zip(names, names[1:])) + f" | {names[-1]} / {names[0]} | "
          "max rel. difference of scalars |")
    print("|---|" + "---:|" * (2 * len(names) - 1) + "---:|")
    for label, config, sets in SETTINGS:
        runs = {n: [] for n in names}
        for _ in range(a.repeats):
            for n, path in builds:
                if runs[n] is None:
                    continue
                try:
                    runs[n].append(run(path, config, sets))
                except RuntimeError:
                    runs[n] = None
        ok = [n for n in names if runs[n]]
        t = {n: statistics.median(r["wall_time_s"] for r in runs[n]) for n in ok}
        its = {n: runs[n][0]["solve"]["newton_iterations"] for n in ok}
        diff = 0.0
        if ok:
            first = runs[ok[0]][0]["scalars"]
            for n in ok[1:]:
                for k, vb in first.items():
                    va = runs[n][0]["scalars"].get(k)
                    if isinstance(vb, (int, float)) and isinstance(va, (int, float)) and vb != 0:
                        diff = max(diff, abs(va - vb) / abs(vb))
        cells = [f"{t[n]:.4f}, {its[n]}" if n in t else "—" for n in names]
        ratio = lambda p, n: f"{t[p] / t[n]:.2f}×" if p in t and n in t else "—"  # noqa: E731
        steps = [ratio(p, n) for p, n in zip(names, names[1:])]
        print(f"| {label} | " + " | ".join(cells) + " | " + " | ".join(steps) +
              f" | {ratio(ok[0] if ok else names[0], names[-1])} | {diff:.1e} |", flush=True)


if __name__ == "__main__":
    main()
