#!/usr/bin/env python3
"""SciPy BDF vs morphgen on the `photo_point` scene, at matched accuracy, timed in one run.

What it compares
----------------
The point photopolymerization kinetics of morphgen's `photo_point` scene
(src/scene/photo/point.rs, src/process/kinetics.rs): PEGDA-250 with diffusion-controlled
propagation/termination and (optionally) oxygen inhibition, state y = (C_I, C_R, C_M, C_O),

    dC_I/dt = -k_pr I C_I
    dC_R/dt = m k_pr I C_I - m k_t(rho) C_R^2 - k_O C_R C_O
    dC_M/dt = -k_p(rho) C_M C_R
    dC_O/dt = -k_O C_R C_O                      (C_O = 0 and k_O = 0 without oxygen)

    k_p = k_p0 / (1 + (k_p0/k_pD0) e^{d rho})
    k_t = 1/(1/k_tSD + e^{d rho}/k_tTD0) + C_RD (1 - rho) k_p,     rho = 1 - C_M/C_M0

The point sits on the resin surface, so I = I0 (no attenuation) for t <= exposure time and
0 afterwards (the default dark time is 0, so the light is constant here). The scene writes
the `cure` curve rho(t) on 301 equally spaced times in [0, 30 s], one column per
(intensity, oxygen) pair; default intensities 20, 50, 100 W/m2, oxygen "both" -> 6 curves.

Python side: the same equations and parameters in numpy, integrated with
`scipy.integrate.solve_ivp(method="BDF", jac=<analytic 4x4 Jacobian>)`, output by
`t_eval` = the scene's grid (BDF's dense output). Error weights follow morphgen's own
(kinetics.rs `scales`): atol_i = rtol * scale_i with scale = (C_I0, 1e-6 C_I0, C_M0, C_O0).

Steps
  1. Reference: Radau at rtol = 1e-12 (atol = 1e-12 * scale), checked against BDF at 1e-12
     and against morphgen at kinetics.tolerance = 1e-10 (and optionally tighter).
  2. morphgen at its default (standard preset: ROS3P Rosenbrock, kinetics.tolerance = 1e-4):
     e_m = max over the output grid (and over curves) of |rho - rho_ref|.
  3. SciPy BDF, rtol scanned over a 1-2-5 sequence 1e-3 ... 1e-10: the loosest rtol whose
     error <= e_m is the matched tolerance.
  4. Timing, warm, single thread, repeats interleaved with morphgen's after one warm-up
     round: SciPy BDF at the matched rtol, median of N repeats of computing the same set of
     curves as one morphgen run (solve_ivp calls only, Python start-up excluded); morphgen: median of N runs of
     `morphgen run <config> --out <tmp>`, both `summary.json` `wall_time_s` (the scene solve
     only) and the process wall time (start-up, CSV/PNG/JSON writing included).
  Two cases: "all" = the 6 default curves (configs/photo_point.toml) and "one" = I0 = 50 W/m2
  with oxygen only (configs/bench/photo_point_matched.toml).
  5. Markdown table on stdout, JSON to --out.

How to run (from the repository root; needs numpy and scipy, uses target/release/morphgen,
never builds it):

    OMP_NUM_THREADS=1 python3 scripts/bench/photo_point_scipy.py [--repeats 20] \
        [--out out/bench/scipy.json] [--mg-ref-tol 1e-10 [1e-12 ...]]
"""

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "RAYON_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse
import csv
import json
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parents[2]
MORPHGEN = ROOT / "target" / "release" / "morphgen"
CONFIG_ALL = ROOT / "configs" / "photo_point.toml"
CONFIG_ONE = ROOT / "configs" / "bench" / "photo_point_matched.toml"

