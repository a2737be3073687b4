"""The examples' pictures, drawn with matplotlib (Agg: files only, no display needed)."""

from __future__ import annotations

from typing import Dict, List, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402

LETTER_COLORS = {"x": "#d62728", "y": "#1f77b4", "z": "#2ca02c", "p": "#bebebe"}
INK_COLORS = {"l": "#fadc78", "h": "#783c14"}
TEMP_COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd"]


def _voxel_map(ax, key: str, rows: List[str]):
    """One factor's voxel map, bottom row at the bottom, one colour per letter."""
    table = LETTER_COLORS if key == "design.voxels" else INK_COLORS
    letters = sorted({ch for row in rows for ch in row})
    codes = np.array([[letters.index(ch) for ch in row] for row in rows])
    cmap = ListedColormap([table.get(ch, "#000000" if key == "design.voxels" else "#dcdcdc") for ch in letters])
    ax.imshow(codes, cmap=cmap, vmin=-0.5, vmax=len(letters) - 0.5, origin="lower", aspect="equal",
              interpolation="nearest")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_ylabel(key.split(".")[1], rotation=0, ha="right", va="center", fontsize=8)


def shape_picture(path: str, rows: Dict[str, List[str]], target, fe, temps_idx: Sequence[int],
                  temps: Sequence[float]):
    """Target midlines (dashed black) and FE midlines (solid, one colour per temperature)
    at the target's temperatures, in units of the beam length, with the clamp as a grey
    bar and the design's voxel maps below."""
    nf = len(rows)
    fig, axes = plt.subplots(1 + nf, 1, figsize=(4.8, 3.6 + 0.5 * nf),
                             gridspec_kw={"height_ratios": [6] + [1] * nf})
    ax = axes[0]
    for j, k in enumerate(temps_idx):
        if np.isfinite(fe[k]).all():
            ax.plot(fe[k][:, 0], fe[k][:, 1], color=TEMP_COLORS[k % len(TEMP_COLORS)], lw=2,
                    label=f"FE {temps[k]:g} °C")
        ax.plot(target[j][:, 0], target[j][:, 1], "k--", lw=1, label="target" if j == 0 else None)
    ax.axvline(0.0, color="0.47", lw=4)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x / L")
    ax.set_ylabel("y / L")
    ax.legend(fontsize=7, loc="best")
    for a, (key, r) in zip(axes[1:], rows.items()):
        _voxel_map(a, key, r)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def learning_curves(path: str, curves: Dict[str, dict]):
    """Error against FE samples: per strategy ({name: {"mean": [(n, err)], "seeds": [[(n,
    err)]…], "color": c}}) the seed mean thick with markers, each seed thin."""
    fig, ax = plt.subplots(figsize=(4.8, 3.2))
    for name, c in curves.items():
        for s in c.get("seeds", []):
            s = np.asarray(s)
            ax.plot(s[:, 0], s[:, 1], color=c["color"], lw=0.8, alpha=0.35)
        m = np.asarray(c["mean"])
        ax.plot(m[:, 0], m[:, 1], "o-", color=c["color"], lw=2, label=name)
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.set_xlabel("FE samples")
    ax.set_ylabel("mean error (% of L)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
