#!/usr/bin/python3
"""morphgen vs FEniCSx on the `lce_crosslink_beam` scene: same model, same mesh, timed.

What it compares
    The two-layer liquid-crystal-elastomer cantilever of thesis 4.5.3 (director x, bottom
    layer G1 = 5 MPa, top G2 = G1/1.25, h1/h2 = 1, L = 8 mm, h = t = 0.5 mm), clamped at
    X = 0, heated *uniformly* from 25 to 100 degC, as configured in
    configs/bench/crosslink_beam_uniform.toml. Both codes solve the same discrete problem:

      * plane stress, total Lagrangian, incompressible neo-classical energy per reference
        volume W2(F2) = G/2 [tr(F2 A2 F2^T) + A33 det(F2)^-2 - 3], F2 = I + grad u;
      * s(T) = q0/(1 + exp((T - T_NI)/c)), q_ref = s(T_start), Q_eff = q_ref + phi(G)(s - q_ref),
        a_perp = (1 - q_ref)/(1 - Q_eff), a_par = (1 + 2 q_ref)/(1 + 2 Q_eff),
        A2 = diag(a_par, a_perp), A33 = a_perp (director x), phi(G) as in
        src/material/lce.rs (Effectiveness::phi);
      * 9-node Lagrange quadrilaterals (Q2), structured, `cells_x` cells along x and
        `cells_y` cells per layer through the thickness (rows aligned with y = h1),
        3 x 3 Gauss points per cell;
      * Newton on the temperature ramp with a direct LU solve (MUMPS here).

    The FEniCSx model states the energy in UFL and lets UFL derive the residual and the
    Jacobian (ufl.derivative). Its physical parameters are not typed in twice: they are
    read from the `parameters` block of the summary.json that morphgen writes for the
    same config (resolved SI values), so both sides always run the identical config.

    Step sequences differ: morphgen uses its adaptive T steps (solver.max_step = 5 K,
    stops every output.curve_step = 5 K), FEniCSx 15 equal 5 K steps. The problem is
    hyperelastic and unloaded, so the final state does not depend on the path; the final
    corner positions P = (L, 0) must agree up to the Newton tolerances. The script also
    solves a refined mesh (2x along x, 2x per layer) with both codes to measure the
    discretisation error and checks that the cross-code difference is far below it.

Timing
    Warm, one process/one thread each (OMP_NUM_THREADS = OPENBLAS_NUM_THREADS = 1, one
    MPI rank). FEniCSx: one sample is built and solved first (JIT compilation of the
    forms), then --repeats complete samples are timed (mesh, function spaces, forms from
    the JIT cache, solver, the whole ramp, reading the tip). morphgen: one warm-up run,
    then --repeats runs of the binary; reported are the medians of its `wall_time_s`
    (solve time inside the process) and of the subprocess wall time.

Run from the repository root (needs dolfinx 0.5.2 from Debian, hence /usr/bin/python3,
and an existing target/release/morphgen; the script never builds it):

    /usr/bin/python3 scripts/bench/crosslink_beam_fenicsx.py [--repeats 5]
        [--out out/bench/fenicsx.json] [--morphgen target/release/morphgen]

It prints a Markdown table and one JSON line with all figures (also written to --out) and
exits with status 1 when the agreement check fails.
"""

import os

# One thread for everything; must be set before PETSc/BLAS are loaded.
for _k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "RAYON_NUM_THREADS"):
    os.environ[_k] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import logging  # noqa: E402
import platform  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from mpi4py import MPI  # noqa: E402
from petsc4py import PETSc  # noqa: E402

import basix  # noqa: E402
import dolfinx  # noqa: E402
import dolfinx.fem.petsc  # noqa: E402
import dolfinx.nls.petsc  # noqa: E402
import ufl  # noqa: E402
from dolfinx import fem  # noqa: E402
from dolfinx import mesh as dmesh  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fenicsx_common as common  # noqa: E402
from morphgen_runs import morphgen_run  # noqa: E402

