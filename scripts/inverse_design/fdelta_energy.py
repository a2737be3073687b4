#!/usr/bin/env python3
"""The thesis' energy-optimal process (Eq. 5.22, configs/photo_optimize.toml) solved through a
surrogate and compared with `photo_optimize`'s projected modified Newton search
(docs/photopolymerization.md, "Target F–δ design").

    PYTHONPATH=scripts python3 -m inverse_design.fdelta_energy --dataset DIR --optimize DIR --out DIR --bin MORPHGEN

--dataset: a configs/photo_energy_tension.toml dataset (single-pass tension part, the
optimizer's forward model, Sobol over its (v, I_m) box). --optimize: the output folder of
`morphgen run configs/photo_optimize.toml` (optima.csv, summary.json), the reference.

The surrogate: an equinox MLP of δ' = (δ − δ̄)/δ in box coordinates of the sampled
(v, I_m) (logarithmic for log-uniform samplers), sigmoid output (δ' ∈ [0, 1); a failed solve is δ' = 1, as in the
optimizer), trained with optax Adam on the train + val rows. Γ/Γ_max is the closed form
(Γ ∝ I_m/v). For each weight a of the optimizer, h_1a = δ' + a Γ/Γ_max is minimised over a
201 × 201 grid of the box and refined with optax Adam (clipped to the box); the optimum is
verified by `morphgen run` of the part. Writes OUT/report.json: per weight, both optima, the
verified h, and the cost of each route in forward simulations and wall time.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import time

import morphgen_data as md
import numpy as np

from . import campaign as camp
from .campaign import quantity as si
from .runner import morphgen

os.environ.setdefault("JAX_PLATFORMS", "cpu")
import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import optax  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--optimize", required=True, help="output folder of morphgen run configs/photo_optimize.toml")
    ap.add_argument("--out", required=True)
    ap.add_argument("--bin", required=True)
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    t0 = time.perf_counter()
    os.makedirs(args.out, exist_ok=True)
    campaign = camp.read(args.dataset)
    sv, si_ = campaign["sample"]["laser.speed"], campaign["sample"]["laser.intensity"]
    v_lo, v_hi, i_lo, i_hi = si(sv["low"]), si(sv["high"]), si(si_["low"]), si(si_["high"])
    # Box coordinates of the surrogate: logarithmic for a log-uniform sampler (the dose I/v
    # spans decades and the optima of large weights sit at low dose), else linear.
    logs = [sv["dist"] == "log_uniform", si_["dist"] == "log_uniform"]

    def to_box(x, lo, hi, log):
        return np.log(x / lo) / math.log(hi / lo) if log else (x - lo) / (hi - lo)

    def from_box(t, lo, hi, log):
        return lo * (hi / lo) ** t if log else lo + t * (hi - lo)
    d = md.load_numpy(args.dataset, columns=["laser.speed", "laser.intensity", "out.delta_prime_end", "status"],
                      status=None)
    ok = d["status"] == "ok"
    u = np.stack([to_box(d["laser.speed"], v_lo, v_hi, logs[0]), to_box(d["laser.intensity"], i_lo, i_hi, logs[1])], -1)
    y = np.where(ok, d["out.delta_prime_end"], 1.0)
    split = md.load_numpy(args.dataset, columns=["split"], status=None)["split"]
    fit, test = split != "test", split == "test"

    model = eqx.nn.MLP(2, "scalar", 32, 3, activation=jnp.tanh, key=jax.random.PRNGKey(args.seed))
    opt = optax.adam(optax.cosine_decay_schedule(1e-2, args.steps, alpha=1e-2))
    state = opt.init(eqx.filter(model, eqx.is_array))
    # Targets on the logit scale, failures (δ' = 1) held at δ' = 0.999.
    xt, yt = jnp.asarray(u[fit]), jnp.asarray(np.clip(y[fit], 1e-4, 0.999))

    def delta_prime(m, x):
        return jax.nn.sigmoid(m(x))

    def loss(m):
        return jnp.mean((jax.vmap(m)(xt) - jnp.log(yt / (1 - yt))) ** 2)

    @eqx.filter_jit
    def step(m, s):
        l, g = eqx.filter_value_and_grad(loss)(m)
        upd, s = opt.update(g, s, eqx.filter(m, eqx.is_array))
        return eqx.apply_updates(m, upd), s, l

    for _ in range(args.steps):
        model, state, _ = step(model, state)
    pred_test = np.asarray(jax.vmap(lambda x: delta_prime(model, x))(jnp.asarray(u[test])))
    test_err = float(np.max(np.abs(pred_test - y[test]))) if test.any() else None
    t_train = time.perf_counter() - t0

    # Γ/Γ_max = (I/v)/(I_max/v_min): the closed form's geometry factor cancels.
    def gamma_prime(x):
        v = from_box(jnp.clip(x[0], 0, 1), v_lo, v_hi, logs[0])
        i = from_box(jnp.clip(x[1], 0, 1), i_lo, i_hi, logs[1])
        return (i / v) / (i_hi / v_lo)

    with open(os.path.join(args.optimize, "optima.csv")) as fh:
        reference = list(csv.DictReader(fh))
    with open(os.path.join(args.optimize, "summary.json")) as fh:
        opt_summary = json.load(fh)
    grid = np.stack(np.meshgrid(np.linspace(0, 1, 201), np.linspace(0, 1, 201), indexing="ij"), -1).reshape(-1, 2)
    results = []
    sims = 0
    for ref in reference:
        a = float(ref["weight"])

        def h(x, a=a):
            return delta_prime(model, x) + a * gamma_prime(x)

        hv = np.asarray(jax.vmap(h)(jnp.asarray(grid)))
        x = jnp.asarray(grid[int(np.argmin(hv))])
        adam = optax.adam(1e-3)
        s = adam.init(x)
        for _ in range(300):
            g = jax.grad(h)(x)
            upd, s = adam.update(g, s)
            x = jnp.clip(optax.apply_updates(x, upd), 0.0, 1.0)
        x = np.asarray(x)
        v, i = float(from_box(x[0], v_lo, v_hi, logs[0])), float(from_box(x[1], i_lo, i_hi, logs[1]))
        sim = simulate(args.bin, campaign, v, i, os.path.join(args.out, f"a{a:g}"))
        sims += 1
        dp_sim = sim["delta_prime"] if sim["status"] == "ok" else 1.0
        gp = float(gamma_prime(jnp.asarray(x)))
        results.append({
            "weight": a,
            "surrogate": {"v": v, "I_m": i, "v_prime": (v - v_lo) / (v_hi - v_lo), "I_prime": (i - i_lo) / (i_hi - i_lo),
                          "h_predicted": float(h(jnp.asarray(x))), "delta_prime_predicted": float(delta_prime(model, x)),
                          "Gamma_prime": gp, "delta_prime_simulated": dp_sim, "h_simulated": dp_sim + a * gp,
                          "sim_status": sim["status"]},
            "photo_optimize": {"v": float(ref["v"]), "I_m": float(ref["I_m"]), "h": float(ref["h"]),
                               "delta_prime": float(ref["delta_prime"]), "Gamma_prime": float(ref["Gamma_prime"]),
                               "iterations": int(ref["iterations"])},
        })
    n_rows = int(len(y))
    report = {
        "surrogate_test_max_abs_error_delta_prime": test_err,
        "rows": n_rows, "failed_rows": int((~ok).sum()),
        "weights": results,
        "cost": {"surrogate_forward_runs": n_rows + sims, "surrogate_train_wall_s": t_train,
                 "photo_optimize_forward_runs": int(opt_summary["scalars"]["forward_evaluations"]),
                 "photo_optimize_wall_s": float(opt_summary["wall_time_s"])},
        "wall_time_s": time.perf_counter() - t0,
    }
    with open(os.path.join(args.out, "report.json"), "w") as fh:
        json.dump(report, fh, indent=1)
    for r in results:
        s, p = r["surrogate"], r["photo_optimize"]
        print(f"a = {r['weight']:g}: surrogate h {s['h_simulated']:.4f} (v {s['v'] * 1e3:.4g} mm/s, I {s['I_m']:.4g}),"
              f" photo_optimize h {p['h']:.4f} (v {p['v'] * 1e3:.4g} mm/s, I {p['I_m']:.4g})")
    c = report["cost"]
    print(f"forward runs: surrogate {c['surrogate_forward_runs']}, photo_optimize {c['photo_optimize_forward_runs']}")


def simulate(binary, campaign, v, i, folder):
    """δ' of the part at (v, I_m); a failed solve is reported as morphgen reports it (δ' = 1)."""
    design = {"laser.speed": f"{v * 1e3:.9g} mm/s", "laser.intensity": f"{i:.9g} W/m2"}
    run = morphgen(binary, "run", camp.scene_config(campaign, design, "Design proposal: the campaign's [fixed] "
                                                   "parameters and the design."),
                   folder, config="design.toml", out="sim", failed_ok=True)
    return {"status": run.summary["solve"]["status"], "delta_prime": run.summary["scalars"].get("delta_prime_end", 1.0)}


if __name__ == "__main__":
    main()