# ---- parameters: Kinetics::pegda250 / DiffusionRates::pegda250 / scene defaults ----------
C_I0, C_M0, C_O0 = 20.0, 3000.0, 1.0  # mol/m3
M = 2.0
K_PR = 8.999e-4  # m2/J
K_P0, K_PD0, K_TSD, K_TTD0, D, C_RD = 1.86048, 9.994e8, 4.39e3, 1.002443e4, 34.149, 1.0146
K_O = 3.5e3  # m3/(mol s)
T_EXP = 30.0  # s, dark time 0
N_SAMPLES = 301
INTENSITIES = [20.0, 50.0, 100.0]
# kinetics.rs `scales`: C_R has no natural scale, 1e-6 C_I0.
SCALE = np.array([max(C_I0, 1e-12), 1e-6 * max(C_I0, 1e-6), C_M0, max(C_O0, 1e-12)])
GRID = np.array([T_EXP * k / (N_SAMPLES - 1) for k in range(N_SAMPLES)])  # as the scene

# (I0, oxygen) in morphgen's column order: for each intensity, oxygen off then on.
CURVES_ALL = [(i, o) for i in INTENSITIES for o in (False, True)]
CURVES_ONE = [(50.0, True)]


def col_name(i0, oxygen):
    s = f"rho_I{i0:g}"
    return s + "_O2" if oxygen else s


def rates(rho):
    """(k_p, k_t, dk_p/drho, dk_t/drho), Rates::eval for the diffusion law."""
    e = np.exp(D * rho)
    kp = K_P0 / (1.0 + K_P0 / K_PD0 * e)
    dkp = -kp * kp * D * e / K_PD0
    kt1 = 1.0 / (1.0 / K_TSD + e / K_TTD0)
    dkt1 = -kt1 * kt1 * D * e / K_TTD0
    kt = kt1 + C_RD * (1.0 - rho) * kp
    dkt = dkt1 + C_RD * (-kp + (1.0 - rho) * dkp)
    return kp, kt, dkp, dkt


def make_problem(i0, oxygen):
    ko = K_O if oxygen else 0.0
    a = K_PR * i0  # light constant over [0, T_EXP] (dark time 0)

    def rhs(t, y):
        ci, r, cm, co = y
        kp, kt, _, _ = rates(1.0 - cm / C_M0)
        init = a * ci
        return np.array([
            -init,
            M * init - M * kt * r * r - ko * r * co,
            -kp * cm * r,
            -ko * r * co,
        ])

    def jac(t, y):
        ci, r, cm, co = y
        kp, kt, dkp, dkt = rates(1.0 - cm / C_M0)
        drho_dm = -1.0 / C_M0
        return np.array([
            [-a, 0.0, 0.0, 0.0],
            [M * a, -2.0 * M * kt * r - ko * co, -M * r * r * dkt * drho_dm, -ko * r],
            [0.0, -kp * cm, -kp * r - cm * r * dkp * drho_dm, 0.0],
            [0.0, -ko * co, 0.0, -ko * r],
        ])

    y0 = np.array([C_I0, 0.0, C_M0, C_O0 if oxygen else 0.0])
    return rhs, jac, y0


def solve(i0, oxygen, method, rtol, atol_factor=None):
    """rho on GRID and the solver's counters."""
    rhs, jac, y0 = make_problem(i0, oxygen)
    atol = (rtol if atol_factor is None else atol_factor) * SCALE
    sol = solve_ivp(rhs, (0.0, T_EXP), y0, method=method, t_eval=GRID, jac=jac, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"{method} rtol={rtol} I0={i0} O2={oxygen}: {sol.message}")
    return 1.0 - sol.y[2] / C_M0, {"nfev": int(sol.nfev), "njev": int(sol.njev), "nlu": int(sol.nlu)}


def solve_set(curves, method, rtol):
    return {col_name(i, o): solve(i, o, method, rtol)[0] for i, o in curves}


def max_err(a, b, names):
    return max(float(np.max(np.abs(a[n] - b[n]))) for n in names)


