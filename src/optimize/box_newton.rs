//! Projected modified Newton on the unit box [0, 1]² (the process optimisation, thesis Eqs.
//! 5.25–5.27): modified Newton with a line search, projected onto the
//! box. Gradient d and Hessian H̃ are central finite differences of the objective
//! (7 evaluations per iterate, run in parallel; near a face the stencil is shifted inward,
//! so the derivatives there are those one step inside). H̃ is made positive definite by
//! replacing its eigenvalues λ with max(|λ|, 1e-6 max|λ|); the direction is
//! p = −H̃⁻¹ d over the free coordinates (a coordinate on a face whose gradient points out
//! of the box is held). The update is ξ ← P(ξ + γ p) — along p: the printed Eq. 5.27 steps
//! along d, which contradicts the text around it — with γ = 1, ½, ¼, … until the Armijo
//! condition h(new) ≤ h(ξ) + 1e-4 d·(new − ξ) holds (the thesis only asks for a decrease).
//! Without a Newton decrease the steepest-descent direction is tried; without either the
//! search stops ("stalled"). Converged: projected-gradient norm ‖P(ξ − d) − ξ‖ below
//! `Search::tolerance`, or a step shorter than 1e-4.

/// Settings of the projected modified Newton search.
#[derive(Clone, Copy, Debug)]
pub struct Search {
    pub max_iterations: usize,
    /// Finite-difference step in normalised coordinates.
    pub fd_step: f64,
    /// Projected-gradient norm at convergence.
    pub tolerance: f64,
    pub max_halvings: usize,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iterate {
    pub x: [f64; 2],
    pub h: f64,
    /// Projected-gradient norm at x (NaN for the last iterate when the search stopped before
    /// differentiating there: reported as the previous value).
    pub grad_norm: f64,
}

/// How a search ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    Gradient,
    Step,
    Stalled,
    MaxIterations,
}

impl Stop {
    /// The reason as the number the `optima` table stores in its `stop` column (tables
    /// hold numbers only): 0 iteration limit, 1 gradient, 2 step, 3 stalled.
    pub fn table_value(&self) -> f64 {
        match self {
            Stop::Gradient => 1.0,
            Stop::Step => 2.0,
            Stop::Stalled => 3.0,
            Stop::MaxIterations => 0.0,
        }
    }
}

#[derive(Clone, Debug)]
pub struct SearchResult {
    pub path: Vec<Iterate>,
    pub stop: Stop,
}

/// The objective on a batch of design points (`Err` only for inputs that cannot run).
pub type BatchObjective<'a> = dyn Fn(&[[f64; 2]]) -> Result<Vec<f64>, String> + Sync + 'a;

/// The point of the box nearest x.
pub fn clamp01(x: [f64; 2]) -> [f64; 2] {
    [x[0].clamp(0.0, 1.0), x[1].clamp(0.0, 1.0)]
}

