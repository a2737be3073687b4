//! Geometrically exact planar (Simo–Reissner) beam for slender LCE cantilevers: a cheap
//! fidelity level beside the 2D plane-stress finite-element model.
//!
//! The cantilever is clamped at X = 0 and unloaded; actuation is purely thermal. The part
//! of the beam beyond any section then has no load to balance, so the resultants N, V, M
//! vanish there exactly, whatever the deformation. No boundary-value problem along X is
//! left: each section's strains follow locally from N(ε, κ) = M(ε, κ) = 0 (and V = 0 gives
//! γ = 0), and the shape from θ' = κ, r' = (1 + ε)(cos θ, sin θ). Sections are piecewise
//! constant in X, so that integral is a chain of circular arcs done in closed form. Nothing
//! is linearised in rotation or strain; the only modelling is the section law:
//!
//! * plane sections: the fibre at reference height y sits at the deformed offset d(y) =
//!   ∫_{y_ref}^{y} μ dy' from the axis along the section normal, so it stretches by
//!   λ = 1 + ε − κ d(y); d depends on the fibres' transverse stretches μ, so each
//!   section solve is a fixed point over d around the (ε, κ) Newton iteration;
//! * uniaxial fibres: free across the thickness (P22 = 0, solved for μ) and out of plane
//!   (the law is plane stress).
//!
//! Against the 2D solution the model drops the transverse stress of a curved strip
//! (∂P22/∂y = −κ P11) and the boundary layers at the clamp and at block junctions. With
//! the reference offset y − y_ref in place of d(y) the bending response was off by a
//! relative O(strain) (1.8 % of L at the tip of the default lce_crosslink_beam, 0.14 %
//! with d(y)); both vanish in the small-strain limit (Timoshenko's bimorph).
//!
//! Fibres tile the thickness in cells of width `weight` stacked up from the section's
//! bottom `y0` (Gauss nodes lie inside their cumulative-weight cells, by the
//! Chebyshev–Markov–Stieltjes separation theorem, and a layer's weights sum to its
//! thickness). The deformed offset d(y) = ∫_{y_ref}^{y} μ dy' takes μ constant on a cell:
//! at layer boundaries it is the quadrature sum Σ wᵢ μᵢ, inside a cell linear in y.

use crate::fe::element::gauss_1d;
use crate::material::Law;
use crate::material::lce::Material;

/// Newton iterations, per section (outer) and per fibre evaluation (inner).
const MAX_ITER: usize = 60;
/// Resultant tolerance, relative to modulus·h (N) and modulus·h² (M).
const TOL: f64 = 1e-12;
/// Passes of the fixed point on the deformed fibre offsets.
const OFFSET_ITER: usize = 50;
/// Transverse-stress tolerance of a fibre, relative to its modulus.
const INNER_TOL: f64 = 1e-13;

#[derive(Clone, Copy, Debug)]
pub struct Fibre {
    pub y: f64,
    pub weight: f64,
    pub material: Material,
}

/// A stretch of beam [x0, x1] with one cross-section; fibres sorted by y, their cells
/// stacked from `y0`.
#[derive(Clone, Debug)]
pub struct Section {
    pub x0: f64,
    pub x1: f64,
    pub y0: f64,
    pub fibres: Vec<Fibre>,
}

impl Section {
    /// Gauss–Legendre fibres: `n` points (1 to 4, the rules `gauss_1d` has; split a layer
    /// in `bounds` for more) in each layer [y_k, y_{k+1}] of the sorted `bounds`.
    pub fn layered(x0: f64, x1: f64, bounds: &[f64], n: usize, material_at: impl Fn(f64) -> Material) -> Self {
        let (pts, wts) = gauss_1d(n.clamp(1, 4));
        let mut fibres = Vec::with_capacity(bounds.len().saturating_sub(1) * pts.len());
        for b in bounds.windows(2) {
            let (mid, half) = (0.5 * (b[0] + b[1]), 0.5 * (b[1] - b[0]));
            for (p, w) in pts.iter().zip(&wts) {
                let y = mid + half * p;
                fibres.push(Fibre { y, weight: half * w, material: material_at(y) });
            }
        }
        Self { x0, x1, y0: bounds.first().copied().unwrap_or(0.0), fibres }
    }

