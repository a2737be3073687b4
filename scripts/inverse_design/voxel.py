"""Shared pieces of the voxel-beam inverse design (docs/inverse-design.md, "Voxel beams"):
the design encoding read from a dataset's campaign, the shape metrics, the two
surrogates (equinox modules trained with optax), the targets, FE verification through a
`table` campaign, and the target-vs-FE pictures.

A design is one categorical choice per voxel and factor: the director code of
`design.voxels` and, where the campaign samples it, the ink of `design.inks`. Only the
letters the campaign samples are choices (their order: the dataset alphabet's), so the
search never proposes a design outside the dataset's design space. Designs are stored
as integer arrays (F, n_y, n_x) of choice indices, F factors.

Shapes are the dataset's `array.shape` midlines (K, N, 2) divided by the beam length L.
"""

from __future__ import annotations

import json
import os
from typing import Dict, List, Optional, Sequence

import numpy as np

import morphgen_data

from . import plot
from .campaign import read as read_campaign
from .campaign import toml_value
from .runner import morphgen

os.environ.setdefault("JAX_PLATFORMS", "cpu")
import equinox as eqx  # noqa: E402
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import optax  # noqa: E402

FACTORS = ("design.voxels", "design.inks")
HERE = os.path.dirname(os.path.abspath(__file__))  # the package folder, with its data files


class Space:
    """The design space of a voxel campaign: factors, their sampled letters, the grid
    size, the shape temperatures, the beam length and the fixed sections (for the
    verification campaigns)."""

    def __init__(self, meta: dict):
        self.meta = meta
        self.factors: List[str] = meta["factors"]
        self.letters: List[str] = meta["letters"]
        self.alphabets: List[str] = meta["alphabets"]
        self.ny, self.nx = meta["ny"], meta["nx"]
        self.temps: List[float] = meta["temps"]
        self.n_points: int = meta["n_points"]
        self.length: float = meta["length"]
        self.p0 = np.asarray(meta["p0"])

    @classmethod
    def from_dataset(cls, path: str) -> "Space":
        c = read_campaign(path)
        fixed = c.get("fixed", {})
        factors, letters, alphabets = [], [], []
        for key in FACTORS:
            spec = c.get("sample", {}).get(key)
            if spec is None:
                continue
            alpha = morphgen_data.alphabet(path, key)
            used = "".join(ch for ch in alpha if ch in spec["probabilities"] and spec["probabilities"][ch] > 0)
            factors.append(key)
            letters.append(used)
            alphabets.append(alpha)
        if "design.voxels" not in factors:
            raise SystemExit(f"{path}: the campaign does not sample design.voxels")
        a = morphgen_data.load_numpy(path, ["array.shape", "geometry.length"])
        length = float(a["geometry.length"][0])
        shapes = a["array.shape"] / length
        temps = [float(str(t).split()[0]) for t in fixed["output"]["shape_temperatures"]]
        meta = {
            "factors": factors, "letters": letters, "alphabets": alphabets,
            "ny": int(fixed["design"]["ny"]), "nx": int(fixed["design"]["nx"]),
            "temps": temps, "n_points": int(shapes.shape[2]), "length": length,
            "p0": shapes[0, 0, 0].tolist(),
            # Median midline length per temperature: the length given to drawn targets.
            "median_length": np.median(np.linalg.norm(np.diff(shapes, axis=2), axis=-1).sum(-1), axis=0).tolist(),
            "campaign": c,
        }
        return cls(meta)

    @property
    def n_choices(self) -> List[int]:
        return [len(s) for s in self.letters]

    @property
    def channels(self) -> int:
        return self.ny * sum(self.n_choices)

    def load(self, path: str, split: Optional[str] = None):
        """(designs (rows, F, ny, nx) choice indices, shapes (rows, K, N, 2) / L, index)."""
        a = morphgen_data.load_numpy(path, list(self.factors) + ["array.shape"], split=split)
        designs = []
        for key, used, alpha in zip(self.factors, self.letters, self.alphabets):
            codes = a[key]
            lut = np.full(len(alpha), -1)
            for i, ch in enumerate(used):
                lut[alpha.index(ch)] = i
            d = lut[codes]
            if (d < 0).any():
                raise SystemExit(f"{path}: {key} holds a letter outside the sampled {used!r}")
            designs.append(d)
        x = np.stack(designs, axis=1).astype(np.int32) if len(a["index"]) else np.zeros((0, len(self.factors), self.ny, self.nx), np.int32)
        return x, a["array.shape"] / self.length, a["index"]

    def one_hot(self, designs):
        """(…, F, ny, nx) indices -> (…, C, nx) channels (rows × choices, per factor)."""
        parts = [jnp.moveaxis(jax_one_hot(designs[..., f, :, :], n), -1, -3) for f, n in enumerate(self.n_choices)]
        h = jnp.concatenate(parts, axis=-3)  # (…, Σ n_f, ny, nx)
        return h.reshape(h.shape[:-3] + (-1, self.nx))

    def soft(self, logits_list, tau):
        """Relaxed channels from per-factor logits (…, ny, nx, n_f) at temperature tau."""
        parts = [jnp.moveaxis(jax.nn.softmax(lg / tau, axis=-1), -1, -3) for lg in logits_list]
        h = jnp.concatenate(parts, axis=-3)
        return h.reshape(h.shape[:-3] + (-1, self.nx))

    def rows(self, design) -> Dict[str, List[str]]:
        """A design as voxel-map strings per factor key, bottom row first."""
        return {key: ["".join(used[i] for i in row) for row in np.asarray(design[f])]
                for f, (key, used) in enumerate(zip(self.factors, self.letters))}

    def jitted(self, name: str, fn):
        """One compiled function per space and name (a new closure would recompile)."""
        cache = self.__dict__.setdefault("_jit", {})
        if name not in cache:
            cache[name] = eqx.filter_jit(fn)
        return cache[name]

    def to_json(self) -> dict:
        return {k: v for k, v in self.meta.items() if k != "campaign"}