# Keep the JIT compiler's INFO chatter (cffi/setuptools build lines) off stderr.
logging.disable(logging.INFO)

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs/bench/crosslink_beam_uniform.toml"
# 3-point Gauss per direction on quadrilaterals: basix's default quadrature for degree
# 4 (and 5) on a quadrilateral is the 3 x 3 Gauss-Legendre (Gauss-Jacobi) tensor rule.
QUAD_DEGREE = 4
FENICS_STEP_K = 5.0
NEWTON_RTOL = 1e-9
NEWTON_ATOL = 1e-13  # N; far below rtol * (first residual), only guards round-off


# ----------------------------------------------------------------------------- morphgen

def run_morphgen(binary, config, cells_x=None, cells_y=None):
    """Runs `morphgen run` once; returns (summary dict, subprocess wall time in s)."""
    sets = [] if cells_x is None else [f"mesh.cells_x={cells_x}", f"mesh.cells_y={cells_y}"]
    with morphgen_run(binary, config, sets) as (_, summary, wall):
        pass
    if summary["solve"]["status"] != "ok":
        raise RuntimeError(f"morphgen solve failed: {summary['solve']}")
    return summary, wall


def model_from_summary(summary):
    """The model parameters (SI, temperatures in degC) from morphgen's resolved config."""
    def val(key):
        return common.param(summary, key)

    expect = {"design.kind": "layers", "support.kind": "cantilever", "model.beam": "fe",
              "heating.mode": "uniform", "mesh.order": "quadratic"}
    for k, want in expect.items():
        if val(k) != want:
            raise SystemExit(f"config {k} = {val(k)!r}; this benchmark models only {want!r}")
    if val("heating.hold") != 0.0:
        raise SystemExit("heating.hold must be 0 (the FEniCSx side ramps only)")
    keys = {
        "L": "geometry.length", "h": "geometry.thickness", "depth": "geometry.depth",
        "m": "design.thickness_ratio", "g1": "design.g_bottom", "ratio": "design.ratio",
        "g_opt": "material.g_opt", "g_t": "material.g_t", "alpha_1": "material.alpha_1",
        "alpha_2": "material.alpha_2", "q0": "material.q0", "c": "material.c",
        "t_ni": "material.t_ni", "t_start": "heating.t_start", "t_end": "heating.t_end",
        "cells_x": "mesh.cells_x", "cells_y": "mesh.cells_y", "rel_tol": "solver.rel_tol",
    }
    return {name: val(k) for name, k in keys.items()}


# ----------------------------------------------------------------------------- the model

def order(mp, t):
    """s(T) (plain Python, for q_ref)."""
    return common.order(mp["q0"], mp["t_ni"], mp["c"], t)


def phi(mp, g):
    """Cross-link effectiveness phi(G), as Effectiveness::phi in src/material/lce.rs."""
    return common.phi(g, mp["g_opt"], mp["g_t"], mp["alpha_1"], mp["alpha_2"])


def layer_cells(mp, cells_y):
    """Cells in the bottom and top layer, as LceCrosslinkBeam::run (src/scene/lce/beam.rs)."""
    m = mp["m"]
    n1 = max(round(2 * cells_y * m / (1.0 + m)), 1)
    n2 = max(2 * cells_y - n1, 1)
    return n1, n2


def energy_density(mp, u, G, Phi, T):
    """W2(F2) per reference volume in UFL: neo-classical, plane stress, director x."""
    q_ref = order(mp, mp["t_start"])
    s = common.order(mp["q0"], mp["t_ni"], mp["c"], T, exp=ufl.exp)
    q_eff = q_ref + Phi * (s - q_ref)
    a_perp, a_par = common.step_ratios(q_ref, q_eff)
    A2 = ufl.as_matrix([[a_par, 0.0], [0.0, a_perp]])
    return common.neo_classical_energy(u, G, A2, a_perp)


