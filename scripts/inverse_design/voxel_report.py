"""Markdown tables of a voxel_run.sh report (the numbers of docs/inverse-design.md,
"Voxel beams"), and the pictures copied next to the document.

    PYTHONPATH=scripts python -m inverse_design.voxel_report OUT [--figures docs/figures/voxel_inverse]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil


def fmt(x, digits=2):
    return "—" if x is None else f"{x:.{digits}f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out")
    ap.add_argument("--figures", default="")
    args = ap.parse_args()
    r = json.load(open(os.path.join(args.out, "report.json")))
    lines = [f"Mode: {r['mode']}; rows {r['rows']}.", "",
             "| surrogate | parameters | train s | " + " | ".join(
                 f"{e['temperature_C']:g} °C mean / p95 (% L)" for e in r["baseline_mean_shape"]) + " |",
             "|---|---|---|" + "---|" * len(r["baseline_mean_shape"])]
    for name, m in r["surrogates"].items():
        lines.append(f"| {name} | {m['parameters']} | {m['train_seconds']:.0f} | " + " | ".join(
            f"{e['mean_pct_L']:.2f} / {e['p95_pct_L']:.2f}" for e in m["held_out"]) + " |")
    lines.append("| mean training shape | 0 | — | " + " | ".join(
        f"{e['mean_pct_L']:.2f} / {e['p95_pct_L']:.2f}" for e in r["baseline_mean_shape"]) + " |")
    vf = r.get("verified_fidelity") or {"preset": "—"}
    sf = r.get("search_fidelity", "—")
    lines += ["", f"Searched at {sf}, verified at {vf['preset']}; no held-out target in any training set: "
              f"{all(c['clean'] for c in r.get('leak_check', {}).values())}.", "",
              f"| target | kind | verified FE error at {vf['preset']} (% L) | at {sf} | exploited | own-error bound | by | "
              f"round 1 at {sf} | genetic | gradient | closest training design at {vf['preset']} / {sf} | picture |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for t in r["targets"] + r.get("inks_targets", []):
        bm = t.get("search_fidelity_by_method_pct_L") or {}
        ct = t["closest_training"]
        lines.append(f"| {t['name']} | {t['kind']} | **{fmt(t['verified_pct_L'])}** | {fmt(t.get('search_fidelity_pct_L'))} | "
                     f"{fmt(t.get('model_error_exploited_pct_L'))} | {fmt(t.get('verified_fidelity_error_pct_L'))} | "
                     f"{t['verified_method']} | {fmt(t.get('search_fidelity_round_1_pct_L'))} | {fmt(bm.get('genetic'))} | "
                     f"{fmt(bm.get('gradient'))} | {fmt(ct.get('verified_pct_L'))} / {fmt(ct['fe_error_pct_L'])} | "
                     f"{t.get('picture') or ''} |")
    d = r["direct"]
    lines += ["", f"Direct FE search on `{d['target']}`: {d['direct']['best_pct_L']:.2f} % L after "
              f"{d['direct']['fe_evals']} FE runs in {d['direct']['seconds']:.0f} s; surrogate pipeline "
              f"{d['surrogate_pipeline'].get('search_fidelity_pct_L', d['surrogate_pipeline']['verified_pct_L']):.2f} % L with {d['surrogate_pipeline']['fe_samples']} FE runs in "
              f"{d['surrogate_pipeline']['seconds']:.0f} s. Ratios direct / surrogate: error "
              f"{d['ratios']['error_direct_over_surrogate']:.2f}, time {d['ratios']['seconds_direct_over_surrogate']:.2f}, "
              f"FE runs {d['ratios']['fe_evals_direct_over_surrogate']:.2f}; matched: {d['direct']['matched_surrogate']}."]
    a = r["active"]
    seeds = a.get("seeds", [0])
    lines += ["", f"Active learning, {len(seeds)} seed(s) (means over the seeds; the seeds' range in brackets):", "",
              "| FE samples | random: mean (range) / p95 (% L) | active: mean (range) / p95 (% L) | "
              "active − random, per seed (% L) |", "|---|---|---|---|"]

    def rng(e):
        lo, hi = e.get("mean_range_pct_L", [e["mean_pct_L"]] * 2)
        return f"{e['mean_pct_L']:.2f} ({lo:.2f}–{hi:.2f}) / {e['p95_pct_L']:.2f}"

    for x, y in zip(a["random"], a["active"]):
        lo, hi = y.get("active_minus_random_mean_pct_L", [y["mean_pct_L"] - x["mean_pct_L"]] * 2)
        lines.append(f"| {x['fe_samples']} | {rng(x)} | {rng(y)} | {lo:+.2f} to {hi:+.2f} |")
    lines += ["", f"Wall times (s): {json.dumps({k: round(v) for k, v in r['wall_time_s'].items()})}"]
    print("\n".join(lines))
    if args.figures:
        os.makedirs(args.figures, exist_ok=True)
        for sub in ("invert", "inks/invert"):
            src = os.path.join(args.out, sub)
            if os.path.isdir(src):
                for f in os.listdir(src):
                    if f.endswith(".png"):
                        prefix = "inks_" if sub.startswith("inks") else ""
                        shutil.copy(os.path.join(src, f), os.path.join(args.figures, prefix + f))
        shutil.copy(os.path.join(args.out, "active", "active_learning.png"), os.path.join(args.figures, "active_learning.png"))


if __name__ == "__main__":
    main()
