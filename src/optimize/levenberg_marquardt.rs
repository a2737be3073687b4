//! Levenberg–Marquardt with Marquardt's diagonal scaling for a least-squares problem in
//! three parameters inside a box: the problem supplies residuals and their Jacobian at a
//! point; the solver damps J^T J + μ diag(J^T J), takes the Cholesky step, keeps it when the
//! sum of squares falls, and stops on the stationarity measure, a stall or the iteration
//! limit ([`Stop`]).

use nalgebra::{Matrix3, Vector3};

use super::Stop;

/// Residuals r, their Jacobian (rows ∂r_i/∂x), the sum of squares and a stationarity
/// measure (0 at an optimum, e.g. MINPACK's gradient cosine) at one point.
pub struct Residuals {
    pub r: Vec<f64>,
    pub jx: Vec<[f64; 3]>,
    pub sse: f64,
    pub gcos: f64,
}

#[derive(Clone, Copy, Debug)]
pub struct Settings {
    pub max_iterations: usize,
    /// Stop once the stationarity measure is below this.
    pub gradient_tolerance: f64,
}

/// From `x0`, within `bounds` (each step is clamped to them); `eval` returns `None` where
/// the problem cannot be evaluated (such a step is refused). `None` when `x0` itself
/// cannot be evaluated.
pub fn minimise(
    x0: [f64; 3],
    bounds: ([f64; 3], [f64; 3]),
    set: &Settings,
    eval: &dyn Fn(&[f64; 3]) -> Option<Residuals>,
) -> Option<([f64; 3], Stop)> {
    let mut x = x0;
    let mut cur = eval(&x)?;
    let mut mu = 1e-3;
    for _ in 0..set.max_iterations {
        if cur.gcos < set.gradient_tolerance {
            return Some((x, Stop::Gradient));
        }
        let mut a = Matrix3::<f64>::zeros();
        let mut g = Vector3::<f64>::zeros();
        for (j, &r) in cur.jx.iter().zip(&cur.r) {
            for p in 0..3 {
                g[p] += j[p] * r;
                for q in 0..3 {
                    a[(p, q)] += j[p] * j[q];
                }
            }
        }
        let mut accepted = false;
        while mu < 1e16 {
            let mut m = a;
            for k in 0..3 {
                m[(k, k)] += mu * a[(k, k)].max(1e-300);
            }
            let Some(chol) = m.cholesky() else {
                mu *= 10.0;
                continue;
            };
            let step = chol.solve(&(-g));
            let xn: [f64; 3] = std::array::from_fn(|k| (x[k] + step[k]).clamp(bounds.0[k], bounds.1[k]));
            if let Some(next) = eval(&xn) {
                // Near the optimum the decrease of S drops below its rounding noise before the
                // gradient is small, so a step that does not raise S beyond that noise is also
                // taken when it clearly improves stationarity.
                let noise = 1e-13 * cur.sse;
                if next.sse < cur.sse || (next.sse <= cur.sse + noise && next.gcos < 0.5 * cur.gcos) {
                    x = xn;
                    cur = next;
                    mu = (mu / 3.0).max(1e-12);
                    accepted = true;
                    break;
                }
            }
            mu *= 4.0;
        }
        if !accepted {
            return Some((x, Stop::Stalled));
        }
    }
    let stop = if cur.gcos < set.gradient_tolerance { Stop::Gradient } else { Stop::MaxIterations };
    Some((x, stop))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A linear least-squares problem (residuals A x − b) is solved to round-off, and the
    /// stop says why: its exact solution is (1, −2, 0.5).
    #[test]
    fn linear_least_squares_to_round_off() {
        let a = [[1.0, 0.0, 2.0], [0.0, 3.0, 1.0], [1.0, 1.0, 0.0], [2.0, -1.0, 1.0]];
        let xs = [1.0, -2.0, 0.5];
        let b: Vec<f64> = a.iter().map(|r| r[0] * xs[0] + r[1] * xs[1] + r[2] * xs[2]).collect();
        let eval = |x: &[f64; 3]| {
            let r: Vec<f64> =
                a.iter().zip(&b).map(|(row, bi)| row[0] * x[0] + row[1] * x[1] + row[2] * x[2] - bi).collect();
            let sse = r.iter().map(|v| v * v).sum();
            let rn = (r.iter().map(|v| v * v).sum::<f64>()).sqrt();
            let gcos = (0..3)
                .map(|k| {
                    let jr: f64 = a.iter().zip(&r).map(|(row, v)| row[k] * v).sum();
                    let jn = a.iter().map(|row| row[k] * row[k]).sum::<f64>().sqrt();
                    if rn == 0.0 { 0.0 } else { jr.abs() / (jn * rn) }
                })
                .fold(0.0, f64::max);
            Some(Residuals { r, jx: a.to_vec(), sse, gcos })
        };
        let set = Settings { max_iterations: 200, gradient_tolerance: 1e-12 };
        let (x, stop) = minimise([0.0; 3], ([-10.0; 3], [10.0; 3]), &set, &eval).unwrap();
        for k in 0..3 {
            assert!((x[k] - xs[k]).abs() < 1e-9, "{x:?} ({stop:?})");
        }
        assert!(matches!(stop, Stop::Gradient | Stop::Stalled), "{stop:?}");
        // A start it cannot evaluate gives no result.
        assert!(minimise([0.0; 3], ([-10.0; 3], [10.0; 3]), &set, &|_| None).is_none());
    }
}