    /// D(y) = ∫_{y0}^{y} μ with μ constant on each fibre's cell (extrapolated past the faces).
    fn cumulative(&self, mu: &[f64], y: f64) -> f64 {
        let (mut top, mut d) = (self.y0, 0.0);
        for (i, (f, m)) in self.fibres.iter().zip(mu).enumerate() {
            if y <= top + f.weight || i + 1 == self.fibres.len() {
                return d + m * (y - top);
            }
            top += f.weight;
            d += f.weight * m;
        }
        y - self.y0
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct SectionState {
    pub strain: f64,
    pub curvature: f64,
    /// Transverse stretch of each fibre.
    pub mu: Vec<f64>,
}

/// Sections must tile [0, L] in order; `states[k]` belongs to `sections[k]`.
#[derive(Clone, Debug)]
pub struct Beam {
    pub sections: Vec<Section>,
    pub y_ref: f64,
    pub t_start: f64,
    pub states: Vec<SectionState>,
    // Scratch reused by every update, so the per-update loop does not allocate.
    laws: Vec<Law>,
    mu_cur: Vec<f64>,
    mu_try: Vec<f64>,
    offsets: Vec<f64>,
}

impl Beam {
    /// Starts undeformed: ε = κ = 0, μ = 1.
    pub fn new(sections: Vec<Section>, y_ref: f64, t_start: f64) -> Self {
        let states = sections
            .iter()
            .map(|s| SectionState { strain: 0.0, curvature: 0.0, mu: vec![1.0; s.fibres.len()] })
            .collect();
        Self {
            sections,
            y_ref,
            t_start,
            states,
            laws: Vec::new(),
            mu_cur: Vec::new(),
            mu_try: Vec::new(),
            offsets: Vec::new(),
        }
    }

    /// Equilibrates every section with fibre temperatures from `temp_at(y)` (one profile for
    /// all sections: heat flows through the thickness only), warm-started from the current
    /// states. Returns the total Newton iterations. On `Err` the failing section keeps its
    /// previous state but those before it hold the new one: treat the beam as invalid.
    pub fn update(&mut self, temp_at: &dyn Fn(f64) -> f64) -> Result<usize, String> {
        self.check()?;
        let n_max = self.sections.iter().map(|s| s.fibres.len()).max().unwrap_or(0);
        self.mu_cur.resize(n_max, 1.0);
        self.mu_try.resize(n_max, 1.0);
        let mut total = 0;
        for (k, (sec, st)) in self.sections.iter().zip(&mut self.states).enumerate() {
            let at = |why: String| format!("beam section {k} [{}, {}]: {why}", sec.x0, sec.x1);
            self.laws.clear();
            for f in &sec.fibres {
                let t = temp_at(f.y);
                if !t.is_finite() {
                    return Err(at(format!("temperature {t} at y = {} is not finite", f.y)));
                }
                let law = f.material.law(self.t_start, t);
                let g = law.modulus();
                if !(g.is_finite() && g > 0.0) {
                    return Err(at(format!("fibre at y = {}: modulus {g} is not positive", f.y)));
                }
                self.laws.push(law);
            }
            let n = sec.fibres.len();
            let (cur, trial) = (&mut self.mu_cur[..n], &mut self.mu_try[..n]);
            // Fibres sit at their deformed offsets d(y), which depend on the transverse
            // stretches: fixed point over d around the (ε, κ) Newton solve.
            let h: f64 = sec.fibres.iter().map(|f| f.weight).sum();
            self.offsets.resize(n, 0.0);
            let offsets = &mut self.offsets[..n];
            let set_offsets = |mu: &[f64], out: &mut [f64]| {
                let d_ref = sec.cumulative(mu, self.y_ref);
                let mut change = 0.0f64;
                for (i, f) in sec.fibres.iter().enumerate() {
                    let d = sec.cumulative(mu, f.y) - d_ref;
                    change = change.max((d - out[i]).abs());
                    out[i] = d;
                }
                change
            };
            set_offsets(&st.mu, offsets);
            let mut converged = false;
            for _ in 0..OFFSET_ITER {
                let solve = Solve { sec, laws: &self.laws, offsets };
                total += solve.equilibrate(st, cur, trial).map_err(at)?;
                if set_offsets(&st.mu, offsets) <= 1e-13 * h {
                    converged = true;
                    break;
                }
            }
            if !converged {
                return Err(at(format!("fibre offsets did not settle in {OFFSET_ITER} passes")));
            }
        }
        Ok(total)
    }

    fn check(&self) -> Result<(), String> {
        if self.sections.is_empty() || self.states.len() != self.sections.len() {
            return Err(format!("beam: {} sections, {} states", self.sections.len(), self.states.len()));
        }
        let mut end = 0.0;
        for (k, (s, st)) in self.sections.iter().zip(&self.states).enumerate() {
            if !(s.x1 > s.x0 && s.x1.is_finite()) || (s.x0 - end).abs() > 1e-12 * s.x1.abs() {
                return Err(format!("beam section {k} [{}, {}] does not continue [0, {end}]", s.x0, s.x1));
            }
            end = s.x1;
            let ok =
                s.y0.is_finite() && s.fibres.iter().all(|f| f.y.is_finite() && f.weight.is_finite() && f.weight > 0.0);
            if !ok || s.fibres.is_empty() || !s.fibres.is_sorted_by(|a, b| a.y <= b.y) || st.mu.len() != s.fibres.len()
            {
                return Err(format!("beam section {k}: fibres must be non-empty, sorted by y, of positive weight"));
            }
        }
        Ok(())
    }

    /// Deformed position of reference point (X, y), X in [0, L] (extrapolated outside).
    pub fn position(&self, p: [f64; 2]) -> [f64; 2] {
        let [x, y] = p;
        let (mut r, mut th) = ([0.0, self.y_ref], 0.0);
        let n = self.sections.len().min(self.states.len());
        for (k, (sec, st)) in self.sections.iter().zip(&self.states).enumerate() {
            let here = x < sec.x1 || k + 1 == n;
            let dx = if here { x - sec.x0 } else { sec.x1 - sec.x0 };
            let c = chord(1.0 + st.strain, st.curvature * dx, th, dx);
            r = [r[0] + c[0], r[1] + c[1]];
            th += st.curvature * dx;
            if here {
                let d = sec.cumulative(&st.mu, y) - sec.cumulative(&st.mu, self.y_ref);
                return [r[0] - d * th.sin(), r[1] + d * th.cos()];
            }
        }
        p
    }
}

/// Δr over an arc of reference length dx turning by φ from θ0: the chord, written with the
/// half angle so that neither φ → 0 nor a full turn loses digits to cancellation.
fn chord(stretch: f64, phi: f64, th0: f64, dx: f64) -> [f64; 2] {
    let half = 0.5 * phi;
    let sinc = if half.abs() < 1e-8 { 1.0 - half * half / 6.0 } else { half.sin() / half };
    let len = stretch * dx * sinc;
    let (s, c) = (th0 + half).sin_cos();
    [len * c, len * s]
}

/// A free fibre at axial stretch λ: solves P22(diag(λ, μ)) = 0 from `warm`; returns μ, P11
/// and the uniaxial tangent dP11/dλ = c00 − c03 c30 / c33 (μ condensed out).
fn fibre(law: &Law, lambda: f64, warm: f64) -> Result<(f64, f64, f64), String> {
    if !(lambda > 0.0 && lambda.is_finite()) {
        return Err(format!("axial stretch {lambda:e} is not positive"));
    }
    let g = law.modulus();
    let mut mu = if warm > 0.0 && warm.is_finite() { warm } else { 1.0 };
    for _ in 0..MAX_ITER {
        let f = [[lambda, 0.0], [0.0, mu]];
        let Some((p, c)) = law.stress_tangent(&f, true) else {
            return Err(law
                .check(&f)
                .err()
                .map_or(format!("law not evaluable at λ = {lambda}, μ = {mu}"), |w| w.to_string()));
        };
        let (p11, p22, c33) = (p[0][0], p[1][1], c[3][3]);
        let step = -p22 / c33;
        if !(p11.is_finite() && step.is_finite() && c33 > 0.0) {
            return Err(format!("non-finite stress or transverse stiffness at λ = {lambda}, μ = {mu}"));
        }
        if p22.abs() <= INNER_TOL * g || step.abs() <= 1e-15 * mu {
            let t = c[0][0] - c[0][3] * c[3][0] / c33;
            return if t.is_finite() { Ok((mu, p11, t)) } else { Err(format!("non-finite tangent at λ = {lambda}")) };
        }
        let mut s = 1.0;
        while mu + s * step <= 0.0 {
            s *= 0.5;
        }
        mu += s * step;
    }
    Err(format!("transverse stress did not vanish in {MAX_ITER} iterations at λ = {lambda}"))
}

/// One section at one temperature profile: its fibres' laws and the reference axis.
struct Solve<'a> {
    sec: &'a Section,
    laws: &'a [Law],
    /// Deformed offset d of each fibre from the reference axis.
    offsets: &'a [f64],
}

impl Solve<'_> {
    /// (N, M) at (ε, κ) and their exact Jacobian; fibre μ warm-started from `warm`, written to `out`.
    fn resultants(&self, [e, k]: [f64; 2], warm: &[f64], out: &mut [f64]) -> Result<([f64; 2], [[f64; 2]; 2]), String> {
        let (mut r, mut j) = ([0.0; 2], [[0.0; 2]; 2]);
        for (i, (f, law)) in self.sec.fibres.iter().zip(self.laws).enumerate() {
            let z = self.offsets[i];
            let (mu, p, t) =
                fibre(law, 1.0 + e - k * z, warm[i]).map_err(|why| format!("fibre at y = {}: {why}", f.y))?;
            out[i] = mu;
            let w = f.weight;
            (r[0], r[1]) = (r[0] + w * p, r[1] - w * p * z);
            (j[0][0], j[0][1], j[1][1]) = (j[0][0] + w * t, j[0][1] - w * t * z, j[1][1] + w * t * z * z);
        }
        j[1][0] = j[0][1];
        Ok((r, j))
    }

