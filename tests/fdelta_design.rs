//! Target F–δ design in its quick mode (scripts/inverse_design/fdelta_run.sh --quick,
//! docs/photopolymerization.md): 64 layered-cure cantilevers, the equinox/optax surrogate
//! of the deflection array, three prescribed curves and the energy-optimal program, each
//! proposal verified by `morphgen run`. Needs MORPHGEN_PYTHON with numpy, pyarrow, jax,
//! equinox and optax (scripts/test sets it); about a minute on 2 cores.

mod common;

use serde_json::Value;
use std::path::Path;
use std::process::Command;

fn num(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("no number `{key}` in {v}"))
}

#[test]
fn quick_fdelta_design_meets_its_targets_in_forward_simulation() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let d = std::env::temp_dir().join(format!("morphgen-fdelta-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let py = common::python().get_program().to_owned();
    let o = Command::new("bash")
        .arg(root.join("scripts/inverse_design/fdelta_run.sh"))
        .args(["--quick", "--threads", "2", "--out"])
        .arg(&d)
        .arg("--bin")
        .arg(env!("CARGO_BIN_EXE_morphgen"))
        .env("JAX_PLATFORMS", "cpu")
        .env("MORPHGEN_PYTHON", py)
        .output()
        .expect("bash must be installed");
    assert!(
        o.status.success(),
        "fdelta_run.sh --quick failed\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let r: Value = serde_json::from_str(&std::fs::read_to_string(d.join("design/report.json")).unwrap()).unwrap();
    // The surrogate on held-out programs: well below the mean-curve baseline (measured:
    // quick 1.5 % vs 9.1 %; 256 samples 0.24 % vs 7.1 %).
    let s = &r["surrogate"];
    assert!(num(s, "test_rel_rmse") < 0.3 * num(s, "baseline_mean_curve_test_rel_rmse"), "{s}");
    let targets = r["targets"].as_array().unwrap();
    assert_eq!(targets.len(), 3);
    for t in targets {
        assert_eq!(t["sim_status"], "ok", "{t}");
        let (sim, pred) = (num(t, "simulated_rel_rmse"), num(t, "surrogate_rel_rmse"));
        // The verified curve error is what the surrogate promised (it predicts the
        // proposal's simulation to within 1 %), and no worse than the best train row
        // plus that margin.
        assert!(num(t, "surrogate_vs_simulation_rel_rmse") < 1e-2, "{t}");
        assert!(sim < num(t, "baseline_best_train_row_rel_rmse") + 1e-2, "{t}");
        assert!((sim - pred).abs() < 1e-2, "{t}");
    }
    // The linear target of the train-median stiffness is met within 2.5 % (measured: quick
    // 1.7 %, 256 samples 1.2 %; the family's
    // curves soften by p ≈ 1.017 in δ ∝ F^p, which bounds how linear a curve can be).
    assert!(num(&targets[0], "simulated_rel_rmse") < 2.5e-2, "{}", targets[0]);
    // The energy-optimal program: the stiffness met within 5 % by simulation (measured:
    // quick −2.4 %, 256 samples −0.9 %), with Γ the
    // closed form of the proposed scans.
    let e = &r["energy_optimal"];
    assert_eq!(e["sim_status"], "ok");
    assert!(num(e, "stiffness_rel_error").abs() < 5e-2, "{e}");
    assert!((num(e, "Gamma") / num(e, "Gamma_closed_form") - 1.0).abs() < 1e-9, "{e}");
    let _ = std::fs::remove_dir_all(&d);
}