def solve_fenicsx(mp, cells_x, cells_y, step_k=FENICS_STEP_K):
    """One complete sample: mesh, spaces, forms, solver, the ramp; returns a dict."""
    t0 = time.perf_counter()
    comm = MPI.COMM_WORLD
    L, h = mp["L"], mp["h"]
    h1 = h * mp["m"] / (1.0 + mp["m"])
    n1, n2 = layer_cells(mp, cells_y)
    msh = dmesh.create_rectangle(comm, [np.array([0.0, 0.0]), np.array([L, h])], [cells_x, n1 + n2],
                                 cell_type=dmesh.CellType.quadrilateral)
    # Map the uniform rows onto n1 rows in [0, h1] and n2 rows in [h1, h] (affine per
    # layer, so the cells stay parallelograms and the rows align with the interface).
    y = msh.geometry.x[:, 1]
    ys = y / h * (n1 + n2)  # row coordinate
    msh.geometry.x[:, 1] = np.where(ys <= n1, ys / n1 * h1, h1 + (ys - n1) / n2 * (h - h1))

    V = fem.VectorFunctionSpace(msh, ("Lagrange", 2))  # Q2, 9 nodes per cell
    DG0 = fem.FunctionSpace(msh, ("DG", 0))
    tdim = msh.topology.dim
    n_cells = msh.topology.index_map(tdim).size_local
    mid = dmesh.compute_midpoints(msh, tdim, np.arange(n_cells, dtype=np.int32))
    g_cells = np.where(mid[:, 1] < h1, mp["g1"], mp["g1"] / mp["ratio"])
    G = fem.Function(DG0, name="G")
    Phi = fem.Function(DG0, name="phi")
    G.x.array[:n_cells] = g_cells
    Phi.x.array[:n_cells] = [phi(mp, g) for g in g_cells]
    G.x.scatter_forward()
    Phi.x.scatter_forward()

    T = fem.Constant(msh, PETSc.ScalarType(mp["t_start"]))
    u = fem.Function(V, name="u")
    v = ufl.TestFunction(V)
    du = ufl.TrialFunction(V)
    W = energy_density(mp, u, G, Phi, T)
    dx = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": QUAD_DEGREE})
    energy = W * mp["depth"] * dx
    residual = ufl.derivative(energy, u, v)
    jacobian = ufl.derivative(residual, u, du)

    left = dmesh.locate_entities_boundary(msh, tdim - 1, lambda x: np.isclose(x[0], 0.0))
    left_dofs = fem.locate_dofs_topological(V, tdim - 1, left)
    bc = fem.dirichletbc(np.zeros(2, dtype=PETSc.ScalarType), left_dofs, V)

    problem = dolfinx.fem.petsc.NonlinearProblem(residual, u, bcs=[bc], J=jacobian)
    solver = dolfinx.nls.petsc.NewtonSolver(comm, problem)
    solver.convergence_criterion = "residual"
    solver.rtol = NEWTON_RTOL
    solver.atol = NEWTON_ATOL
    solver.max_it = 25
    solver.error_on_nonconvergence = True
    ksp = solver.krylov_solver
    ksp.setType("preonly")
    ksp.getPC().setType("lu")
    ksp.getPC().setFactorSolverType("mumps")

    xdofs = V.tabulate_dof_coordinates()
    tip = int(np.argmin(np.hypot(xdofs[:, 0] - L, xdofs[:, 1])))
    assert np.hypot(xdofs[tip, 0] - L, xdofs[tip, 1]) < 1e-12 * L, "no node at P = (L, 0)"
    t_setup = time.perf_counter() - t0

    n_steps = int(round(abs(mp["t_end"] - mp["t_start"]) / step_k))
    iterations = 0
    for k in range(1, n_steps + 1):
        T.value = mp["t_start"] + (mp["t_end"] - mp["t_start"]) * k / n_steps
        its, converged = solver.solve(u)
        if not converged:
            raise RuntimeError(f"FEniCSx Newton failed at T = {float(T.value)} degC")
        iterations += its
    ub = u.x.array.reshape(-1, 2)
    result = {
        "corner_x_end": L + float(ub[tip, 0]),
        "corner_y_end": float(ub[tip, 1]),
        "steps": n_steps,
        "newton_iterations": iterations,
        "n_cells": n_cells,
        "n_dofs": V.dofmap.index_map.size_global * V.dofmap.index_map_bs,
        "setup_s": t_setup,
        "time_s": time.perf_counter() - t0,
    }
    return result


