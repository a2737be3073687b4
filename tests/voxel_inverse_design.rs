//! The voxel-beam inverse design in its quick mode (scripts/inverse_design/voxel_run.sh
//! --quick, docs/inverse-design.md "Voxel beams"): 320 FE designs of 8 × 2 voxels with two
//! inks, the conv and MLP surrogates (equinox + optax), genetic and softmax-gradient
//! searches verified with the FE model through `table` campaigns, the direct FE search and
//! active learning. Needs MORPHGEN_PYTHON with numpy, pyarrow, jax, equinox and optax
//! (scripts/test sets it); about 3–4 min on 2 cores.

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

    let targets = report["targets"].as_array().unwrap();
    let names: Vec<&str> = targets.iter().map(|t| t["name"].as_str().unwrap()).collect();
    for want in ["held-out 1", "arc", "S-shape", "hook", "hand-drawn", "two-temperature", "loop (unreachable)"] {
        assert!(names.contains(&want), "target {want} missing from {names:?}");
    }
    for t in targets {
        let name = t["name"].as_str().unwrap();
        let v = num(t, &["verified_pct_L"]);
        assert!(v.is_finite() && v > 0.0, "{name}: verified FE error {v}");
        // Its picture (target vs FE midline at each temperature) was written.
        let pic = d.join("invert").join(t["picture"].as_str().unwrap());
        assert!(std::fs::read(&pic).unwrap().starts_with(b"\x89PNG"), "{}", pic.display());
        if t["kind"] == "reachable" {
            // The verified FE error of the proposed design beats the closest training design
            // (its FE shape from the dataset): the search adds what a lookup cannot.
            let near = num(t, &["closest_training", "fe_error_pct_L"]);
            assert!(v < near, "{name}: verified {v} % L vs closest training design {near} % L");
            // The table campaign is faithful: the true design re-simulated gives the
            // dataset's shape.
            let repro = num(t, &["true_design_resimulated_pct_L"]);
            assert!(repro < 1e-9, "{name}: true design re-simulated with error {repro} % L");
        }
    }

    // The direct FE search ran on its budget and reports its ratios.
    let direct = &report["direct"];
    assert!(num(direct, &["direct", "fe_evals"]) >= 16.0);
    assert!(num(direct, &["ratios", "error_direct_over_surrogate"]).is_finite());
    assert!(num(direct, &["ratios", "seconds_direct_over_surrogate"]) > 0.0);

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
