"""One `morphgen run` into a temporary folder, for the benchmark scripts (standard library).

    with morphgen_run(binary, config, ["mesh.cells_x=24"]) as (out, summary, wall):
        ...  # read out/tip_path.csv etc.; the folder is removed afterwards
"""

import contextlib
import json
import shutil
import subprocess
import tempfile
import time
from pathlib import Path


@contextlib.contextmanager
def morphgen_run(binary, config, sets=(), prefix="morphgen_bench_"):
    """Runs `binary run config --set s ...`; yields (result folder, summary.json as a dict,
    the subprocess wall time in s). Raises RuntimeError, with the command and its output,
    when the process fails."""
    out = Path(tempfile.mkdtemp(prefix=prefix))
    cmd = [str(binary), "run", str(config), "--out", str(out)]
    for s in sets:
        cmd += ["--set", s]
    try:
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr}{proc.stdout}")
        yield out, json.loads((out / "summary.json").read_text()), wall
    finally:
        shutil.rmtree(out, ignore_errors=True)
