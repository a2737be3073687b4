#!/usr/bin/python3
"""morphgen vs a tuned FEniCSx on `lce_crosslink_beam` at equal accuracy of the tip path.

The problem is that of crosslink_beam_fenicsx.py (configs/bench/crosslink_beam_uniform.toml:
the two-layer cross-link cantilever heated uniformly 25 -> 100 degC, the same UFL energy,
parameters read from morphgen's resolved summary.json). This script asks which setting of
each code is the cheapest that reaches a given accuracy, and what it costs:

Accuracy
    The tip path: P = (L, 0) at the 15 temperatures 30, 35, ..., 100 degC. The error of a
    setting is max over those temperatures of |P - P_ref| / L. The reference P_ref is the
    Richardson extrapolation of FEniCSx Q3 on three meshes (each twice as fine as the one
    before, along x and through each layer), with the observed order; its uncertainty is
    the distance of the extrapolated path from the finest mesh's path (an upper estimate:
    the finest mesh is that far off, the extrapolation is closer). A setting meets an
    accuracy level when its error plus that uncertainty is at most the level.

FEniCSx, tuned
    dolfinx 0.5.2 (Debian) with PETSc's own sparse LU (not MUMPS: at these sizes MUMPS's
    setup costs more than the factorization), a secant predictor (u_k = 2 u_{k-1} - u_{k-2}
    before each Newton solve; the steps are equal; --fenicsx-predictor cubic gives it
    morphgen's cubic extrapolation instead), the same absolute Newton tolerance as
    morphgen (||R|| <= rel_tol * G_max * depth * h_min, morphgen's rule for this unloaded
    cantilever, no relative criterion), Lagrange Q1, Q2 or Q3 with (p+1)^2 Gauss points,
    15 equal 5 K steps. Warm in one process: the forms of each mesh are compiled and built
    once, and a timed sample is the ramp from u = 0 with those forms (the per-sample cost a
    campaign over material parameters would pay). The rebuild (mesh, spaces, forms from
    the JIT cache) is timed once per setting and reported beside it.

morphgen
    `morphgen run` on the same config with --set mesh.order, mesh.cells_x, mesh.cells_y,
    and once at its beam level (model.beam = "reissner"); the time is the median of the
    runs' `wall_time_s` (the sample inside the process).

Each setting is timed --repeats times (median); both codes run one thread, one after the
other on the same machine. The grids are fixed below; "cheapest" means the cheapest
setting of the grid that meets the level, among the FE settings and, for morphgen, also
at its beam level.

    /usr/bin/python3 scripts/bench/crosslink_beam_equal_accuracy.py \
        --morphgen target/release/morphgen [--repeats 3] [--fenicsx-predictor secant|cubic]
        [--out out/bench/equal_accuracy.json]

Prints the Markdown tables and writes every figure as JSON to --out.
"""

import os

for _k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "RAYON_NUM_THREADS"):
    os.environ[_k] = "1"

import argparse  # noqa: E402
import csv  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import crosslink_beam_fenicsx as base  # noqa: E402
from morphgen_runs import morphgen_run  # noqa: E402
import fenicsx_common as common  # noqa: E402

import numpy as np  # noqa: E402
import dolfinx  # noqa: E402
import dolfinx.fem.petsc  # noqa: E402
import ufl  # noqa: E402
from dolfinx import fem  # noqa: E402
from dolfinx import mesh as dmesh  # noqa: E402
from mpi4py import MPI  # noqa: E402
from petsc4py import PETSc  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
LEVELS = (1e-2, 1e-3, 3e-4)
STEP_K = 5.0
# One grid of meshes (cells along x, cells per layer) for both codes, so that "cheapest"
# is chosen from the same candidates.
Q1_MESHES = [(32, 2), (64, 4), (128, 8)]
Q2_MESHES = [(8, 1), (16, 1), (16, 2), (24, 1), (32, 1), (32, 2), (48, 1), (48, 2), (64, 1), (64, 2), (64, 3),
             (96, 2), (96, 3), (112, 3)]
Q3_MESHES = [(8, 1), (12, 1), (16, 1), (16, 2), (24, 1), (24, 2), (32, 1), (32, 2), (44, 2)]
FENICSX_GRID = [(1, nx, ny) for nx, ny in Q1_MESHES] + [(2, nx, ny) for nx, ny in Q2_MESHES] + \
    [(3, nx, ny) for nx, ny in Q3_MESHES]
