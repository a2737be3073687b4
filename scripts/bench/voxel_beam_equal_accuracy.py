#!/usr/bin/python3
"""morphgen vs a tuned FEniCSx on `lce_voxel_beam` at equal accuracy of the shapes.

The problem
    The voxel LCE cantilever of configs/lce_voxel_beam.toml (docs/model.md, voxel beam):
    n_x x n_y voxels, each x or y (in-plane director), z (director e3) or p (passive),
    clamped at X = 0 and heated uniformly from heating.t_start to heating.t_end. Both codes
    solve the same discrete problem:

      * plane stress, total Lagrangian, the incompressible neo-classical energy per
        reference volume W2(F2) = G/2 [tr(F2 A2 F2^T) + A33 det(F2)^-2 - 3], F2 = I + grad u;
      * per voxel: s(T) = q0/(1 + exp((T - T_NI)/c)), q_ref = s(T_start),
        Q_eff = q_ref + phi (s - q_ref), a_perp = (1 - q_ref)/(1 - Q_eff),
        a_par = (1 + 2 q_ref)/(1 + 2 Q_eff); A2 = a_perp I + (a_par - a_perp) n n and
        A33 = a_perp for an in-plane director n (x or y), A2 = a_perp I and A33 = a_par for
        z; passive voxels are neo-Hookean (A = I, which is phi = 0); phi = phi(G) of
        src/material/lce.rs where design.g sets G per voxel, else 1 (src/scene/lce/voxel.rs);
      * the material is constant per cell (DG0 fields from the voxel layout): a mesh has
        mesh.cells_x x mesh.cells_y Lagrange cells per voxel, (p + 1)^2 Gauss points each.

    The FEniCSx model states the energy in UFL (residual and Jacobian by ufl.derivative).
    Its parameters are read from the summary.json that morphgen writes for the same config
    (resolved SI values), so both sides run the identical config; keys it does not model
    (inks, heat conduction, a hold, gravity, the plane support) make it stop with a message.

Outputs compared
    The dataset outputs of the scene: the midline (at h/2) at output.shape_points points
    equally spaced in reference arc length at output.shape_temperatures (array `shape`),
    and the path of the midline tip (L, h/2) every output.curve_step of T (`tip_path`).
    The error of a setting is the larger of max |P - P_ref| / L over the tip path and
    max |x - x_ref| / L over the midline points at the shape temperatures.

Agreement
    First, both codes solve the same Q2 meshes (the config's and one twice as fine each
    way; Q1 and, when morphgen has it, Q3 on the config's mesh too). The cross-code
    difference must be at most 1e-6 L and 1 % of the discretisation error (the Q2 mesh
    against the twice finer one); the script prints the check and exits with status 1
    when it fails, before timing anything.

Reference
    Richardson extrapolation of FEniCSx Q3 on three meshes, each twice as fine as the one
    before in both directions, with the observed order; its uncertainty is the distance of
    the extrapolated outputs from the finest mesh's. A setting meets an accuracy level when
    its error plus that uncertainty is at most the level.

FEniCSx, tuned
    dolfinx 0.5.2 (Debian) with PETSc's own sparse LU (not MUMPS), a secant predictor
    before each Newton solve, the same absolute Newton tolerance as morphgen's floor for
    an unloaded body (rel_tol * G_max * depth * h_min, src/fe/newton.rs; no relative
    criterion), Q1, Q2 or Q3; one equal step per output.curve_step, which lands on every
    output temperature, halved where Newton fails (as morphgen's stepping cuts back; Q1
    with 4x2 cells per voxel, not in the grid, needs it once). Warm in one process: the forms of a mesh are compiled and built
    once; a timed sample is the ramp from u = 0 with those forms, reading the outputs at
    every stop (what a campaign over material parameters pays). The rebuild (mesh, spaces,
    forms from the JIT cache) is timed once per setting and reported beside it.

morphgen
    `morphgen run` on the same config with --set mesh.order, mesh.cells_x, mesh.cells_y
    and output.fields = false (no VTU files or pictures), and once at its beam level
    (model.beam = "reissner"). mesh.order = "cubic" is tried once; where the binary accepts
    it, morphgen's Q3 joins the grid and the agreement check. The time is the median of
    the runs' `wall_time_s` (the sample inside the process).

Timing
    One thread each (OMP/OpenBLAS/MKL/Rayon threads = 1, one MPI rank), the settings of
    the two codes interleaved so that both see the same background load, --repeats timed
    samples per setting (median). "Cheapest" is the cheapest setting of the grid below
    that meets the level: among the FE settings, and for morphgen also its beam level.

    /usr/bin/python3 scripts/bench/voxel_beam_equal_accuracy.py \\
        --morphgen target/release/morphgen [--repeats 3] [--out out/bench/voxel_equal_accuracy.json]
        [--check-only]

Prints the agreement check and the Markdown tables and writes every figure as JSON to --out.
"""