/// Finite-difference gradient and Hessian of `h` at x.
///
/// Inside the box: central differences on the 7-point [`stencil`] (shifted inward by up
/// to one step near a face). On a face, the derivative across it is first probed one-sided
/// (one point inward); when it points out of the box that coordinate is held by the
/// search, and only the derivatives along the face are needed, taken on the face itself
/// (central, 2 more points): the optimum of this problem lies on the slow-scan face, and a
/// stencil shifted off it sees a different slope there (Γ ∝ 1/v changes by ~2 across it).
fn derivatives(h: &BatchObjective, x: [f64; 2], s: f64) -> Result<([f64; 2], [[f64; 2]; 2]), String> {
    let on_face = [x[0] <= 0.0 || x[0] >= 1.0, x[1] <= 0.0 || x[1] >= 1.0];
    if on_face[0] || on_face[1] {
        let inward = |i: usize| if x[i] <= 0.0 { 1.0 } else { -1.0 };
        let mut pts = vec![x];
        for i in 0..2 {
            if on_face[i] {
                let mut y = x;
                y[i] += inward(i) * s;
                pts.push(y);
            }
        }
        let f = h(&pts)?;
        let mut g = [0.0; 2];
        let mut k = 1;
        let mut held = [false; 2];
        for i in 0..2 {
            if on_face[i] {
                g[i] = (f[k] - f[0]) / (inward(i) * s);
                held[i] = g[i] * inward(i) > 0.0;
                k += 1;
            }
        }
        if held == on_face {
            let mut hm = [[0.0; 2]; 2];
            for j in (0..2).filter(|&j| !held[j]) {
                let cj = x[j].clamp(s, 1.0 - s);
                let (mut a, mut b, mut c) = (x, x, x);
                a[j] = cj - s;
                b[j] = cj;
                c[j] = cj + s;
                let fj = h(&[a, b, c])?;
                g[j] = (fj[2] - fj[0]) / (2.0 * s);
                hm[j][j] = (fj[2] - 2.0 * fj[1] + fj[0]) / (s * s);
            }
            return Ok((g, hm));
        }
    }
    let f = h(&stencil(x, s))?;
    let g = [(f[1] - f[2]) / (2.0 * s), (f[3] - f[4]) / (2.0 * s)];
    let h11 = (f[1] - 2.0 * f[0] + f[2]) / (s * s);
    let h22 = (f[3] - 2.0 * f[0] + f[4]) / (s * s);
    let h12 = (f[5] + f[6] - f[1] - f[2] - f[3] - f[4] + 2.0 * f[0]) / (2.0 * s * s);
    Ok((g, [[h11, h12], [h12, h22]]))
}

/// p = −H̃⁻¹ d on the free coordinates, H̃ with eigenvalues max(|λ|, 1e-6 max|λ|).
fn newton_direction(g: [f64; 2], hm: [[f64; 2]; 2], free: [bool; 2]) -> [f64; 2] {
    match free {
        [true, true] => {
            let (a, b, d) = (hm[0][0], hm[0][1], hm[1][1]);
            let mean = 0.5 * (a + d);
            let r = (0.25 * (a - d) * (a - d) + b * b).sqrt();
            let (l1, l2) = (mean + r, mean - r);
            // Eigenvector of l1: (b, l1 − a), or the axis when H is diagonal.
            let v1 = if r > 1e-14 * (a.abs() + d.abs() + b.abs()) {
                let (x, y) = if (l1 - a).abs() > (l1 - d).abs() { (b, l1 - a) } else { (l1 - d, b) };
                let n = (x * x + y * y).sqrt();
                [x / n, y / n]
            } else {
                [1.0, 0.0]
            };
            let v2 = [-v1[1], v1[0]];
            let floor = (1e-6 * l1.abs().max(l2.abs())).max(1e-12);
            let (m1, m2) = (l1.abs().max(floor), l2.abs().max(floor));
            let (c1, c2) = ((v1[0] * g[0] + v1[1] * g[1]) / m1, (v2[0] * g[0] + v2[1] * g[1]) / m2);
            [-(c1 * v1[0] + c2 * v2[0]), -(c1 * v1[1] + c2 * v2[1])]
        }
        [true, false] => [-g[0] / hm[0][0].abs().max(1e-12), 0.0],
        [false, true] => [0.0, -g[1] / hm[1][1].abs().max(1e-12)],
        [false, false] => [0.0, 0.0],
    }
}

