//! Newton–Raphson with a line search on the energy slope.
//!
//! Along the Newton direction du, a step length α is accepted once the slope
//! g(α) = du·R(u + α du), the directional derivative of the energy of a hyperelastic body,
//! has come down to at most half of |g(0)|; otherwise α shrinks by a secant towards g = 0
//! (kept inside [0.1 α, 0.9 α]), or is halved. Where du is no descent direction
//! (g(0) ≥ 0: an indefinite tangent) the test is instead a sufficient decrease of ‖R‖.
//! A trial whose assembly fails (an inverted or inadmissible element) halves α; when no
//! trial is accepted, the one with the smallest ‖R‖ is taken.

use crate::fe::solid::{AssemblyError, Solid};

#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct NewtonSettings {
    /// Converged when ‖R‖ ≤ rel_tol · max(force scale, G_max t h_min).
    pub rel_tol: f64,
    pub max_iterations: usize,
    /// Step-length reductions tried per iteration after the full step; when none passes
    /// the line-search test, the trial with the smallest residual is taken (a step fails
    /// only when no trial could be assembled).
    pub max_backtracks: usize,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        Self { rel_tol: 1e-9, max_iterations: 25, max_backtracks: 10 }
    }
}

#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct NewtonStats {
    pub iterations: usize,
    pub residual: f64,
    pub tolerance: f64,
    /// Largest relative residual of the linear solves, ‖K du + R‖∞/‖R‖∞.
    pub linear_residual: f64,
}

/// Why a load/temperature step failed; the stepping driver cuts back on any of these.
#[derive(Clone, Debug, PartialEq)]
pub enum StepFailure {
    Inverted {
        element: usize,
    },
    Inadmissible {
        element: usize,
        reason: String,
    },
    NonFinite,
    Diverged {
        residual: f64,
        tolerance: f64,
    },
    Linear(String),
    /// A linear solve whose relative residual stayed above 1e-6.
    Inaccurate {
        residual: f64,
    },
}

impl StepFailure {
    /// The class of a solve that ends on this failure after the last cut-back.
    pub fn class(&self) -> crate::fe::stepping::ReasonClass {
        use crate::fe::stepping::ReasonClass;
        match self {
            StepFailure::Inaccurate { .. } => ReasonClass::LinearSolverInaccurate,
            // Assembly reports a law's inadmissible state only for chain locking.
            StepFailure::Inadmissible { .. } => ReasonClass::ChainLocking,
            _ => ReasonClass::MinStep,
        }
    }
}

impl std::fmt::Display for StepFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StepFailure::Inverted { element } => write!(f, "inverted element {element} (det F ≤ 0)"),
            StepFailure::Inadmissible { element, reason } => write!(f, "element {element}: {reason}"),
            StepFailure::NonFinite => write!(f, "non-finite residual"),
            StepFailure::Diverged { residual, tolerance } => {
                write!(f, "Newton did not converge (residual {residual:.3e} > tolerance {tolerance:.3e})")
            }
            StepFailure::Linear(s) => write!(f, "linear solver: {s}"),
            StepFailure::Inaccurate { residual } => {
                write!(f, "linear solver: inaccurate solve (relative residual {residual:.2e})")
            }
        }
    }
}

impl From<AssemblyError> for StepFailure {
    fn from(e: AssemblyError) -> Self {
        match e {
            AssemblyError::Inverted { element } => StepFailure::Inverted { element },
            AssemblyError::Inadmissible { element, reason } => StepFailure::Inadmissible { element, reason },
            AssemblyError::NonFinite => StepFailure::NonFinite,
        }
    }
}

