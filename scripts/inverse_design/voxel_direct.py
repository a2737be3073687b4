"""The same genetic search run directly on the FE model (docs/inverse-design.md, "Cost
against direct search").

    PYTHONPATH=scripts python -m inverse_design.voxel_direct --dataset DIR --bin MORPHGEN --out OUT --target arc \
        --surrogate-report INVERT/report.json [--pop 32] [--budget-s 600] [--max-evals 640]

Every generation is one `table` campaign of `--pop` designs simulated with the FE model
(the dataset's campaign, fidelity and outputs); selection, crossover and mutation are
voxel_invert.py's, the fitness is the exact FE error of the target (Hausdorff distance,
% of L). The initial population is drawn at random from the campaign's letters (no
dataset is used: the direct search needs none). It stops when its wall time reaches
`--budget-s` (the surrogate pipeline's: dataset + training + search + verification, from
the run script), when it has spent `--max-evals` simulations, or when it matches the
surrogate pipeline's error for the target at the same (the dataset's) fidelity. The
report has its error against FE evaluations and wall time and the ratios to the surrogate
pipeline; its best design is re-run at the pipeline's verification fidelity too.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from . import voxel as vc
from . import voxel_invert as vi


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", required=True, help="the surrogate's dataset (its campaign defines the design space)")
    ap.add_argument("--bin", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--target", default="arc")
    ap.add_argument("--surrogate-report", required=True, help="voxel_invert.py's report.json")
    ap.add_argument("--pipeline-seconds", type=float, required=True,
                    help="wall time of dataset + training + surrogate search + verification")
    ap.add_argument("--pipeline-fe-samples", type=int, required=True,
                    help="FE simulations of the surrogate pipeline (dataset rows + verified designs)")
    ap.add_argument("--pop", type=int, default=32)
    ap.add_argument("--budget-s", type=float, default=0.0, help="wall-time cap (0: --pipeline-seconds)")
    ap.add_argument("--max-evals", type=int, default=640)
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()

    space = vc.Space.from_dataset(args.dataset)
    with open(args.surrogate_report) as fh:
        sur = json.load(fh)
    x_te, y_te, _ = space.load(args.dataset, "test")
    target = vi.make_targets(space, [args.target], 1, x_te, y_te, os.path.join(vc.HERE, "hand_drawn_curve.csv"))[0]
    goal = next((t for t in sur["targets"] if t["name"] == target["name"]), None)
    if goal is None or goal.get("verified_pct_L") is None:
        raise SystemExit(f"the surrogate report has no verified result for target {target['name']!r}")
    # Like for like: the direct search runs at the dataset's fidelity, so its goal is the
    # pipeline's error at that fidelity; both winners are re-run at the converged one below.
    goal_pct = goal.get("search_fidelity_pct_L", goal["verified_pct_L"])
    budget = args.budget_s or args.pipeline_seconds
    os.makedirs(args.out, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    nc = np.asarray(space.n_choices)

    def random(m):
        return np.stack([rng.integers(0, c, (m, space.ny, space.nx)) for c in nc], 1).astype(np.int32)

    cache = {}

    def fe_score(designs, gen):
        """FE errors of designs (simulating only those not seen before); NaN (failed) -> inf."""
        new = [d for d in {d.tobytes(): d for d in designs}.values() if d.tobytes() not in cache]
        if new:
            sh, _, _ = vc.simulate(space, np.stack(new), os.path.join(args.out, f"gen_{gen:03d}"), args.bin,
                                   args.threads or None, name=f"direct_{gen}")
            for d, e in zip(new, vi.fe_error(sh, target)):
                cache[d.tobytes()] = float(e) if np.isfinite(e) else np.inf
        return np.array([cache[d.tobytes()] for d in designs]), len(new)

    t0 = time.time()
    p = random(args.pop)
    s, n_new = fe_score(p, 0)
    evals = n_new
    hist = [{"generation": 0, "fe_evals": evals, "seconds": time.time() - t0, "best_pct_L": 100 * float(s.min())}]
    print(f"  direct gen 0: {evals} FE runs, best {100 * s.min():.2f} % L ({time.time() - t0:.0f} s)")
    shape = (len(nc), space.ny, space.nx)
    rate = 1.5 / np.prod(shape)
    gen = 0
    reached = None
    while True:
        if 100 * s.min() <= goal_pct and reached is None:
            reached = hist[-1]
        if reached or time.time() - t0 >= budget or evals + args.pop > args.max_evals:
            break
        gen += 1
        order = np.argsort(s, kind="stable")
        m = args.pop - 2
        a, b = rng.integers(0, args.pop, (m, 3)), rng.integers(0, args.pop, (m, 3))
        pa, pb = p[a[np.arange(m), s[a].argmin(1)]], p[b[np.arange(m), s[b].argmin(1)]]
        child = np.where(rng.random((m, 1, space.ny, space.nx)) < 0.5, pa, pb)
        child = np.where(rng.random((m,) + shape) < rate, random(m), child)
        p = np.concatenate([p[order[:2]], child]).astype(np.int32)
        s, n_new = fe_score(p, gen)
        evals += n_new
        hist.append({"generation": gen, "fe_evals": evals, "seconds": time.time() - t0, "best_pct_L": 100 * float(s.min())})
        print(f"  direct gen {gen}: {evals} FE runs, best {100 * s.min():.2f} % L ({time.time() - t0:.0f} s)")
    wall = time.time() - t0
    best = hist[-1]
    # The best design found, re-run at the fidelity the pipeline's designs are verified at.
    best_design = p[int(np.argmin(s))]
    vf = sur.get("verified_fidelity") or {"preset": "reference", "mesh": None}
    sh, _, _ = vc.simulate(space, best_design[None], os.path.join(args.out, "verify_converged"), args.bin,
                           args.threads or None, name="direct_converged", fidelity=vf["preset"], mesh=vf.get("mesh"))
    e_conv = float(vi.fe_error(sh, target)[0])
    best_converged = 100 * e_conv if np.isfinite(e_conv) else None
    report = {
        "target": target["name"], "pop": args.pop, "budget_seconds": budget, "max_evals": args.max_evals,
        "search_fidelity": vc.campaign_fidelity(space), "verified_fidelity": vf,
        "direct": {"fe_evals": evals, "seconds": wall, "best_pct_L": best["best_pct_L"], "history": hist,
                   "matched_surrogate": reached is not None, "best_verified_pct_L": best_converged},
        "surrogate_pipeline": {"search_fidelity_pct_L": goal_pct, "verified_pct_L": goal.get("verified_pct_L"),
                               "seconds": args.pipeline_seconds, "fe_samples": args.pipeline_fe_samples},
        "ratios": {
            "error_direct_over_surrogate": best["best_pct_L"] / goal_pct if goal_pct > 0 else None,
            "seconds_direct_over_surrogate": wall / args.pipeline_seconds,
            "fe_evals_direct_over_surrogate": evals / args.pipeline_fe_samples,
        },
    }
    if reached:
        report["direct"]["matched_at"] = reached
    with open(os.path.join(args.out, "report.json"), "w") as fh:
        json.dump(report, fh, indent=2)
    r = report["ratios"]
    print(f"  direct FE search on {target['name']}: {best['best_pct_L']:.2f} % L after {evals} FE runs, {wall:.0f} s; "
          f"surrogate pipeline {goal_pct:.2f} % L with {args.pipeline_fe_samples} FE runs, {args.pipeline_seconds:.0f} s "
          f"(error ratio {r['error_direct_over_surrogate']:.2f}, time ratio {r['seconds_direct_over_surrogate']:.2f}; "
          f"errors at {vc.campaign_fidelity(space)}); at {vf['preset']}: direct "
          f"{'—' if best_converged is None else f'{best_converged:.2f}'} % L, pipeline "
          f"{'—' if goal.get('verified_pct_L') is None else format(goal['verified_pct_L'], '.2f')} % L")


if __name__ == "__main__":
    main()
