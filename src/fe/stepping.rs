//! Adaptive stepping in a scalar pseudo-time (time, temperature or load factor) with
//! cut-back on divergence or an inverted element, stopping exactly at output points.

use crate::fe::newton::{self, NewtonSettings};
use crate::fe::solid::Solid;

#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct StepControl {
    pub initial: f64,
    pub min: f64,
    pub max: f64,
    /// Growth factor after an easy step (≤ `easy_iterations` Newton iterations).
    pub grow: f64,
    pub easy_iterations: usize,
    /// Reduction factor after a failed step.
    pub cut: f64,
    /// Degree of the polynomial through the last converged states that predicts the
    /// next one (1: the secant; at most [`MAX_PREDICTOR_ORDER`]).
    pub predictor_order: usize,
    /// How messages state `min` when the key that sets it has another unit than the
    /// pseudo-time (a step given in kelvin of T_B but marched in seconds): the key, its
    /// value and its unit.
    #[serde(skip)]
    pub min_key: Option<(&'static str, f64, &'static str)>,
}

impl StepControl {
    pub fn new(initial: f64, min: f64, max: f64) -> Self {
        Self { initial, min, max, grow: 1.5, easy_iterations: 5, cut: 0.25, predictor_order: 3, min_key: None }
    }

    /// The minimum step as its key states it (e.g. "1e-4 K (solver.min_step)").
    pub fn min_text(&self) -> String {
        match self.min_key {
            Some((key, v, unit)) => format!("{v:e} {unit} ({key})"),
            None => format!("{:.3e}", self.min),
        }
    }
}

/// Highest predictor degree: beyond cubic the extrapolation of unevenly spaced states
/// (after a cut-back) starts to amplify their Newton-tolerance noise.
pub const MAX_PREDICTOR_ORDER: usize = 3;

/// Converged states (s, u), oldest first, the newest last: what the predictor
/// extrapolates. Holds at most `predictor_order + 1` states.
pub struct History {
    states: std::collections::VecDeque<(f64, Vec<f64>)>,
    order: usize,
}

impl History {
    pub fn new(order: usize) -> Self {
        let order = order.clamp(1, MAX_PREDICTOR_ORDER);
        Self { states: std::collections::VecDeque::with_capacity(order + 1), order }
    }

    pub fn push(&mut self, s: f64, u: &[f64]) {
        if self.states.len() > self.order {
            // Reuse the oldest state's storage for the new one.
            if let Some((_, mut old)) = self.states.pop_front() {
                old.copy_from_slice(u);
                self.states.push_back((s, old));
                return;
            }
        }
        self.states.push_back((s, u.to_vec()));
    }

    pub fn len(&self) -> usize {
        self.states.len()
    }

    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }

    /// The Lagrange polynomial through the stored states, evaluated at `s` (needs two).
    ///
    /// The secant predictor moves every node along a straight line; a stiff part that
    /// rotates (a hinge's tile, a bending beam's cross-section) is then stretched by the
    /// chord error, O(Δs²), and Newton spends its first iterations undoing that. The
    /// quadratic and cubic predictors follow the arc to O(Δs³) and O(Δs⁴): measured over
    /// the shipped configs, 26–45 % fewer Newton iterations (docs/performance.md).
    pub fn extrapolate(&self, s: f64, out: &mut [f64]) {
        out.iter_mut().for_each(|v| *v = 0.0);
        for (j, (sj, uj)) in self.states.iter().enumerate() {
            let mut l = 1.0;
            for (m, (sm, _)) in self.states.iter().enumerate() {
                if m != j {
                    l *= (s - sm) / (sj - sm);
                }
            }
            for (o, v) in out.iter_mut().zip(uj) {
                *o += l * v;
            }
        }
    }
}

/// What kind of failure a failed solve is: a small fixed set a dataset user can group by
/// (the `reason_class` column), while the reason text beside it carries the numbers of
/// the sample. Set where the failure is made, never read back from the text.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReasonClass {
    /// The adaptive step was cut back below the minimum step.
    MinStep,
    /// A linear solve stayed inaccurate after refinement (relative residual above 1e-6).
    LinearSolverInaccurate,
    /// An Arruda–Boyce network reached its locking stretch.
    ChainLocking,
    /// The mechanics failed with the load carried by uncured (ersatz) material.
    UncuredLoadPoint,
    /// The cure kinetics could not be integrated (an integrator's step or stability limit).
    CureUnresolved,
    /// The beam model found no equilibrium of a cross-section.
    BeamEquilibrium,
    /// The sample ran over its step or wall-time budget.
    BudgetExceeded,
    /// The sample's parameters cannot be simulated (checked before any solve).
    InvalidSample,
    /// The scene finished but an output is NaN or infinite.
    NonFiniteOutput,
    Other,
}

