#!/usr/bin/env python3
"""Target F–δ design of a part cured layer by layer (docs/photopolymerization.md,
"Target F–δ design"): a surrogate of the deflection array from the per-layer program,
inverted for prescribed F–δ curves, each proposal verified by `morphgen run`.

    PYTHONPATH=scripts python3 -m inverse_design.fdelta_design --dataset DIR --out DIR --bin MORPHGEN

Dataset: a program campaign (configs/photo_program_cantilever.toml,
configs/photo_program_tension.toml): inputs `layers.speeds` and `layers.intensities` (one
value per layer), output the campaign's array (`deflection` or `extension`: δ at
F_k = k F/n). Inputs are mapped to box coordinates u in [0, 1]
(logarithmically: the samplers are log-uniform), outputs are log δ, standardised per load
level with the train split's statistics.

Surrogate: an equinox MLP trained with optax (AdamW, cosine decay, full batch); the val
split picks the checkpoint, the test split gives the held-out error. Inversion: optax Adam
on u (clipped to the box) from several starts, minimising the relative curve error against
the target; the best proposal is written as a scene config and simulated.

Targets (`--targets`, F the campaign's force grid, k the train median of F_end/δ_end
unless --stiffness): `linear` is δ = F/k; `power:P` is δ = (F_end/k) (F/F_end)^P, stiffening
for P < 1 and softening for P > 1. With --energy, also the energy-optimal problem: least
process energy Γ (closed form of the scan, summed over the layers) with F_end/δ_end = k. Curve errors are RMS relative errors over
the load levels. Writes OUT/report.json.
"""

from __future__ import annotations

import argparse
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

KEYS = ("layers.speeds", "layers.intensities")


def read_box(campaign: dict):
    """(low, high) in SI of the per-layer samplers, and the layer count."""
    n = int(campaign["fixed"]["layers"]["count"])
    box = []
    for key in KEYS:
        el = campaign["sample"][key]["element"]
        if el["dist"] != "log_uniform":
            raise SystemExit(f"{key}: expected a log_uniform element sampler")
        box.append((si(el["low"]), si(el["high"])))
    return n, box


def to_u(speeds, intens, box):
    (vl, vh), (il, ih) = box
    return np.concatenate([np.log(speeds / vl) / math.log(vh / vl), np.log(intens / il) / math.log(ih / il)], -1)


def from_u(u, n, box):
    (vl, vh), (il, ih) = box
    u = np.clip(np.asarray(u, float), 0.0, 1.0)
    return vl * (vh / vl) ** u[:n], il * (ih / il) ** u[n:]


def gamma_of(speeds, intens, width, c):
    """Process energy of one scan per layer (Laser::energy, thesis Eq. 5.19–5.20)."""
    per = math.sqrt(math.pi * c) * width * math.erf(width / math.sqrt(c)) + c * math.expm1(-width * width / c)
    return float(np.sum(np.asarray(intens) / np.asarray(speeds)) * per)


def gamma_u(u, n, box, width, c):
    """Γ as a differentiable function of the box coordinates."""
    (vl, vh), (il, ih) = box
    per = math.sqrt(math.pi * c) * width * math.erf(width / math.sqrt(c)) + c * math.expm1(-width * width / c)
    v = vl * (vh / vl) ** jnp.clip(u[:n], 0, 1)
    i = il * (ih / il) ** jnp.clip(u[n:], 0, 1)
    return jnp.sum(i / v) * per


# The curve file of each scene and its δ column (`morphgen run` output).
CURVES = {"photo_cantilever": ("load_deflection.csv", "delta_y"), "photo_tension": ("load_displacement.csv", "delta_x")}


def load(dataset):
    campaign = camp.read(dataset)
    n, box = read_box(campaign)
    array = "array." + campaign["outputs"]["arrays"][0]
    out = {}
    for split in ("train", "val", "test"):
        d = md.load_numpy(dataset, columns=list(KEYS) + [array], split=split)
        sp, it = d["layers.speeds"].reshape(-1, n), d["layers.intensities"].reshape(-1, n)
        out[split] = (to_u(sp, it, box), np.log(d[array]), d["index"])
    return campaign, n, box, out