import os

# One thread for everything; must be set before PETSc/BLAS are loaded.
for _k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "RAYON_NUM_THREADS"):
    os.environ[_k] = "1"

import argparse  # noqa: E402
import csv  # noqa: E402
import json  # noqa: E402
import logging  # noqa: E402
import math  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import dolfinx  # noqa: E402
import dolfinx.fem.petsc  # noqa: E402
import dolfinx.geometry  # noqa: E402
import ufl  # noqa: E402
from dolfinx import fem  # noqa: E402
from dolfinx import mesh as dmesh  # noqa: E402
from mpi4py import MPI  # noqa: E402
from petsc4py import PETSc  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fenicsx_common as common  # noqa: E402
from morphgen_runs import morphgen_run  # noqa: E402

# Keep the JIT compiler's INFO chatter (cffi/setuptools build lines) off stderr.
logging.disable(logging.INFO)

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs/lce_voxel_beam.toml"
LEVELS = (1e-2, 1e-3, 3e-4)
# Cells per voxel (mesh.cells_x, mesh.cells_y), one grid for both codes so that "cheapest"
# is chosen from the same candidates; Q3 runs in FEniCSx, and in morphgen where it has it.
Q1_MESHES = [(2, 2), (4, 4)]
Q2_MESHES = [(1, 1), (2, 1), (3, 1), (2, 2), (4, 1), (4, 2), (6, 2), (8, 2), (4, 4), (6, 4), (8, 4), (8, 8)]
Q3_MESHES = [(1, 1), (2, 1), (2, 2), (3, 1), (4, 2), (6, 2), (4, 4), (8, 4)]
REFERENCE_MESHES = [(4, 2), (8, 4), (16, 8)]  # Q3, each twice as fine
ORDER_NAMES = {1: "linear", 2: "quadratic", 3: "cubic"}
CROSS_ABS = 1e-6  # agreement: cross-code difference at most this many L ...
CROSS_REL = 1e-2  # ... and at most this fraction of the discretisation error


# ----------------------------------------------------------------------------- the model

