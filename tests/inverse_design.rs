//! The inverse-design example end to end in its quick mode (scripts/inverse_design/,
//! docs/inverse-design.md): generate 64 hinge simulations, train the JAX surrogate, invert
//! one held-out curve through it and verify the proposed design with `morphgen run`.
//! Needs MORPHGEN_PYTHON with numpy, pyarrow and jax (scripts/test sets it); about 20–30 s.

mod common;

use common::num;
use serde_json::Value;

#[test]
fn quick_inverse_design_meets_a_held_out_curve_in_forward_simulation() {
    let d = common::run_quick_example("run_all.sh", "inverse");
    let report: Value = serde_json::from_str(&std::fs::read_to_string(d.join("report.json")).unwrap()).unwrap();

    // Held-out error of the surrogate: finite and well below predicting the train-mean
    // curve for every test design (the no-model baseline; ~33° here, the model ~6°).
    let held_out = num(&report, &["held_out_rmse_deg"]);
    let mean_base = num(&report, &["surrogate", "baseline_mean_curve_test_rmse_deg"]);
    assert!(held_out.is_finite() && held_out > 0.0, "held-out RMSE {held_out}");
    assert!(held_out < 0.5 * mean_base, "held-out RMSE {held_out}° vs mean-curve baseline {mean_base}°");

    let targets = report["inversion"]["targets"].as_array().unwrap();
    assert_eq!(targets.len(), 1);
    let t = &targets[0];
    assert_eq!(t["kind"], "held-out");
    let p = &t["proposed"];
    assert_eq!(p["sim_status"], "ok");
    // The written config path is faithful: the true design of the held-out row,
    // re-simulated through it, reproduces the dataset curve.
    let repro = num(t, &["true_design_resimulated_rmse_deg"]);
    assert!(repro < 1e-3, "true design re-simulated with RMSE {repro}°");
    // The verified forward error of the proposed design. Bounds: a quarter of the error of
    // the train-mean curve for this target (the no-design answer; measured ~1° vs ~35°),
    // and below the best of the 54 simulated train rows (a pure dataset lookup, ~5.5°):
    // the inversion must add something a lookup of the training data does not.
    let sim = num(p, &["simulated_rmse_deg"]);
    let mean_t = num(t, &["baseline_mean_curve_rmse_deg"]);
    let lookup = num(t, &["baseline_best_train_row", "rmse_deg"]);
    assert!(sim.is_finite(), "simulated RMSE {sim}");
    assert!(sim < 0.25 * mean_t, "verified forward RMSE {sim}° vs mean-curve baseline {mean_t}°");
    assert!(sim < lookup, "verified forward RMSE {sim}° vs best train row {lookup}°");
    // The simulation behind it exists and is the one reported.
    assert!(d.join("invert").join(p["sim_dir"].as_str().unwrap()).join("rotation.csv").is_file());
    let _ = std::fs::remove_dir_all(&d);
}