def auto_quadrature_degree(mp):
    """The degree UFL/FFCx would estimate for the residual without the explicit metadata."""
    msh = dmesh.create_rectangle(MPI.COMM_SELF, [np.array([0.0, 0.0]), np.array([1.0, 1.0])], [1, 1],
                                 cell_type=dmesh.CellType.quadrilateral)
    V = fem.VectorFunctionSpace(msh, ("Lagrange", 2))
    DG0 = fem.FunctionSpace(msh, ("DG", 0))
    u = fem.Function(V)
    W = energy_density(mp, u, fem.Function(DG0), fem.Function(DG0), fem.Constant(msh, PETSc.ScalarType(25.0)))
    integrand = ufl.algorithms.expand_derivatives(ufl.derivative(W, u, ufl.TestFunction(V)))
    return int(ufl.algorithms.estimate_total_polynomial_degree(integrand))


# ----------------------------------------------------------------------------- main

def fmt(x, nd=6):
    return f"{x:.{nd}g}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5, help="timed warm samples per code (median reported)")
    ap.add_argument("--out", type=Path, default=ROOT / "out/bench/fenicsx.json", help="JSON result file")
    ap.add_argument("--morphgen", type=Path, default=ROOT / "target/release/morphgen", help="morphgen binary")
    ap.add_argument("--config", type=Path, default=CONFIG, help="morphgen scene config (uniform heating)")
    args = ap.parse_args()
    if MPI.COMM_WORLD.size != 1:
        raise SystemExit("run on one MPI rank")
    for _ in range(24):  # the binary may be missing for a moment while it is relinked
        if args.morphgen.exists():
            break
        time.sleep(5)
    if not args.morphgen.exists():
        raise SystemExit(f"{args.morphgen} not found (build morphgen first; this script never builds it)")

    # Run a private copy of the binary: the file may be rebuilt while this script runs.
    tmp_bin = Path(tempfile.mkdtemp(prefix="morphgen_bin_")) / "morphgen"
    shutil.copy2(args.morphgen, tmp_bin)
    bin_info = {"path": str(args.morphgen), "mtime": time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(
        args.morphgen.stat().st_mtime)), "size": args.morphgen.stat().st_size}
    binary = tmp_bin

    # Warm-up morphgen run; it also gives the resolved parameters for the FEniCSx model.
    summary, _ = run_morphgen(binary, args.config)
    mp = model_from_summary(summary)
    nx, ny = mp["cells_x"], mp["cells_y"]
    L = mp["L"]
    print(f"config {args.config}: {nx} x ({ny}+{ny}) Q9 cells, T {mp['t_start']} -> {mp['t_end']} degC; "
          f"morphgen binary {bin_info['path']} of {bin_info['mtime']}", file=sys.stderr)

    # FEniCSx: the first sample compiles the forms (JIT). Then the timed warm samples of
    # both codes, interleaved so that both see the same background load.
    t0 = time.perf_counter()
    fx_first = solve_fenicsx(mp, nx, ny)
    jit_s = time.perf_counter() - t0
    load_before = os.getloadavg()[0]
    fx_runs, mg_runs = [], []
    for _ in range(args.repeats):
        fx_runs.append(solve_fenicsx(mp, nx, ny))
        mg_runs.append(run_morphgen(binary, args.config))
    load_after = os.getloadavg()[0]
    fx = fx_runs[-1]
    fx_times = [r["time_s"] for r in fx_runs]
    fx_setup = [r["setup_s"] for r in fx_runs]
    fx_solve = [r["time_s"] - r["setup_s"] for r in fx_runs]
    mg = mg_runs[-1][0]
    mg_solve = [s["wall_time_s"] for s, _ in mg_runs]
    mg_wall = [w for _, w in mg_runs]

    # Refined mesh, both codes (2x along x, 2x per layer), for the discretisation error.
    fx_fine = solve_fenicsx(mp, 2 * nx, 2 * ny)
    mg_fine, mg_fine_wall = run_morphgen(binary, args.config, 2 * nx, 2 * ny)
    shutil.rmtree(tmp_bin.parent, ignore_errors=True)

    def tip(d):
        return np.array([d["corner_x_end"], d["corner_y_end"]])

    def tip_mg(s):
        return np.array([s["scalars"]["corner_x_end"], s["scalars"]["corner_y_end"]])

    d_coarse = np.abs(tip(fx) - tip_mg(mg))
    d_fine = np.abs(tip(fx_fine) - tip_mg(mg_fine))
    disc_fx = np.abs(tip(fx) - tip(fx_fine))
    disc_mg = np.abs(tip_mg(mg) - tip_mg(mg_fine))
    repeat_spread = max(np.max(np.abs(tip(r) - tip(fx))) for r in fx_runs + [fx_first])
    cross = float(max(d_coarse.max(), d_fine.max()) / L)
    disc = float(min(disc_fx.max(), disc_mg.max()) / L)
    ok = cross <= 1e-6 and cross <= 1e-2 * disc
    mismatch = cross > 1e-3

    # This process keeps about one CPU busy itself; more than half a CPU beyond that
    # (or a full machine) means other work competed with the timed runs.
    contended = max(load_before, load_after) > max(1.5, (os.cpu_count() or 1) - 0.5)
    med_fx, med_mg, med_mg_wall = statistics.median(fx_times), statistics.median(mg_solve), statistics.median(mg_wall)
    fine_label = f"{2 * nx}x({2 * ny}+{2 * ny})"
    coarse_label = f"{nx}x({ny}+{ny})"
    mumps = PETSc.Sys.hasExternalPackage("mumps")

    lines = [
        f"### lce_crosslink_beam, uniform heating {mp['t_start']:g} -> {mp['t_end']:g} degC, "
        f"Q9 {coarse_label} cells, 1 thread, warm, median of {args.repeats}",
        "",
        "| code | per sample (s) | solve only (s) | process wall (s) | steps | Newton its | "
        "ms / Newton it | x_P (mm) | y_P (mm) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
        f"| FEniCSx {dolfinx.__version__} (PETSc {'.'.join(map(str, PETSc.Sys.getVersion()))}, "
        f"{'MUMPS' if mumps else 'PETSc'} LU) | {med_fx:.4f} | {statistics.median(fx_solve):.4f} | "
        f"n/a (in-process) | {fx['steps']} | {fx['newton_iterations']} | "
        f"{1e3 * med_fx / fx['newton_iterations']:.2f} | {fmt(1e3 * fx['corner_x_end'], 10)} | "
        f"{fmt(1e3 * fx['corner_y_end'], 10)} |",
        f"| morphgen {mg['morphgen_version']} | {med_mg:.4f} | {med_mg:.4f} (wall_time_s) | {med_mg_wall:.4f} | "
        f"{mg['solve']['steps']} | {mg['solve']['newton_iterations']} | "
        f"{1e3 * med_mg / mg['solve']['newton_iterations']:.2f} | "
        f"{fmt(1e3 * mg['scalars']['corner_x_end'], 10)} | {fmt(1e3 * mg['scalars']['corner_y_end'], 10)} |",
        "",
        f"ratio FEniCSx / morphgen: {med_fx / med_mg:.1f}x per sample (morphgen wall_time_s), "
        f"{med_fx / med_mg_wall:.1f}x against morphgen's whole process; FEniCSx first sample "
        f"(JIT compile, or load from the ~/.cache/fenics disk cache) {jit_s:.2f} s",
        f"fastest of {args.repeats}: FEniCSx {min(fx_times):.4f} s, morphgen {min(mg_solve):.4f} s, "
        f"ratio {min(fx_times) / min(mg_solve):.1f}x (less sensitive to background load)",
        f"refined mesh {fine_label}, one warm run each: FEniCSx {fx_fine['time_s']:.3f} s "
        f"({fx_fine['newton_iterations']} its), morphgen {mg_fine['wall_time_s']:.3f} s wall_time_s "
        f"({mg_fine['solve']['newton_iterations']} its), ratio {fx_fine['time_s'] / mg_fine['wall_time_s']:.2f}x",
        f"(load average {load_before:.2f} -> {load_after:.2f} on {os.cpu_count()} CPUs during the timed runs"
        + ("; CONTENDED, timings unreliable)" if contended else ")"),
        "",
        "| agreement of P = (L, 0) | |dx_P|/L | |dy_P|/L |",
        "|---|---:|---:|",
        f"| FEniCSx - morphgen, {coarse_label} | {d_coarse[0] / L:.2e} | {d_coarse[1] / L:.2e} |",
        f"| FEniCSx - morphgen, {fine_label} | {d_fine[0] / L:.2e} | {d_fine[1] / L:.2e} |",
        f"| discretisation: FEniCSx {coarse_label} - {fine_label} | {disc_fx[0] / L:.2e} | {disc_fx[1] / L:.2e} |",
        f"| discretisation: morphgen {coarse_label} - {fine_label} | {disc_mg[0] / L:.2e} | {disc_mg[1] / L:.2e} |",
        "",
        f"cross-code {cross:.2e} L vs discretisation {disc:.2e} L: "
        + ("PASS" if ok else ("MODEL MISMATCH" if mismatch else "FAIL (not far below the discretisation error)")),
    ]
    print("\n".join(lines))

    result = {
        "bench": "lce_crosslink_beam uniform heating, FEniCSx vs morphgen",
        "config": str(args.config),
        "mesh": coarse_label,
        "fine_mesh": fine_label,
        "repeats": args.repeats,
        "threads": 1,
        "morphgen_binary": bin_info,
        "load_average_1min": [load_before, load_after],
        "cpus": os.cpu_count(),
        "contended": bool(contended),
        "quadrature_degree": QUAD_DEGREE,
        "quadrature_points_per_cell": int(len(basix.make_quadrature(basix.CellType.quadrilateral, QUAD_DEGREE)[1])),
        "ufl_auto_quadrature_degree": auto_quadrature_degree(mp),
        "versions": {
            "dolfinx": dolfinx.__version__, "basix": basix.__version__, "ufl": ufl.__version__,
            "petsc": ".".join(map(str, PETSc.Sys.getVersion())), "mumps": mumps,
            "python": platform.python_version(), "morphgen": mg["morphgen_version"],
        },
        "fenicsx": {
            "median_s": med_fx, "min_s": min(fx_times), "times_s": fx_times,
            "median_setup_s": statistics.median(fx_setup), "median_solve_s": statistics.median(fx_solve), "first_sample_with_jit_s": jit_s,
            "steps": fx["steps"], "newton_iterations": fx["newton_iterations"], "n_dofs": fx["n_dofs"],
            "corner_x_end": fx["corner_x_end"], "corner_y_end": fx["corner_y_end"],
            "fine": {k: fx_fine[k] for k in ("corner_x_end", "corner_y_end", "time_s", "steps", "newton_iterations")},
            "repeat_spread_m": float(repeat_spread),
        },
        "morphgen": {
            "median_wall_time_s": med_mg, "min_wall_time_s": min(mg_solve), "wall_time_s": mg_solve,
            "median_process_s": med_mg_wall, "process_s": mg_wall,
            "steps": mg["solve"]["steps"], "newton_iterations": mg["solve"]["newton_iterations"],
            "corner_x_end": mg["scalars"]["corner_x_end"], "corner_y_end": mg["scalars"]["corner_y_end"],
            "fine": {"corner_x_end": mg_fine["scalars"]["corner_x_end"], "corner_y_end": mg_fine["scalars"]["corner_y_end"],
                     "wall_time_s": mg_fine["wall_time_s"], "process_s": mg_fine_wall,
                     "steps": mg_fine["solve"]["steps"], "newton_iterations": mg_fine["solve"]["newton_iterations"]},
        },
        "ratio_fenicsx_over_morphgen": med_fx / med_mg,
        "ratio_fenicsx_over_morphgen_process": med_fx / med_mg_wall,
        "ratio_fenicsx_over_morphgen_min": min(fx_times) / min(mg_solve),
        "agreement": {
            "cross_code_coarse_over_L": (d_coarse / L).tolist(),
            "cross_code_fine_over_L": (d_fine / L).tolist(),
            "discretisation_fenicsx_over_L": (disc_fx / L).tolist(),
            "discretisation_morphgen_over_L": (disc_mg / L).tolist(),
            "max_cross_over_L": cross, "min_discretisation_over_L": disc, "pass": bool(ok),
        },
    }
    line = json.dumps(result)
    print(line)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(line + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
