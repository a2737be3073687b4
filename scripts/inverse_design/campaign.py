"""A dataset's campaign as the examples read it, the units its values carry, and the TOML
they write back (scene configs of proposals, `table` campaigns of verifications).

The campaign is read only here (`read`): every example takes its design box, fixed
sections and outputs from the campaign.toml stored next to the dataset's shards, so a
surrogate is always trained and verified against the physics that made its data.
"""

from __future__ import annotations

import json
import os
import re
import tomllib

# The unit table: unit -> (dimension, factor, offset), value in the dimension's base unit
# = factor * number + offset. The base units are the ones the dataset columns are stored
# in (m, Pa, degC, m/s, W/m2, N); temperatures are based on degC as the columns are. A
# column in K holds a temperature difference (e.g. material.c, the width of the
# transition), for which K and degC are the same step: only the factor applies.
UNITS = {
    "m": ("length", 1.0, 0.0), "cm": ("length", 1e-2, 0.0), "mm": ("length", 1e-3, 0.0),
    "um": ("length", 1e-6, 0.0), "µm": ("length", 1e-6, 0.0),
    "Pa": ("stress", 1.0, 0.0), "kPa": ("stress", 1e3, 0.0), "MPa": ("stress", 1e6, 0.0),
    "GPa": ("stress", 1e9, 0.0),
    "degC": ("temperature", 1.0, 0.0), "°C": ("temperature", 1.0, 0.0), "C": ("temperature", 1.0, 0.0),
    "K": ("temperature", 1.0, -273.15),
    "m/s": ("speed", 1.0, 0.0), "mm/s": ("speed", 1e-3, 0.0),
    "W/m2": ("intensity", 1.0, 0.0),
    "N": ("force", 1.0, 0.0),
    "1": ("number", 1.0, 0.0), "": ("number", 1.0, 0.0),
}

# The unit a design value of a dataset unit is written with in a scene config.
DISPLAY = {"m": "mm", "Pa": "MPa"}


def read(dataset: str) -> dict:
    """The campaign.toml stored in a dataset folder."""
    with open(os.path.join(dataset, "campaign.toml"), "rb") as fh:
        return tomllib.load(fh)


def quantity(value, unit: str = "") -> float:
    """A campaign value ("0.5 mm", "40 degC", "2 mm/s", a bare number) in `unit`, a
    dataset column's unit; without `unit`, in the base unit of the value's own dimension."""
    if isinstance(value, (int, float)):
        if unit not in ("1", ""):
            raise ValueError(f"bare number {value} for a quantity in {unit}")
        return float(value)
    m = re.fullmatch(r"\s*([-+0-9.eE]+)\s*(\S*)\s*", str(value))
    if not m:
        raise ValueError(f"cannot read quantity {value!r}")
    if m.group(2) not in UNITS:
        raise ValueError(f"unknown unit {m.group(2)!r} in {value!r} (known: {', '.join(k for k in UNITS if k)})")
    dim, f, off = UNITS[m.group(2)]
    if unit and UNITS.get(unit, (None,))[0] != dim:
        raise ValueError(f"unit {m.group(2)!r} in {value!r} not convertible to the dataset unit {unit!r}")
    if unit == "K":
        return float(m.group(1)) * f
    if unit and UNITS[unit][1:] != (1.0, 0.0):
        raise ValueError(f"dataset unit {unit!r} is not a base unit ({value!r})")
    return float(m.group(1)) * f + off


def format_value(x: float, unit: str) -> str:
    """A design value in a dataset unit, written with its unit ("1.234 mm", "0.7 MPa")."""
    if unit in ("1", ""):
        return repr(float(x))
    shown = DISPLAY.get(unit, unit)
    return f"{x / UNITS[shown][1]:.7g} {shown}" if shown in UNITS else f"{x:.7g} {unit}"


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


def scene_config(campaign: dict, design: dict, header: str) -> str:
    """A scene config: the campaign's [fixed] sections with `design` ({"section.key":
    value}) set over them, under a comment line `header`."""
    sections = {sec: dict(t) for sec, t in campaign.get("fixed", {}).items()}
    for name, value in design.items():
        sec, key = name.split(".", 1)
        sections.setdefault(sec, {})[key] = value
    lines = [f"# {header}", f"scene = {toml_value(campaign['campaign']['scene'])}", ""]
    for sec, table in sections.items():
        lines.append(f"[{sec}]")
        lines += [f"{k} = {toml_value(v)}" for k, v in table.items()]
        lines.append("")
    return "\n".join(lines)
