"""Inverse design of voxel beams for target shapes (docs/inverse-design.md, "Voxel beams").

    PYTHONPATH=scripts python -m inverse_design.voxel_invert --dataset DIR --model MODEL_DIR --bin MORPHGEN --out OUT \
        [--targets reachable,arc,s,hook,drawn,two,loop] [--reachable 3] [--pop 384 --gens 120]

For every target: a genetic search on the surrogate (tournament selection, uniform voxel
crossover, per-voxel mutation, elitism; seeded with the closest training designs) and a
gradient search through a softmax relaxation of every voxel's choices (optax Adam, the
softmax temperature annealed, then rounded to the most likely letter), each scored by the
surrogate. The best distinct designs of both are verified in one `table` campaign with
the FE model; a target's error is the Hausdorff distance between the target curve and the
FE midline, largest over the target's temperatures, in % of L. The baseline is the
closest training design (its FE shape from the dataset, the same metric): a search that
does not beat it added nothing to a dataset lookup.

The loop is closed by forward simulation over `--rounds` rounds: after each verification the
FE shapes of the verified designs join the training data, the surrogate is fine-tuned on
them (they lie where the search goes, where the dataset is thin) and both searches run
again, seeded with the best verified designs. Every verified design counts as an FE sample.
A held-out target's true design and FE shape never enter any training set: the script
checks every one (the train split and each round's fine-tuning set) and stops if they do
(`leak_check` in the report).

The searches and their verification rounds run at the dataset's fidelity (the search
fidelity), where the surrogate was trained; each target's design is chosen there. The
reported error (`verified_pct_L`) is one more forward run of that design at
`--verify-fidelity` (default `reference`; `--verify-cells` sets the cells per voxel), beside
its error at the search fidelity and their difference, the model error the search
exploited (`model_error_exploited_pct_L`). The closest training design and a held-out
target's true design are re-run at that fidelity too, so every error is compared at one
fidelity.

Targets (drawn ones get the dataset's median midline length at their temperature, start at
the clamp along +x): `reachable` held-out test designs' shapes at every temperature; `arc`
constant curvature κ L = 1.5; `s` κ(s) L = 3 cos(π s / ℓ); `hook` straight half, then 3 rad
over the second half; `drawn` the hand-drawn curve of hand_drawn_curve.csv; `two` (campaigns
that sample inks) curling up at the first and down at the last temperature, κ L = ±1.2;
`loop` a full circle of radius 0.35 L (2.2 L of midline), the deliberately unreachable one. Single-temperature targets are
set at the last shape temperature.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from . import voxel as vc

jax, jnp, eqx, optax = vc.jax, vc.jnp, vc.eqx, vc.optax


# ------------------------------------------------------------------- targets


def make_targets(space: vc.Space, names, n_reach: int, test_x, test_y, drawn_csv: str):
    k_last = len(space.temps) - 1
    n = space.n_points
    length = space.meta["median_length"]
    targets = []

    def single(name, kind, kappa, about):
        curve = vc.curve_from_curvature(kappa, length[k_last], n, space.p0)
        targets.append({"name": name, "kind": kind, "temps": [k_last], "curves": curve[None], "about": about})

    for name in names:
        if name == "reachable":
            # Held-out designs spread over the range of tip heights at the last temperature.
            order = np.argsort(test_y[:, k_last, -1, 1], kind="stable")
            picks = order[(np.linspace(0.15, 0.85, n_reach) * (len(order) - 1)).round().astype(int)] \
                if n_reach > 1 else order[[len(order) // 2]]
            for j, i in enumerate(picks):
                targets.append({"name": f"held-out {j + 1}", "kind": "reachable", "temps": list(range(len(space.temps))),
                                "curves": test_y[i], "true_design": test_x[i],
                                "about": "FE shape of a test-split design at every temperature"})
        elif name == "arc":
            single("arc", "drawn", lambda s: np.full_like(s, 1.5), "constant curvature κ L = 1.5")
        elif name == "s":
            ell = length[k_last]
            single("S-shape", "drawn", lambda s: 3.0 * np.cos(np.pi * s / ell), "κ L = 3 cos(π s / ℓ)")
        elif name == "hook":
            ell = length[k_last]
            single("hook", "drawn", lambda s: np.where(s < 0.5 * ell, 0.0, 3.0 / (0.5 * ell)),
                   "straight half, then 3 rad of turning over the second half")
        elif name == "drawn":
            pts = vc.read_points_csv(drawn_csv)
            curve = vc.resample(pts, length[k_last], n, space.p0)
            targets.append({"name": "hand-drawn", "kind": "drawn", "temps": [k_last], "curves": curve[None],
                            "about": f"{os.path.basename(drawn_csv)}, resampled to {n} arc-length points"})
        elif name == "two":
            if "design.inks" not in space.factors:
                raise SystemExit("target `two` needs a campaign that samples design.inks (two inks of different T_NI)")
            a = vc.curve_from_curvature(lambda s: np.full_like(s, 1.2), length[0], n, space.p0)
            b = vc.curve_from_curvature(lambda s: np.full_like(s, -1.2), length[k_last], n, space.p0)
            targets.append({"name": "two-temperature", "kind": "two-temperature", "temps": [0, k_last],
                            "curves": np.stack([a, b]),
                            "about": f"up (κ L = +1.2) at {space.temps[0]:g} °C, down (κ L = −1.2) at "
                                     f"{space.temps[k_last]:g} °C"})
        elif name == "loop":
            # One full circle of radius 0.35 L needs 2.2 L of midline: no design of a beam of
            # length L (stretched at most a few per cent) can trace it.
            curve = vc.curve_from_curvature(lambda s: np.full_like(s, 1 / 0.35), 2 * np.pi * 0.35, n, space.p0)
            targets.append({"name": "loop (unreachable)", "kind": "unreachable", "temps": [k_last], "curves": curve[None],
                            "about": "a full circle of radius 0.35 L: 2.2 L of midline, more than twice the beam"})
        else:
            raise SystemExit(f"unknown target {name!r}; allowed reachable, arc, s, hook, drawn, two, loop")
    return targets


def fe_error(shapes, target):
    """Exact polyline Hausdorff distance (units of L), largest over the target temperatures;
    NaN for a failed simulation. shapes (M, K, N, 2) -> (M,)."""
    out = np.full(len(shapes), np.nan)
    for m, s in enumerate(shapes):
        if np.isfinite(s[target["temps"]]).all():
            out[m] = max(vc.hausdorff(s[k], c) for k, c in zip(target["temps"], target["curves"]))
    return out


@jax.jit
def _nearest(s, tc):
    return jnp.max(vc.hausdorff_fast(s, tc), axis=-1)


def closest_training(shapes, target):
    """The training row whose dataset FE shape is closest (a coarse pre-screen on the
    upsampled-point Hausdorff distance, then the exact metric on the 32 best)."""
    tc = jnp.asarray(target["curves"], dtype=jnp.float32)
    sel = shapes[:, target["temps"]].astype(np.float32)
    n = len(sel)
    sel = np.concatenate([sel, np.repeat(sel[-1:], -n % 512, axis=0)])  # whole batches: one compile
    approx = np.concatenate([np.asarray(_nearest(jnp.asarray(sel[i:i + 512]), tc))
                             for i in range(0, len(sel), 512)])[:n]
    best = np.argsort(approx)[:32]
    exact = fe_error(shapes[best], target)
    j = int(np.nanargmin(exact))
    return int(best[j]), float(exact[j]), best


def training_leaks(train_x, train_y, targets, tol: float = 1e-9) -> dict:
    """Rows of a training set that carry a held-out target: its true design, or its FE
    shape at the target's temperatures (within `tol` of L at every point). Both must be
    zero: a surrogate trained on the answer is no test of the inversion."""
    designs = shapes = 0
    x = np.asarray(train_x)
    y = np.asarray(train_y)
    for t in targets:
        if "true_design" in t:
            designs += int((x.reshape(len(x), -1) == np.asarray(t["true_design"]).reshape(1, -1)).all(1).sum())
        if t["kind"] == "reachable" and len(y):
            d = np.abs(y[:, t["temps"]] - np.asarray(t["curves"])[None])
            shapes += int((np.nan_to_num(d, nan=np.inf).reshape(len(y), -1) <= tol).all(1).sum())
    return {"rows": int(len(x)), "true_designs": designs, "target_shapes": shapes}


def check_no_leak(stage: str, train_x, train_y, targets, log: list):
    found = training_leaks(train_x, train_y, targets)
    found["stage"] = stage
    log.append(found)
    if found["true_designs"] or found["target_shapes"]:
        raise SystemExit(f"{stage}: the training set holds {found['true_designs']} true design(s) and "
                         f"{found['target_shapes']} FE shape(s) of held-out targets; held-out targets must "
                         f"never be trained on")


# ------------------------------------------------------------------- searches


def padded(space, target):
    """A target's curves on all K temperatures (zeros where unset) and the mask of its own:
    one compiled search function serves every target."""
    tc = np.zeros((len(space.temps), space.n_points, 2), np.float32)
    mask = np.zeros(len(space.temps), np.float32)
    tc[target["temps"]] = target["curves"]
    mask[target["temps"]] = 1.0
    return jnp.asarray(tc), jnp.asarray(mask)


def objective_fn(model, space, target):
    """Surrogate error of a batch of designs: upsampled-point Hausdorff distance, largest
    over the target's temperatures."""
    tc, mask = padded(space, target)
    f = space.jitted("score", lambda m, d, tc, mask: jnp.max(
        vc.hausdorff_fast(jax.vmap(m)(space.one_hot(d)), tc) * mask, axis=-1))
    return lambda designs: f(model, designs, tc, mask)


