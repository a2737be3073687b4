"""Active learning of the voxel shape surrogate against random sampling (docs/inverse-design.md,
"Active learning").

    PYTHONPATH=scripts python -m inverse_design.voxel_active --dataset DIR --bin MORPHGEN --out OUT [--start 100 --add 100 --rounds 4]

Both arms start from the same `--start` random designs (a random subset of the training
rows, drawn from the seed) and add `--add` designs per round. The pool is the rest of the training split, its FE shapes
hidden. The random arm takes pool designs in a random order (each is a random draw of the
campaign: its shapes are what simulating it gives, so the dataset's are used). The active
arm trains an ensemble of `--members` conv surrogates (different seeds) on its designs,
scores every pool design by the ensemble's disagreement (largest standard deviation of a
predicted midline point over the members, any temperature) and writes the `--add` most
disputed ones as a `table` campaign, simulates them with the FE model and appends their
shapes. After every round both arms' surrogates (a fresh ensemble each, the ensemble mean
as the prediction) are scored on the test split: mean max midline distance in % of L.
With `--seeds S` the whole comparison is repeated for S seeds (start set, pool order,
ensemble initialisations); the report gives each arm's curve averaged over the seeds, the
seeds' range and the paired difference active − random per size. Writes report.json and
active_learning.png (error against FE samples; random grey, active blue; seed means thick,
each seed thin).
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from . import plot
from . import voxel as vc

jax = vc.jax


def ensemble(space, x, y, members, steps, seed):
    models = []
    for m in range(members):
        model = vc.make_model("conv", space, jax.random.PRNGKey(seed + m))
        model, _ = vc.train(model, space, x, y, steps, min(64, len(x)), 3e-3, seed + m)
        models.append(model)
    return models


def predict_all(models, space, x):
    return np.stack([vc.predict(m, space, x) for m in models])  # (M, rows, K, N, 2)


def one_seed(args, space, x_tr, y_tr, x_te, y_te, seed):
    """Both arms from one seed's start set; returns their curves, the active arm's FE
    seconds and the largest table-rerun difference."""
    rng = np.random.default_rng(seed)
    perm = rng.permutation(len(x_tr))
    start, pool = perm[: args.start], perm[args.start:]
    arms = {"random": {"x": x_tr[start], "y": y_tr[start], "curve": []},
            "active": {"x": x_tr[start], "y": y_tr[start], "curve": [], "left": np.sort(pool)}}
    fe_seconds, mismatch = 0.0, 0.0
    for rnd in range(args.rounds + 1):
        for name, arm in arms.items():
            models = ensemble(space, arm["x"], arm["y"], args.members, args.steps, seed * 1000 + 100 * rnd)
            pred = predict_all(models, space, x_te).mean(0)
            err = vc.pointwise_max(pred, y_te)  # (rows, K)
            arm["curve"].append({"fe_samples": len(arm["x"]), "mean_pct_L": 100 * float(err.mean()),
                                 "p95_pct_L": 100 * float(np.percentile(err.max(-1), 95))})
            print(f"  seed {seed}, {name}, {len(arm['x'])} FE samples: held-out mean max distance "
                  f"{100 * err.mean():.2f} % L")
            if rnd == args.rounds:
                continue
            if name == "random":
                take = pool[rnd * args.add:(rnd + 1) * args.add]
                arm["x"] = np.concatenate([arm["x"], x_tr[take]])
                arm["y"] = np.concatenate([arm["y"], y_tr[take]])
            else:
                left = arm["left"]
                spread = predict_all(models, space, x_tr[left]).std(0)  # (rows, K, N, 2)
                dis = np.linalg.norm(spread, axis=-1).max(axis=(1, 2))
                pick = left[np.argsort(-dis, kind="stable")[: args.add]]
                arm["left"] = np.setdiff1d(left, pick)
                shapes, _, wall = vc.simulate(space, x_tr[pick], os.path.join(args.out, f"seed_{seed}_round_{rnd + 1}"),
                                              args.bin, args.threads or None, name=f"active_{seed}_{rnd + 1}")
                fe_seconds += wall
                ok = np.isfinite(shapes).all(axis=(1, 2, 3))
                # The table campaign reruns dataset designs: its shapes must be the dataset's.
                mismatch = max(mismatch, float(np.abs(shapes[ok] - y_tr[pick][ok]).max(initial=0.0)))
                arm["x"] = np.concatenate([arm["x"], x_tr[pick][ok]])
                arm["y"] = np.concatenate([arm["y"], shapes[ok]])
    return {"random": arms["random"]["curve"], "active": arms["active"]["curve"]}, fe_seconds, mismatch


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--bin", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--start", type=int, default=100)
    ap.add_argument("--add", type=int, default=100)
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--members", type=int, default=3)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--seed", type=int, default=0, help="first seed")
    ap.add_argument("--seeds", type=int, default=1, help="repetitions with seeds seed, seed + 1, ...")
    args = ap.parse_args()

    space = vc.Space.from_dataset(args.dataset)
    x_tr, y_tr, _ = space.load(args.dataset, "train")
    x_te, y_te, _ = space.load(args.dataset, "test")
    need = args.start + args.add * args.rounds
    if need > len(x_tr):
        raise SystemExit(f"--start + --add × --rounds = {need} exceeds the {len(x_tr)} training designs of the pool")
    os.makedirs(args.out, exist_ok=True)
    t0 = time.time()
    runs, fe_seconds, mismatch = [], 0.0, 0.0
    for seed in range(args.seed, args.seed + args.seeds):
        curves, fe_s, mis = one_seed(args, space, x_tr, y_tr, x_te, y_te, seed)
        runs.append({"seed": seed, **curves})
        fe_seconds += fe_s
        mismatch = max(mismatch, mis)

    # Per arm and size: the mean over seeds, with the seeds' range and the paired
    # difference active − random (same start set and test split per seed).
    def summary(arm):
        rows = []
        for k, first in enumerate(runs[0][arm]):
            vals = np.array([[r[arm][k]["mean_pct_L"], r[arm][k]["p95_pct_L"]] for r in runs])
            diff = np.array([r["active"][k]["mean_pct_L"] - r["random"][k]["mean_pct_L"] for r in runs])
            rows.append({"fe_samples": first["fe_samples"], "mean_pct_L": float(vals[:, 0].mean()),
                         "p95_pct_L": float(vals[:, 1].mean()), "mean_range_pct_L": [float(vals[:, 0].min()),
                                                                                     float(vals[:, 0].max())],
                         "active_minus_random_mean_pct_L": [float(diff.min()), float(diff.max())]})
        return rows

    report = {"start": args.start, "add": args.add, "rounds": args.rounds, "members": args.members,
              "steps": args.steps, "seeds": [r["seed"] for r in runs], "seconds": time.time() - t0,
              "fe_seconds_active": fe_seconds, "table_rerun_max_abs_diff_L": mismatch,
              "random": summary("random"), "active": summary("active"), "per_seed": runs}
    with open(os.path.join(args.out, "report.json"), "w") as fh:
        json.dump(report, fh, indent=2)

    # The curve as a picture: the seed mean thick, each seed thin.
    plot.learning_curves(os.path.join(args.out, "active_learning.png"), {
        name: {"color": color, "mean": [(p["fe_samples"], p["mean_pct_L"]) for p in report[name]],
               "seeds": [[(p["fe_samples"], p["mean_pct_L"]) for p in r[name]] for r in runs] if len(runs) > 1 else []}
        for name, color in (("random", "0.5"), ("active", "#1f77b4"))})


if __name__ == "__main__":
    main()
