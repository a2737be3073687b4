//! Target F–δ design in its quick mode (scripts/inverse_design/fdelta_run.sh --quick,
//! docs/photopolymerization.md): programs of 3-layer parts -> F–δ arrays, the
//! equinox/optax surrogates, a linear and a stiffening cantilever curve, a softening
//! tension curve and the least-Γ program, each proposal verified by `morphgen run`; and
//! photo_optimize's energy-optimal problem through a surrogate against the optimizer.
//! Needs MORPHGEN_PYTHON with numpy, pyarrow, jax, equinox and optax (scripts/test sets
//! it); about 2 minutes on 2 cores.

mod common;

use serde_json::Value;
use std::path::Path;

fn num(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("no number `{key}` in {v}"))
}

fn report(d: &Path, part: &str) -> Value {
    let path = d.join(part).join("design/report.json");
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap()
}

/// Every target of a design report: the proposal simulated, its verified curve error the
/// one the surrogate promised, and no worse than the best train row by more than `slack`.
fn check_targets(r: &Value, expect: usize, slack: f64) -> Vec<Value> {
    let s = &r["surrogate"];
    assert!(num(s, "test_rel_rmse") < 0.3 * num(s, "baseline_mean_curve_test_rel_rmse"), "{s}");
    let targets = r["targets"].as_array().unwrap().clone();
    assert_eq!(targets.len(), expect);
    for t in &targets {
        assert_eq!(t["sim_status"], "ok", "{t}");
        let sim = num(t, "simulated_rel_rmse");
        assert!(num(t, "surrogate_vs_simulation_rel_rmse") < 2e-2, "{t}");
        assert!(sim < num(t, "baseline_best_train_row_rel_rmse") + slack, "{t}");
    }
    targets
}

#[test]
fn quick_fdelta_design_meets_its_targets_in_forward_simulation() {
    let d = common::run_quick_example("fdelta_run.sh", "fdelta");
    // Cantilever: linear and stiffening targets within a few per cent (the family's
    // S-shaped curves leave ~1 % to a pure power law: docs/photopolymerization.md).
    let cant = report(&d, "cantilever");
    let t = check_targets(&cant, 2, 1e-2);
    assert!(num(&t[0], "simulated_rel_rmse") < 3e-2, "{}", t[0]);
    assert!(num(&t[1], "simulated_rel_rmse") < 4e-2, "{}", t[1]);
    // The least-Γ program meets its stiffness in simulation; Γ is the closed form.
    let e = &cant["energy_optimal"];
    assert_eq!(e["sim_status"], "ok");
    assert!(num(e, "stiffness_rel_error").abs() < 5e-2, "{e}");
    assert!((num(e, "Gamma") / num(e, "Gamma_closed_form") - 1.0).abs() < 1e-8, "{e}");
    // Tension: the softening target.
    let ten = report(&d, "tension");
    let t = check_targets(&ten, 1, 1e-2);
    assert!(num(&t[0], "simulated_rel_rmse") < 4e-2, "{}", t[0]);
    // photo_optimize's problem through the surrogate: the verified objective within 5 % of
    // the optimizer's (measured at full size: 0.06 %) from fewer forward runs.
    let en = report(&d, "energy");
    for w in en["weights"].as_array().unwrap() {
        let (s, p) = (&w["surrogate"], &w["photo_optimize"]);
        assert_eq!(s["sim_status"], "ok", "{w}");
        assert!(num(s, "h_simulated") < 1.05 * num(p, "h"), "{w}");
    }
    let c = &en["cost"];
    assert!(num(c, "surrogate_forward_runs") < num(c, "photo_optimize_forward_runs"), "{c}");
    let _ = std::fs::remove_dir_all(&d);
}