def genetic(space, score, rng, pop: int, gens: int, seeds, elite: int = 4):
    """Minimise score over designs (F, ny, nx) of choice indices; returns the final
    population sorted by score and the best score per generation."""
    nc = np.asarray(space.n_choices)
    shape = (len(nc), space.ny, space.nx)

    def random(m):
        return np.stack([rng.integers(0, c, (m, space.ny, space.nx)) for c in nc], 1).astype(np.int32)

    p = random(pop)
    p[: len(seeds)] = seeds[:pop]
    s = np.asarray(score(p))
    hist = [float(s.min())]
    rate = 1.5 / np.prod(shape)
    for _ in range(gens):
        order = np.argsort(s, kind="stable")
        kids = [p[order[:elite]]]
        m = pop - elite
        a = rng.integers(0, pop, (m, 3))
        b = rng.integers(0, pop, (m, 3))
        pa = p[a[np.arange(m), s[a].argmin(1)]]
        pb = p[b[np.arange(m), s[b].argmin(1)]]
        # Uniform crossover by voxel (all factors of a voxel from one parent), then mutation.
        take = rng.random((m, 1, space.ny, space.nx)) < 0.5
        child = np.where(take, pa, pb)
        mut = rng.random((m,) + shape) < rate
        child = np.where(mut, random(m), child)
        kids.append(child)
        p = np.concatenate(kids).astype(np.int32)
        s = np.asarray(score(p))
        hist.append(float(s.min()))
    order = np.argsort(s, kind="stable")
    return p[order], s[order], hist