def voxel_model(summary):
    """The voxel beam's parameters (SI, degC) and per-voxel material from morphgen's summary."""
    if summary["scene"] != "lce_voxel_beam":
        raise SystemExit(f"config scene = {summary['scene']!r}; this benchmark models only 'lce_voxel_beam'")

    def val(key):
        return common.param(summary, key)

    expect = {"support.kind": "cantilever", "model.beam": "fe", "heating.mode": "uniform", "mesh.order": "quadratic"}
    for k, want in expect.items():
        if val(k) != want:
            raise SystemExit(f"config {k} = {val(k)!r}; this benchmark models only {want!r}")
    for k in ("heating.hold", "support.gravity"):
        if val(k) != 0.0:
            raise SystemExit(f"config {k} = {val(k)!r}; this benchmark models only 0")
    if val("design.inks"):
        raise SystemExit("config design.inks is set; this benchmark models only the order law of material.*")
    mp = {name: val(k) for name, k in {
        "L": "geometry.length", "h": "geometry.thickness", "depth": "geometry.depth",
        "nx": "design.nx", "ny": "design.ny", "q0": "material.q0", "c": "material.c",
        "t_start": "heating.t_start", "t_end": "heating.t_end", "rel_tol": "solver.rel_tol",
        "cells_x": "mesh.cells_x", "cells_y": "mesh.cells_y", "curve_step": "output.curve_step",
        "shape_temperatures": "output.shape_temperatures", "shape_points": "output.shape_points",
    }.items()}
    nx, ny = mp["nx"], mp["ny"]
    codes = val("design.voxels")  # one string per row, from the bottom
    g_list, t_ni_list = val("design.g"), val("design.t_ni")
    eff = [val(k) for k in ("material.g_opt", "material.g_t", "material.alpha_1", "material.alpha_2")]
    g = np.full((ny, nx), val("material.g")) if not g_list else np.array(g_list, float).reshape(ny, nx)
    t_ni = np.full((ny, nx), val("material.t_ni")) if not t_ni_list else np.array(t_ni_list, float).reshape(ny, nx)
    # phi(G) acts only where the design sets G per voxel (a uniform G is the optimum); a
    # passive voxel is phi = 0: Q_eff = q_ref, a_perp = a_par = 1, A = I (neo-Hookean).
    phi = np.ones((ny, nx)) if not g_list else np.vectorize(lambda x: common.phi(x, *eff))(g)
    nn = np.zeros((ny, nx, 4))  # n n (xx, xy, yy) of an in-plane director, then 1 for e3
    for j, row in enumerate(codes):
        for i, code in enumerate(row):
            if code == "x":
                nn[j, i, 0] = 1.0
            elif code == "y":
                nn[j, i, 2] = 1.0
            elif code == "z":
                nn[j, i, 3] = 1.0
            elif code == "p":
                phi[j, i] = 0.0
            else:
                raise SystemExit(f"config design.voxels: code {code!r}; this benchmark models x, y, z, p")
    mp.update(g=g, t_ni=t_ni, phi=phi, nn=nn, codes=codes)
    return mp


def output_temperatures(mp):
    """(stops, tip-path temperatures, shape temperatures), as thermo::stop_times."""
    n = max(math.ceil(round((mp["t_end"] - mp["t_start"]) / mp["curve_step"], 9)), 1)
    curve = [mp["t_start"] + (mp["t_end"] - mp["t_start"]) * k / n for k in range(1, n + 1)]
    stops = sorted(set(round(t, 9) for t in curve + list(mp["shape_temperatures"])))
    return stops, curve, list(mp["shape_temperatures"])