/// Solves R(u) = 0 from the current `solid.u`; on failure `solid.u` is unspecified and
/// the caller restores it.
///
/// `predictor_tangent`, when given, is used instead of the current tangent in the first
/// iteration. The stepping driver passes the tangent of the last converged state: right
/// after a temperature change the undeformed state carries an unequilibrated
/// prestress (compressive in layers that want to expand), and its geometric stiffness
/// can make the current tangent nearly singular (a spurious buckling mode), sending the
/// first Newton step far away. The converged state's tangent has no such prestress.
pub fn solve(
    solid: &mut Solid,
    settings: &NewtonSettings,
    predictor_tangent: Option<&[f64]>,
) -> Result<NewtonStats, StepFailure> {
    let n = solid.dofs.n_eq;
    let floor = solid.max_modulus() * solid.thickness * solid.mesh.min_cell_size();
    let mut u0 = solid.u.clone();
    let mut du = vec![0.0; n];
    let mut work = vec![0.0; n];
    let mut rhs = vec![0.0; n];
    let mut correction = vec![0.0; n];
    let mut trial = solid.u.clone();
    let b = solid.mesh.bounds();
    let size = (b[1] - b[0]).max(b[3] - b[2]);
    let mut last_step = f64::INFINITY;
    let debug = std::env::var_os("MORPHGEN_DEBUG_NEWTON").is_some();
    let mut stats = NewtonStats::default();
    let mut norms = solid.assemble(&u0, true)?;
    for it in 0..=settings.max_iterations {
        let tol = settings.rel_tol * norms.force_scale.max(floor);
        stats.iterations = it;
        stats.residual = norms.residual;
        stats.tolerance = tol;
        if debug {
            eprintln!(
                "newton it {it}: residual {:.3e} tol {:.3e} scale {:.3e}",
                norms.residual, tol, norms.force_scale
            );
        }
        // Round-off stagnation: the last correction was at the level of machine
        // precision against the body size while the residual sits just above tolerance.
        if norms.residual <= tol || (it > 0 && last_step <= 1e-14 * size && norms.residual <= 1e3 * tol) {
            return Ok(stats);
        }
        if it == settings.max_iterations {
            break;
        }
        for i in 0..n {
            rhs[i] = -solid.r[i];
        }
        let k = match predictor_tangent {
            Some(k) if it == 0 => k,
            _ => &solid.k_values[..],
        };
        solid.lu.factor(&solid.pattern, k).map_err(StepFailure::Linear)?;
        let lr = solid
            .lu
            .solve_refined(&solid.pattern, k, &rhs, &mut du, &mut work, &mut correction)
            .map_err(StepFailure::Linear)?;
        stats.linear_residual = stats.linear_residual.max(lr);
        if lr > 1e-6 {
            return Err(StepFailure::Inaccurate { residual: lr });
        }
        // Line search on the slope g(α) = du·R(u + α du) (Crisfield): for a hyperelastic
        // body this is the directional derivative of the energy, so it looks for the
        // energy minimum along du. A residual-norm test would reject good full steps
        // when a stiff part rotates: the rotation's second-order stretch raises ‖R‖
        // although the step is right and the next iteration removes it.
        let g0: f64 = du.iter().zip(&solid.r).map(|(d, r)| d * r).sum();
        let r0 = norms.residual;
        let mut alpha = 1.0;
        let mut accepted = None;
        let mut best: Option<(f64, f64)> = None;
        let mut last_err = None;
        // The full step is accepted in most iterations: its trial assembles the tangent
        // too, which the next iteration then reuses instead of assembling the same state
        // again (about a third less assembly per iteration; bit-identical results).
        let mut full_step_norms = None;
        for trial_no in 0..=settings.max_backtracks {
            solid.u.copy_from_slice(&u0);
            solid.dofs.scatter_add(&du, &mut solid.u, alpha);
            std::mem::swap(&mut solid.u, &mut trial);
            let res = solid.assemble(&trial, trial_no == 0);
            std::mem::swap(&mut solid.u, &mut trial);
            match res {
                Ok(nr) => {
                    if trial_no == 0 {
                        full_step_norms = Some(nr);
                    }
                    let g: f64 = du.iter().zip(&solid.r).map(|(d, r)| d * r).sum();
                    if debug {
                        eprintln!("  alpha {alpha:.4}: residual {:.3e}, slope {g:.3e} (g0 {g0:.3e})", nr.residual);
                    }
                    if best.is_none_or(|(_, r)| nr.residual < r) {
                        best = Some((alpha, nr.residual));
                    }
                    let descent = g0 < 0.0;
                    if (descent && g <= 0.5 * g0.abs()) || (!descent && nr.residual <= (1.0 - 1e-4 * alpha) * r0) {
                        accepted = Some(alpha);
                        break;
                    }
                    // Secant towards g = 0 on [0, α], kept inside [0.1 α, 0.9 α].
                    alpha = if descent && g > 0.0 {
                        (alpha * g0 / (g0 - g)).clamp(0.1 * alpha, 0.9 * alpha)
                    } else {
                        0.5 * alpha
                    };
                }
                Err(e) => {
                    if debug {
                        eprintln!("  alpha {alpha:.4}: {e:?}");
                    }
                    last_err = Some(e);
                    alpha *= 0.5;
                }
            }
        }
        let alpha = match (accepted, best) {
            (Some(a), _) => a,
            (None, Some((a, _))) => a,
            (None, None) => return Err(last_err.map_or(StepFailure::NonFinite, StepFailure::from)),
        };
        last_step = alpha * du.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        solid.u.copy_from_slice(&u0);
        solid.dofs.scatter_add(&du, &mut solid.u, alpha);
        u0.copy_from_slice(&solid.u);
        norms = match (accepted, full_step_norms) {
            // The last assembly was the accepted full step's, tangent included.
            (Some(a), Some(nr)) if a == 1.0 && alpha == 1.0 => nr,
            _ => solid.assemble(&u0, true)?,
        };
    }
    Err(StepFailure::Diverged { residual: stats.residual, tolerance: stats.tolerance })
}