def gradient(space, model, target, rng, starts: int, steps: int, lr: float = 0.1):
    """Softmax relaxation: logits per voxel and factor, Adam on the summed soft distance,
    softmax temperature annealed 1 -> 0.05; returns the rounded designs (starts, F, ny, nx)."""
    tc, mask = padded(space, target)
    logits = [jnp.asarray(rng.normal(0, 0.5, (starts, space.ny, space.nx, c)), dtype=jnp.float32)
              for c in space.n_choices]
    opt = optax.adam(lr)
    state = opt.init(logits)

    def loss(lg, m, tau, tc, mask):
        pred = jax.vmap(m)(space.soft(lg, tau))  # (starts, K, N, 2)
        d = jax.vmap(lambda p: jax.vmap(vc.soft_distance)(p, tc))(pred)  # (starts, K)
        return jnp.sum(d * mask)

    def step(lg, st, m, tau, tc, mask):
        val, g = jax.value_and_grad(loss)(lg, m, tau, tc, mask)
        upd, st = opt.update(g, st, lg)
        return optax.apply_updates(lg, upd), st, val

    f = space.jitted("gradient_step", step)
    for it in range(steps):
        tau = jnp.float32(np.exp(np.log(0.05) * it / max(steps - 1, 1)))
        logits, state, _ = f(logits, state, model, tau, tc, mask)
    return np.stack([np.asarray(jnp.argmax(lg, -1)) for lg in logits], 1).astype(np.int32)