class FenicsxVoxel:
    """One degree and mesh: forms and solver built once; `ramp()` is a timed sample."""

    def __init__(self, mp, degree, cells_x, cells_y):
        t0 = time.perf_counter()
        self.mp = mp
        L, h, nx, ny = mp["L"], mp["h"], mp["nx"], mp["ny"]
        msh = dmesh.create_rectangle(MPI.COMM_WORLD, [np.array([0.0, 0.0]), np.array([L, h])],
                                     [nx * cells_x, ny * cells_y], cell_type=dmesh.CellType.quadrilateral)
        V = fem.VectorFunctionSpace(msh, ("Lagrange", degree))
        DG0 = fem.FunctionSpace(msh, ("DG", 0))
        tdim = msh.topology.dim
        n_cells = msh.topology.index_map(tdim).size_local
        mid = dmesh.compute_midpoints(msh, tdim, np.arange(n_cells, dtype=np.int32))
        vi = np.minimum((mid[:, 0] / (L / nx)).astype(int), nx - 1)
        vj = np.minimum((mid[:, 1] / (h / ny)).astype(int), ny - 1)

        def cell_field(values):
            f = fem.Function(DG0)
            f.x.array[:n_cells] = values[vj, vi]
            return f

        G, Phi, Tni = cell_field(mp["g"]), cell_field(mp["phi"]), cell_field(mp["t_ni"])
        nxx, nxy, nyy, nz = (cell_field(mp["nn"][:, :, k]) for k in range(4))
        self.T = fem.Constant(msh, PETSc.ScalarType(mp["t_start"]))
        q_ref = common.order(mp["q0"], Tni, mp["c"], mp["t_start"], exp=ufl.exp)
        q_eff = q_ref + Phi * (common.order(mp["q0"], Tni, mp["c"], self.T, exp=ufl.exp) - q_ref)
        a_perp, a_par = common.step_ratios(q_ref, q_eff)
        d = a_par - a_perp
        A2 = ufl.as_matrix([[a_perp + d * nxx, d * nxy], [d * nxy, a_perp + d * nyy]])
        self.u = fem.Function(V)
        W = common.neo_classical_energy(self.u, G, A2, a_perp + d * nz)
        # (p + 1) Gauss points per direction: basix's quadrature of degree 2p on quads.
        dx = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": 2 * degree})
        residual = ufl.derivative(W * mp["depth"] * dx, self.u, ufl.TestFunction(V))
        jacobian = ufl.derivative(residual, self.u, ufl.TrialFunction(V))
        left = dmesh.locate_entities_boundary(msh, tdim - 1, lambda x: np.isclose(x[0], 0.0))
        bc = fem.dirichletbc(np.zeros(2, dtype=PETSc.ScalarType), fem.locate_dofs_topological(V, tdim - 1, left), V)
        problem = dolfinx.fem.petsc.NonlinearProblem(residual, self.u, bcs=[bc], J=jacobian)
        h_min = min(L / (nx * cells_x), h / (ny * cells_y))
        # morphgen's floor of the absolute threshold for an unloaded body (src/fe/newton.rs).
        self.atol = mp["rel_tol"] * float(np.max(mp["g"])) * mp["depth"] * h_min
        self.solver = common.lu_newton(problem, self.atol)

        # The outputs: the midline tip and the midline points at (s_j, h/2).
        n_pts = mp["shape_points"]
        pts = np.zeros((n_pts, 3))
        pts[:, 0] = np.linspace(0.0, L, n_pts)
        pts[-1, 0] = L
        pts[:, 1] = h / 2.0
        tree = dolfinx.geometry.BoundingBoxTree(msh, tdim)
        hits = dolfinx.geometry.compute_colliding_cells(msh, dolfinx.geometry.compute_collisions(tree, pts), pts)
        self.pts = pts
        self.cells = np.array([hits.links(k)[0] for k in range(n_pts)], dtype=np.int32)
        self.n_dofs = V.dofmap.index_map.size_global * V.dofmap.index_map_bs
        self.build_s = time.perf_counter() - t0

    def positions(self):
        return self.pts[:, :2] + self.u.eval(self.pts, self.cells)

    def ramp(self):
        """The heating ramp from u = 0: (tip path, midline shapes, Newton its, seconds)."""
        mp = self.mp
        t0 = time.perf_counter()
        self.u.x.array[:] = 0.0
        stops, curve, shape_t = output_temperatures(mp)
        self.prev, self.t_prev, self.t_cur = None, None, mp["t_start"]
        path, shapes = [], []
        self.its, self.cutbacks = 0, 0
        for t in stops:
            self.advance(t, 0)
            if any(abs(t - c) < 1e-9 for c in curve) or any(abs(t - s) < 1e-9 for s in shape_t):
                x = self.positions()
                if any(abs(t - c) < 1e-9 for c in curve):
                    path.append(x[-1])
                for _ in (s for s in shape_t if abs(t - s) < 1e-9):
                    shapes.append(x)
        return np.array(path), np.array(shapes), self.its, time.perf_counter() - t0

    def advance(self, t, depth):
        """Newton from the secant predictor to temperature t; where it fails, back to the
        last converged state and two half steps (morphgen's stepping cuts back likewise)."""
        cur = self.u.x.array.copy()
        if self.prev is not None:
            self.u.x.array[:] = cur + (t - self.t_cur) / (self.t_cur - self.t_prev) * (cur - self.prev)
        self.T.value = t
        try:
            i, ok = self.solver.solve(self.u)
        except RuntimeError:
            ok = False
        if ok:
            self.its += i
            self.prev, self.t_prev, self.t_cur = cur, self.t_cur, t
            return
        if depth >= 10:
            raise RuntimeError(f"FEniCSx Newton failed at T = {t} after {depth} cutbacks")
        self.cutbacks += 1
        self.its += self.solver.max_it
        self.u.x.array[:] = cur
        self.advance(0.5 * (self.t_cur + t), depth + 1)
        self.advance(t, depth + 1)


