"""Shared pieces of the inverse-design example: the campaign's design box, the input
transform, the MLP surrogate (pure JAX) and saving/loading its parameters.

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
import re
import subprocess
import sys
import time
import tomllib
from typing import List, Sequence

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))  # scripts/, for morphgen_data

import morphgen_data  # noqa: E402

# Unit strings accepted in a campaign, per unit of the dataset column (the field
# metadata): value_in_dataset_unit = factor * number + offset.
_UNITS = {
    "m": {"m": (1.0, 0.0), "cm": (1e-2, 0.0), "mm": (1e-3, 0.0), "um": (1e-6, 0.0), "µm": (1e-6, 0.0)},
    "Pa": {"Pa": (1.0, 0.0), "kPa": (1e3, 0.0), "MPa": (1e6, 0.0), "GPa": (1e9, 0.0)},
    "degC": {"degC": (1.0, 0.0), "°C": (1.0, 0.0), "C": (1.0, 0.0), "K": (1.0, -273.15)},
    "K": {"K": (1.0, 0.0), "degC": (1.0, 0.0), "°C": (1.0, 0.0), "C": (1.0, 0.0)},
    "1": {"": (1.0, 0.0)},
}

# How a design value is written into a scene config: dataset unit -> (unit, factor).
DISPLAY = {"m": ("mm", 1e3), "Pa": ("MPa", 1e-6), "degC": ("degC", 1.0), "K": ("K", 1.0)}


def quantity(value, unit: str) -> float:
    """A campaign value ("0.5 mm", "40 degC", a bare number) in the dataset column's unit."""
    if isinstance(value, (int, float)):
        if unit not in ("1", ""):
            raise ValueError(f"bare number {value} for a quantity in {unit}")
        return float(value)
    m = re.fullmatch(r"\s*([-+0-9.eE]+)\s*(\S*)\s*", str(value))
    if not m:
        raise ValueError(f"cannot read quantity {value!r}")
    table = _UNITS.get(unit)
    if table is None or m.group(2) not in table:
        raise ValueError(f"unit {m.group(2)!r} in {value!r} not convertible to the dataset unit {unit!r}")
    f, off = table[m.group(2)]
    return float(m.group(1)) * f + off


def format_value(x: float, unit: str) -> str:
    """A design value for a scene config, with its unit ("1.234 mm", "0.7 MPa")."""
    if unit in ("1", ""):
        return repr(float(x))
    u, f = DISPLAY.get(unit, (unit, 1.0))
    return f"{x * f:.7g} {u}"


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


def read_campaign(path: str) -> dict:
    with open(os.path.join(path, "campaign.toml"), "rb") as fh:
        return tomllib.load(fh)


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


# ---------------------------------------------------------------- the MLP (pure JAX)


def init_mlp(sizes: Sequence[int], seed: int) -> List[dict]:
    """Glorot-uniform weights, zero biases (numpy; converted to jax by the caller)."""
    rng = np.random.default_rng(seed)
    layers = []
    for n_in, n_out in zip(sizes[:-1], sizes[1:]):
        lim = math.sqrt(6.0 / (n_in + n_out))
        layers.append({"w": rng.uniform(-lim, lim, (n_in, n_out)), "b": np.zeros(n_out)})
    return layers


def mlp(params, u):
    """Box coordinates u (…, d) in [0, 1] -> normalised outputs (…, m); tanh hidden layers."""
    import jax.numpy as jnp

    h = 2.0 * u - 1.0
    for layer in params[:-1]:
        h = jnp.tanh(h @ layer["w"] + layer["b"])
    return h @ params[-1]["w"] + params[-1]["b"]


class Surrogate:
    """Parameters + normalisation: curve(u) = mean + scale * mask * mlp(u)."""

    def __init__(self, params, y_mean, y_scale, mask, box: Box, grid, meta: dict):
        self.params, self.y_mean, self.y_scale, self.mask = params, y_mean, y_scale, mask
        self.box, self.grid, self.meta = box, grid, meta

    def curve(self, u):
        return self.y_mean + self.y_scale * self.mask * mlp(self.params, u)

    def save(self, out_dir: str):
        os.makedirs(out_dir, exist_ok=True)
        arrays = {"y_mean": np.asarray(self.y_mean), "y_scale": np.asarray(self.y_scale),
                  "mask": np.asarray(self.mask), "grid": np.asarray(self.grid)}
        for i, layer in enumerate(self.params):
            arrays[f"w{i}"] = np.asarray(layer["w"])
            arrays[f"b{i}"] = np.asarray(layer["b"])
        np.savez(os.path.join(out_dir, "surrogate.npz"), **arrays)
        with open(os.path.join(out_dir, "surrogate.json"), "w") as fh:
            json.dump({"box": self.box.to_json(), "layers": len(self.params), **self.meta}, fh, indent=2)

    @classmethod
    def load(cls, out_dir: str) -> "Surrogate":
        import jax.numpy as jnp

        with open(os.path.join(out_dir, "surrogate.json")) as fh:
            meta = json.load(fh)
        z = np.load(os.path.join(out_dir, "surrogate.npz"))
        params = [{"w": jnp.asarray(z[f"w{i}"]), "b": jnp.asarray(z[f"b{i}"])} for i in range(meta["layers"])]
        box = Box.from_json(meta.pop("box"))
        return cls(params, jnp.asarray(z["y_mean"]), float(z["y_scale"]), jnp.asarray(z["mask"]), box,
                   np.asarray(z["grid"]), meta)


def setup_jax():
    """Float64 on the CPU (the problem is tiny; double precision keeps gradients clean)."""
    os.environ.setdefault("JAX_PLATFORMS", "cpu")
    import jax

    jax.config.update("jax_enable_x64", True)
    return jax


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(type(v))


def morphgen_run(binary: str, cfg: str, sim: str):
    """`morphgen run CFG --out SIM`: its summary.json and the wall time; raises on failure."""
    t0 = time.perf_counter()
    p = subprocess.run([binary, "run", cfg, "--out", sim], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f"morphgen run {cfg} exited {p.returncode}:\n{p.stdout}\n{p.stderr}")
    with open(os.path.join(sim, "summary.json")) as fh:
        return json.load(fh), wall