def distinct(designs, scores, k):
    out, seen = [], set()
    for d, s in zip(designs, scores):
        key = d.tobytes()
        if key not in seen:
            seen.add(key)
            out.append((d, float(s)))
        if len(out) == k:
            break
    return out


# ------------------------------------------------------------------- main


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--model", required=True, help="folder of voxel_train.py")
    ap.add_argument("--kind", default="conv", help="which trained surrogate searches (conv or mlp)")
    ap.add_argument("--bin", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--targets", default="reachable,arc,s,hook,drawn,loop")
    ap.add_argument("--reachable", type=int, default=3)
    ap.add_argument("--pop", type=int, default=384)
    ap.add_argument("--gens", type=int, default=120)
    ap.add_argument("--starts", type=int, default=48)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--verify-top", type=int, default=2, help="distinct designs verified per method and target")
    ap.add_argument("--rounds", type=int, default=2, help="search-verify rounds; later ones fine-tune on the verified shapes")
    ap.add_argument("--refine-steps", type=int, default=500)
    ap.add_argument("--verify-fidelity", default="reference",
                    help="preset of the final forward run of every target's chosen design (the reported error)")
    ap.add_argument("--verify-cells", default="",
                    help="CX,CY cells per voxel for that run, overriding the preset's mesh (e.g. 8,8)")
    ap.add_argument("--check-cells", default="2,2",
                    help="CX,CY cells per voxel of a coarser run of the same designs at the same preset: the "
                         "shape change to the verifying mesh bounds that mesh's own error ('' skips it)")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--drawn", default=os.path.join(vc.HERE, "hand_drawn_curve.csv"))
    args = ap.parse_args()

    space = vc.Space.from_dataset(args.dataset)
    model, _ = vc.load_model(args.model, args.kind, space)
    x_tr, y_tr, _ = space.load(args.dataset, "train")
    x_te, y_te, idx_te = space.load(args.dataset, "test")
    targets = make_targets(space, args.targets.split(","), args.reachable, x_te, y_te, args.drawn)
    rng = np.random.default_rng(args.seed)
    os.makedirs(args.out, exist_ok=True)

    for t in targets:
        j, err, near = closest_training(y_tr, t)
        t["closest_training"] = {"train_row": j, "fe_error_pct_L": 100 * err}
        t["_seeds"] = x_tr[near[:8]]
        t["proposals"], t["search"] = [], []
    t_search = t_verify = 0.0
    seen_x, seen_y = [], []
    verified_n = 0
    leak_log = []
    # The dataset's train split trained the surrogate (voxel_train.py; val only picks the
    # checkpoint): no held-out target may sit in it.
    check_no_leak("train split", x_tr, y_tr, targets, leak_log)
    for rnd in range(args.rounds):
        t0 = time.time()
        if rnd:
            # Close the loop: the FE shapes of the verified proposals join the training
            # data (weighted up: they sit where the search goes) before searching again.
            vx, vy = np.stack(seen_x), np.stack(seen_y)
            ok = np.isfinite(vy).all(axis=(1, 2, 3))
            rep = max(1, len(x_tr) // (4 * max(int(ok.sum()), 1)))
            xa = np.concatenate([x_tr] + [vx[ok]] * rep)
            ya = np.concatenate([y_tr] + [vy[ok]] * rep)
            check_no_leak(f"fine-tuning set of round {rnd + 1}", xa, ya, targets, leak_log)
            model, _ = vc.train(model, space, xa, ya, args.refine_steps, min(128, len(xa)), 1e-3, args.seed + rnd)
        batch, owners = [], []
        for t in targets:
            score = objective_fn(model, space, t)
            t1 = time.time()
            pop, s, hist = genetic(space, score, rng, args.pop, args.gens, t["_seeds"])
            t_ga = time.time() - t1
            t1 = time.time()
            g = gradient(space, model, t, rng, args.starts, args.steps)
            gs = np.asarray(score(g))
            order = np.argsort(gs, kind="stable")
            t_gd = time.time() - t1
            t["search"].append({
                "round": rnd,
                "genetic": {"seconds": t_ga, "best_surrogate_pct_L": 100 * float(s[0]),
                            "history_pct_L": [100 * h for h in hist]},
                "gradient": {"seconds": t_gd, "best_surrogate_pct_L": 100 * float(gs[order[0]])},
            })
            done = {np.asarray(p["_design"]).tobytes() for p in t["proposals"]}
            for method, (ds, ss) in (("genetic", (pop, s)), ("gradient", (g[order], gs[order]))):
                keep = [(d, sc) for d, sc in zip(ds, ss) if d.tobytes() not in done]
                for d, sc in distinct([k[0] for k in keep], [k[1] for k in keep], args.verify_top):
                    t["proposals"].append({"round": rnd, "method": method, "surrogate_pct_L": 100 * sc,
                                           "design": space.rows(d), "_design": d})
                    batch.append(d)
                    owners.append((t, len(t["proposals"]) - 1))
            if "true_design" in t and rnd == 0:
                batch.append(t["true_design"])
                owners.append((t, "true"))
            print(f"  round {rnd + 1}, {t['name']}: surrogate best GA {100 * s[0]:.2f} % L ({t_ga:.0f} s), "
                  f"gradient {100 * gs[order[0]]:.2f} % L ({t_gd:.0f} s); closest training design "
                  f"{t['closest_training']['fe_error_pct_L']:.2f} % L (FE)")
        t_search += time.time() - t0
        shapes, status, wall = vc.simulate(space, np.stack(batch), os.path.join(args.out, f"verify_{rnd + 1}"),
                                           args.bin, args.threads or None)
        t_verify += wall
        verified_n += len(batch)
        for (t, slot), d, sh, st in zip(owners, batch, shapes, status):
            e = float(fe_error(sh[None], t)[0])
            if slot == "true":
                # A check of the verification path only: the true design and its shape are the
                # target's answer and never join the fine-tuning data.
                t["true_design_resimulated_pct_L"] = 100 * e
                continue
            # A proposal that is some target's true design, or traces its shape exactly (the
            # ink of a passive voxel does not act), is kept out too: it is that target.
            found = training_leaks(d[None], sh[None], targets)
            if not (found["true_designs"] or found["target_shapes"]):
                seen_x.append(d)
                seen_y.append(sh)
            pr = t["proposals"][slot]
            pr["fe_status"] = st
            pr["fe_error_pct_L"] = 100 * e if np.isfinite(e) else None
            pr["_shape"] = sh
        for t in targets:
            ok = [p for p in t["proposals"] if p.get("fe_error_pct_L") is not None]
            best = sorted(ok, key=lambda p: p["fe_error_pct_L"])[:4]
            t["_seeds"] = np.concatenate([np.stack([p["_design"] for p in best]), t["_seeds"]])[:8] if best else t["_seeds"]

    search_fid = vc.campaign_fidelity(space)

    def cells(opt, value):
        if not value:
            return None
        try:
            cx, cy = (int(v) for v in value.split(","))
        except ValueError:
            raise SystemExit(f"{opt} {value!r}: expected CX,CY (cells per voxel, integers 1-64)")
        if not (1 <= cx <= 64 and 1 <= cy <= 64):
            raise SystemExit(f"{opt} {value!r}: cells per voxel must lie in 1-64")
        return {"cells_x": cx, "cells_y": cy}

    mesh = cells("--verify-cells", args.verify_cells)
    check_mesh = cells("--check-cells", args.check_cells)
    verify_fid = {"preset": args.verify_fidelity, "mesh": mesh, "check_mesh": check_mesh}
    verify_label = args.verify_fidelity + (f" with {mesh['cells_x']} x {mesh['cells_y']} cells per voxel" if mesh else "")
    for t in targets:
        ok = [p for p in t["proposals"] if p.get("fe_error_pct_L") is not None]
        t["search_fidelity_by_method_pct_L"] = {}
        for method in ("genetic", "gradient"):
            m = [p for p in ok if p["method"] == method]
            t["search_fidelity_by_method_pct_L"][method] = min(p["fe_error_pct_L"] for p in m) if m else None
        t["search_fidelity_round_1_pct_L"] = min((p["fe_error_pct_L"] for p in ok if p["round"] == 0), default=None)
        # The design is chosen at the search fidelity (the dataset's preset), before any
        # converged run, so the converged run below is a test of the choice, not part of it.
        best = min(ok, key=lambda p: p["fe_error_pct_L"]) if ok else None
        t["_best"] = best
        t["search_fidelity_pct_L"] = best["fe_error_pct_L"] if best else None
        t["verified_method"] = best["method"] if best else None

    # One forward run at the converged fidelity per target: the chosen design, the closest
    # training design (the lookup baseline at the same fidelity) and, for held-out targets,
    # the true design (the error a perfect inversion would have there).
    batch, owners = [], []
    for t in targets:
        if t["_best"] is not None:
            batch.append(t["_best"]["_design"])
            owners.append((t, "best"))
        batch.append(x_tr[t["closest_training"]["train_row"]])
        owners.append((t, "closest"))
        if "true_design" in t:
            batch.append(t["true_design"])
            owners.append((t, "true"))
    shapes, status, wall = vc.simulate(space, np.stack(batch), os.path.join(args.out, "verify_converged"), args.bin,
                                       args.threads or None, name="verify_converged",
                                       fidelity=args.verify_fidelity, mesh=mesh)
    t_converged = wall
    conv = {}
    for (t, slot), sh, st in zip(owners, shapes, status):
        e = float(fe_error(sh[None], t)[0])
        conv[(id(t), slot)] = (100 * e if np.isfinite(e) else None, sh, st)
    print(f"  searched at {search_fid}, verified at {verify_label} ({len(batch)} runs, {wall:.0f} s)")
    # The verifying mesh's own error: the same designs on a mesh half as fine at the same
    # preset. With convergence of order p >= 1 the verifying mesh is off the converged
    # shape by at most the distance between the two (by 1/(2^p - 1) of it).
    check = {}
    if check_mesh:
        csh, _, cwall = vc.simulate(space, np.stack(batch), os.path.join(args.out, "verify_check"), args.bin,
                                    args.threads or None, name="verify_check", fidelity=args.verify_fidelity,
                                    mesh=check_mesh)
        t_converged += cwall
        for (t, slot), a, b in zip(owners, shapes, csh):
            d = np.linalg.norm(a[t["temps"]] - b[t["temps"]], axis=-1).max()
            check[(id(t), slot)] = 100 * float(d) if np.isfinite(d) else None
    for t in targets:
        best = t.pop("_best")
        t["search_fidelity"] = search_fid
        t["verified_fidelity"] = verify_fid
        e_best, sh_best, st_best = conv.get((id(t), "best"), (None, None, "missing"))
        t["verified_pct_L"] = e_best
        t["verified_status"] = st_best
        # Bound on the verifying fidelity's own error for this design (None: not measured).
        t["verified_fidelity_error_pct_L"] = check.get((id(t), "best"))
        t["model_error_exploited_pct_L"] = (e_best - t["search_fidelity_pct_L"]
                                            if e_best is not None and t["search_fidelity_pct_L"] is not None else None)
        e_near = conv[(id(t), "closest")][0]
        t["closest_training"]["verified_pct_L"] = e_near
        if "true_design" in t:
            t["true_design_verified_pct_L"] = conv[(id(t), "true")][0]
        if best and sh_best is not None and np.isfinite(sh_best[t["temps"]]).all():
            best["verified_pct_L"] = e_best
            slug = t["name"].split(" (")[0].replace(" ", "_").replace("-", "_").lower()
            pic = os.path.join(args.out, f"{slug}.png")
            vc.picture(pic, space, best["_design"], t["curves"], sh_best, t["temps"])
            t["picture"] = os.path.basename(pic)
        for p in t["proposals"]:
            p.pop("_shape", None)
            p.pop("_design", None)
        t["beats_closest_training"] = bool(e_best is not None and e_near is not None and e_best < e_near)
        t["beats_closest_training_at_search_fidelity"] = bool(
            t["search_fidelity_pct_L"] is not None
            and t["search_fidelity_pct_L"] < t["closest_training"]["fe_error_pct_L"])
        f2 = lambda v: "—" if v is None else f"{v:.2f}"  # noqa: E731
        print(f"  {t['name']}: verified FE {f2(e_best)} % L at {args.verify_fidelity} ({t['verified_method']}; "
              f"that mesh's own error at most {f2(t['verified_fidelity_error_pct_L'])}); "
              f"{f2(t['search_fidelity_pct_L'])} % L at {search_fid}, model error exploited "
              f"{f2(t['model_error_exploited_pct_L'])}; closest training design {f2(e_near)} % L at "
              f"{args.verify_fidelity}, {t['closest_training']['fe_error_pct_L']:.2f} at {search_fid}"
              + (f"; true design {f2(t['true_design_verified_pct_L'])} at {args.verify_fidelity}, re-simulated at "
                 f"{search_fid} {t['true_design_resimulated_pct_L']:.2g}" if "true_design_resimulated_pct_L" in t else ""))

    report = {
        "dataset": os.path.abspath(args.dataset), "surrogate": args.kind, "train_rows": len(x_tr),
        "search_seconds": t_search, "verify_seconds": t_verify, "verified_designs": verified_n,
        "search_fidelity": search_fid, "verified_fidelity": verify_fid, "verify_converged_seconds": t_converged,
        "verified_converged_designs": len(batch),
        "leak_check": {"held_out_true_designs": sum("true_design" in t for t in targets), "training_sets": leak_log,
                       "clean": all(not (r["true_designs"] or r["target_shapes"]) for r in leak_log)},
        "settings": {"pop": args.pop, "gens": args.gens, "starts": args.starts, "steps": args.steps,
                     "verify_top": args.verify_top, "rounds": args.rounds, "refine_steps": args.refine_steps},
        "targets": [{k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in t.items()
                     if k not in ("true_design", "_seeds")} for t in targets],
    }
    with open(os.path.join(args.out, "report.json"), "w") as fh:
        json.dump(report, fh, indent=2)


if __name__ == "__main__":
    main()
