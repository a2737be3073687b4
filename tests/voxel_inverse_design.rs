//! The voxel-beam inverse design in its quick mode (scripts/inverse_design/voxel_run.sh
//! --quick, docs/inverse-design.md "Voxel beams"): 320 FE designs of 8 × 2 voxels with two
//! inks, the conv and MLP surrogates (equinox + optax), genetic and softmax-gradient
//! searches verified with the FE model through `table` campaigns at the dataset's draft
//! preset, each target's chosen design re-run at the reference preset (the reported
//! error), the direct FE search and active learning. Needs MORPHGEN_PYTHON with numpy,
//! pyarrow, jax, equinox and optax (scripts/test sets it); about 7 min on the 2 shared cores.

mod common;

use common::num;
use serde_json::Value;

#[test]
fn quick_voxel_inverse_design_beats_the_closest_training_design_in_forward_simulation() {
    let d = common::run_quick_example("voxel_run.sh", "voxel-inverse");
    let report: Value = serde_json::from_str(&std::fs::read_to_string(d.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["mode"], "quick");

    // Held-out error per temperature, in % of L: the conv surrogate beats predicting the
    // mean training shape (the no-model answer) and the unstructured MLP at every
    // temperature (measured: conv ~11 %, MLP ~40 %, mean shape ~60 %).
    let base = report["baseline_mean_shape"].as_array().unwrap();
    let conv = report["surrogates"]["conv"]["held_out"].as_array().unwrap();
    let mlp = report["surrogates"]["mlp"]["held_out"].as_array().unwrap();
    assert_eq!(conv.len(), 2, "two shape temperatures");
    for k in 0..2 {
        let (c, m, b) = (num(&conv[k], &["mean_pct_L"]), num(&mlp[k], &["mean_pct_L"]), num(&base[k], &["mean_pct_L"]));
        assert!(c.is_finite() && c > 0.0, "conv held-out error {c}");
        assert!(c < 0.5 * b, "T index {k}: conv {c} % L vs mean-shape baseline {b} % L");
        assert!(c < m, "T index {k}: conv {c} % L vs MLP {m} % L");
        assert!(num(&conv[k], &["p95_pct_L"]) >= c);
    }

    // No held-out target reaches a training set: the train split and every round's
    // fine-tuning set were checked against the targets' true designs and FE shapes.
    let leak = &report["leak_check"]["main"];
    assert_eq!(leak["clean"], true, "{leak}");
    assert_eq!(num(leak, &["held_out_true_designs"]), 3.0);
    let sets = leak["training_sets"].as_array().unwrap();
    assert_eq!(sets.len(), 2, "the train split and the round-2 fine-tuning set: {leak}");
    for s in sets {
        assert!(num(s, &["rows"]) >= 262.0, "{s}");
        assert_eq!(num(s, &["true_designs"]), 0.0, "{s}");
        assert_eq!(num(s, &["target_shapes"]), 0.0, "{s}");
    }

    // Searched at the dataset's preset, verified at the reference preset.
    assert_eq!(report["search_fidelity"], "draft");
    assert_eq!(report["verified_fidelity"]["preset"], "reference");

    let targets = report["targets"].as_array().unwrap();
    let names: Vec<&str> = targets.iter().map(|t| t["name"].as_str().unwrap()).collect();
    for want in ["held-out 1", "arc", "S-shape", "hook", "hand-drawn", "two-temperature", "loop (unreachable)"] {
        assert!(names.contains(&want), "target {want} missing from {names:?}");
    }
    for t in targets {
        let name = t["name"].as_str().unwrap();
        let v = num(t, &["verified_pct_L"]);
        let s = num(t, &["search_fidelity_pct_L"]);
        assert!(v.is_finite() && v > 0.0, "{name}: verified FE error {v}");
        assert!(s.is_finite() && s >= 0.0, "{name}: FE error at the search fidelity {s}");
        assert!((num(t, &["model_error_exploited_pct_L"]) - (v - s)).abs() < 1e-9, "{name}");
        // The verifying mesh's own error on this design: its distance to a mesh half as
        // fine bounds it for convergence of order p >= 1, and divided by 2^p - 1 = 2.4
        // (p = 1.75, the smallest order measured against 8 × 8 cells per voxel on the five
        // worst of these designs, docs/inverse-design.md) it stays below a tenth of the
        // error reported, so the reported number is the design's, not the mesh's
        // (measured up to 0.22 of it).
        let own = num(t, &["verified_fidelity_error_pct_L"]);
        assert!(own < 0.24 * v, "{name}: verifying fidelity's own error bound {own} % L vs reported {v} % L");
        // Its picture (target vs FE midline at each temperature) was written.
        let pic = d.join("invert").join(t["picture"].as_str().unwrap());
        assert!(std::fs::read(&pic).unwrap().starts_with(b"\x89PNG"), "{}", pic.display());
        if t["kind"] == "reachable" {
            // At the search fidelity the proposed design beats the closest training design
            // (its FE shape from the dataset): the search adds what a lookup cannot.
            let near = num(t, &["closest_training", "fe_error_pct_L"]);
            assert!(s < near, "{name}: at draft {s} % L vs closest training design {near} % L");
            assert!(num(t, &["closest_training", "verified_pct_L"]).is_finite(), "{name}");
            assert!(num(t, &["true_design_verified_pct_L"]).is_finite(), "{name}");
            // The table campaign is faithful: the true design re-simulated gives the
            // dataset's shape.
            let repro = num(t, &["true_design_resimulated_pct_L"]);
            assert!(repro < 1e-9, "{name}: true design re-simulated with error {repro} % L");
        }
    }
    doc_quick_table_matches(&report);

    // The direct FE search ran on its budget and reports its ratios.
    let direct = &report["direct"];
    assert!(num(direct, &["direct", "fe_evals"]) >= 16.0);
    assert!(num(direct, &["ratios", "error_direct_over_surrogate"]).is_finite());
    assert!(num(direct, &["ratios", "seconds_direct_over_surrogate"]) > 0.0);
    assert!(num(direct, &["direct", "best_verified_pct_L"]).is_finite());

    // Active learning: both arms start from the same designs and add the same number each
    // round; the designs it simulated through a table campaign reproduce the dataset.
    let active = &report["active"];
    let (r, a) = (active["random"].as_array().unwrap(), active["active"].as_array().unwrap());
    assert_eq!(r.len(), 3);
    assert_eq!(a.len(), 3);
    assert_eq!(num(&r[0], &["mean_pct_L"]), num(&a[0], &["mean_pct_L"]));
    for (x, y) in r.iter().zip(a) {
        assert_eq!(x["fe_samples"], y["fe_samples"]);
    }
    assert_eq!(num(active, &["table_rerun_max_abs_diff_L"]), 0.0);
    assert!(std::fs::read(d.join("active/active_learning.png")).unwrap().starts_with(b"\x89PNG"));
    let _ = std::fs::remove_dir_all(&d);
}

/// The quick-mode table of docs/inverse-design.md (between its `quick-table` markers) is
/// what the quick mode prints: every number of a row within the run-to-run spread of a
/// fresh run (10 % of the value, 0.05 % L at least).
fn doc_quick_table_matches(report: &Value) {
    let doc = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/inverse-design.md"))
        .unwrap();
    let start = doc.find("<!-- quick-table").expect("docs/inverse-design.md has no quick-table marker");
    let end = doc.find("<!-- /quick-table -->").expect("docs/inverse-design.md has no /quick-table marker");
    let f = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    let mut rows = 0;
    for line in doc[start..end].lines().filter(|l| l.starts_with("| ") && !l.starts_with("| target")) {
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        let Some(t) = report["targets"].as_array().unwrap().iter().find(|t| t["name"] == cells[0]) else {
            continue;
        };
        let want = [
            f(&t["verified_pct_L"]),
            f(&t["search_fidelity_pct_L"]),
            f(&t["model_error_exploited_pct_L"]),
            f(&t["closest_training"]["verified_pct_L"]),
            f(&t["closest_training"]["fe_error_pct_L"]),
        ];
        for (cell, w) in cells[1..].iter().zip(want) {
            let got: f64 =
                cell.trim_matches('*').parse().unwrap_or_else(|_| panic!("{line}: {cell:?} is not a number"));
            assert!(
                (got - w).abs() <= (0.1 * w.abs()).max(0.05),
                "docs/inverse-design.md quick table, {}: {got} in the doc, {w} in this run",
                cells[0]
            );
        }
        rows += 1;
    }
    assert_eq!(rows, report["targets"].as_array().unwrap().len(), "one quick-table row per target");
}

/// The leak guard of inverse_design.voxel_invert: a training set that holds a held-out target's true
/// design, or its FE shape under another design, is refused; the clean one passes.
#[test]
fn the_leak_guard_refuses_a_training_set_that_holds_a_held_out_target() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let o = common::python()
        .current_dir(root.join("scripts"))
        .env("JAX_PLATFORMS", "cpu")
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .args([
            "-c",
            r#"
import numpy as np
from inverse_design import voxel_invert as vi
rng = np.random.default_rng(0)
x = rng.integers(0, 3, (20, 2, 2, 8)).astype(np.int32)
y = rng.normal(size=(20, 2, 17, 2))
true_x, true_y = rng.integers(0, 3, (2, 2, 8)).astype(np.int32), rng.normal(size=(2, 17, 2))
t = [{"kind": "reachable", "temps": [0, 1], "curves": true_y, "true_design": true_x},
     {"kind": "drawn", "temps": [1], "curves": true_y[1:]}]
assert vi.training_leaks(x, y, t) == {"rows": 20, "true_designs": 0, "target_shapes": 0}
xd = x.copy(); xd[3] = true_x
assert vi.training_leaks(xd, y, t)["true_designs"] == 1
yd = y.copy(); yd[5] = true_y
assert vi.training_leaks(x, yd, t)["target_shapes"] == 1
log = []
vi.check_no_leak("clean", x, y, t, log)
try:
    vi.check_no_leak("leaky", xd, yd, t, log)
    raise AssertionError("a leak passed")
except SystemExit as e:
    assert "held-out targets" in str(e), e
assert [r["stage"] for r in log] == ["clean", "leaky"]
print("ok")
"#,
        ])
        .output()
        .expect("MORPHGEN_PYTHON must run");
    assert!(
        o.status.success() && String::from_utf8_lossy(&o.stdout).contains("ok"),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}