impl ReasonClass {
    pub const ALL: [ReasonClass; 10] = [
        ReasonClass::MinStep,
        ReasonClass::LinearSolverInaccurate,
        ReasonClass::ChainLocking,
        ReasonClass::UncuredLoadPoint,
        ReasonClass::CureUnresolved,
        ReasonClass::BeamEquilibrium,
        ReasonClass::BudgetExceeded,
        ReasonClass::InvalidSample,
        ReasonClass::NonFiniteOutput,
        ReasonClass::Other,
    ];

    pub fn as_str(&self) -> &'static str {
        match self {
            ReasonClass::MinStep => "min_step",
            ReasonClass::LinearSolverInaccurate => "linear_solver_inaccurate",
            ReasonClass::ChainLocking => "chain_locking",
            ReasonClass::UncuredLoadPoint => "uncured_load_point",
            ReasonClass::CureUnresolved => "cure_unresolved",
            ReasonClass::BeamEquilibrium => "beam_equilibrium",
            ReasonClass::BudgetExceeded => "budget_exceeded",
            ReasonClass::InvalidSample => "invalid_sample",
            ReasonClass::NonFiniteOutput => "non_finite_output",
            ReasonClass::Other => "other",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    Ok,
    Failed(ReasonClass, String),
}

impl Status {
    pub fn reason(&self) -> Option<&str> {
        match self {
            Status::Ok => None,
            Status::Failed(_, r) => Some(r),
        }
    }
}

// As {"status": "ok"} or {"status": "failed", "reason": …, "reason_class": …}, flattened
// into a report.
impl serde::Serialize for Status {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(None)?;
        match self {
            Status::Ok => m.serialize_entry("status", "ok")?,
            Status::Failed(class, reason) => {
                m.serialize_entry("status", "failed")?;
                m.serialize_entry("reason", reason)?;
                m.serialize_entry("reason_class", class.as_str())?;
            }
        }
        m.end()
    }
}

/// Per-solve report.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SolveReport {
    #[serde(flatten)]
    pub status: Status,
    pub steps: usize,
    pub cutbacks: usize,
    pub newton_iterations: usize,
    pub max_iterations_per_step: usize,
    pub final_residual: f64,
    pub final_tolerance: f64,
    pub max_linear_residual: f64,
    /// Pseudo-time reached (the last converged state).
    pub reached: f64,
}

impl SolveReport {
    pub fn new(s0: f64) -> Self {
        Self {
            status: Status::Ok,
            steps: 0,
            cutbacks: 0,
            newton_iterations: 0,
            max_iterations_per_step: 0,
            final_residual: 0.0,
            final_tolerance: 0.0,
            max_linear_residual: 0.0,
            reached: s0,
        }
    }
    pub fn ok(&self) -> bool {
        self.status == Status::Ok
    }
}