# ---- morphgen -------------------------------------------------------------------------------
def morphgen_run(config, sets=(), keep=False):
    """One `morphgen run`; returns (curves dict, wall_time_s, process wall s, summary)."""
    if not MORPHGEN.exists():
        sys.exit(f"{MORPHGEN} missing (this script never builds it)")
    tmp = tempfile.mkdtemp(prefix="mg_photo_point_")
    out = Path(tmp) / "run"
    cmd = [str(MORPHGEN), "run", str(config), "--out", str(out)]
    for s in sets:
        cmd += ["--set", s]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=os.environ.copy())
    wall = time.perf_counter() - t0
    try:
        if p.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed ({p.returncode}): {p.stderr or p.stdout}")
        summary = json.loads((out / "summary.json").read_text())
        if summary["solve"]["status"] != "ok":
            raise RuntimeError(f"morphgen status {summary['solve']['status']}")
        with open(out / "cure.csv") as f:
            rows = list(csv.reader(f))
        header, data = rows[0], np.array([[float(x) for x in r] for r in rows[1:]])
        if not np.array_equal(data[:, 0], GRID):
            if np.max(np.abs(data[:, 0] - GRID)) > 1e-12:
                raise RuntimeError("morphgen output grid differs from the scene grid assumed here")
        curves = {h: data[:, k] for k, h in enumerate(header) if h != "t"}
        return curves, float(summary["wall_time_s"]), wall, summary
    finally:
        if not keep:
            shutil.rmtree(tmp, ignore_errors=True)