def train(data, steps, seed, width=64, depth=3):
    u_tr, y_tr, _ = data["train"]
    mu, sd = y_tr.mean(0), y_tr.std(0) + 1e-12
    model = eqx.nn.MLP(u_tr.shape[1], y_tr.shape[1], width, depth, activation=jnp.tanh, key=jax.random.PRNGKey(seed))
    sched = optax.cosine_decay_schedule(3e-3, steps, alpha=1e-2)
    opt = optax.adamw(sched, weight_decay=1e-6)
    state = opt.init(eqx.filter(model, eqx.is_array))
    xt, yt = jnp.asarray(u_tr), jnp.asarray((y_tr - mu) / sd)

    def loss(m, x, y):
        return jnp.mean((jax.vmap(m)(x) - y) ** 2)

    @eqx.filter_jit
    def step(m, s):
        l, g = eqx.filter_value_and_grad(loss)(m, xt, yt)
        upd, s = opt.update(g, s, eqx.filter(m, eqx.is_array))
        return eqx.apply_updates(m, upd), s, l

    def rel_rmse(m, split):
        u, y, _ = data[split]
        pred = np.asarray(jax.vmap(m)(jnp.asarray(u))) * sd + mu
        return float(np.sqrt(np.mean((np.exp(pred - y) - 1.0) ** 2)))

    best, best_val = model, float("inf")
    for k in range(steps):
        model, state, _ = step(model, state)
        if (k + 1) % 100 == 0 or k + 1 == steps:
            v = rel_rmse(model, "val")
            if v < best_val:
                best, best_val = model, v
    mean_curve = np.exp(y_tr.mean(0))
    u_te, y_te, _ = data["test"]
    base = float(np.sqrt(np.mean((mean_curve / np.exp(y_te) - 1.0) ** 2)))
    report = {"val_rel_rmse": best_val, "test_rel_rmse": rel_rmse(best, "test"), "train_rel_rmse": rel_rmse(best, "train"),
              "baseline_mean_curve_test_rel_rmse": base, "train_rows": int(len(u_tr)), "steps": steps}
    return best, mu, sd, report


def invert(model, mu, sd, objective, dim, starts, steps, seed):
    """Adam on u from `starts` random points (clipped to the box); the best end point."""
    opt = optax.adam(2e-2)

    @jax.jit
    def run(u0):
        def body(carry, _):
            u, s = carry
            l, g = jax.value_and_grad(objective)(u)
            upd, s = opt.update(g, s)
            return (jnp.clip(optax.apply_updates(u, upd), 0.0, 1.0), s), l
        (u, _), _ = jax.lax.scan(body, (u0, opt.init(u0)), None, length=steps)
        return u, objective(u)

    u0s = jax.random.uniform(jax.random.PRNGKey(seed), (starts, dim))
    us, ls = jax.vmap(run)(u0s)
    k = int(jnp.argmin(ls))
    return np.asarray(us[k]), float(ls[k])


def scene_config(campaign, design):
    """The campaign's [fixed] parameters plus `design` ({"section.key": value})."""
    return camp.scene_config(campaign, design, "Design proposal: the campaign's [fixed] parameters and the design.")


def simulate(binary, campaign, speeds, intens, folder):
    run = morphgen(binary, "run", scene_config(campaign, {
        "layers.speeds": [f"{x * 1e3:.9g} mm/s" for x in speeds], "layers.intensities": [f"{x:.9g} W/m2" for x in intens]}),
        folder, config="design.toml", out="sim")
    name, col = CURVES[campaign["campaign"]["scene"]]
    with open(os.path.join(run.out, name)) as fh:
        header = fh.readline().strip().split(",")
    rows = np.loadtxt(os.path.join(run.out, name), delimiter=",", skiprows=1)
    return {"config": run.config, "status": run.summary["solve"]["status"], "wall_time_s": run.wall_s,
            "delta": rows[1:, header.index(col)], "Gamma": run.summary["scalars"]["Gamma"]}


