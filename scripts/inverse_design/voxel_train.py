"""Train the voxel-beam shape surrogates (docs/inverse-design.md, "Voxel beams").

    PYTHONPATH=scripts python -m inverse_design.voxel_train --dataset DIR --out MODEL_DIR [--steps 4000] [--models conv,mlp]

Both models map a design (n_y × n_x voxels, each a director letter and, where the campaign
samples inks, an ink letter) to the midline at every shape temperature, (K, N, 2) / L:
`conv`, a 1-D CNN over the voxel columns that outputs per-segment turning and stretch and
integrates them from the clamp, and `mlp`, a plain MLP over the flattened voxels that
outputs the points. Trained on the dataset's `train` split with optax AdamW, the
checkpoint with the lowest `val` error kept; the report gives the held-out (`test`) error
per temperature: mean and 95th percentile of the largest distance between predicted and
FE midline points, in % of L.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from . import voxel as vc


def held_out(pred, true, temps):
    d = vc.pointwise_max(pred, true)  # (rows, K)
    return [{"temperature_C": t, "mean_pct_L": 100 * float(d[:, k].mean()),
             "p95_pct_L": 100 * float(np.percentile(d[:, k], 95)), "max_pct_L": 100 * float(d[:, k].max())}
            for k, t in enumerate(temps)]


def fit(kind, space, data, steps, batch, lr, seed, width, log):
    import jax

    (x_tr, y_tr), (x_va, y_va) = data["train"], data["val"]
    model = vc.make_model(kind, space, jax.random.PRNGKey(seed), width)
    t0 = time.time()
    model, hist = vc.train(model, space, x_tr, y_tr, steps, batch, lr, seed, x_va, y_va, log=log)
    return model, hist, time.time() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--models", default="conv,mlp")
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--batch", type=int, default=128)
    ap.add_argument("--lr", type=float, default=3e-3)
    ap.add_argument("--width", type=int, default=64)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-train", type=int, default=0, help="use only the first N training rows (0: all)")
    args = ap.parse_args()

    space = vc.Space.from_dataset(args.dataset)
    data = {}
    for split in ("train", "val", "test"):
        x, y, _ = space.load(args.dataset, split)
        data[split] = (x, y)
    if args.max_train:
        data["train"] = tuple(a[: args.max_train] for a in data["train"])
    n = {k: len(v[0]) for k, v in data.items()}
    print(f"  {args.dataset}: {n['train']} train / {n['val']} val / {n['test']} test designs, "
          f"{space.ny}×{space.nx} voxels, factors {space.factors} {space.letters}, T = {space.temps} °C")
    report = {"dataset": os.path.abspath(args.dataset), "rows": n, "space": space.to_json(), "models": {}}
    x_te, y_te = data["test"]
    # The no-model baseline: every test design predicted as the mean training shape.
    mean_shape = data["train"][1].mean(0)
    report["baseline_mean_shape"] = held_out(np.broadcast_to(mean_shape, y_te.shape), y_te, space.temps)
    for kind in args.models.split(","):
        model, hist, wall = fit(kind, space, data, args.steps, args.batch, args.lr, args.seed, args.width,
                                lambda s: None)
        pred = vc.predict(model, space, x_te)
        err = held_out(pred, y_te, space.temps)
        vc.save_model(model, kind, space, args.out, kind, {"width": args.width, "seed": args.seed})
        import equinox as eqx
        import jax

        n_params = int(sum(a.size for a in jax.tree_util.tree_leaves(eqx.filter(model, eqx.is_array))))
        report["models"][kind] = {"held_out": err, "train_seconds": wall, "steps": args.steps, "parameters": n_params,
                                  "history": hist}
        per_t = ", ".join(f"{e['temperature_C']:g} °C {e['mean_pct_L']:.2f} / {e['p95_pct_L']:.2f}" for e in err)
        print(f"  {kind}: held-out max midline distance mean / p95 (% L): {per_t}  ({wall:.0f} s, {n_params} parameters)")
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "report.json"), "w") as fh:
        json.dump(report, fh, indent=2)


if __name__ == "__main__":
    main()