# ----------------------------------------------------------------------------- morphgen

def morphgen_shapes(binary, config, sets):
    """`morphgen run` with --set pairs; returns (tip path, midline shapes, summary)."""
    with morphgen_run(binary, config, ["output.fields=false", *sets], prefix="morphgen_voxel_") as (out, s, _):
        t_start = common.param(s, "heating.t_start")
        with open(out / "tip_path.csv") as f:
            path = np.array([(float(r["x_P"]), float(r["y_P"])) for r in csv.DictReader(f)
                             if float(r["T_B"]) > t_start + 1e-9])
        with open(out / "midline.csv") as f:
            rows = list(csv.reader(f))
    if s["solve"]["status"] != "ok":
        raise RuntimeError(f"morphgen solve failed: {s['solve']}")
    vals = np.array(rows[1:], float)[:, 1:]  # columns x@T1, y@T1, x@T2, ...
    shapes = vals.reshape(vals.shape[0], -1, 2).transpose(1, 0, 2)
    return path, shapes, s


def mesh_sets(order_name, cx, cy):
    return [f'mesh.order="{order_name}"', f"mesh.cells_x={cx}", f"mesh.cells_y={cy}"]


def has_cubic(binary, config):
    """Whether this morphgen binary accepts mesh.order = "cubic" (tried once, on one cell per voxel)."""
    try:
        morphgen_shapes(binary, config, mesh_sets("cubic", 1, 1))
        return True
    except RuntimeError as e:
        if "mesh.order" in str(e):
            return False
        raise


# ----------------------------------------------------------------------------- measures

def errors(path, shapes, ref_path, ref_shapes, L):
    """(tip-path error, midline error) / L."""
    tip = float(np.max(np.hypot(*(path - ref_path).T)) / L)
    mid = float(np.max(np.linalg.norm(shapes - ref_shapes, axis=-1)) / L)
    return tip, mid


def mesh_label(mp, p, cx, cy):
    return f"Q{p} {cx}x{cy}/voxel ({mp['nx'] * cx}x{mp['ny'] * cy})"