MORPHGEN_GRID = [("linear", nx, ny) for nx, ny in Q1_MESHES] + [("quadratic", nx, ny) for nx, ny in Q2_MESHES] + \
    [("cubic", nx, ny) for nx, ny in Q3_MESHES] + \
    [("reissner", 0, 0)]  # morphgen's beam level (model.beam = "reissner"), a cheaper model of the same cantilever
REFERENCE_MESHES = [(32, 2), (64, 4), (128, 8)]  # Q3, each twice as fine


class FenicsxSample:
    """One mesh and degree: forms and solver built once; `ramp()` is a timed sample."""

    def __init__(self, mp, degree, cells_x, cells_y, predictor="secant"):
        t0 = time.perf_counter()
        self.mp = mp
        self.predictor = predictor
        L, h = mp["L"], mp["h"]
        h1 = h * mp["m"] / (1.0 + mp["m"])
        n1, n2 = base.layer_cells(mp, cells_y)
        msh = dmesh.create_rectangle(MPI.COMM_WORLD, [np.array([0.0, 0.0]), np.array([L, h])], [cells_x, n1 + n2],
                                     cell_type=dmesh.CellType.quadrilateral)
        y = msh.geometry.x[:, 1]
        ys = y / h * (n1 + n2)
        msh.geometry.x[:, 1] = np.where(ys <= n1, ys / n1 * h1, h1 + (ys - n1) / n2 * (h - h1))
        V = fem.VectorFunctionSpace(msh, ("Lagrange", degree))
        DG0 = fem.FunctionSpace(msh, ("DG", 0))
        tdim = msh.topology.dim
        n_cells = msh.topology.index_map(tdim).size_local
        mid = dmesh.compute_midpoints(msh, tdim, np.arange(n_cells, dtype=np.int32))
        g_cells = np.where(mid[:, 1] < h1, mp["g1"], mp["g1"] / mp["ratio"])
        G, Phi = fem.Function(DG0), fem.Function(DG0)
        G.x.array[:n_cells] = g_cells
        Phi.x.array[:n_cells] = [base.phi(mp, g) for g in g_cells]
        self.T = fem.Constant(msh, PETSc.ScalarType(mp["t_start"]))
        self.u = fem.Function(V)
        v, du = ufl.TestFunction(V), ufl.TrialFunction(V)
        W = base.energy_density(mp, self.u, G, Phi, self.T)
        # (p + 1) Gauss points per direction: basix's quadrature of degree 2p on quads.
        dx = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": 2 * degree})
        residual = ufl.derivative(W * mp["depth"] * dx, self.u, v)
        jacobian = ufl.derivative(residual, self.u, du)
        left = dmesh.locate_entities_boundary(msh, tdim - 1, lambda x: np.isclose(x[0], 0.0))
        bc = fem.dirichletbc(np.zeros(2, dtype=PETSc.ScalarType), fem.locate_dofs_topological(V, tdim - 1, left), V)
        problem = dolfinx.fem.petsc.NonlinearProblem(residual, self.u, bcs=[bc], J=jacobian)
        h_min = min(L / cells_x, h1 / n1, (h - h1) / n2)
        # morphgen's absolute threshold for this unloaded cantilever (src/fe/newton.rs).
        self.atol = mp["rel_tol"] * max(mp["g1"], mp["g1"] / mp["ratio"]) * mp["depth"] * h_min
        self.solver = common.lu_newton(problem, self.atol)
        xd = V.tabulate_dof_coordinates()
        self.tip = int(np.argmin(np.hypot(xd[:, 0] - L, xd[:, 1])))
        assert np.hypot(xd[self.tip, 0] - L, xd[self.tip, 1]) < 1e-12 * L
        self.n_dofs = V.dofmap.index_map.size_global * V.dofmap.index_map_bs
        self.build_s = time.perf_counter() - t0

    def ramp(self):
        mp = self.mp
        t0 = time.perf_counter()
        self.u.x.array[:] = 0.0
        n = int(round(abs(mp["t_end"] - mp["t_start"]) / STEP_K))
        # Converged states, newest last; equal steps, so the extrapolation weights are
        # fixed: secant 2, -1; cubic (morphgen's predictor) 4, -6, 4, -1, lower degrees
        # while the history is short.
        weights = {1: [2.0, -1.0], 2: [3.0, -3.0, 1.0], 3: [4.0, -6.0, 4.0, -1.0]}
        degree = 1 if self.predictor == "secant" else 3
        hist, path, its = [], [], 0
        for k in range(1, n + 1):
            hist = (hist + [self.u.x.array.copy()])[-(degree + 1):]
            if len(hist) >= 2:
                w = weights[len(hist) - 1]
                self.u.x.array[:] = sum(wi * hi for wi, hi in zip(w, reversed(hist)))
            self.T.value = mp["t_start"] + (mp["t_end"] - mp["t_start"]) * k / n
            i, ok = self.solver.solve(self.u)
            if not ok:
                raise RuntimeError(f"FEniCSx Newton failed at T = {float(self.T.value)}")
            its += i
            ub = self.u.x.array.reshape(-1, 2)[self.tip]
            path.append((mp["L"] + float(ub[0]), float(ub[1])))
        return np.array(path), its, time.perf_counter() - t0


