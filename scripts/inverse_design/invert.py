#!/usr/bin/env python3
"""Inverse design through the surrogate, verified by forward simulation.

    PYTHONPATH=scripts python3 -m inverse_design.invert --dataset datasets/inverse_hinge \
        --model out/inverse/model --bin target/release/morphgen --out out/inverse/invert \
        --heldout 2 --spec "60 deg at 70 degC=70:60"

Targets:
  --heldout N   N curves of test-split simulations (never seen in training), chosen at
                evenly spaced quantiles of their final value; matched at every learned
                grid point (the start point, 0 by construction, is left out).
  --spec NAME=T:Y[,T:Y...]
                a designed target: the curve should pass through the points (T, Y)
                (e.g. "70:60": 60° at T_B = 70 °C); the curve is interpolated linearly
                on the stored grid, for the surrogate and the simulation alike.

For each target: projected Adam in box coordinates (u in [0, 1]^d, log for log-uniform
variables; projection = clipping) from --starts starts (random in the box plus the
--warm train rows closest to the target), all in one vmapped jit; the design with the
lowest surrogate loss is proposed (a tiny pull towards the box centre, --prior, picks
one design out of a flat valley of equally good ones). The proposed design (and the
next --verify-top - 1 distinct ones) is written as a scene config: the campaign's
[fixed] parameters plus the design, values with units; `morphgen run CONFIG --out DIR`
simulates it, DIR/<curve>.csv is read and the forward error (RMSE between target and
simulated response at the target points) is reported next to the surrogate's own
predicted error. Held-out targets also re-simulate their true design as a check that
`morphgen run` with the written config reproduces the dataset row.

Writes OUT/report.json and, per target, OUT/<target>/{design.toml, sim/, curves.csv}.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import time

import numpy as np

from . import campaign as camp
from . import hinge
from .hinge import jax, jnp  # jax with float64 on the CPU
from .runner import morphgen


def simulate(binary: str, campaign: dict, box: hinge.Box, x: np.ndarray, folder: str, curve: str, xcol: str,
             ycol: str) -> dict:
    """Write the config, run `morphgen run`, read the curve; check the parameters it used."""
    design = {n: camp.format_value(float(v), un) for n, v, un in zip(box.names, x, box.units)}
    text = camp.scene_config(campaign, design, "Inverse-design proposal: the campaign's [fixed] parameters plus the "
                             "design (" + ", ".join(f"{k} = {v}" for k, v in design.items()) + ").")
    run = morphgen(binary, "run", text, folder, config="design.toml", out="sim")
    summary, wall, cfg, sim = run.summary, run.wall_s, run.config, run.out
    # The simulated parameters are the proposed ones (up to the 7 digits written).
    for name, value in zip(box.names, x):
        used = summary["parameters"][name]["value"]
        if abs(used - value) > 1e-6 * max(abs(value), 1e-12):
            raise RuntimeError(f"{name}: simulated {used}, proposed {value}")
    with open(os.path.join(sim, f"{curve}.csv")) as fh:
        rows = list(csv.DictReader(fh))
    return {"config": cfg, "dir": sim, "status": summary["solve"]["status"], "wall_time_s": wall,
            "x": np.array([float(r[xcol]) for r in rows]), "y": np.array([float(r[ycol]) for r in rows])}


def parse_spec(s: str, k: int) -> dict:
    name, _, pts = s.rpartition("=")
    T, Y = [], []
    for pair in pts.split(","):
        a, b = pair.split(":")
        T.append(float(a))
        Y.append(float(b))
    return {"name": name or f"spec{k}", "kind": "designed", "T": np.array(T), "y": np.array(Y)}


def slug(s: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in s).strip("_")[:60] or "target"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--model", required=True, help="folder written by train.py")
    ap.add_argument("--bin", default=os.environ.get("MORPHGEN", "target/release/morphgen"),
                    help="morphgen binary (default: $MORPHGEN or target/release/morphgen)")
    ap.add_argument("--out", required=True)
    ap.add_argument("--heldout", type=int, default=2, help="number of held-out (test split) curve targets")
    ap.add_argument("--spec", action="append", default=[], help="designed target NAME=T:Y[,T:Y...]")
    ap.add_argument("--starts", type=int, default=64, help="random starts per target")
    ap.add_argument("--warm", type=int, default=4, help="extra starts at the train rows closest to the target")
    ap.add_argument("--steps", type=int, default=400, help="projected Adam steps")
    ap.add_argument("--lr", type=float, default=0.02, help="Adam step in box coordinates")
    ap.add_argument("--prior", type=float, default=1e-3, help="weight (deg^2) of |u - 1/2|^2")
    ap.add_argument("--verify-top", type=int, default=1, help="distinct best designs to simulate per target")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()

    import optax

    binary = os.path.abspath(args.bin)
    if not os.access(binary, os.X_OK):
        raise SystemExit(f"morphgen binary {binary} not found or not executable (--bin or $MORPHGEN)")
    t_all = time.perf_counter()
    campaign = camp.read(args.dataset)
    curve, xcol, ycol = hinge.curve_spec(campaign)
    sur = hinge.Surrogate.load(args.model)
    box, grid = sur.box, sur.grid
    mask = np.asarray(sur.mask) > 0
    mean_curve = np.asarray(sur.y_mean)
    x_tr, y_tr, _, idx_tr = hinge.load_split(args.dataset, box, curve, xcol, ycol, "train")
    x_te, y_te, _, idx_te = hinge.load_split(args.dataset, box, curve, xcol, ycol, "test")
    u_tr = box.to_unit(x_tr)

    targets = []
    if args.heldout > 0:
        if len(x_te) == 0:
            raise SystemExit("no test rows for held-out targets")
        order = np.argsort(y_te[:, -1], kind="stable")
        picks = [order[min(int((k + 0.5) / args.heldout * len(order)), len(order) - 1)] for k in range(args.heldout)]
        for i in dict.fromkeys(picks):
            targets.append({"name": f"held-out test row {int(idx_te[i])}", "kind": "held-out", "T": grid[mask],
                            "y": y_te[i][mask], "true_x": x_te[i], "index": int(idx_te[i])})
    targets += [parse_spec(s, k) for k, s in enumerate(args.spec)]
    if not targets:
        raise SystemExit("no targets (--heldout N and/or --spec ...)")

    grid_j = jnp.asarray(grid)

    def predict_at(u, T):
        return jnp.interp(T, grid_j, sur.curve(u))

    def make_solver(T, Y):
        T, Y = jnp.asarray(T), jnp.asarray(Y)

        def fit(u):
            return jnp.mean((predict_at(u, T) - Y) ** 2)

        def objective(u):
            return fit(u) + args.prior * jnp.sum((u - 0.5) ** 2)

        g = jax.grad(objective)
        opt = optax.adam(args.lr, b1=0.9, b2=0.999, eps=1e-8)

        def step(k, s):
            u, state = s
            updates, state = opt.update(g(u), state, u)
            return jnp.clip(optax.apply_updates(u, updates), 0.0, 1.0), state  # projection onto the box

        def solve(u0):
            u, _ = jax.lax.fori_loop(0, args.steps, step, (u0, opt.init(u0)))
            return u, objective(u), fit(u)

        return jax.jit(jax.vmap(solve))

    rng = np.random.default_rng(args.seed)
    results = []
    for ti, tg in enumerate(targets):
        t0 = time.perf_counter()
        T, Y = tg["T"], tg["y"]
        if T.min() < grid[0] or T.max() > grid[-1]:
            raise SystemExit(f"target {tg['name']}: temperatures outside the stored grid [{grid[0]}, {grid[-1]}]")
        # Dataset lookups: the train rows whose simulated curves are closest to the target.
        lookup = np.sqrt(np.mean((np.array([np.interp(T, grid, c) for c in y_tr]) - Y) ** 2, axis=1))
        near = np.argsort(lookup)[: args.warm]
        u0 = np.concatenate([rng.uniform(0, 1, (args.starts, len(box.names))), u_tr[near]])
        u_opt, obj, fit = (np.asarray(a) for a in make_solver(T, Y)(jnp.asarray(u0)))
        order = np.argsort(obj)
        chosen = []
        for i in order:  # distinct designs (box distance > 0.02)
            if all(np.abs(u_opt[i] - u_opt[j]).max() > 0.02 for j in chosen):
                chosen.append(i)
            if len(chosen) == args.verify_top:
                break
        t_opt = time.perf_counter() - t0
        folder = os.path.join(args.out, f"{ti:02d}_{slug(tg['name'])}")
        verified = []
        for rank, i in enumerate(chosen):
            x = box.from_unit(u_opt[i])
            sim = simulate(binary, campaign, box, x, os.path.join(folder, f"rank{rank}"), curve, xcol, ycol)
            y_sim_T = np.interp(T, sim["x"], sim["y"])
            pred_T = np.asarray(predict_at(jnp.asarray(u_opt[i]), jnp.asarray(T)))
            pred_grid = np.asarray(sur.curve(jnp.asarray(u_opt[i])))
            y_sim_grid = np.interp(grid, sim["x"], sim["y"])
            verified.append({
                "rank": rank,
                "design": {n: float(v) for n, v in zip(box.names, x)},
                "design_written": {n: camp.format_value(float(v), un) for n, v, un in zip(box.names, x, box.units)},
                "design_box_coords": u_opt[i].tolist(),
                "at_box_bound": [n for n, uu in zip(box.names, u_opt[i]) if uu <= 1e-9 or uu >= 1 - 1e-9],
                "surrogate_rmse_deg": float(np.sqrt(fit[i])),
                "simulated_rmse_deg": float(np.sqrt(np.mean((y_sim_T - Y) ** 2))),
                "simulated_max_abs_err_deg": float(np.abs(y_sim_T - Y).max()),
                "surrogate_vs_simulation_rmse_deg": float(np.sqrt(np.mean((pred_grid - y_sim_grid)[mask] ** 2))),
                "points": [{"T": float(a), "target": float(b), "surrogate": float(c), "simulated": float(d)}
                           for a, b, c, d in zip(T, Y, pred_T, y_sim_T)],
                "config": os.path.relpath(sim["config"], args.out),
                "sim_dir": os.path.relpath(sim["dir"], args.out),
                "sim_status": sim["status"],
                "sim_wall_time_s": sim["wall_time_s"],
                "curve_grid": grid.tolist(),
                "curve_surrogate": pred_grid.tolist(),
                "curve_simulated": y_sim_grid.tolist(),
            })
        res = {
            "name": tg["name"],
            "kind": tg["kind"],
            "target_points": [{"T": float(a), "y": float(b)} for a, b in zip(T, Y)],
            "proposed": verified[0],
            "alternatives": verified[1:],
            "baseline_mean_curve_rmse_deg": float(np.sqrt(np.mean((np.interp(T, grid, mean_curve) - Y) ** 2))),
            "baseline_best_train_row": {"index": int(idx_tr[near[0]]), "rmse_deg": float(lookup[near[0]]),
                                        "design": {n: float(v) for n, v in zip(box.names, x_tr[near[0]])}},
            "optimisation": {
                "starts": int(len(u0)), "steps": args.steps, "lr": args.lr, "prior": args.prior,
                "best_surrogate_rmse_deg": float(np.sqrt(fit[order[0]])),
                "median_surrogate_rmse_deg": float(np.sqrt(np.median(fit))),
                "starts_within_0.5deg_of_best": int(np.sum(np.sqrt(fit) <= np.sqrt(fit[order[0]]) + 0.5)),
                "wall_time_s": t_opt,
            },
        }
        if tg["kind"] == "held-out":
            # The true design through the same config path: must reproduce the dataset row.
            sim = simulate(binary, campaign, box, tg["true_x"], os.path.join(folder, "true_design"), curve, xcol, ycol)
            res["true_design"] = {n: float(v) for n, v in zip(box.names, tg["true_x"])}
            # How far the proposal is from the design that made the target, as a fraction
            # of each variable's box range (in box coordinates: log for log-uniform ones).
            res["design_error_box_fraction"] = {
                n: float(abs(a - b)) for n, a, b in
                zip(box.names, verified[0]["design_box_coords"], box.to_unit(tg["true_x"]))}
            res["true_design_resimulated_rmse_deg"] = float(np.sqrt(np.mean((np.interp(T, sim["x"], sim["y"]) - Y) ** 2)))
            res["true_design_surrogate_rmse_deg"] = float(np.sqrt(np.mean(
                (np.asarray(predict_at(jnp.asarray(box.to_unit(tg["true_x"])), jnp.asarray(T))) - Y) ** 2)))
        with open(os.path.join(folder, "curves.csv"), "w") as fh:
            w = csv.writer(fh)
            w.writerow([xcol, "surrogate", "simulated"])
            for a, b, c in zip(grid, verified[0]["curve_surrogate"], verified[0]["curve_simulated"]):
                w.writerow([a, b, c])
        results.append(res)
        p = res["proposed"]
        print(f"[{tg['name']}] design " + ", ".join(f"{k}={v}" for k, v in p["design_written"].items()))
        print(f"    surrogate-predicted RMSE {p['surrogate_rmse_deg']:.3f} deg, simulated (verified) RMSE "
              f"{p['simulated_rmse_deg']:.3f} deg; mean-curve baseline {res['baseline_mean_curve_rmse_deg']:.2f} deg, "
              f"best train row {res['baseline_best_train_row']['rmse_deg']:.2f} deg", flush=True)

    report = {
        "dataset": os.path.abspath(args.dataset),
        "model": os.path.abspath(args.model),
        "binary": binary,
        "surrogate_test_rmse_deg": sur.meta["report"]["test_rmse_deg"],
        "targets": results,
        "max_simulated_rmse_deg": max(r["proposed"]["simulated_rmse_deg"] for r in results),
        "wall_time_s": time.perf_counter() - t_all,
    }
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "report.json"), "w") as fh:
        json.dump(report, fh, indent=2)
    print(f"{len(results)} targets in {report['wall_time_s']:.1f} s -> {args.out}/report.json")


if __name__ == "__main__":
    main()