def jax_one_hot(x, n):
    return jax.nn.one_hot(x, n)


# ------------------------------------------------------------------- shape metrics


def pointwise_max(a, b):
    """Max distance between matching midline points, per temperature: (…, K, N, 2) -> (…, K)."""
    return np.linalg.norm(np.asarray(a) - np.asarray(b), axis=-1).max(-1)


def _seg_dist(p, a, b):
    """Distance of points p (n, 2) to segments a→b (m, 2): (n, m)."""
    ab = b - a
    t = np.clip(np.einsum("nmk,mk->nm", p[:, None, :] - a[None], ab) / np.maximum((ab * ab).sum(-1), 1e-30), 0, 1)
    q = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(p[:, None, :] - q, axis=-1)


def hausdorff(c1, c2) -> float:
    """Symmetric Hausdorff distance of two polylines (n, 2), (m, 2) (vertex to segment, exact
    for polylines up to the vertex sampling of the other curve's vertices)."""
    c1, c2 = np.asarray(c1, float), np.asarray(c2, float)
    d12 = _seg_dist(c1, c2[:-1], c2[1:]).min(1).max()
    d21 = _seg_dist(c2, c1[:-1], c1[1:]).min(1).max()
    return float(max(d12, d21))


def upsample(c, factor: int = 4):
    """Linear interpolation of a polyline (…, N, 2) to factor·(N−1)+1 points (jax or numpy)."""
    t = jnp.linspace(0.0, 1.0, factor + 1)[:-1]
    a, b = c[..., :-1, None, :], c[..., 1:, None, :]
    mid = a + t[:, None] * (b - a)
    mid = mid.reshape(c.shape[:-2] + (-1, 2))
    return jnp.concatenate([mid, c[..., -1:, :]], axis=-2)


def soft_distance(pred, target):
    """Search objective of one temperature: the larger of the two mean squared nearest-point
    distances between the upsampled curves plus the worst nearest-point distance (a
    smooth-enough stand-in for the Hausdorff distance; gradients exist almost everywhere)."""
    p, t = upsample(pred), upsample(target)
    d2 = ((p[..., :, None, :] - t[..., None, :, :]) ** 2).sum(-1)
    a, b = d2.min(-1), d2.min(-2)
    return jnp.sqrt(jnp.maximum(a.max(-1), b.max(-1)) + 1e-12) + jnp.sqrt(jnp.maximum(a.mean(-1), b.mean(-1)) + 1e-12)


