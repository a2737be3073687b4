"""The hinge example's pieces (docs/inverse-design.md): the campaign's design box, the
input transform, the MLP surrogate (an equinox module) and saving/loading it.

The design box comes from the campaign TOML stored in the dataset folder
(`campaign.toml`): every `[sample."section.key"]` with a `uniform` or `log_uniform`
distribution is one design variable. Inputs are mapped to box coordinates u in [0, 1]
(logarithmically for `log_uniform`), which is both the surrogate's input scaling and the
space the inversion optimises in (projection onto the box = clipping u to [0, 1]).
"""

from __future__ import annotations

import json
import math
import os
from typing import List, Sequence

import numpy as np

import morphgen_data

from .campaign import quantity

os.environ.setdefault("JAX_PLATFORMS", "cpu")
import equinox as eqx  # noqa: E402
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

# Float64: the problem is tiny and double precision keeps the gradients clean.
jax.config.update("jax_enable_x64", True)


class Box:
    """The campaign's sampled parameters as a box, in dataset units."""

    def __init__(self, names: List[str], low: np.ndarray, high: np.ndarray, log: np.ndarray, units: List[str]):
        self.names, self.low, self.high, self.log, self.units = names, low, high, log, units

    @classmethod
    def from_dataset(cls, path: str, campaign: dict) -> "Box":
        col_units = morphgen_data.units(path)
        names, low, high, log, units = [], [], [], [], []
        for key, spec in campaign.get("sample", {}).items():
            dist = spec.get("dist")
            if dist not in ("uniform", "log_uniform"):
                raise ValueError(f"sample.{key}: only uniform/log_uniform parameters can be design variables")
            unit = col_units.get(key, "1")
            names.append(key)
            low.append(quantity(spec["low"], unit))
            high.append(quantity(spec["high"], unit))
            log.append(dist == "log_uniform")
            units.append(unit)
        return cls(names, np.array(low), np.array(high), np.array(log), units)

    def _lh(self):
        lo = np.where(self.log, np.log(np.maximum(self.low, 1e-300)), self.low)
        hi = np.where(self.log, np.log(np.maximum(self.high, 1e-300)), self.high)
        return lo, hi

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        lo, hi = self._lh()
        x = np.where(self.log, np.log(np.maximum(x, 1e-300)), x)
        return (x - lo) / (hi - lo)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        lo, hi = self._lh()
        x = lo + np.asarray(u) * (hi - lo)
        return np.where(self.log, np.exp(x), x)

    def to_json(self) -> dict:
        return {
            "names": self.names,
            "low": self.low.tolist(),
            "high": self.high.tolist(),
            "log": self.log.tolist(),
            "units": self.units,
        }

    @classmethod
    def from_json(cls, d: dict) -> "Box":
        return cls(list(d["names"]), np.array(d["low"]), np.array(d["high"]), np.array(d["log"]), list(d["units"]))


def curve_spec(campaign: dict) -> tuple:
    """(curve name, x column, y column) of the campaign's first curve output."""
    curves = campaign.get("outputs", {}).get("curves", [])
    if not curves or len(curves[0]["columns"]) < 2:
        raise ValueError("the campaign must store a curve with two columns (x, y), e.g. T_B and rotation_deg")
    return curves[0]["name"], curves[0]["columns"][0], curves[0]["columns"][1]


def load_split(path: str, box: Box, curve: str, xcol: str, ycol: str, split: str):
    """(x in dataset units, y curves, x-grid curves, index) of one split."""
    cols = box.names + [f"curve.{curve}.{xcol}", f"curve.{curve}.{ycol}"]
    a = morphgen_data.load_numpy(path, cols, split=split)
    x = np.stack([a[n].astype(np.float64) for n in box.names], axis=1) if len(a["index"]) else np.zeros((0, len(box.names)))
    return x, a[f"curve.{curve}.{ycol}"].astype(np.float64), a[f"curve.{curve}.{xcol}"].astype(np.float64), a["index"]


# ---------------------------------------------------------------- the MLP


class MLP(eqx.Module):
    """Box coordinates u (…, d) in [0, 1] -> normalised outputs (…, m); tanh hidden layers."""

    ws: tuple
    bs: tuple

    @classmethod
    def init(cls, sizes: Sequence[int], seed: int) -> "MLP":
        """Glorot-uniform weights, zero biases, drawn with numpy's generator of `seed`."""
        rng = np.random.default_rng(seed)
        ws, bs = [], []
        for n_in, n_out in zip(sizes[:-1], sizes[1:]):
            lim = math.sqrt(6.0 / (n_in + n_out))
            ws.append(jnp.asarray(rng.uniform(-lim, lim, (n_in, n_out))))
            bs.append(jnp.asarray(np.zeros(n_out)))
        return cls(tuple(ws), tuple(bs))

    def __call__(self, u):
        h = 2.0 * u - 1.0
        for w, b in zip(self.ws[:-1], self.bs[:-1]):
            h = jnp.tanh(h @ w + b)
        return h @ self.ws[-1] + self.bs[-1]


class Surrogate:
    """The MLP + normalisation: curve(u) = mean + scale * mask * params(u)."""

    def __init__(self, params, y_mean, y_scale, mask, box: Box, grid, meta: dict):
        self.params, self.y_mean, self.y_scale, self.mask = params, y_mean, y_scale, mask
        self.box, self.grid, self.meta = box, grid, meta

    def curve(self, u):
        return self.y_mean + self.y_scale * self.mask * self.params(u)

    def save(self, out_dir: str):
        os.makedirs(out_dir, exist_ok=True)
        arrays = {"y_mean": np.asarray(self.y_mean), "y_scale": np.asarray(self.y_scale),
                  "mask": np.asarray(self.mask), "grid": np.asarray(self.grid)}
        for i, (w, b) in enumerate(zip(self.params.ws, self.params.bs)):
            arrays[f"w{i}"] = np.asarray(w)
            arrays[f"b{i}"] = np.asarray(b)
        np.savez(os.path.join(out_dir, "surrogate.npz"), **arrays)
        with open(os.path.join(out_dir, "surrogate.json"), "w") as fh:
            json.dump({"box": self.box.to_json(), "layers": len(self.params.ws), **self.meta}, fh, indent=2)

    @classmethod
    def load(cls, out_dir: str) -> "Surrogate":
        with open(os.path.join(out_dir, "surrogate.json")) as fh:
            meta = json.load(fh)
        z = np.load(os.path.join(out_dir, "surrogate.npz"))
        params = MLP(tuple(jnp.asarray(z[f"w{i}"]) for i in range(meta["layers"])),
                     tuple(jnp.asarray(z[f"b{i}"]) for i in range(meta["layers"])))
        box = Box.from_json(meta.pop("box"))
        return cls(params, jnp.asarray(z["y_mean"]), float(z["y_scale"]), jnp.asarray(z["mask"]), box,
                   np.asarray(z["grid"]), meta)
