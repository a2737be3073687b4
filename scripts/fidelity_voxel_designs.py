"""Fidelity of the voxel-beam presets over the inverse-design campaigns' own designs
(docs/fidelity.md, "lce_voxel_beam over the design campaigns").

    python scripts/fidelity_voxel_designs.py --bin target/release/morphgen --out out/fidelity_voxel \
        [--campaign configs/voxel_beam.toml:12 --campaign configs/voxel_beam_inks.toml:12 ...] [--threads 2]

For each campaign the first N designs of its own design (the campaign with `samples = N`)
are generated at every level, each level one `morphgen generate` of the campaign with
`fidelity` and `[fixed.mesh]` set:

- draft, standard, reference: the scene's presets (reference: 4 × 4 Q9 cells per voxel);
- `coarse`: the reference preset with 2 × 2 cells per voxel, half reference's in both
  directions at the same steps;
- `fine` (8 × 8 per voxel) and `cubic` (4 × 4 Q16), on request only: on the two-ink
  designs tried they fail (Newton at `solver.min_step` inside the transition) after
  150–270 s a row.

The yardstick is the reference preset. Its own error on a design is bounded by the
distance between its shape and the coarse one: with convergence of order p >= 1 under
halving of the cells, the reference is off the converged shape by that distance / (2^p − 1)
at most. Error of a level on a design: the largest distance between its midline points
and the reference ones over every shape temperature, % of L (the inverse-design held-out
metric). The report gives mean and max over the designs per campaign and level, writes
`fidelity_voxel.json` and prints markdown tables. A design that fails at any level is
counted and left out.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import time
import tomllib

import numpy as np

import morphgen_data  # scripts/, this script's folder, is first on the import path
from inverse_design.campaign import toml_value

HERE = os.path.dirname(os.path.abspath(__file__))

LEVELS = {
    "draft": ("draft", None),
    "standard": ("standard", None),
    "reference": ("reference", None),
    "coarse": ("reference", (2, 2)),
    "fine": ("reference", (8, 8)),
    "cubic": ("reference", "cubic"),
}
# Newton's relative tolerance on the 8 × 8 mesh: the default 1e-9 stalls at round-off
# there (residual ~3e-8 of its scale), and 1e-7 moves the shapes by far less than the
# discretisation error measured.
FINE_REL_TOL = 1e-7


def campaign_text(c: dict, n: int, preset: str, mesh) -> str:
    camp = dict(c["campaign"])
    camp["samples"] = n
    camp["fidelity"] = preset
    camp["shard_rows"] = n
    camp["row_group_rows"] = n
    camp["name"] = f"{camp['name']}_fidelity"
    lines = ["[campaign]"] + [f"{k} = {toml_value(v)}" for k, v in camp.items()]
    fixed = {s: dict(t) for s, t in c.get("fixed", {}).items()}
    if mesh == "cubic":
        fixed.setdefault("mesh", {})["order"] = "cubic"
    elif mesh:
        fixed.setdefault("mesh", {}).update({"cells_x": mesh[0], "cells_y": mesh[1]})
        if mesh[0] * mesh[1] > 16:
            fixed.setdefault("solver", {})["rel_tol"] = FINE_REL_TOL
    for sec, tab in fixed.items():
        lines += ["", f"[fixed.{sec}]"] + [f"{k} = {toml_value(v)}" for k, v in tab.items()]
    for key, spec in c.get("sample", {}).items():
        lines += ["", f'[sample."{key}"]'] + [f"{k} = {toml_value(v)}" for k, v in spec.items()]
    lines += ["", "[outputs]", 'arrays = ["shape"]', ""]
    return "\n".join(lines)


def run_level(binary, c, n, level, out, threads):
    preset, mesh = LEVELS[level]
    d = os.path.join(out, level)
    os.makedirs(d, exist_ok=True)
    cfg = os.path.join(d, "campaign.toml")
    with open(cfg, "w") as fh:
        fh.write(campaign_text(c, n, preset, mesh))
    data = os.path.join(d, "dataset")
    t0 = time.time()
    p = subprocess.run([binary, "generate", cfg, "--out", data, "--quiet", "--resume", "--threads", str(threads)],
                       capture_output=True, text=True)
    wall = time.time() - t0
    if p.returncode != 0:
        raise SystemExit(f"{cfg}: generate failed\n{p.stdout}\n{p.stderr}")
    keys = [k for k in ("design.voxels", "design.inks") if k in c.get("sample", {})]
    a = morphgen_data.load_numpy(data, keys + ["array.shape", "geometry.length", "wall_time_s", "status"], status=None)
    shapes = np.full((n,) + a["array.shape"].shape[1:], np.nan)
    idx = a["index"].astype(int)
    ok = np.array([str(s) == "ok" for s in a["status"]])
    shapes[idx[ok]] = a["array.shape"][ok] / a["geometry.length"][ok][:, None, None, None]
    designs = {k: a[k][np.argsort(idx)] for k in keys}
    return {"shapes": shapes, "designs": designs, "wall": wall, "row_seconds": float(np.sum(a["wall_time_s"])),
            "failed": int((~ok).sum())}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--campaign", action="append", default=[],
                    help="CONFIG:N, the first N designs of the campaign CONFIG (repeatable)")
    ap.add_argument("--levels", default="draft,standard,coarse,reference")
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    root = os.path.dirname(HERE)
    camps = args.campaign or [f"{root}/configs/voxel_beam.toml:12", f"{root}/configs/voxel_beam_inks.toml:12",
                              f"{root}/configs/voxel_inverse_quick.toml:8"]
    levels = args.levels.split(",")
    for lv in levels:
        if lv not in LEVELS:
            raise SystemExit(f"--levels: unknown level {lv!r}; allowed {', '.join(LEVELS)}")
    report = {"levels": {k: {"preset": v[0], "cells_per_voxel": v[1]} for k, v in LEVELS.items() if k in levels},
              "campaigns": []}
    for spec in camps:
        path, _, n = spec.rpartition(":")
        if not path or not n.isdigit() or int(n) < 1:
            raise SystemExit(f"--campaign {spec!r}: expected CONFIG:N with N >= 1")
        n = int(n)
        with open(path, "rb") as fh:
            c = tomllib.load(fh)
        name = os.path.splitext(os.path.basename(path))[0]
        out = os.path.join(args.out, name)
        res = {}
        for lv in levels:
            res[lv] = run_level(args.bin, c, n, lv, out, args.threads)
            print(f"  {name} {lv}: {res[lv]['wall']:.1f} s wall, {res[lv]['row_seconds'] / n:.2f} s a row, "
                  f"{res[lv]['failed']} failed", flush=True)
        first = res[levels[0]]["designs"]
        for lv in levels[1:]:
            for k, v in first.items():
                if not np.array_equal(v, res[lv]["designs"][k]):
                    raise SystemExit(f"{name}: level {lv} simulated other designs than {levels[0]}")
        sh = {lv: res[lv]["shapes"] for lv in levels}
        good = np.all([np.isfinite(s).all(axis=(1, 2, 3)) for s in sh.values()], axis=0)

        def dist(a, b):  # (n, K, N, 2) -> (n,) largest point distance over temperatures, % of L
            return 100 * np.linalg.norm(a - b, axis=-1).max(axis=(1, 2))

        entry = {"campaign": os.path.relpath(path, root), "designs": n, "compared": int(good.sum()),
                 "failed_at_some_level": int((~good).sum()),
                 "two_ink": "design.inks" in c.get("sample", {}), "campaign_fidelity": c["campaign"].get("fidelity", "standard"),
                 "seconds_per_row": {lv: res[lv]["row_seconds"] / n for lv in levels}}
        if "reference" not in levels:
            raise SystemExit("--levels must include reference (the yardstick)")
        conv = sh["reference"][good]
        if "coarse" in levels:
            bound = dist(sh["coarse"][good], conv)
            entry["reference_error_bound_pct_L"] = {"mean": float(bound.mean()) if good.any() else None,
                                                   "max": float(bound.max()) if good.any() else None}
        entry["error_pct_L"] = {}
        for lv in levels:
            e = dist(sh[lv][good], conv)
            if not good.any():
                continue
            entry["error_pct_L"][lv] = {"mean": float(e.mean()), "max": float(e.max()),
                                        "worst_design": int(np.flatnonzero(good)[int(np.argmax(e))]),
                                        "per_design": [float(x) for x in e]}
        report["campaigns"].append(entry)

    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "fidelity_voxel.json"), "w") as fh:
        json.dump(report, fh, indent=2)
    shown = [lv for lv in levels if lv != "reference"]
    lines = ["| campaign | designs (failed) | " + " | ".join(f"{lv} mean / max (% L)" for lv in shown)
             + " | reference's own error: bound mean / max (% L) |",
             "|---|---|" + "---|" * len(shown) + "---|"]
    for e in report["campaigns"]:
        u = e.get("reference_error_bound_pct_L")
        ok = lambda lv: lv in e["error_pct_L"]  # noqa: E731
        lines.append(f"| `{e['campaign']}` | {e['compared']} ({e['failed_at_some_level']}) | "
                     + " | ".join(f"{e['error_pct_L'][lv]['mean']:.3f} / {e['error_pct_L'][lv]['max']:.3f}" if ok(lv) else "—"
                                  for lv in shown)
                     + (f" | {u['mean']:.3f} / {u['max']:.3f} |" if u and u["mean"] is not None else " | — |"))
    lines += ["", "| campaign | " + " | ".join(f"{lv} s/row" for lv in levels) + " |", "|---|" + "---|" * len(levels)]
    for e in report["campaigns"]:
        lines.append(f"| `{e['campaign']}` | " + " | ".join(f"{e['seconds_per_row'][lv]:.2f}" for lv in levels) + " |")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