/// Projected modified Newton with line search from `start` (module docs). `h` evaluates
/// a batch of points; `Err` aborts the search (input errors only).
///
/// When neither direction gives a decrease the finite-difference step is cut by 4 (once)
/// before the search is declared stalled: near the slow-scan face Γ ∝ 1/v
/// changes by a factor ~2 across one stencil, and the coarse derivatives there can point
/// the wrong way.
pub fn minimise(h: &BatchObjective, start: [f64; 2], set: &Search) -> Result<SearchResult, String> {
    let mut x = clamp01(start);
    let mut hx = h(&[x])?[0];
    let mut path: Vec<Iterate> = Vec::new();
    let mut s = set.fd_step;
    let mut refinements = 0;
    let mut k = 0;
    while k < set.max_iterations {
        let (g, hm) = derivatives(h, x, s)?;
        let pg = clamp01([x[0] - g[0], x[1] - g[1]]);
        let pg_norm = ((pg[0] - x[0]).powi(2) + (pg[1] - x[1]).powi(2)).sqrt();
        match path.last_mut() {
            Some(last) if last.x == x => last.grad_norm = pg_norm,
            _ => path.push(Iterate { x, h: hx, grad_norm: pg_norm }),
        }
        if pg_norm < set.tolerance {
            return Ok(SearchResult { path, stop: Stop::Gradient });
        }
        let free = [
            !((x[0] <= 0.0 && g[0] > 0.0) || (x[0] >= 1.0 && g[0] < 0.0)),
            !((x[1] <= 0.0 && g[1] > 0.0) || (x[1] >= 1.0 && g[1] < 0.0)),
        ];
        let mask = |p: [f64; 2]| [if free[0] { p[0] } else { 0.0 }, if free[1] { p[1] } else { 0.0 }];
        let mut p = newton_direction(g, hm, free);
        if g[0] * p[0] + g[1] * p[1] >= 0.0 {
            p = mask([-g[0], -g[1]]);
        }
        let steepest = mask([-g[0], -g[1]]);
        let mut accepted = None;
        'dirs: for dir in [p, steepest] {
            // The box has unit size: a longer step only moves along a face.
            let len = dir[0].abs().max(dir[1].abs());
            let dir = if len > 1.0 { [dir[0] / len, dir[1] / len] } else { dir };
            let trials: Vec<([f64; 2], [f64; 2])> = (0..=set.max_halvings)
                .map(|j| {
                    let gam = 0.5f64.powi(j as i32);
                    let y = clamp01([x[0] + gam * dir[0], x[1] + gam * dir[1]]);
                    (y, [y[0] - x[0], y[1] - x[1]])
                })
                .take_while(|(_, dx)| dx[0].abs().max(dx[1].abs()) >= 1e-12)
                .collect();
            for (y, dx) in trials {
                let hy = h(&[y])?[0];
                if hy <= hx + 1e-4 * (g[0] * dx[0] + g[1] * dx[1]) {
                    accepted = Some((y, hy));
                    break 'dirs;
                }
            }
        }
        let Some((y, hy)) = accepted else {
            if refinements < 1 {
                refinements += 1;
                s *= 0.25;
                continue;
            }
            return Ok(SearchResult { path, stop: Stop::Stalled });
        };
        let step = ((y[0] - x[0]).powi(2) + (y[1] - x[1]).powi(2)).sqrt();
        x = y;
        hx = hy;
        k += 1;
        if step < 1e-4 {
            path.push(Iterate { x, h: hx, grad_norm: pg_norm });
            return Ok(SearchResult { path, stop: Stop::Step });
        }
    }
    let (g, _) = derivatives(h, x, s)?;
    let pg = clamp01([x[0] - g[0], x[1] - g[1]]);
    let pg_norm = ((pg[0] - x[0]).powi(2) + (pg[1] - x[1]).powi(2)).sqrt();
    path.push(Iterate { x, h: hx, grad_norm: pg_norm });
    let stop = if pg_norm < set.tolerance { Stop::Gradient } else { Stop::MaxIterations };
    Ok(SearchResult { path, stop })
}