def agreement(mp, binary, config, cubic):
    """Both codes on the same meshes; returns (report lines, pass, figures)."""
    L = mp["L"]
    cx, cy = mp["cells_x"], mp["cells_y"]
    cases = [(2, cx, cy), (2, 2 * cx, 2 * cy), (1, cx, cy)] + ([(3, cx, cy)] if cubic else [])
    res = {}
    for p, a, b in cases:
        fx_path, fx_shapes, fx_its, _ = FenicsxVoxel(mp, p, a, b).ramp()
        mg_path, mg_shapes, s = morphgen_shapes(binary, config, mesh_sets(ORDER_NAMES[p], a, b))
        if mg_path.shape != fx_path.shape or mg_shapes.shape != fx_shapes.shape:
            raise SystemExit(f"output shapes differ: morphgen {mg_path.shape}/{mg_shapes.shape}, "
                             f"FEniCSx {fx_path.shape}/{fx_shapes.shape}")
        res[(p, a, b)] = {"fx": (fx_path, fx_shapes), "mg": (mg_path, mg_shapes),
                          "cross": errors(fx_path, fx_shapes, mg_path, mg_shapes, L),
                          "its": (fx_its, s["solve"]["newton_iterations"]), "steps": s["solve"]["steps"]}
    coarse, fine = res[(2, cx, cy)], res[(2, 2 * cx, 2 * cy)]
    disc_fx = errors(*coarse["fx"], *fine["fx"], L)
    disc_mg = errors(*coarse["mg"], *fine["mg"], L)
    disc = min(min(disc_fx), min(disc_mg))
    cross = max(max(r["cross"]) for r in res.values())
    ok = cross <= CROSS_ABS and cross <= CROSS_REL * disc
    lines = ["| agreement, same mesh | tip path: max |d|/L | midline: max |d|/L | Newton its FEniCSx / morphgen |",
             "|---|---:|---:|---:|"]
    for (p, a, b), r in res.items():
        lines.append(f"| FEniCSx - morphgen, {mesh_label(mp, p, a, b)} | {r['cross'][0]:.2e} | {r['cross'][1]:.2e} | "
                     f"{r['its'][0]} / {r['its'][1]} |")
    lines += [f"| discretisation: FEniCSx Q2 {cx}x{cy} - {2 * cx}x{2 * cy} per voxel | {disc_fx[0]:.2e} | "
              f"{disc_fx[1]:.2e} | |",
              f"| discretisation: morphgen Q2 {cx}x{cy} - {2 * cx}x{2 * cy} per voxel | {disc_mg[0]:.2e} | "
              f"{disc_mg[1]:.2e} | |", "",
              f"cross-code {cross:.2e} L vs discretisation {disc:.2e} L (required: <= {CROSS_ABS:g} L and <= "
              f"{CROSS_REL:g} x discretisation): " + ("PASS" if ok else "FAIL")]
    figures = {"cases": {mesh_label(mp, *k): {"cross_tip_mid_over_L": list(r["cross"]), "newton_its_fx_mg": r["its"]}
                         for k, r in res.items()},
               "discretisation_fenicsx_over_L": list(disc_fx), "discretisation_morphgen_over_L": list(disc_mg),
               "max_cross_over_L": cross, "min_discretisation_over_L": disc, "pass": bool(ok)}
    return lines, ok, figures


# ----------------------------------------------------------------------------- main

def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n\n", 1)[1])
    ap.add_argument("--repeats", type=int, default=3, help="timed samples per setting (median reported)")
    ap.add_argument("--out", type=Path, default=ROOT / "out/bench/voxel_equal_accuracy.json", help="JSON result file")
    ap.add_argument("--morphgen", type=Path, default=ROOT / "target/release/morphgen", help="morphgen binary")
    ap.add_argument("--config", type=Path, default=CONFIG, help="lce_voxel_beam config (uniform heating)")
    ap.add_argument("--check-only", action="store_true", help="stop after the agreement check")
    args = ap.parse_args()
    if MPI.COMM_WORLD.size != 1:
        raise SystemExit("run on one MPI rank")
    binary, bin_info = common.private_binary(args.morphgen)
    try:
        return bench(args, binary, bin_info)
    finally:
        shutil.rmtree(binary.parent, ignore_errors=True)