def morphgen_tip_path(binary, config, t_start, order, nx, ny):
    if order == "reissner":  # the beam level: no 2D mesh
        sets = ['model.beam="reissner"']
    else:
        sets = [f'mesh.order="{order}"', f"mesh.cells_x={nx}", f"mesh.cells_y={ny}"]
    with morphgen_run(binary, config, sets, prefix="morphgen_eqacc_") as (out, s, _):
        with open(out / "tip_path.csv") as f:
            rows = [r for r in csv.DictReader(f) if float(r["T_B"]) > t_start + 1e-9]
    path = np.array([(float(r["x_P"]), float(r["y_P"])) for r in rows])
    temps = [float(r["T_B"]) for r in rows]
    return path, temps, s


def error(path, ref, L):
    return float(np.max(np.hypot(*(path - ref).T)) / L)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=ROOT / "out/bench/equal_accuracy.json")
    ap.add_argument("--morphgen", type=Path, default=ROOT / "target/release/morphgen")
    ap.add_argument("--config", type=Path, default=base.CONFIG)
    ap.add_argument("--fenicsx-predictor", choices=["secant", "cubic"], default="secant",
                    help="FEniCSx's first guess per step: the secant (default) or morphgen's cubic extrapolation")
    args = ap.parse_args()
    tmp_bin = Path(tempfile.mkdtemp(prefix="morphgen_bin_")) / "morphgen"
    shutil.copy2(args.morphgen, tmp_bin)
    summary, _ = base.run_morphgen(tmp_bin, args.config)
    mp = base.model_from_summary(summary)
    L = mp["L"]
    load = [os.getloadavg()[0]]
    t_start = time.time()

    # Reference: Richardson on Q3 over three meshes, ratio 2.
    ref_paths = []
    for nx, ny in REFERENCE_MESHES:
        path, its, _ = FenicsxSample(mp, 3, nx, ny).ramp()
        ref_paths.append(path)
        print(f"reference Q3 {nx}x({ny}+{ny}): {its} its", file=sys.stderr)
    u1, u2, u3 = ref_paths
    d12, d23 = np.max(np.hypot(*(u2 - u1).T)), np.max(np.hypot(*(u3 - u2).T))
    order = math.log(d12 / d23, 2.0)
    ref = u3 + (u3 - u2) / (2.0 ** order - 1.0)
    ref_unc = error(u3, ref, L)

    def fenicsx(p, nx, ny):
        s = FenicsxSample(mp, p, nx, ny, args.fenicsx_predictor)
        path, its, _ = s.ramp()  # first ramp: warms caches, not timed
        times = [s.ramp()[2] for _ in range(args.repeats)]
        return {"code": "FEniCSx", "setting": f"Q{p} {nx}x({ny}+{ny})", "dofs": s.n_dofs,
                "newton_iterations": its, "time_s": statistics.median(times), "min_s": min(times), "times_s": times,
                "rebuild_s": s.build_s, "atol_N": s.atol, "error_L": error(path, ref, L)}

    def morphgen(order_name, nx, ny):
        runs = [morphgen_tip_path(tmp_bin, args.config, mp["t_start"], order_name, nx, ny)
                for _ in range(args.repeats)]
        path, temps, s = runs[0]
        if len(path) != len(ref):
            raise SystemExit(f"morphgen tip path has {len(path)} temperatures, the reference {len(ref)}: {temps}")
        q = {"linear": "Q1", "quadratic": "Q2", "cubic": "Q3"}.get(order_name)
        times = [r[2]["wall_time_s"] for r in runs]
        return {"code": "morphgen", "setting": f"{q} {nx}x({ny}+{ny})" if q else "Reissner beam level",
                "newton_iterations": s["solve"]["newton_iterations"], "steps": s["solve"]["steps"],
                "time_s": statistics.median(times), "min_s": min(times), "times_s": times,
                "error_L": error(path, ref, L)}

    # The two grids interleaved, so that both codes see the same background load.
    jobs = [(fenicsx, g) for g in FENICSX_GRID]
    mg_jobs = [(morphgen, g) for g in MORPHGEN_GRID]
    order_jobs = []
    for i in range(max(len(jobs), len(mg_jobs))):
        order_jobs += jobs[i:i + 1] + mg_jobs[i:i + 1]
    rows = []
    for fn, g in order_jobs:
        rows.append(fn(*g))
        r = rows[-1]
        print(f"{r['code']} {r['setting']}: {r['error_L']:.2e} L, {r['time_s']:.4f} s", file=sys.stderr)
    shutil.rmtree(tmp_bin.parent, ignore_errors=True)
    load.append(os.getloadavg()[0])

    # A setting meets a level when its error plus the reference's uncertainty does: a
    # margin smaller than what the reference itself is unsure of proves nothing.
    def cheapest(code, level, fe_only):
        ok = [r for r in rows if r["code"] == code and r["error_L"] + ref_unc <= level
              and not (fe_only and r["setting"].startswith("Reissner"))]
        return min(ok, key=lambda r: r["time_s"]) if ok else None

    out = [f"reference: Richardson of FEniCSx Q3 {', '.join(f'{a}x({b}+{b})' for a, b in REFERENCE_MESHES)}, "
           f"observed order {order:.2f}, uncertainty {ref_unc:.1e} L "
           f"(load average {load[0]:.1f} -> {load[1]:.1f} on {os.cpu_count()} CPUs, "
           f"{time.time() - t_start:.0f} s); a setting meets a level when error + uncertainty <= level", "",
           "| accuracy (tip path, max over 15 T) | cheapest FEniCSx | s/sample | cheapest morphgen FE | s/sample | "
           "FEniCSx / morphgen FE | cheapest morphgen, any level | s/sample | FEniCSx / morphgen |",
           "|---|---|---:|---|---:|---:|---|---:|---:|"]
    table = []

    def cell(r):
        return (f"{r['setting']} ({r['error_L']:.1e}, {r['newton_iterations']} its)", f"{r['time_s']:.4f}") \
            if r else ("none in the grid", "")

    for lv in LEVELS:
        f, m, a = cheapest("FEniCSx", lv, True), cheapest("morphgen", lv, True), cheapest("morphgen", lv, False)
        ratio = lambda x: f"{f['time_s'] / x['time_s']:.2f}x" if f and x else "n/a"
        out.append(f"| {lv:.0e} L | " + " | ".join(cell(f)) + " | " + " | ".join(cell(m)) + f" | {ratio(m)} | "
                   + " | ".join(cell(a)) + f" | {ratio(a)} |")
        table.append({"level": lv, "fenicsx": f, "morphgen_fe": m, "morphgen_any": a,
                      "ratio_fe": (f["time_s"] / m["time_s"]) if f and m else None,
                      "ratio_any": (f["time_s"] / a["time_s"]) if f and a else None})
    out += ["", "| code | setting | error / L | s/sample (median) | fastest | Newton its |",
            "|---|---|---:|---:|---:|---:|"]
    out += [f"| {r['code']} | {r['setting']} | {r['error_L']:.2e} | {r['time_s']:.4f} | {r['min_s']:.4f} | "
            f"{r['newton_iterations']} |" for r in sorted(rows, key=lambda r: (r["code"], r["error_L"]))]
    print("\n".join(out))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({
        "reference": {"meshes_q3": REFERENCE_MESHES, "observed_order": order, "uncertainty_L": ref_unc,
                      "path_m": ref.tolist()},
        "load_average_1min": load, "cpus": os.cpu_count(), "repeats": args.repeats,
        "fenicsx_predictor": args.fenicsx_predictor,
        "versions": {"dolfinx": dolfinx.__version__, "petsc": ".".join(map(str, PETSc.Sys.getVersion())),
                     "morphgen": summary["morphgen_version"]},
        "levels": table, "rows": rows}) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
