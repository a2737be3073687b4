//! Newton–Raphson with a backtracking line search on the residual norm.

use crate::solid::{AssemblyError, Solid};

#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct NewtonSettings {
    /// Converged when ‖R‖ ≤ rel_tol · max(force scale, G_max t h_min).
    pub rel_tol: f64,
    pub max_iterations: usize,
    /// Step halvings tried before a Newton step is rejected.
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
    Inverted { element: usize },
    NonFinite,
    Diverged { residual: f64, tolerance: f64 },
    Linear(String),
}

impl std::fmt::Display for StepFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StepFailure::Inverted { element } => write!(f, "inverted element {element} (det F ≤ 0)"),
            StepFailure::NonFinite => write!(f, "non-finite residual"),
            StepFailure::Diverged { residual, tolerance } => {
                write!(f, "Newton did not converge (residual {residual:.3e} > tolerance {tolerance:.3e})")
            }
            StepFailure::Linear(s) => write!(f, "linear solver: {s}"),
        }
    }
}

impl From<AssemblyError> for StepFailure {
    fn from(e: AssemblyError) -> Self {
        match e {
            AssemblyError::Inverted { element } => StepFailure::Inverted { element },
            AssemblyError::NonFinite => StepFailure::NonFinite,
        }
    }
}

/// Solves R(u) = 0 from the current `solid.u`; on failure `solid.u` is unspecified and
/// the caller restores it.
pub fn solve(solid: &mut Solid, settings: &NewtonSettings) -> Result<NewtonStats, StepFailure> {
    let n = solid.dofs.n_eq;
    let floor = solid.max_modulus() * solid.thickness * solid.mesh.min_cell_size();
    let mut u0 = solid.u.clone();
    let mut du = vec![0.0; n];
    let mut work = vec![0.0; n];
    let mut rhs = vec![0.0; n];
    let mut stats = NewtonStats::default();
    let mut norms = solid.assemble(&u0, true)?;
    for it in 0..=settings.max_iterations {
        let tol = settings.rel_tol * norms.force_scale.max(floor);
        stats.iterations = it;
        stats.residual = norms.residual;
        stats.tolerance = tol;
        if norms.residual <= tol {
            return Ok(stats);
        }
        if it == settings.max_iterations {
            break;
        }
        for i in 0..n {
            rhs[i] = -solid.r[i];
        }
        du.copy_from_slice(&rhs);
        solid.lu.factor(&solid.k_values).map_err(StepFailure::Linear)?;
        solid.lu.solve(&mut du).map_err(StepFailure::Linear)?;
        let lr = crate::solver::linear::relative_residual(&solid.pattern, &solid.k_values, &du, &rhs, &mut work);
        stats.linear_residual = stats.linear_residual.max(lr);
        if lr > 1e-6 {
            return Err(StepFailure::Linear(format!("inaccurate solve (relative residual {lr:.2e})")));
        }
        // Backtracking: accept the first α with sufficient decrease; keep the best valid
        // trial otherwise, so a step near round-off level still makes progress.
        let r0 = norms.residual;
        let mut alpha = 1.0;
        let mut best: Option<(f64, f64)> = None;
        let mut accepted = None;
        let mut last_err = None;
        for _ in 0..=settings.max_backtracks {
            solid.u.copy_from_slice(&u0);
            solid.dofs.scatter_add(&du, &mut solid.u, alpha);
            let trial_u = solid.u.clone();
            match solid.assemble(&trial_u, false) {
                Ok(nr) => {
                    if nr.residual <= (1.0 - 1e-4 * alpha) * r0 {
                        accepted = Some(alpha);
                        break;
                    }
                    if best.is_none_or(|(_, r)| nr.residual < r) {
                        best = Some((alpha, nr.residual));
                    }
                }
                Err(e) => last_err = Some(e),
            }
            alpha *= 0.5;
        }
        let alpha = match (accepted, best) {
            (Some(a), _) => a,
            (None, Some((a, _))) => a,
            (None, None) => return Err(last_err.map_or(StepFailure::NonFinite, StepFailure::from)),
        };
        solid.u.copy_from_slice(&u0);
        solid.dofs.scatter_add(&du, &mut solid.u, alpha);
        u0.copy_from_slice(&solid.u);
        norms = solid.assemble(&u0, true)?;
    }
    Err(StepFailure::Diverged { residual: stats.residual, tolerance: stats.tolerance })
}