def bench(args, binary, bin_info):
    _, _, summary = morphgen_shapes(binary, args.config, [])
    mp = voxel_model(summary)
    L = mp["L"]
    cubic = has_cubic(binary, args.config)
    t_begin = time.time()
    load = [os.getloadavg()[0]]
    print(f"config {args.config}: {mp['nx']} x {mp['ny']} voxels {mp['codes']}, T {mp['t_start']:g} -> "
          f"{mp['t_end']:g} degC; morphgen binary {bin_info['path']} of {bin_info['mtime']}, "
          f"mesh.order = \"cubic\" {'accepted' if cubic else 'not accepted'}", file=sys.stderr)

    lines, ok, agree = agreement(mp, binary, args.config, cubic)
    print("\n".join(lines))
    result = {"bench": "lce_voxel_beam uniform heating, FEniCSx vs morphgen at equal accuracy",
              "config": str(args.config), "morphgen_binary": bin_info, "morphgen_cubic": cubic,
              "cpus": os.cpu_count(), "threads": 1, "repeats": args.repeats, "agreement": agree,
              "versions": {"dolfinx": dolfinx.__version__, "petsc": ".".join(map(str, PETSc.Sys.getVersion())),
                           "morphgen": summary["morphgen_version"]}}
    if not ok or args.check_only:
        load.append(os.getloadavg()[0])
        result["load_average_1min"] = load
        write(args.out, result)
        return 0 if ok else 1

    # Reference: Richardson on Q3 over three meshes, ratio 2 in both directions.
    ref_runs = []
    for cx, cy in REFERENCE_MESHES:
        path, shapes, its, secs = FenicsxVoxel(mp, 3, cx, cy).ramp()
        ref_runs.append(np.concatenate([path.ravel(), shapes.ravel()]))
        print(f"reference {mesh_label(mp, 3, cx, cy)}: {its} its, {secs:.1f} s", file=sys.stderr)
    u1, u2, u3 = ref_runs
    n_path = len(output_temperatures(mp)[1]) * 2
    d12, d23 = np.max(np.abs(u2 - u1)), np.max(np.abs(u3 - u2))
    order = math.log(d12 / d23, 2.0)
    ref = u3 + (u3 - u2) / (2.0 ** order - 1.0)
    ref_path, ref_shapes = ref[:n_path].reshape(-1, 2), ref[n_path:].reshape(len(mp["shape_temperatures"]), -1, 2)
    ref_unc = max(errors(u3[:n_path].reshape(-1, 2), u3[n_path:].reshape(ref_shapes.shape), ref_path, ref_shapes, L))

    def scored(row, path, shapes):
        row["error_tip_L"], row["error_midline_L"] = errors(path, shapes, ref_path, ref_shapes, L)
        row["error_L"] = max(row["error_tip_L"], row["error_midline_L"])
        return row

    def fenicsx(p, cx, cy):
        s = FenicsxVoxel(mp, p, cx, cy)
        runs = [s.ramp() for _ in range(args.repeats + 1)]  # the first ramp warms caches, not timed
        path, shapes, its, _ = runs[-1]
        times = [r[3] for r in runs[1:]]
        return scored({"code": "FEniCSx", "setting": mesh_label(mp, p, cx, cy), "dofs": s.n_dofs,
                       "newton_iterations": its, "cutbacks": s.cutbacks, "time_s": statistics.median(times),
                       "min_s": min(times),
                       "times_s": times, "rebuild_s": s.build_s, "atol_N": s.atol}, path, shapes)

    def morphgen(order_name, cx, cy):
        sets = ['model.beam="reissner"'] if order_name == "reissner" else mesh_sets(order_name, cx, cy)
        runs = [morphgen_shapes(binary, args.config, sets) for _ in range(args.repeats)]
        path, shapes, s = runs[0]
        times = [r[2]["wall_time_s"] for r in runs]
        p = {"linear": 1, "quadratic": 2, "cubic": 3}.get(order_name)
        return scored({"code": "morphgen", "setting": mesh_label(mp, p, cx, cy) if p else "Reissner beam level",
                       "newton_iterations": s["solve"]["newton_iterations"], "steps": s["solve"]["steps"],
                       "time_s": statistics.median(times), "min_s": min(times), "times_s": times}, path, shapes)

    fx_grid = [(1, a, b) for a, b in Q1_MESHES] + [(2, a, b) for a, b in Q2_MESHES] + \
        [(3, a, b) for a, b in Q3_MESHES]
    mg_grid = [("linear", a, b) for a, b in Q1_MESHES] + [("quadratic", a, b) for a, b in Q2_MESHES] + \
        ([("cubic", a, b) for a, b in Q3_MESHES] if cubic else []) + [("reissner", 0, 0)]
    jobs = []
    for i in range(max(len(fx_grid), len(mg_grid))):
        jobs += [(fenicsx, g) for g in fx_grid[i:i + 1]] + [(morphgen, g) for g in mg_grid[i:i + 1]]
    rows = []
    for fn, g in jobs:
        rows.append(fn(*g))
        r = rows[-1]
        print(f"{r['code']} {r['setting']}: {r['error_L']:.2e} L, {r['time_s']:.4f} s", file=sys.stderr)
    load.append(os.getloadavg()[0])

    def cheapest(code, level, fe_only):
        ok = [r for r in rows if r["code"] == code and r["error_L"] + ref_unc <= level
              and not (fe_only and r["setting"].startswith("Reissner"))]
        return min(ok, key=lambda r: r["time_s"]) if ok else None

    def cell(r):
        return (f"{r['setting']} ({r['error_L']:.1e}, {r['newton_iterations']} its)", f"{r['time_s']:.4f}") \
            if r else ("none in the grid", "")

    n_tip, n_shape = len(output_temperatures(mp)[1]), len(mp["shape_temperatures"])
    out = ["", f"reference: Richardson of FEniCSx Q3 {', '.join(f'{a}x{b}' for a, b in REFERENCE_MESHES)} cells per "
           f"voxel, observed order {order:.2f}, uncertainty {ref_unc:.1e} L (load average {load[0]:.1f} -> "
           f"{load[1]:.1f} on {os.cpu_count()} CPUs, {time.time() - t_begin:.0f} s); a setting meets a level "
           "when error + uncertainty <= level", "",
           f"| accuracy (tip path at {n_tip} T, midline at {n_shape} T) | cheapest FEniCSx | s/sample | "
           "cheapest morphgen FE | s/sample | FEniCSx / morphgen FE | cheapest morphgen, any level | s/sample | "
           "FEniCSx / morphgen |", "|---|---|---:|---|---:|---:|---|---:|---:|"]
    table = []
    for lv in LEVELS:
        f, m, a = cheapest("FEniCSx", lv, True), cheapest("morphgen", lv, True), cheapest("morphgen", lv, False)

        def ratio(x):
            return f"{f['time_s'] / x['time_s']:.2f}x" if f and x else "n/a"

        out.append(f"| {lv:.0e} L | " + " | ".join(cell(f)) + " | " + " | ".join(cell(m)) + f" | {ratio(m)} | "
                   + " | ".join(cell(a)) + f" | {ratio(a)} |")
        table.append({"level": lv, "fenicsx": f, "morphgen_fe": m, "morphgen_any": a,
                      "ratio_fe": (f["time_s"] / m["time_s"]) if f and m else None,
                      "ratio_any": (f["time_s"] / a["time_s"]) if f and a else None})
    out += ["", "| code | setting | error / L | tip path | midline | s/sample (median) | fastest | Newton its |",
            "|---|---|---:|---:|---:|---:|---:|---:|"]
    out += [f"| {r['code']} | {r['setting']} | {r['error_L']:.2e} | {r['error_tip_L']:.2e} | "
            f"{r['error_midline_L']:.2e} | {r['time_s']:.4f} | {r['min_s']:.4f} | {r['newton_iterations']} |"
            for r in sorted(rows, key=lambda r: (r["code"], r["error_L"]))]
    print("\n".join(out))
    result.update({"reference": {"meshes_q3_per_voxel": REFERENCE_MESHES, "observed_order": order,
                                 "uncertainty_L": ref_unc, "tip_path_m": ref_path.tolist(),
                                 "shapes_m": ref_shapes.tolist()},
                   "load_average_1min": load, "elapsed_s": time.time() - t_begin, "levels": table, "rows": rows})
    write(args.out, result)
    return 0


def write(path, result):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result) + "\n")


if __name__ == "__main__":
    sys.exit(main())