/// The 7-point stencil [`derivatives`] evaluates about x (a caller may evaluate it ahead,
/// in one parallel batch).
pub fn stencil(x: [f64; 2], s: f64) -> [[f64; 2]; 7] {
    let c = [x[0].clamp(s, 1.0 - s), x[1].clamp(s, 1.0 - s)];
    [
        c,
        [c[0] + s, c[1]],
        [c[0] - s, c[1]],
        [c[0], c[1] + s],
        [c[0], c[1] - s],
        [c[0] + s, c[1] + s],
        [c[0] - s, c[1] - s],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn batch(f: impl Fn([f64; 2]) -> f64) -> impl Fn(&[[f64; 2]]) -> Result<Vec<f64>, String> {
        move |xs: &[[f64; 2]]| Ok(xs.iter().map(|x| f(*x)).collect())
    }

    fn settings() -> Search {
        Search { max_iterations: 50, fd_step: 1e-3, tolerance: 1e-8, max_halvings: 30 }
    }

    /// A rotated, anisotropic quadratic with its minimum inside the box: Newton with exact
    /// (FD of a quadratic is exact up to round-off) derivatives lands on it in one step.
    #[test]
    fn interior_quadratic_minimum_in_one_newton_step() {
        let m = [0.3, 0.7];
        let f = batch(move |x| {
            let (a, b) = (x[0] - m[0], x[1] - m[1]);
            3.0 * a * a + 2.0 * a * b + 0.5 * b * b
        });
        let r = minimise(&f, [0.5, 0.5], &settings()).unwrap();
        let x = r.path.last().unwrap().x;
        assert!((x[0] - m[0]).abs() < 1e-6 && (x[1] - m[1]).abs() < 1e-6, "{x:?}");
        assert_eq!(r.path.len(), 2, "{:?}", r.path);
        assert_eq!(r.stop, Stop::Gradient);
    }

    /// Minimum outside the box: the projected search stops on the face at the minimiser of
    /// the function restricted to it (KKT point), found analytically.
    #[test]
    fn minimum_outside_the_box_lands_on_the_face() {
        // f = (x − 1.4)² + (y − 0.2)² + x y: on x = 1 the minimiser is y = 0.2 − 0.5 = −0.3 → 0.
        // Check x = 1 is optimal there: ∂f/∂x = 2(1 − 1.4) + 0 = −0.8 < 0 (pushes out).
        let f = batch(|x| (x[0] - 1.4).powi(2) + (x[1] - 0.2).powi(2) + x[0] * x[1]);
        let r = minimise(&f, [0.5, 0.5], &settings()).unwrap();
        let x = r.path.last().unwrap().x;
        assert!((x[0] - 1.0).abs() < 1e-9 && x[1].abs() < 1e-9, "{x:?} after {:?}", r.stop);
        // Rosenbrock-like non-convex valley: the modified Hessian keeps every step a descent.
        let f = batch(|x| 10.0 * (x[1] - x[0] * x[0]).powi(2) + (0.6 - x[0]).powi(2));
        let r = minimise(&f, [0.05, 0.9], &settings()).unwrap();
        let x = r.path.last().unwrap().x;
        assert!((x[0] - 0.6).abs() < 1e-4 && (x[1] - 0.36).abs() < 1e-4, "{x:?} after {:?}", r.stop);
        for w in r.path.windows(2) {
            assert!(w[1].h <= w[0].h, "h increased: {:?}", r.path);
        }
    }

    /// Indefinite Hessian: eigenvalue modification turns the saddle direction into descent.
    #[test]
    fn modified_direction_is_descent_for_indefinite_hessian() {
        let g = [0.3, -0.4];
        let hm = [[1.0, 2.0], [2.0, -1.0]];
        let p = newton_direction(g, hm, [true, true]);
        assert!(g[0] * p[0] + g[1] * p[1] < 0.0, "{p:?}");
        // For a positive definite H it is exactly −H⁻¹g.
        let hm = [[2.0, 0.5], [0.5, 1.0]];
        let p = newton_direction(g, hm, [true, true]);
        let det = 2.0 - 0.25;
        let exact = [-(1.0 * g[0] - 0.5 * g[1]) / det, -(-0.5 * g[0] + 2.0 * g[1]) / det];
        assert!((p[0] - exact[0]).abs() < 1e-12 && (p[1] - exact[1]).abs() < 1e-12, "{p:?} vs {exact:?}");
    }
}
