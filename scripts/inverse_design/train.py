#!/usr/bin/env python3
"""Train an MLP surrogate of a morphgen curve (default: the hinge's rotation vs T_B) in
JAX: an equinox MLP, trained with optax's Adam (cosine-decayed step).

    PYTHONPATH=scripts python3 -m inverse_design.train --dataset datasets/inverse_hinge --out out/inverse/model

Inputs: the campaign's sampled parameters, mapped to box coordinates u in [0, 1]
(log for log-uniform ones; the box is read from the dataset's campaign.toml).
Outputs: the stored curve (fixed grid), normalised with the train split's per-point
mean and one global scale (the RMS of the centred train curves), so the loss is
proportional to the mean squared error in degrees. Points that are constant over the
train split (the stress-free start, rotation 0 at T_start) are not learned: the model
returns the mean there.

The train split is fitted (full batch), the val split picks the checkpoint (the one
with the lowest val RMSE, checked every --eval-every steps), the test split is only used
for the reported held-out error. Writes OUT/surrogate.npz, OUT/surrogate.json and
OUT/report.json.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from . import campaign as camp
from . import hinge
from .hinge import jax, jnp  # jax with float64 on the CPU


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", required=True, help="morphgen dataset folder")
    ap.add_argument("--out", required=True, help="output folder for the surrogate and report")
    ap.add_argument("--hidden", type=int, default=64, help="width of each hidden layer")
    ap.add_argument("--depth", type=int, default=3, help="number of hidden layers")
    ap.add_argument("--steps", type=int, default=8000, help="Adam steps (full batch)")
    ap.add_argument("--lr", type=float, default=3e-3, help="peak learning rate (cosine decay to lr/100)")
    ap.add_argument("--weight-decay", type=float, default=1e-7, help="L2 penalty on the weights")
    ap.add_argument("--eval-every", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    import optax

    t0 = time.perf_counter()
    campaign = camp.read(args.dataset)
    box = hinge.Box.from_dataset(args.dataset, campaign)
    curve, xcol, ycol = hinge.curve_spec(campaign)
    data = {s: hinge.load_split(args.dataset, box, curve, xcol, ycol, s) for s in ("train", "val", "test")}
    x_tr, y_tr, g_tr, _ = data["train"]
    if len(x_tr) < 4:
        raise SystemExit(f"only {len(x_tr)} train rows in {args.dataset}")
    grid = g_tr[0]
    for s, (_, _, g, _) in data.items():
        if len(g) and np.abs(g - grid).max() > 1e-9 * max(1.0, np.abs(grid).max()):
            raise SystemExit(f"curve.{curve}.{xcol} differs between rows ({s} split): the surrogate needs one fixed "
                             "grid (store the curve without snapshot stops, see configs/inverse_hinge.toml)")
    if len(data["val"][0]) == 0:
        print("no val rows: the checkpoint is chosen on the train split")
        data["val"] = data["train"]

    y_mean = y_tr.mean(axis=0)
    mask = (y_tr.std(axis=0) > 1e-9 * max(1.0, np.abs(y_tr).max())).astype(np.float64)
    y_scale = float(np.sqrt((((y_tr - y_mean) * mask) ** 2).sum() / (mask.sum() * len(y_tr))))
    u = {s: jnp.asarray(box.to_unit(d[0])) for s, d in data.items()}
    yn = {s: jnp.asarray((d[1] - y_mean) / y_scale * mask) for s, d in data.items()}
    mask_j = jnp.asarray(mask)
    n_out = int(len(grid))

    sizes = [len(box.names)] + [args.hidden] * args.depth + [n_out]
    params = hinge.MLP.init(sizes, args.seed)

    def loss(p, uu, yy):
        r = (p(uu) - yy) * mask_j
        mse = (r ** 2).sum() / (mask_j.sum() * uu.shape[0])
        l2 = sum((w ** 2).sum() for w in p.ws)
        return mse + args.weight_decay * l2

    grad = jax.grad(loss)

    def lr_at(k):
        frac = jnp.minimum(k / args.steps, 1.0)
        return args.lr * (0.01 + 0.99 * 0.5 * (1.0 + jnp.cos(jnp.pi * frac)))

    opt = optax.adam(lr_at, b1=0.9, b2=0.999, eps=1e-8)

    def adam_step(k, state):
        p, s = state
        updates, s = opt.update(grad(p, u["train"], yn["train"]), s, p)
        return optax.apply_updates(p, updates), s

    @jax.jit
    def run_chunk(state, k0):
        return jax.lax.fori_loop(k0, k0 + args.eval_every, adam_step, state)

    def rmse_deg(p, s):
        if u[s].shape[0] == 0:
            return float("nan")
        r = (p(u[s]) - yn[s]) * mask_j
        return float(jnp.sqrt((r ** 2).sum() / (mask_j.sum() * u[s].shape[0]))) * y_scale

    state = (params, opt.init(params))
    best = (float("inf"), params, 0)
    history = []
    for k0 in range(0, args.steps, args.eval_every):
        state = run_chunk(state, float(k0))
        step = k0 + args.eval_every
        tr, va = rmse_deg(state[0], "train"), rmse_deg(state[0], "val")
        history.append({"step": step, "train_rmse_deg": tr, "val_rmse_deg": va})
        if va < best[0]:
            best = (va, state[0], step)
        if step % max(args.eval_every, args.steps // 10) == 0:
            print(f"step {step:6d}  train RMSE {tr:7.3f} deg  val RMSE {va:7.3f} deg", flush=True)
    params = best[1]
    t_train = time.perf_counter() - t0

    # Held-out error on the test split, in degrees over the learned (non-constant) points.
    x_te, y_te, _, idx_te = data["test"]
    sur = hinge.Surrogate(params, jnp.asarray(y_mean), y_scale, mask_j, box, grid, {})
    pred = np.asarray(sur.curve(u["test"])) if len(x_te) else np.zeros((0, n_out))
    sel = mask > 0
    err = (pred - y_te)[:, sel]
    test_rmse = float(np.sqrt((err ** 2).mean())) if len(x_te) else float("nan")
    rms_y = float(np.sqrt((y_te[:, sel] ** 2).mean())) if len(x_te) else float("nan")
    base = (y_mean - y_te)[:, sel]  # predicting the train-mean curve for every test design
    base_rmse = float(np.sqrt((base ** 2).mean())) if len(x_te) else float("nan")
    per_sample = np.sqrt((err ** 2).mean(axis=1)) if len(x_te) else np.zeros(0)

    # Sensitivity: how much the predicted curve moves when one variable sweeps its whole
    # range with the others at the test designs (RMS over points and test designs).
    sens = {}
    uu = np.asarray(u["test"]) if len(x_te) else np.asarray(u["train"])
    for j, name in enumerate(box.names):
        lo, hi = uu.copy(), uu.copy()
        lo[:, j], hi[:, j] = 0.0, 1.0
        d = np.asarray(sur.curve(jnp.asarray(hi)) - sur.curve(jnp.asarray(lo)))[:, sel]
        sens[name] = float(np.sqrt((d ** 2).mean()))

    report = {
        "dataset": os.path.abspath(args.dataset),
        "campaign": campaign.get("campaign", {}).get("name"),
        "curve": f"curve.{curve}.{ycol}",
        "grid": {"column": f"curve.{curve}.{xcol}", "values": grid.tolist()},
        "learned_points": int(mask.sum()),
        "inputs": box.names,
        "rows": {s: int(len(d[0])) for s, d in data.items()},
        "model": {"sizes": sizes, "activation": "tanh", "parameters": int(sum(a * b + b for a, b in zip(sizes, sizes[1:])))},
        "training": {"steps": args.steps, "lr": args.lr, "weight_decay": args.weight_decay, "seed": args.seed,
                     "best_step": best[2], "wall_time_s": t_train},
        "train_rmse_deg": rmse_deg(params, "train"),
        "val_rmse_deg": best[0],
        "test_rmse_deg": test_rmse,
        "test_relative_rmse": test_rmse / rms_y if rms_y > 0 else float("nan"),
        "test_max_abs_err_deg": float(np.abs(err).max()) if len(x_te) else float("nan"),
        "test_worst_sample": {"index": int(idx_te[per_sample.argmax()]), "rmse_deg": float(per_sample.max())}
        if len(x_te) else None,
        "test_rmse_per_point_deg": np.sqrt(((pred - y_te) ** 2).mean(axis=0)).tolist() if len(x_te) else [],
        "test_end_rmse_deg": float(np.sqrt(((pred - y_te)[:, -1] ** 2).mean())) if len(x_te) else float("nan"),
        "test_rms_curve_deg": rms_y,
        "baseline_mean_curve_test_rmse_deg": base_rmse,
        "sensitivity_full_range_rms_deg": sens,
        "history": history,
    }
    sur.meta = {"report": {k: report[k] for k in ("test_rmse_deg", "val_rmse_deg", "curve", "grid")},
                "train_mean_curve": y_mean.tolist()}
    sur.save(args.out)
    with open(os.path.join(args.out, "report.json"), "w") as fh:
        json.dump(report, fh, indent=2)
    print(f"held-out (test, {len(x_te)} rows): RMSE {test_rmse:.3f} deg, relative {report['test_relative_rmse']:.4f}, "
          f"max |err| {report['test_max_abs_err_deg']:.2f} deg; train-mean-curve baseline {base_rmse:.2f} deg")
    print("sensitivity (curve change over the full range, RMS deg): "
          + ", ".join(f"{k} {v:.2f}" for k, v in sens.items()))
    print(f"trained in {t_train:.1f} s (best val at step {best[2]}) -> {args.out}")


if __name__ == "__main__":
    main()