/// Marches from `s0` through the increasing `stops`. `set_state(solid, s)` sets the
/// laws/loads for pseudo-time s; `on_stop(solid, i, s)` records output at stop i.
/// On failure the solid is left at the last converged state.
pub fn march(
    solid: &mut Solid,
    s0: f64,
    stops: &[f64],
    control: &StepControl,
    settings: &NewtonSettings,
    set_state: &mut dyn FnMut(&mut Solid, f64),
    on_stop: &mut dyn FnMut(&Solid, usize, f64),
) -> SolveReport {
    let mut report = SolveReport::new(s0);
    let mut s = s0;
    let mut ds = control.initial;
    let mut saved = solid.u.clone();
    let mut history = History::new(control.predictor_order);
    history.push(s0, &solid.u);
    // Equilibrium at the start state (non-trivial when loads or contact act at s0).
    set_state(solid, s0);
    for (i, &target) in stops.iter().enumerate() {
        while s < target {
            let s_new = if target - s <= ds * 1.0001 { target } else { s + ds };
            saved.copy_from_slice(&solid.u);
            // Predictor. With history: extrapolate the converged states, so a smoothly
            // rotating stiff part (a tile) starts near its new position and Newton only
            // corrects it; a linearised rotation of a stiff part stretches it and
            // forces tiny line-search steps. Without history: one step with the
            // tangent of the converged state (see newton::solve).
            let mut predictor = None;
            if history.len() >= 2 {
                history.extrapolate(s_new, &mut solid.u);
            } else {
                let u_now = solid.u.clone();
                if solid.assemble(&u_now, true).is_ok() {
                    predictor = Some(solid.k_values.clone());
                }
            }
            set_state(solid, s_new);
            if history.len() >= 2 {
                let u_pred = solid.u.clone();
                if solid.assemble(&u_pred, false).is_err() {
                    solid.u.copy_from_slice(&saved);
                }
            }
            if let Err(why) = crate::budget::step(1) {
                solid.u.copy_from_slice(&saved);
                set_state(solid, s);
                report.status = Status::Failed(ReasonClass::BudgetExceeded, format!("at {s:.6}: {why}"));
                return report;
            }
            match newton::solve(solid, settings, predictor.as_deref()) {
                Ok(st) => {
                    report.steps += 1;
                    report.newton_iterations += st.iterations;
                    report.max_iterations_per_step = report.max_iterations_per_step.max(st.iterations);
                    report.final_residual = st.residual;
                    report.final_tolerance = st.tolerance;
                    report.max_linear_residual = report.max_linear_residual.max(st.linear_residual);
                    s = s_new;
                    history.push(s, &solid.u);
                    report.reached = s;
                    if st.iterations <= control.easy_iterations {
                        ds = (ds * control.grow).min(control.max);
                    }
                }
                Err(fail) => {
                    solid.u.copy_from_slice(&saved);
                    report.cutbacks += 1;
                    ds *= control.cut;
                    if ds < control.min {
                        set_state(solid, s);
                        report.status = Status::Failed(
                            fail.class(),
                            format!(
                                "step from {s:.6} to {s_new:.6} failed after cut-back to the minimum step {}: {fail}",
                                control.min_text()
                            ),
                        );
                        return report;
                    }
                }
            }
        }
        on_stop(solid, i, s);
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The predictor of degree p reproduces a path polynomial of degree p in s exactly,
    /// on unevenly spaced states (as after a cut-back), and keeps only p + 1 states.
    #[test]
    fn predictor_is_exact_for_paths_of_its_degree() {
        let path = |s: f64, p: usize| -> Vec<f64> {
            (0..3).map(|i| (1..=p).map(|k| (s * (i + 1) as f64).powi(k as i32)).sum()).collect()
        };
        for p in 1..=MAX_PREDICTOR_ORDER {
            let mut h = History::new(p);
            for s in [0.0, 0.5, 0.625, 1.4, 2.0, 2.3] {
                h.push(s, &path(s, p));
            }
            assert_eq!(h.len(), p + 1);
            let mut out = vec![0.0; 3];
            h.extrapolate(2.9, &mut out);
            for (o, e) in out.iter().zip(path(2.9, p)) {
                assert!((o - e).abs() < 1e-9 * e.abs().max(1.0), "degree {p}: {o} vs {e}");
            }
            // One degree more is not reproduced (the test can fail).
            let mut h = History::new(p);
            for s in [0.5, 1.0, 1.5, 2.0] {
                h.push(s, &path(s, p + 1));
            }
            h.extrapolate(2.9, &mut out);
            assert!((out[0] - path(2.9, p + 1)[0]).abs() > 1e-3, "degree {p}");
        }
    }

    /// The class names are the column's stable vocabulary: distinct, snake_case, and a
    /// failed status serialises with its class beside its reason.
    #[test]
    fn reason_classes_are_distinct_and_serialised() {
        let names: std::collections::BTreeSet<&str> = ReasonClass::ALL.iter().map(|c| c.as_str()).collect();
        assert_eq!(names.len(), ReasonClass::ALL.len());
        assert!(names.iter().all(|n| n.chars().all(|c| c.is_ascii_lowercase() || c == '_')), "{names:?}");
        let failed = Status::Failed(ReasonClass::LinearSolverInaccurate, "x".into());
        assert_eq!(
            serde_json::to_value(&failed).unwrap(),
            serde_json::json!({"status": "failed", "reason": "x", "reason_class": "linear_solver_inaccurate"})
        );
        assert_eq!(serde_json::to_value(Status::Ok).unwrap(), serde_json::json!({"status": "ok"}));
        let inaccurate = crate::fe::newton::StepFailure::Inaccurate { residual: 2e-3 };
        assert_eq!(inaccurate.class(), ReasonClass::LinearSolverInaccurate);
        assert_eq!(inaccurate.to_string(), "linear solver: inaccurate solve (relative residual 2.00e-3)");
    }
}
