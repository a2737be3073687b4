"""Pieces the FEniCSx benchmark scripts share: morphgen's resolved parameters, the LCE law in
plain Python and in UFL, the tuned Newton solver, a private copy of the morphgen binary.

Import it after the script has pinned the thread counts (OMP_NUM_THREADS etc.): importing
it loads PETSc.
"""

import math
import shutil
import tempfile
import time
from pathlib import Path

import dolfinx.nls.petsc
import ufl
from mpi4py import MPI


def param(summary, key):
    """A resolved parameter of morphgen's summary.json (SI units, temperatures in degC)."""
    v = summary["parameters"][key]
    for tag in ("Text", "Integer", "Bool", "TextList"):
        if tag in v:
            return v[tag]
    return v["value"]


def order(q0, t_ni, c, t, exp=math.exp):
    """s(T) = q0 / (1 + exp((T - T_NI)/c)); `exp=ufl.exp` gives the UFL expression."""
    return q0 / (1.0 + exp((t - t_ni) / c))


def phi(g, g_opt, g_t, alpha_1, alpha_2):
    """Cross-link effectiveness phi(G), as Effectiveness::phi in src/material/lce.rs."""
    if g <= 0.0 or g >= g_t:
        return 0.0
    if g < g_opt:
        return 1.0 / (1.0 + ((g_opt - g) / g) ** alpha_1)
    return 1.0 - ((g - g_opt) / (g_t - g_opt)) ** alpha_2


def step_ratios(q_ref, q_eff):
    """(a_perp, a_par) of A = a_perp (I - n0 n0) + a_par n0 n0 (src/material/lce.rs)."""
    return (1.0 - q_ref) / (1.0 - q_eff), (1.0 + 2.0 * q_ref) / (1.0 + 2.0 * q_eff)


def neo_classical_energy(u, G, A2, A33):
    """W2(F2) = G/2 [tr(F2 A2 F2^T) + A33 det(F2)^-2 - 3] per reference volume (plane
    stress, incompressible, src/material/neo_classical.rs), F2 = I + grad u, in UFL."""
    F2 = ufl.Identity(2) + ufl.grad(u)
    return 0.5 * G * (ufl.tr(F2 * A2 * F2.T) + A33 / ufl.det(F2) ** 2 - 3.0)


def lu_newton(problem, atol, max_it=25):
    """Newton on an absolute residual norm, no relative test, with PETSc's own sparse LU
    (at these sizes MUMPS's setup costs more than the factorization)."""
    solver = dolfinx.nls.petsc.NewtonSolver(MPI.COMM_WORLD, problem)
    solver.convergence_criterion = "residual"
    solver.atol = atol
    solver.rtol = 0.0
    solver.max_it = max_it
    solver.error_on_nonconvergence = True
    ksp = solver.krylov_solver
    ksp.setType("preonly")
    ksp.getPC().setType("lu")
    ksp.getPC().setFactorSolverType("petsc")
    return solver


def private_binary(binary, wait_s=120):
    """Copies the morphgen binary to a temporary folder (the original may be rebuilt while
    a benchmark runs); returns (copy, facts about the original). The caller removes
    copy.parent."""
    binary = Path(binary)
    for _ in range(int(wait_s / 5)):  # the binary may be missing for a moment while it is relinked
        if binary.exists():
            break
        time.sleep(5)
    if not binary.exists():
        raise SystemExit(f"{binary} not found (build morphgen first; the benchmarks never build it)")
    copy = Path(tempfile.mkdtemp(prefix="morphgen_bin_")) / "morphgen"
    shutil.copy2(binary, copy)
    st = binary.stat()
    info = {"path": str(binary), "mtime": time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(st.st_mtime)),
            "size": st.st_size}
    return copy, info