def rel_rms(a, b):
    return float(np.sqrt(np.mean((np.asarray(a) / np.asarray(b) - 1.0) ** 2)))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--bin", required=True, help="morphgen binary for the verifying runs")
    ap.add_argument("--steps", type=int, default=4000, help="training steps")
    ap.add_argument("--starts", type=int, default=32, help="inversion starts")
    ap.add_argument("--invert-steps", type=int, default=400)
    ap.add_argument("--stiffness", type=float, default=0.0,
                    help="target secant stiffness F_end/δ_end, N/m (0: the train median)")
    ap.add_argument("--targets", default="linear", help="comma-separated: linear, power:P")
    ap.add_argument("--energy", action="store_true", help="also the energy-optimal program")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    t0 = time.perf_counter()
    os.makedirs(args.out, exist_ok=True)
    campaign, n, box, data = load(args.dataset)
    fixed = campaign["fixed"]
    f_end = si(fixed["load"]["force"])
    levels = data["train"][1].shape[1]
    forces = f_end * np.arange(1, levels + 1) / levels
    width = si(fixed["geometry"]["width"])
    c_spot = 1e-6  # laser.c: the scenes' default, not set by the campaign
    if "laser" in fixed and "c" in fixed["laser"]:
        raise SystemExit("laser.c set in the campaign: not read here")
    model, mu, sd, rep_train = train(data, args.steps, args.seed)
    t_train = time.perf_counter() - t0

    def predict(u):
        return jnp.exp(model(u) * sd + mu)

    y_tr = np.exp(data["train"][1])
    k_med = float(np.median(f_end / y_tr[:, -1]))
    k_t = args.stiffness or k_med
    d_end = f_end / k_t
    targets = []
    for spec in args.targets.split(","):
        if spec == "linear":
            targets.append(("linear", f"linear, k = {k_t * 1e-3:.4g} N/mm", forces / k_t))
        elif spec.startswith("power:"):
            pw = float(spec.split(":")[1])
            tag = "stiffening" if pw < 1 else "softening"
            words = f"{tag}, δ = (F_end/k)(F/F_end)^{pw}, k = {k_t * 1e-3:.4g} N/mm"
            targets.append((f"{tag}_p{pw}", words, d_end * (forces / f_end) ** pw))
        else:
            raise SystemExit(f"--targets: unknown target {spec!r} (linear, power:P)")
    # Exponent p of the dataset's own curves (least squares in log–log): the shapes it holds.
    p_data = np.array([np.polyfit(np.log(forces), np.log(r), 1)[0] for r in y_tr])
    results = []
    for tag, words, target in targets:
        tj = jnp.asarray(target)

        def objective(u, tj=tj):
            return jnp.mean((predict(u) / tj - 1.0) ** 2)

        u, _ = invert(model, mu, sd, objective, 2 * n, args.starts, args.invert_steps, args.seed + 1)
        sp, it = from_u(u, n, box)
        pred = np.asarray(predict(jnp.asarray(u)))
        sim = simulate(args.bin, campaign, sp, it, os.path.join(args.out, tag))
        best_row = int(np.argmin([rel_rms(r, target) for r in y_tr]))
        results.append({
            "kind": tag, "target": words, "target_delta": target.tolist(), "speeds": sp.tolist(),
            "intensities": it.tolist(), "surrogate_rel_rmse": rel_rms(pred, target),
            "simulated_rel_rmse": rel_rms(sim["delta"], target) if sim["status"] == "ok" else None,
            "surrogate_vs_simulation_rel_rmse": rel_rms(pred, sim["delta"]) if sim["status"] == "ok" else None,
            "sim_status": sim["status"], "simulated_delta": sim["delta"].tolist(), "Gamma": sim["Gamma"],
            "baseline_best_train_row_rel_rmse": rel_rms(y_tr[best_row], target), "sim_wall_time_s": sim["wall_time_s"],
            "config": os.path.relpath(sim["config"], args.out),
        })
    energy = None
    if args.energy:
        # Energy-optimal program: least Γ with F_end/δ_end = k_t (quadratic penalty on the
        # relative stiffness error; Γ scaled by the box's largest Γ).
        g_max = gamma_of(np.full(n, box[0][0]), np.full(n, box[1][1]), width, c_spot)

        def energy_objective(u):
            k = f_end / predict(u)[-1]
            return gamma_u(u, n, box, width, c_spot) / g_max + 1e3 * (k / k_t - 1.0) ** 2

        u, _ = invert(model, mu, sd, energy_objective, 2 * n, args.starts, 2 * args.invert_steps, args.seed + 2)
        sp, it = from_u(u, n, box)
        sim = simulate(args.bin, campaign, sp, it, os.path.join(args.out, "energy"))
        k_sim = f_end / sim["delta"][-1]
        # The dataset rows within 1 % of the stiffness: the least Γ among them (a lookup).
        gam_tr = np.array([gamma_of(*from_u(x, n, box), width, c_spot) for x in data["train"][0]])
        near = np.abs(f_end / y_tr[:, -1] / k_t - 1.0) < 1e-2
        energy = {"target_stiffness_N_per_m": k_t, "speeds": sp.tolist(), "intensities": it.tolist(),
                  "Gamma": sim["Gamma"], "Gamma_closed_form": gamma_of(sp, it, width, c_spot),
                  "simulated_stiffness_N_per_m": k_sim, "stiffness_rel_error": k_sim / k_t - 1.0,
                  "sim_status": sim["status"],
                  "lookup_min_Gamma_within_1pct": float(gam_tr[near].min()) if near.any() else None,
                  "lookup_rows_within_1pct": int(near.sum())}
    report = {"surrogate": rep_train, "targets": results, "energy_optimal": energy,
              "dataset_exponent_p": {"min": float(p_data.min()), "max": float(p_data.max())},
              "train_median_stiffness_N_per_m": k_med, "forces": forces.tolist(),
              "wall_time_s": {"train": t_train, "total": time.perf_counter() - t0}}
    with open(os.path.join(args.out, "report.json"), "w") as fh:
        json.dump(report, fh, indent=1)
    for r in results:
        print(f"{r['kind']:>10}: surrogate {r['surrogate_rel_rmse']:.4f}, simulated {r['simulated_rel_rmse']}, "
              f"best train row {r['baseline_best_train_row_rel_rmse']:.4f}")
    if energy:
        print(f"energy-optimal: Γ = {energy['Gamma']:.4g} J/m, stiffness error {energy['stiffness_rel_error']:.4f}, "
              f"lookup Γ {energy['lookup_min_Gamma_within_1pct']}")
    print(f"surrogate: test rel RMSE {rep_train['test_rel_rmse']:.4g} (mean-curve baseline "
          f"{rep_train['baseline_mean_curve_test_rel_rmse']:.4g}); dataset p in [{p_data.min():.4f}, {p_data.max():.4f}]")


if __name__ == "__main__":
    main()