def hausdorff_fast(pred, target):
    """Hausdorff distance of the point sets upsampled 4× (jax, batched; within L/(8(N−1)) of
    the polyline distance): the genetic search's fitness."""
    p, t = upsample(pred, 4), upsample(target, 4)
    d2 = ((p[..., :, None, :] - t[..., None, :, :]) ** 2).sum(-1)
    return jnp.sqrt(jnp.maximum(d2.min(-1).max(-1), d2.min(-2).max(-1)))


# ------------------------------------------------------------------- surrogates


def make_model(kind: str, space: Space, key, width: int = 64):
    if kind == "conv":
        return ConvShape(space, key, width)
    if kind == "mlp":
        return MLPShape(space, key, width)
    raise SystemExit(f"unknown model kind {kind!r}; allowed conv, mlp")


class ConvShape(eqx.Module):
    """Voxel columns along x -> per-segment turning and stretch at every temperature,
    integrated from the clamp to the midline (a 1-D CNN over the columns: bending is local
    in the beam, the shape its integral). Channels: rows × choices of every factor."""

    convs: list
    head: eqx.nn.Conv1d
    p0: jax.Array
    k: int = eqx.field(static=True)
    n_seg: int = eqx.field(static=True)
    nx: int = eqx.field(static=True)

    def __init__(self, space: Space, key, width: int = 64):
        keys = jax.random.split(key, 5)
        c = space.channels
        # Receptive field 15 columns (dilations 1, 2, 4, 1): a voxel's neighbours set how
        # its column bends through the interfaces, the residual path keeps it local.
        self.convs = [
            eqx.nn.Conv1d(c, width, 3, padding=1, key=keys[0]),
            eqx.nn.Conv1d(width, width, 3, padding=2, dilation=2, key=keys[1]),
            eqx.nn.Conv1d(width, width, 3, padding=4, dilation=4, key=keys[2]),
            eqx.nn.Conv1d(width, width, 3, padding=1, key=keys[3]),
        ]
        self.k = len(space.temps)
        self.n_seg = space.n_points - 1
        self.nx = space.nx
        if self.n_seg % self.nx:
            raise SystemExit(f"the conv surrogate needs N - 1 = {self.n_seg} midline segments to be a multiple of n_x = {self.nx}")
        self.head = eqx.nn.Conv1d(width, self.k * 2 * (self.n_seg // self.nx), 1, key=keys[4])
        self.p0 = jnp.asarray(space.p0, dtype=jnp.float32)

    def __call__(self, x):
        """x (C, nx) channels -> (K, N, 2) midline / L."""
        h = x
        for i, conv in enumerate(self.convs):
            z = jax.nn.gelu(conv(h))
            h = z if i == 0 else h + z
        r = self.n_seg // self.nx
        out = self.head(h).reshape(self.k, 2, r, self.nx).transpose(0, 1, 3, 2).reshape(self.k, 2, self.n_seg)
        turn = 0.05 * out[:, 0]  # rad per segment; O(0.05) at initialisation
        stretch = jnp.exp(0.05 * out[:, 1])
        theta = jnp.cumsum(turn, axis=-1)
        seg = stretch[..., None] / self.n_seg * jnp.stack([jnp.cos(theta), jnp.sin(theta)], -1)
        pts = jnp.concatenate([jnp.zeros((self.k, 1, 2)), jnp.cumsum(seg, axis=1)], axis=1)
        return pts + self.p0


class MLPShape(eqx.Module):
    """The baseline: all voxels flattened -> all midline points, no structure."""

    mlp: eqx.nn.MLP
    mean: jax.Array
    k: int = eqx.field(static=True)
    n: int = eqx.field(static=True)

    def __init__(self, space: Space, key, width: int = 64):
        self.k, self.n = len(space.temps), space.n_points
        self.mlp = eqx.nn.MLP(space.channels * space.nx, self.k * self.n * 2, 4 * width, 3,
                              activation=jax.nn.gelu, key=key)
        straight = np.stack([np.linspace(0, 1, self.n), np.zeros(self.n)], -1) + np.asarray(space.p0)
        self.mean = jnp.asarray(np.broadcast_to(straight, (self.k, self.n, 2)), dtype=jnp.float32)

    def __call__(self, x):
        return self.mean + 0.1 * self.mlp(x.reshape(-1)).reshape(self.k, self.n, 2)


def save_model(model, kind: str, space: Space, out_dir: str, name: str, extra: dict):
    os.makedirs(out_dir, exist_ok=True)
    eqx.tree_serialise_leaves(os.path.join(out_dir, f"{name}.eqx"), model)
    with open(os.path.join(out_dir, f"{name}.json"), "w") as fh:
        json.dump({"kind": kind, "width": extra.get("width", 64), "seed": extra.get("seed", 0), "space": space.to_json(), **extra},
                  fh, indent=2)


def load_model(out_dir: str, name: str, space: Space):
    with open(os.path.join(out_dir, f"{name}.json")) as fh:
        meta = json.load(fh)
    like = make_model(meta["kind"], space, jax.random.PRNGKey(0), meta["width"])
    return eqx.tree_deserialise_leaves(os.path.join(out_dir, f"{name}.eqx"), like), meta


def train(model, space: Space, x_tr, y_tr, steps: int, batch: int, lr: float, seed: int, x_val=None, y_val=None,
          log=None):
    """Adam (optax.adamw, cosine-decayed learning rate) on the mean squared point error;
    returns the model with the lowest validation error seen at the checkpoints."""
    sched = optax.warmup_cosine_decay_schedule(0.0, lr, min(200, steps // 10 + 1), steps, lr * 1e-2)
    opt = optax.adamw(sched, weight_decay=1e-5)
    state = opt.init(eqx.filter(model, eqx.is_array))
    xt = jnp.asarray(x_tr)
    yt = jnp.asarray(y_tr, dtype=jnp.float32)

    def loss_fn(m, xb, yb):
        pred = jax.vmap(m)(space.one_hot(xb))
        return jnp.mean((pred - yb) ** 2)

    @eqx.filter_jit
    def step(m, s, xb, yb):
        loss, g = eqx.filter_value_and_grad(loss_fn)(m, xb, yb)
        upd, s = opt.update(g, s, eqx.filter(m, eqx.is_array))
        return eqx.apply_updates(m, upd), s, loss

    rng = np.random.default_rng(seed)
    n = len(xt)
    best, best_err, hist = model, np.inf, []
    every = max(steps // 20, 1)
    perm, pos = rng.permutation(n), 0
    for it in range(steps):
        if pos + batch > n:
            perm, pos = rng.permutation(n), 0
        idx = perm[pos:pos + batch]
        pos += batch
        model, state, loss = step(model, state, xt[idx], yt[idx])
        if (it + 1) % every == 0 or it + 1 == steps:
            if x_val is not None and len(x_val):
                err = float(np.mean(pointwise_max(predict(model, space, x_val), y_val)))
            else:
                err = float(loss)
            hist.append({"step": it + 1, "loss": float(loss), "val_mean_max_dist": err})
            if log:
                log(f"  step {it + 1}: loss {float(loss):.3e}, val mean max distance {100 * err:.3f} % L")
            if err < best_err:
                best, best_err = model, err
    return best, hist


def predict(model, space: Space, designs, batch: int = 4096):
    f = space.jitted("predict", lambda m, d: jax.vmap(m)(space.one_hot(d)))
    out = [np.asarray(f(model, designs[i:i + batch])) for i in range(0, len(designs), batch)]
    return np.concatenate(out) if out else np.zeros((0, len(space.temps), space.n_points, 2))


# ------------------------------------------------------------------- targets


def curve_from_curvature(kappa_fn, length: float, n: int, p0) -> np.ndarray:
    """A clamped midline (tangent +x at s = 0) of curvature κ(s) (per unit L) and arc length
    `length` (units of L), at n points equally spaced in arc length (midpoint-rule angles)."""
    fine = 64 * (n - 1)
    s = (np.arange(fine) + 0.5) / fine * length
    theta = np.cumsum(kappa_fn(s)) * (length / fine) - 0.5 * kappa_fn(s) * (length / fine)
    seg = (length / fine) * np.stack([np.cos(theta), np.sin(theta)], -1)
    pts = np.concatenate([np.zeros((1, 2)), np.cumsum(seg, 0)])
    return pts[:: 64] + np.asarray(p0)


def resample(points, length: float, n: int, p0) -> np.ndarray:
    """A drawn polyline moved to start at the clamp, scaled to arc length `length` and
    resampled at n points equally spaced in arc length."""
    pts = np.asarray(points, float)
    pts = pts - pts[0]
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=-1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    pts = pts * (length / s[-1])
    s = s * (length / s[-1])
    u = np.linspace(0, length, n)
    return np.stack([np.interp(u, s, pts[:, 0]), np.interp(u, s, pts[:, 1])], -1) + np.asarray(p0)


def read_points_csv(path: str) -> np.ndarray:
    rows = []
    with open(path) as fh:
        for line in fh:
            line = line.strip()
            if not line or line.startswith("#") or line[0].isalpha():
                continue
            x, y = line.split(",")[:2]
            rows.append((float(x), float(y)))
    return np.array(rows)


# ------------------------------------------------------------------- FE verification


def campaign_fidelity(space: Space) -> str:
    """The preset the dataset was generated at (`standard` when the campaign names none)."""
    return str(space.meta["campaign"]["campaign"].get("fidelity", "standard"))


def table_campaign(space: Space, name: str, table_file: str, fidelity: Optional[str] = None,
                   mesh: Optional[Dict[str, int]] = None) -> str:
    """A `design = "table"` campaign with the dataset campaign's fixed sections and, unless
    `fidelity` names another preset, its fidelity; `mesh` keys (e.g. cells_x, cells_y per
    voxel) override the preset's."""
    c = space.meta["campaign"]
    camp = c["campaign"]
    lines = ["[campaign]", f"name = {toml_value(name)}", f"scene = {toml_value(camp['scene'])}", "seed = 1",
             'design = "table"', f"table = {toml_value(table_file)}", "shard_rows = 64", "row_group_rows = 64"]
    fid = fidelity or camp.get("fidelity")
    if fid:
        lines.append(f"fidelity = {toml_value(fid)}")
    fixed = {sec: dict(tab) for sec, tab in c.get("fixed", {}).items()}
    if mesh:
        fixed.setdefault("mesh", {}).update(mesh)
    for sec, tab in fixed.items():
        lines += ["", f"[fixed.{sec}]"] + [f"{k} = {toml_value(v)}" for k, v in tab.items()]
    lines += ["", "[outputs]", 'arrays = ["shape"]', ""]
    return "\n".join(lines)


def simulate(space: Space, designs, out_dir: str, binary: str, threads: Optional[int] = None, name: str = "verify",
             fidelity: Optional[str] = None, mesh: Optional[Dict[str, int]] = None):
    """FE shapes of designs (M, F, ny, nx) through one `table` campaign (at the dataset's
    fidelity unless `fidelity` / `mesh` say otherwise); failed rows NaN.
    Returns (shapes (M, K, N, 2) / L, status list, wall seconds)."""
    os.makedirs(out_dir, exist_ok=True)
    keys = list(space.factors)
    with open(os.path.join(out_dir, "designs.csv"), "w") as fh:
        fh.write(",".join(keys) + "\n")
        for d in designs:
            r = space.rows(d)
            fh.write(",".join("/".join(r[k]) for k in keys) + "\n")
    run = morphgen(binary, "generate", table_campaign(space, name, "designs.csv", fidelity, mesh), out_dir,
                   config="campaign.toml", out="dataset", args=["--threads", str(threads)] if threads else [],
                   columns=["array.shape"])
    a = run.rows
    shapes = np.full((len(designs), len(space.temps), space.n_points, 2), np.nan)
    shapes[a["index"].astype(int)] = a["array.shape"] / space.length
    status = ["missing"] * len(designs)
    for i, s in zip(a["index"].astype(int), a["status"]):
        status[i] = str(s)
    return shapes, status, run.wall_s


# ------------------------------------------------------------------- pictures


def picture(path: str, space: Space, design, target, fe, temps_idx: Sequence[int]):
    """Target and FE midlines at the target's temperatures over the design's voxel maps
    (plot.shape_picture)."""
    plot.shape_picture(path, space.rows(design), target, fe, temps_idx, space.temps)