def rtol_scan():
    out = []
    for e in range(3, 11):
        for m in (5.0, 2.0, 1.0):
            v = m * 10.0 ** (-e)
            if 1e-10 <= v <= 1e-3 + 1e-18:
                out.append(float(f"{v:.0e}"))
    return sorted(set(out), reverse=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--out", default=str(ROOT / "out" / "bench" / "scipy.json"))
    ap.add_argument("--mg-ref-tol", type=float, nargs="+", default=[1e-10],
                    help="morphgen reference tolerances to check against the SciPy reference "
                         "(1e-10 takes ~4 s, 1e-12 ~40 s)")
    ap.add_argument("--ref-method", default="Radau", choices=["Radau", "BDF"])
    args = ap.parse_args()
    N = args.repeats
    names_all = [col_name(i, o) for i, o in CURVES_ALL]
    name_one = col_name(*CURVES_ONE[0])
    result = {"python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
              "machine": platform.processor() or platform.machine(), "threads": 1, "repeats": N,
              "grid": {"t_end_s": T_EXP, "samples": N_SAMPLES}, "curves_all": names_all, "curve_one": name_one,
              "error_weights": {"scale": SCALE.tolist(), "atol": "rtol * scale"}}

    # 1. references ---------------------------------------------------------------------------
    t0 = time.perf_counter()
    ref = solve_set(CURVES_ALL, args.ref_method, 1e-12)
    t_ref = time.perf_counter() - t0
    alt = "BDF" if args.ref_method == "Radau" else "Radau"
    ref_alt = solve_set(CURVES_ALL, alt, 1e-12)
    ref_checks = {f"scipy_{alt}_1e-12": {n: float(np.max(np.abs(ref_alt[n] - ref[n]))) for n in names_all}}
    mg_refs = {}
    for tol in args.mg_ref_tol:
        c, w, pw, s = morphgen_run(CONFIG_ALL, [f"kinetics.tolerance={tol:g}"])
        mg_refs[tol] = c
        ref_checks[f"morphgen_tol_{tol:g}"] = {n: float(np.max(np.abs(c[n] - ref[n]))) for n in names_all}
        ref_checks[f"morphgen_tol_{tol:g}"]["wall_time_s"] = w
    result["reference"] = {"method": args.ref_method, "rtol": 1e-12, "atol": "1e-12 * scale",
                           "wall_s": t_ref, "rho_end": {n: float(ref[n][-1]) for n in names_all},
                           "max_abs_diff": ref_checks}
    print(f"reference: SciPy {args.ref_method} rtol=1e-12 ({t_ref:.2f} s for 6 curves)")
    for k, v in ref_checks.items():
        worst = max(v[n] for n in names_all)
        print(f"  vs {k}: max |drho| = {worst:.2e}  (" +
              ", ".join(f"{n} {v[n]:.1e}" for n in names_all) + ")")

    # 2. morphgen default --------------------------------------------------------------------
    mg_all, _, _, mg_sum = morphgen_run(CONFIG_ALL)
    mg_one, _, _, _ = morphgen_run(CONFIG_ONE)
    assert np.array_equal(mg_one[name_one], mg_all[name_one]), "one-curve config differs from the scene's curve"
    e_m_all = max_err(mg_all, ref, names_all)
    e_m_one = max_err(mg_one, ref, [name_one])
    e_m_per = {n: float(np.max(np.abs(mg_all[n] - ref[n]))) for n in names_all}
    print(f"morphgen standard: e_m(all 6) = {e_m_all:.3e}, e_m({name_one}) = {e_m_one:.3e}")

    # 3. rtol scan ------------------------------------------------------------------------------
    scan = []
    for rtol in rtol_scan():
        t0 = time.perf_counter()
        per, stats = {}, {}
        for i, o in CURVES_ALL:
            rho, st = solve(i, o, "BDF", rtol)
            n = col_name(i, o)
            per[n] = float(np.max(np.abs(rho - ref[n])))
            stats[n] = st
        scan.append({"rtol": rtol, "err_all": max(per.values()), "err_one": per[name_one], "err_per_curve": per,
                     "counters": stats, "wall_s_once": time.perf_counter() - t0})
        print(f"  BDF rtol={rtol:.0e}: err(all) {max(per.values()):.2e}, err({name_one}) {per[name_one]:.2e}, "
              f"nfev({name_one}) {stats[name_one]['nfev']}")
    result["scan"] = scan

    def pick(key, e_m):
        ok = [s for s in scan if s[key] <= e_m]
        if not ok:
            return None, False
        best = max(ok, key=lambda s: s["rtol"])
        # Non-monotone: a tighter rtol in the scan above e_m.
        mono = all(s[key] <= e_m for s in scan if s["rtol"] < best["rtol"])
        return best, mono

    m_all, mono_all = pick("err_all", e_m_all)
    m_one, mono_one = pick("err_one", e_m_one)
    dec = [s for s in scan if abs(np.log10(s["rtol"]) - round(np.log10(s["rtol"]))) < 1e-9]
    d_all = max((s for s in dec if s["err_all"] <= e_m_all), key=lambda s: s["rtol"], default=None)
    d_one = max((s for s in dec if s["err_one"] <= e_m_one), key=lambda s: s["rtol"], default=None)
    if m_all is None or m_one is None:
        sys.exit("no rtol in the scan reaches morphgen's error")

    # 4. timing ----------------------------------------------------------------------------------
    # Interleaved (SciPy all, morphgen all, SciPy one, morphgen one) so that load from other
    # processes on the machine hits both sides alike; one warm-up round first.
    def timed(fn):
        t0 = time.perf_counter()
        fn()
        return time.perf_counter() - t0

    ts_sp_all, ts_sp_one, mgw_all, mgp_all, mgw_one, mgp_one = [], [], [], [], [], []
    for rep in range(N + 1):
        a = timed(lambda: solve_set(CURVES_ALL, "BDF", m_all["rtol"]))
        _, w_all, p_all, _ = morphgen_run(CONFIG_ALL)
        b = timed(lambda: solve_set(CURVES_ONE, "BDF", m_one["rtol"]))
        _, w_one, p_one, _ = morphgen_run(CONFIG_ONE)
        if rep == 0:
            continue
        ts_sp_all.append(a)
        ts_sp_one.append(b)
        mgw_all.append(w_all)
        mgp_all.append(p_all)
        mgw_one.append(w_one)
        mgp_one.append(p_one)
    med = statistics.median
    t_sp_all, t_sp_one = med(ts_sp_all), med(ts_sp_one)
    mg_w_all, mg_p_all, mg_w_one, mg_p_one = med(mgw_all), med(mgp_all), med(mgw_one), med(mgp_one)

    cases = {
        "all": {"curves": names_all, "config": str(CONFIG_ALL.relative_to(ROOT)), "e_m": e_m_all,
                "e_m_per_curve": e_m_per, "morphgen_solve": mg_sum["solve"],
                "matched_rtol": m_all["rtol"], "matched_err": m_all["err_all"], "scan_monotone_below": mono_all,
                "matched_rtol_decades_only": d_all["rtol"] if d_all else None,
                "matched_err_decades_only": d_all["err_all"] if d_all else None,
                "scipy_time_s": t_sp_all, "scipy_times_s": ts_sp_all,
                "morphgen_wall_time_s": mg_w_all, "morphgen_wall_time_s_all": mgw_all,
                "morphgen_process_s": mg_p_all, "morphgen_process_s_all": mgp_all,
                "ratio_scipy_over_morphgen_solve": t_sp_all / mg_w_all,
                "ratio_scipy_over_morphgen_process": t_sp_all / mg_p_all},
        "one": {"curves": [name_one], "config": str(CONFIG_ONE.relative_to(ROOT)), "e_m": e_m_one,
                "matched_rtol": m_one["rtol"], "matched_err": m_one["err_one"], "scan_monotone_below": mono_one,
                "matched_rtol_decades_only": d_one["rtol"] if d_one else None,
                "matched_err_decades_only": d_one["err_one"] if d_one else None,
                "scipy_counters": m_one["counters"][name_one],
                "scipy_time_s": t_sp_one, "scipy_times_s": ts_sp_one,
                "morphgen_wall_time_s": mg_w_one, "morphgen_wall_time_s_all": mgw_one,
                "morphgen_process_s": mg_p_one, "morphgen_process_s_all": mgp_one,
                "ratio_scipy_over_morphgen_solve": t_sp_one / mg_w_one,
                "ratio_scipy_over_morphgen_process": t_sp_one / mg_p_one},
    }
    result["cases"] = cases

    # 5. report ------------------------------------------------------------------------------------
    print()
    print(f"SciPy {scipy.__version__}, numpy {np.__version__}, Python {platform.python_version()}; "
          f"single thread; median of {N}; error = max over the 301-point grid (and curves) of |rho - rho_ref|, "
          f"rho_ref = SciPy {args.ref_method} rtol 1e-12")
    print()
    print("| case | method | tolerance | max abs(rho - rho_ref) | time per sample, median (min) | ratio of medians (SciPy / morphgen) |")
    print("|---|---|---|---|---|---|")
    for key, label in (("all", "6 default curves"), ("one", f"{name_one} only")):
        c = cases[key]
        print(f"| {label} | morphgen ROS3P (solve, `wall_time_s`) | 1e-4 | {c['e_m']:.2e} | "
              f"{c['morphgen_wall_time_s'] * 1e3:.2f} ms ({min(c['morphgen_wall_time_s_all']) * 1e3:.2f}) | 1 |")
        print(f"| {label} | morphgen ROS3P (process wall) | 1e-4 | {c['e_m']:.2e} | "
              f"{c['morphgen_process_s'] * 1e3:.2f} ms ({min(c['morphgen_process_s_all']) * 1e3:.2f}) | — |")
        print(f"| {label} | SciPy BDF + analytic Jacobian | rtol {c['matched_rtol']:.0e}, atol = rtol·scale | "
              f"{c['matched_err']:.2e} | {c['scipy_time_s'] * 1e3:.2f} ms ({min(c['scipy_times_s']) * 1e3:.2f}) | "
              f"{c['ratio_scipy_over_morphgen_solve']:.1f} (vs process: "
              f"{c['ratio_scipy_over_morphgen_process']:.1f}) |")
    print()
    for key in ("all", "one"):
        c = cases[key]
        extra = "" if c["scan_monotone_below"] else " (NOTE: some tighter rtol in the scan exceeds e_m)"
        print(f"{key}: matched rtol {c['matched_rtol']:.0e} (decades only: {c['matched_rtol_decades_only']:.0e}, "
              f"err {c['matched_err_decades_only']:.2e}){extra}")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=1))
    print(f"-> {args.out}")


if __name__ == "__main__":
    main()