    /// Newton on N = M = 0 for (ε, κ), halving a step that makes a fibre inadmissible. The
    /// state is written only on success.
    fn equilibrate(&self, st: &mut SectionState, cur: &mut [f64], trial: &mut [f64]) -> Result<usize, String> {
        let g = self.laws.iter().map(|l| l.modulus()).fold(0.0, f64::max);
        let h: f64 = self.sec.fibres.iter().map(|f| f.weight).sum();
        let (tol_n, tol_m) = (TOL * g * h, TOL * g * h * h);
        let mut x = [st.strain, st.curvature];
        let (mut r, mut j) = self.resultants(x, &st.mu, cur)?;
        let mut it = 0;
        while r[0].abs() > tol_n || r[1].abs() > tol_m {
            if it == MAX_ITER {
                return Err(format!("N = M = 0 not reached in {it} iterations (N = {:e}, M = {:e})", r[0], r[1]));
            }
            it += 1;
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            if !det.is_finite() || det.abs() <= 1e-14 * (j[0][0] * j[1][1]).abs() {
                return Err(format!("singular section stiffness (det {det:e}) at ε, κ = {x:?}"));
            }
            let dx = [-(j[1][1] * r[0] - j[0][1] * r[1]) / det, -(j[0][0] * r[1] - j[1][0] * r[0]) / det];
            let mut s = 1.0;
            loop {
                match self.resultants([x[0] + s * dx[0], x[1] + s * dx[1]], cur, trial) {
                    Ok(v) => break (r, j) = v,
                    Err(why) if s < 1e-12 => return Err(format!("no admissible Newton step: {why}")),
                    Err(_) => s *= 0.5,
                }
            }
            x = [x[0] + s * dx[0], x[1] + s * dx[1]];
            cur.copy_from_slice(trial);
            // A step at round-off level: the residual floor is reached, whatever its size.
            if (s * dx[0]).abs() <= 1e-15 * (1.0 + x[0].abs()) && (s * dx[1] * h).abs() <= 1e-15 {
                break;
            }
        }
        [st.strain, st.curvature] = x;
        st.mu.copy_from_slice(cur);
        Ok(it)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::lce::{Director, Lce, OrderLaw, spontaneous_stretch};
    use crate::material::point::free_stretches;
    use std::f64::consts::PI;

    fn lce(q0: f64, g: f64) -> Lce {
        Lce { order: OrderLaw { q0, t_ni: 86.0, c: 10.0 }, g, effectiveness: None, director: Director::InPlane(0.0) }
    }

    fn close(a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
        (a[0] - b[0]).abs() <= tol && (a[1] - b[1]).abs() <= tol
    }

    /// A homogeneous strip heated uniformly stays straight and takes the material-point
    /// free stretches (reference: `free_stretches`, 1e-13 relative residual), to 1e-10.
    #[test]
    fn homogeneous_strip_stretches_freely() {
        let (h, l) = (1e-3, 2e-2);
        let m = lce(0.46, 1e5);
        let pieces =
            [[0.0, 0.5 * l], [0.5 * l, l]].map(|[a, b]| Section::layered(a, b, &[0.0, h], 4, |_| Material::Lce(m)));
        let mut beam = Beam::new(pieces.into(), 0.5 * h, 25.0);
        beam.update(&|_| 120.0).unwrap();
        let free = free_stretches(&m.law(25.0, 120.0), [1.0, 1.0]).unwrap();
        assert!(free[0] < 0.8, "heating contracts along the director: {free:?}");
        for st in &beam.states {
            assert!((st.curvature * h).abs() <= 1e-12, "κh = {}", st.curvature * h);
            assert!((1.0 + st.strain - free[0]).abs() <= 1e-10, "{} vs {}", 1.0 + st.strain, free[0]);
            assert!(st.mu.iter().all(|mu| (mu - free[1]).abs() <= 1e-10), "{:?} vs {}", st.mu, free[1]);
        }
        assert!(close(beam.position([l, 0.5 * h]), [l * free[0], 0.5 * h], 1e-12 * l));
        assert!(close(beam.position([l, h]), [l * free[0], 0.5 * h * (1.0 + free[1])], 1e-12 * l));
        assert_eq!(beam.update(&|_| 120.0).unwrap(), 0, "warm start from the converged state");
    }

    /// Small-strain bimorph (free strains ~1e-4: LCE with Q0 = 1e-4 heated past T_NI, on a
    /// passive layer) against Timoshenko's κ, within 0.5 % (the neglected terms are O(1e-4)).
    #[test]
    fn small_strain_bimorph_is_timoshenko() {
        for (m, n) in [(1.0, 1.0), (2.0, 0.5)] {
            let (h, l, g2) = (1e-3, 1e-2, 1e5);
            let h1 = h * n / (1.0 + n);
            let active = lce(1e-4, m * g2);
            let mat = |y: f64| if y < h1 { Material::Lce(active) } else { Material::Passive(g2) };
            let mut beam = Beam::new(vec![Section::layered(0.0, l, &[0.0, h1, h], 4, mat)], 0.5 * h, 25.0);
            beam.update(&|_| 200.0).unwrap();
            // Bottom layer E1 = 3 m G2 (incompressible), thickness h1 = n h2, free strain ε1; top ε2 = 0.
            let eps1 = spontaneous_stretch(active.order.order(25.0), active.q_eff(25.0, 200.0)) - 1.0;
            assert!(eps1 < -5e-5 && eps1 > -2e-4, "ε1 = {eps1}");
            let c = (1.0 + n) * (1.0 + n);
            // The shorter bottom is the concave side: θ decreases, κ < 0, sign of ε_bottom − ε_top.
            let timoshenko = 6.0 * eps1 * c / (h * (3.0 * c + (1.0 + m * n) * (n * n + 1.0 / (m * n))));
            let kappa = beam.states[0].curvature;
            assert!((kappa / timoshenko - 1.0).abs() < 5e-3, "m {m} n {n}: κ {kappa} vs {timoshenko}");
            assert!(beam.position([l, 0.5 * h])[1] < 0.5 * h, "tip moves down");
        }
    }

    /// Uniform-curvature sections put every point on its circle about the centre
    /// (0, y_ref + (1+ε)/κ), at the angle κX, to 1e-12 of L; κL = 2π closes the circle.
    #[test]
    fn arcs_are_exact() {
        let (h, l) = (1e-3, 3e-2);
        for (eps, kl) in [(0.0, 1.0), (0.0, 2.0 * PI), (0.2, 2.0 * PI), (-0.1, 4.0), (0.05, 1e-9)] {
            let x = [0.0, l / 3.0, 2.0 * l / 3.0, l];
            let pieces = (0..3).map(|k| Section::layered(x[k], x[k + 1], &[0.0, h], 3, |_| Material::Passive(1e5)));
            let mut beam = Beam::new(pieces.collect(), 0.5 * h, 25.0);
            for st in &mut beam.states {
                (st.strain, st.curvature) = (eps, kl / l);
            }
            let rad = (1.0 + eps) * l / kl;
            for (x, y) in [0.0, 0.4 * l, l].into_iter().flat_map(|x| [0.0, 0.5 * h, 0.7 * h, h].map(|y| (x, y))) {
                let (th, d) = (kl * x / l, y - 0.5 * h); // μ = 1
                let s = (0.5 * th).sin();
                let exact = [(rad - d) * th.sin(), 0.5 * h + 2.0 * rad * s * s + d * th.cos()];
                let got = beam.position([x, y]);
                assert!(close(got, exact, 1e-12 * l), "ε {eps} κL {kl} X {x} y {y}: {got:?} vs {exact:?}");
            }
            if kl == 2.0 * PI {
                assert!(close(beam.position([l, 0.5 * h]), [0.0, 0.5 * h], 1e-12 * l), "full turn closes");
            }
        }
    }

    /// Inputs outside the model are errors with a reason; an extreme actuation (Q0 = 0.999,
    /// a free stretch ≈ 14) converges to a finite equilibrium.
    #[test]
    fn inadmissible_inputs_are_errors() {
        let (h, l) = (1e-3, 1e-2);
        let beam = |mat: Material| Beam::new(vec![Section::layered(0.0, l, &[0.0, h], 4, move |_| mat)], 0.5 * h, 25.0);
        let err = beam(Material::Lce(lce(0.46, 1e5))).update(&|_| f64::NAN).unwrap_err();
        assert!(err.contains("temperature"), "{err}");
        let err = beam(Material::Passive(0.0)).update(&|_| 30.0).unwrap_err();
        assert!(err.contains("modulus"), "{err}");
        let pieces = [[0.0, 0.5 * l], [0.6 * l, l]]
            .map(|[a, b]| Section::layered(a, b, &[0.0, h], 2, |_| Material::Passive(1e5)));
        let err = Beam::new(pieces.into(), 0.5 * h, 25.0).update(&|_| 30.0).unwrap_err();
        assert!(err.contains("does not continue"), "{err}");
        // A warm start no fibre can take (λ < 0 at a face) is reported, not evaluated.
        let mut bent = beam(Material::Passive(1e5));
        bent.states[0].curvature = 10.0 / h;
        let err = bent.update(&|_| 30.0).unwrap_err();
        assert!(err.contains("axial stretch"), "{err}");
        let extreme = Lce { order: OrderLaw { q0: 0.999, t_ni: 0.0, c: 1.0 }, ..lce(0.0, 1e5) };
        let mat = move |y: f64| if y < 0.5 * h { Material::Lce(extreme) } else { Material::Passive(1e5) };
        let mut bi = Beam::new(vec![Section::layered(0.0, l, &[0.0, 0.5 * h, h], 4, mat)], 0.5 * h, 500.0);
        // Measured: it converges (47 Newton iterations) to a beam curled up many turns (the
        // ordered bottom layer grows ~14×, so the bottom is the convex side: κ > 0).
        let (res, p) = (bi.update(&|_| -500.0), bi.position([l, h]));
        let kappa = bi.states[0].curvature;
        assert!(res.is_ok(), "{res:?}");
        assert!(bi.states[0].mu.iter().chain(&p).all(|v| v.is_finite()) && kappa.is_finite(), "{p:?} κ {kappa}");
        assert!(kappa * h > 1.0, "curls towards the top layer: κh = {}", kappa * h);
        // The state it reports is an equilibrium: restarting from it takes at most one
        // (polishing) iteration and leaves the tip where it was.
        let again = bi.update(&|_| -500.0);
        assert!(again.as_ref().is_ok_and(|n| *n <= 1), "{again:?}");
        let q = bi.position([l, h]);
        assert!((q[0] - p[0]).hypot(q[1] - p[1]) < 1e-9 * l, "{p:?} → {q:?}");
    }
}
