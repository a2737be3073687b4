"""The one way the examples run morphgen: a config or campaign text written into a folder,
`morphgen run` or `morphgen generate` on it, and its result read back."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import time
from dataclasses import dataclass
from typing import Optional, Sequence

import morphgen_data


@dataclass
class Result:
    """One morphgen command: where it wrote, how long it took (wall seconds), and what it
    gave back: `summary` (summary.json of `run`) or `rows` (the asked-for columns of every
    row of `generate`, failed rows included, with `index` and `status`)."""

    config: str
    out: str
    wall_s: float
    summary: Optional[dict] = None
    rows: Optional[dict] = None


def morphgen(binary: str, verb: str, text: str, folder: str, *, config: str, out: str,
             args: Sequence[str] = (), columns: Sequence[str] = ("status",), failed_ok: bool = False) -> Result:
    """Writes `text` to folder/config and runs `binary verb folder/config --out folder/out
    args…` (verb "run" or "generate").

    `run` starts from an empty result folder and returns its summary.json; a failed solve
    (exit 1, the summary says why) raises unless `failed_ok`. `generate` resumes an
    existing dataset there (`--resume`, so a rerun only adds missing rows) and returns the
    rows' `columns`. Any other failure raises RuntimeError with the command and its output."""
    if verb not in ("run", "generate"):
        raise ValueError(f"verb {verb!r}: expected run or generate")
    os.makedirs(folder, exist_ok=True)
    cfg, dest = os.path.join(folder, config), os.path.join(folder, out)
    with open(cfg, "w") as fh:
        fh.write(text)
    cmd = [binary, verb, cfg, "--out", dest]
    if verb == "run":
        if os.path.exists(dest):
            shutil.rmtree(dest)
    else:
        cmd += ["--quiet", "--resume"]
    cmd += list(args)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0 and not (failed_ok and verb == "run" and p.returncode == 1):
        raise RuntimeError(f"{' '.join(cmd)} exited {p.returncode}:\n{p.stdout}\n{p.stderr}")
    if verb == "run":
        with open(os.path.join(dest, "summary.json")) as fh:
            return Result(cfg, dest, wall, summary=json.load(fh))
    rows = morphgen_data.load_numpy(dest, list(dict.fromkeys(list(columns) + ["status"])), status=None)
    return Result(cfg, dest, wall, rows=rows)
