//! Free-radical photopolymerization kinetics at a material point (thesis Eqs. 5.1–5.3,
//! 5.5, 5.35; docs/model.md §4.2), state y = (C_I, C_R, C_M, C_O) in mol/m³:
//!
//!   dC_I/dt = −k_pr I C_I
//!   dC_R/dt = m k_pr I C_I − m k_t C_R² − k_O C_R C_O
//!   dC_M/dt = −k_p C_M C_R
//!   dC_O/dt = −k_O C_R C_O          (oxygen inhibition on; otherwise C_O ≡ 0)
//!
//! with ρ = 1 − C_M/C_M0 and m = 2. Termination is written m k_t C_R² (the thesis'
//! convention; other papers write 2 k_t C_R²).
//!
//! Two integrators. `Explicit` is the thesis' forward Euler (Eq. 5.32), species updated in
//! sequence; it refuses a step it cannot resolve instead of returning garbage. `Implicit`
//! is backward Euler with step doubling: the two half steps and the full step give the
//! local error estimate, and their Richardson combination 2y_{h/2} − y_h (second order,
//! still L-stable: R(z) = 2/(1 − z/2)² − 1/(1 − z) → 0 as z → −∞) is propagated. Each
//! backward Euler stage is a Newton solve on the 4×4 analytic Jacobian. The PEGDA system
//! is stiff (oxygen scavenges radicals at k_O C_O ≈ 3.5e3 1/s while cure takes seconds),
//! which is what the implicit integrator is for.

use nalgebra::{Matrix4, Vector4};

/// (C_I, C_R, C_M, C_O), mol/m³.
pub type State = Vector4<f64>;

/// Diffusion-controlled propagation and termination (thesis sect. 5.4.1):
/// k_p = k_p0 / (1 + (k_p0/k_pD0) e^{dρ}),
/// k_t = 1/(1/k_tSD + e^{dρ}/k_tTD0) + C_RD (1 − ρ) k_p.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct DiffusionRates {
    pub k_p0: f64,
    pub k_pd0: f64,
    pub k_tsd: f64,
    pub k_ttd0: f64,
    pub d: f64,
    pub c_rd: f64,
}

impl DiffusionRates {
    /// PEGDA-250 values (thesis sect. 5.4.1, m³/(mol s) except d and C_RD).
    pub fn pegda250() -> Self {
        Self { k_p0: 1.86048, k_pd0: 9.994e8, k_tsd: 4.39e3, k_ttd0: 1.002443e4, d: 34.149, c_rd: 1.0146 }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum Rates {
    Constant { k_p: f64, k_t: f64 },
    Diffusion(DiffusionRates),
}

impl Rates {
    /// (k_p, k_t, dk_p/dρ, dk_t/dρ).
    pub fn eval(&self, rho: f64) -> (f64, f64, f64, f64) {
        match *self {
            Rates::Constant { k_p, k_t } => (k_p, k_t, 0.0, 0.0),
            Rates::Diffusion(r) => {
                let e = (r.d * rho).exp();
                let kp = r.k_p0 / (1.0 + r.k_p0 / r.k_pd0 * e);
                let dkp = -kp * kp * r.d * e / r.k_pd0;
                let kt1 = 1.0 / (1.0 / r.k_tsd + e / r.k_ttd0);
                let dkt1 = -kt1 * kt1 * r.d * e / r.k_ttd0;
                let kt = kt1 + r.c_rd * (1.0 - rho) * kp;
                let dkt = dkt1 + r.c_rd * (-kp + (1.0 - rho) * dkp);
                (kp, kt, dkp, dkt)
            }
        }
    }
}

/// Resin composition and rate constants.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Kinetics {
    /// Initial photo-initiator concentration C_I0, mol/m³.
    pub c_i0: f64,
    /// Initial monomer concentration C_M0, mol/m³.
    pub c_m0: f64,
    /// Initial oxygen concentration C_O0, mol/m³ (used only with oxygen inhibition).
    pub c_o0: f64,
    /// Radicals per decomposed initiator, m.
    pub m: f64,
    /// Photo-decomposition constant k_pr, m²/J.
    pub k_pr: f64,
    pub rates: Rates,
    /// Oxygen inhibition constant k_O, m³/(mol s); `None` switches inhibition off.
    pub k_o: Option<f64>,
}

impl Kinetics {
    /// The constant-rate resin of thesis sect. 5.5.
    pub fn thesis() -> Self {
        Self {
            c_i0: 20.0,
            c_m0: 3000.0,
            c_o0: 1.0,
            m: 2.0,
            k_pr: 8e-4,
            rates: Rates::Constant { k_p: 0.21, k_t: 0.21 },
            k_o: None,
        }
    }

    /// PEGDA-250 with diffusion-controlled rates (sect. 5.4.1); oxygen k_O = 3.5e3 m³/(mol s)
    /// and C_O0 = 1 mol/m³ are docs/model.md's assumptions.
    pub fn pegda250(oxygen: bool) -> Self {
        Self {
            c_i0: 20.0,
            c_m0: 3000.0,
            c_o0: 1.0,
            m: 2.0,
            k_pr: 8.999e-4,
            rates: Rates::Diffusion(DiffusionRates::pegda250()),
            k_o: if oxygen { Some(3.5e3) } else { None },
        }
    }

    pub fn validate(&self) -> Result<(), String> {
        let nonneg = |name: &str, v: f64| {
            if v.is_finite() && v >= 0.0 { Ok(()) } else { Err(format!("kinetics: {name} = {v} must be ≥ 0")) }
        };
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 { Ok(()) } else { Err(format!("kinetics: {name} = {v} must be > 0")) }
        };
        nonneg("C_I0", self.c_i0)?;
        pos("C_M0", self.c_m0)?;
        nonneg("C_O0", self.c_o0)?;
        pos("m", self.m)?;
        nonneg("k_pr", self.k_pr)?;
        match self.rates {
            Rates::Constant { k_p, k_t } => {
                nonneg("k_p", k_p)?;
                nonneg("k_t", k_t)?;
            }
            Rates::Diffusion(r) => {
                pos("k_p0", r.k_p0)?;
                pos("k_pD0", r.k_pd0)?;
                pos("k_tSD", r.k_tsd)?;
                pos("k_tTD0", r.k_ttd0)?;
                nonneg("d", r.d)?;
                nonneg("C_RD", r.c_rd)?;
            }
        }
        if let Some(k) = self.k_o {
            nonneg("k_O", k)?;
        }
        Ok(())
    }

    pub fn initial(&self) -> State {
        State::new(self.c_i0, 0.0, self.c_m0, if self.k_o.is_some() { self.c_o0 } else { 0.0 })
    }

    /// Degree of cure ρ = 1 − C_M/C_M0 (Eq. 5.5).
    pub fn rho(&self, y: &State) -> f64 {
        1.0 - y[2] / self.c_m0
    }

    fn k_o(&self) -> f64 {
        self.k_o.unwrap_or(0.0)
    }

    /// Right-hand side at light intensity `i` (W/m²).
    pub fn rhs(&self, y: &State, i: f64) -> State {
        let (kp, kt, _, _) = self.rates.eval(self.rho(y));
        let ko = self.k_o();
        let init = self.k_pr * i * y[0];
        State::new(
            -init,
            self.m * init - self.m * kt * y[1] * y[1] - ko * y[1] * y[3],
            -kp * y[2] * y[1],
            -ko * y[1] * y[3],
        )
    }

    /// ∂f/∂y, including the dependence of k_p, k_t on ρ(C_M).
    pub fn jacobian(&self, y: &State, i: f64) -> Matrix4<f64> {
        let (kp, kt, dkp, dkt) = self.rates.eval(self.rho(y));
        let ko = self.k_o();
        let (r, mo, o) = (y[1], y[2], y[3]);
        let drho_dm = -1.0 / self.c_m0;
        let mut j = Matrix4::zeros();
        j[(0, 0)] = -self.k_pr * i;
        j[(1, 0)] = self.m * self.k_pr * i;
        j[(1, 1)] = -2.0 * self.m * kt * r - ko * o;
        j[(1, 2)] = -self.m * r * r * dkt * drho_dm;
        j[(1, 3)] = -ko * r;
        j[(2, 1)] = -kp * mo;
        j[(2, 2)] = -kp * r - mo * r * dkp * drho_dm;
        j[(3, 1)] = -ko * o;
        j[(3, 3)] = -ko * r;
        j
    }

    /// Estimate of the fastest decay rate (largest |eigenvalue|, 1/s) of the Jacobian: its
    /// diagonal, which dominates because the coupling is one-directional except for the
    /// radical–oxygen pair, whose off-diagonal product k_O² C_R C_O is below the product of
    /// the diagonals. Dominated by 2 m k_t C_R + k_O C_O. The oxygen self-rate k_O C_R only
    /// counts while oxygen is left: with C_O = 0 that mode carries nothing.
    pub fn stiffness(&self, y: &State, i: f64) -> f64 {
        self.fastest_rate(y, i).0
    }

    /// [`Kinetics::stiffness`] and the name of the term that sets it.
    pub fn fastest_rate(&self, y: &State, i: f64) -> (f64, &'static str) {
        let (kp, kt, dkp, _) = self.rates.eval(self.rho(y));
        let ko = self.k_o();
        let (r, mo, o) = (y[1], y[2], y[3]);
        let terms = [
            (self.k_pr * i, "initiator decomposition k_pr I"),
            (2.0 * self.m * kt * r + ko * o, "radical balance 2 m k_t C_R + k_O C_O"),
            ((kp * r - mo * r * dkp / self.c_m0).abs(), "propagation k_p C_R"),
            (if o > 0.0 { ko * r } else { 0.0 }, "oxygen consumption k_O C_R"),
        ];
        terms.into_iter().fold((0.0, terms[0].1), |a, b| if b.0 > a.0 { b } else { a })
    }

    /// Error weights: absolute floors per species (C_R has no natural scale; radical levels
    /// of interest are above 1e-6 C_I0).
    fn scales(&self) -> [f64; 4] {
        [self.c_i0.max(1e-12), 1e-6 * self.c_i0.max(1e-6), self.c_m0, self.c_o0.max(1e-12)]
    }
}

/// Settings of the implicit integrator.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ImplicitSettings {
    /// Local error tolerance, relative to (|y_i| + scale_i) per species; for C_M this is
    /// the error in ρ per step.
    pub tol: f64,
    /// Largest step, s (callers set it to resolve time-varying light).
    pub h_max: f64,
    /// Smallest step before the integrator gives up, s.
    pub h_min: f64,
}

impl ImplicitSettings {
    pub fn new(tol: f64, h_max: f64) -> Self {
        Self { tol, h_max, h_min: 1e-14 }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum Integrator {
    /// Forward Euler with step `dt` (s), sequential species update (Eq. 5.32).
    Explicit {
        dt: f64,
    },
    Implicit(ImplicitSettings),
    /// ROS3P (Lang & Verwer 2001): third-order, L-stable linearly implicit Rosenbrock with
    /// an embedded second-order error estimate. One Jacobian and one 4×4 LU per step,
    /// three stage solves, no Newton iteration.
    Rosenbrock(ImplicitSettings),
}

impl Integrator {
    pub fn validate(&self) -> Result<(), String> {
        match *self {
            Integrator::Explicit { dt } if !(dt.is_finite() && dt > 0.0) => {
                Err(format!("explicit integrator: step {dt} s must be positive"))
            }
            Integrator::Implicit(s) if !(s.tol.is_finite() && s.tol > 0.0 && s.tol < 1.0) => {
                Err(format!("implicit integrator: tolerance {} must lie in (0, 1)", s.tol))
            }
            Integrator::Implicit(s) if !(s.h_max > 0.0 && s.h_min > 0.0 && s.h_min <= s.h_max) => {
                Err(format!("implicit integrator: steps h_min {} s, h_max {} s invalid", s.h_min, s.h_max))
            }
            Integrator::Rosenbrock(s) => Integrator::Implicit(s).validate(),
            _ => Ok(()),
        }
    }
}

/// Work counters, summed over points and calls.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Stats {
    pub steps: usize,
    pub rejected: usize,
    pub newton_iterations: usize,
}

impl Stats {
    pub fn add(&mut self, o: &Stats) {
        self.steps += o.steps;
        self.rejected += o.rejected;
        self.newton_iterations += o.newton_iterations;
    }
}

/// State of one material point plus the implicit integrator's last step, carried across
/// calls so that a point does not restart from a tiny step every light update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointState {
    pub y: State,
    pub h: f64,
}

impl PointState {
    pub fn new(kin: &Kinetics) -> Self {
        Self { y: kin.initial(), h: 0.0 }
    }
}

/// Advances one point from t0 to t1 under the light history `intensity(t)` (W/m²).
/// `Err` says why the integrator could not continue; the state is then that of the last
/// completed step.
pub fn advance<F: Fn(f64) -> f64>(
    kin: &Kinetics,
    p: &mut PointState,
    t0: f64,
    t1: f64,
    intensity: F,
    integrator: &Integrator,
    stats: &mut Stats,
) -> Result<(), String> {
    if t1 <= t0 {
        return Ok(());
    }
    match *integrator {
        Integrator::Explicit { dt } => explicit(kin, p, t0, t1, dt, &intensity, stats),
        Integrator::Implicit(s) => implicit(kin, p, t0, t1, &s, &intensity, stats),
        Integrator::Rosenbrock(s) => rosenbrock(kin, p, t0, t1, &s, &intensity, stats),
    }
}

/// ROS3P in the form G K_i = f(t + α_i h, y + Σ a_ij K_j) + Σ (c_ij/h) K_j + γ_i h ∂f/∂t,
/// G = I/(γ h) − J, y⁺ = y + Σ m_j K_j, error Σ (m_j − m̂_j) K_j (Hairer–Wanner's
/// transformed coefficients; γ = 1/2 + √3/6).
mod ros3p {
    pub const GAMMA: f64 = 7.886751345948129e-1;
    pub const A21: f64 = 1.267949192431123;
    pub const A31: f64 = 1.267949192431123;
    pub const C21: f64 = -1.607695154586736;
    pub const C31: f64 = -3.464101615137755;
    pub const C32: f64 = -1.732050807568877;
    pub const ALPHA: [f64; 3] = [0.0, 1.0, 1.0];
    pub const GAMMAS: [f64; 3] = [7.886751345948129e-1, -2.113248654051871e-1, -1.077350269189626];
    pub const M: [f64; 3] = [2.0, 5.773502691896258e-1, 4.226497308103742e-1];
    pub const E: [f64; 3] = [2.0 - 2.113248654051871, 5.773502691896258e-1 - 1.0, 0.0];
}

fn rosenbrock<F: Fn(f64) -> f64>(
    kin: &Kinetics,
    p: &mut PointState,
    t0: f64,
    t1: f64,
    s: &ImplicitSettings,
    intensity: &F,
    stats: &mut Stats,
) -> Result<(), String> {
    use ros3p::*;
    let stepper =
        Stepper { name: "Rosenbrock", failures: "error test or singular stage matrix", root: f64::cbrt, max_grow: 5.0 };
    stepper.run(p, t0, t1, s, kin.scales(), stats, |y, t, step, w, stats| {
        let i0 = intensity(t);
        // ∂f/∂t enters through the light only: ∂f/∂I · dI/dt at the step start (a
        // forward difference: the light is clamped, not extrapolated, before t0).
        let dt_fd = 1e-6 * step;
        let di_dt = (intensity(t + dt_fd) - i0) / dt_fd;
        let dfdt = State::new(-kin.k_pr * y[0], kin.m * kin.k_pr * y[0], 0.0, 0.0) * di_dt;
        let g = Matrix4::identity() / (GAMMA * step) - kin.jacobian(y, i0);
        stats.newton_iterations += 1;
        let stages = g.lu();
        let solve = |rhs: State| stages.solve(&rhs);
        let k1 = solve(kin.rhs(y, i0) + dfdt * (GAMMAS[0] * step));
        let k2 = k1.and_then(|k1| {
            let y2 = y + k1 * A21;
            solve(kin.rhs(&y2, intensity(t + ALPHA[1] * step)) + k1 * (C21 / step) + dfdt * (GAMMAS[1] * step))
        });
        let k3 = k1.zip(k2).and_then(|(k1, k2)| {
            let y3 = y + k1 * A31;
            solve(
                kin.rhs(&y3, intensity(t + ALPHA[2] * step))
                    + k1 * (C31 / step)
                    + k2 * (C32 / step)
                    + dfdt * (GAMMAS[2] * step),
            )
        });
        let (Some(k1), Some(k2), Some(k3)) = (k1, k2, k3) else {
            return Attempt::Reject(0.25 * step);
        };
        let next = y + k1 * M[0] + k2 * M[1] + k3 * M[2];
        let est = k1 * E[0] + k2 * E[1] + k3 * E[2];
        let err = (0..4).map(|k| (est[k] / w[k]).abs()).fold(0.0, f64::max);
        // An undershoot beyond the tolerance (a species being exhausted) is an error like
        // any other; within it the value is clipped at zero.
        let negative = (0..4).any(|k| next[k] < -w[k]);
        if !(err.is_finite() && (0..4).all(|k| next[k].is_finite())) || negative {
            return Attempt::Reject(0.25 * step);
        }
        if err > 1.0 {
            return Attempt::Reject(step * (0.9 / err.cbrt()).clamp(0.2, 0.9));
        }
        let mut next = next.map(|v| v.max(0.0));
        // Oxygen below 1e-12 C_O0 is exhausted (see `explicit`).
        if next[3] < 1e-12 * kin.c_o0 {
            next[3] = 0.0;
        }
        Attempt::Accept(next, err)
    })
}

/// One attempted step of an adaptive integrator.
enum Attempt {
    /// The new state and its error norm (≤ 1).
    Accept(State, f64),
    /// The step size to try next.
    Reject(f64),
}

/// The adaptive step loop of the implicit and Rosenbrock integrators: starts from the
/// point's last step size, lands exactly on t1, grows an accepted step by
/// 0.9 / root(err) (root: the error estimate's order) up to `max_grow`, and gives up
/// below `h_min` with the integrator's name and likely causes.
struct Stepper {
    name: &'static str,
    failures: &'static str,
    root: fn(f64) -> f64,
    max_grow: f64,
}

impl Stepper {
    #[allow(clippy::too_many_arguments)]
    fn run(
        &self,
        p: &mut PointState,
        t0: f64,
        t1: f64,
        s: &ImplicitSettings,
        scale: [f64; 4],
        stats: &mut Stats,
        mut attempt: impl FnMut(&State, f64, f64, &[f64; 4], &mut Stats) -> Attempt,
    ) -> Result<(), String> {
        let mut t = t0;
        let mut h = if p.h > 0.0 { p.h } else { (1e-6 * (t1 - t0)).max(s.h_min) };
        while t < t1 {
            crate::budget::poll()?;
            h = h.min(s.h_max);
            // The step that reaches t1 (or would leave a sliver of round-off size) is the last.
            let last = t1 - t <= h * (1.0 + 1e-12);
            let step = if last { t1 - t } else { h };
            let y = p.y;
            let mut w = [0.0; 4];
            for k in 0..4 {
                w[k] = s.tol * (y[k].abs() + scale[k]);
            }
            match attempt(&y, t, step, &w, stats) {
                Attempt::Accept(next, err) => {
                    p.y = next;
                    t = if last { t1 } else { t + step };
                    stats.steps += 1;
                    let grow =
                        if err > 0.0 { (0.9 / (self.root)(err)).clamp(0.2, self.max_grow) } else { self.max_grow };
                    // Keep the step that would have been used had t1 not cut it short.
                    h = if last { h.max(step) } else { step * grow };
                }
                Attempt::Reject(next_h) => {
                    h = next_h;
                    stats.rejected += 1;
                    if h < s.h_min {
                        p.h = h;
                        return Err(format!(
                            "{} integrator: step fell below {:.1e} s at t = {t:.6} s ({}; tolerance {:.1e})",
                            self.name, s.h_min, self.failures, s.tol
                        ));
                    }
                }
            }
        }
        p.h = h;
        Ok(())
    }
}

fn explicit<F: Fn(f64) -> f64>(
    kin: &Kinetics,
    p: &mut PointState,
    t0: f64,
    t1: f64,
    dt_max: f64,
    intensity: &F,
    stats: &mut Stats,
) -> Result<(), String> {
    // Equal substeps that land on t1, none longer than the requested Δt.
    let n = ((t1 - t0) / dt_max * (1.0 - 1e-12)).ceil().max(1.0) as usize;
    let dt = (t1 - t0) / n as f64;
    let ko = kin.k_o();
    for k in 1..=n {
        crate::budget::poll()?;
        let t = t0 + k as f64 * dt;
        // Eq. 5.32: the light of the new time level acts on the previous concentrations.
        let i = intensity(t);
        let y = p.y;
        let (lambda, term) = kin.fastest_rate(&y, i);
        if dt * lambda > 1.0 {
            return Err(format!(
                "explicit Euler cannot resolve Δt = {dt:.3e} s at t = {:.6} s: the fastest rate is {lambda:.3e} 1/s \
                 ({term}), so each step overshoots (oscillation for Δt > {:.3e} s, instability for \
                 Δt > {:.3e} s); use Δt ≤ {:.3e} s or the implicit integrator",
                t - dt,
                1.0 / lambda,
                2.0 / lambda,
                1.0 / lambda
            ));
        }
        let (kp, kt, _, _) = kin.rates.eval(kin.rho(&y));
        let init = kin.k_pr * i * y[0];
        let ci = y[0] - dt * init;
        let cr = y[1] + dt * (kin.m * init - kin.m * kt * y[1] * y[1] - ko * y[1] * y[3]);
        // Sequential update: monomer and oxygen see the radicals of the new level.
        let cm = y[2] - dt * kp * y[2] * cr;
        let mut co = y[3] - dt * ko * cr * y[3];
        // Oxygen below 1e-12 C_O0 is exhausted: its radical sink is negligible, and keeping
        // it would only let the (then meaningless) oxygen mode k_O C_R bound Δt.
        if co.abs() < 1e-12 * kin.c_o0 {
            co = 0.0;
        }
        let new = State::new(ci, cr, cm, co);
        if let Some(bad) = (0..4).find(|&s| !new[s].is_finite() || new[s] < 0.0) {
            return Err(format!(
                "explicit Euler: {} became {:.3e} mol/m³ at t = {t:.6} s with Δt = {dt:.3e} s (negative or \
                 non-finite concentration); reduce Δt or use the implicit integrator",
                ["C_I", "C_R", "C_M", "C_O"][bad],
                new[bad]
            ));
        }
        p.y = new;
        stats.steps += 1;
    }
    Ok(())
}

/// One backward Euler step y⁺ = y + h f(y⁺, I(t + h)) by Newton's method, or `None` when
/// Newton does not converge.
fn backward_euler(kin: &Kinetics, y: &State, h: f64, i: f64, w: &[f64; 4], stats: &mut Stats) -> Option<State> {
    // Predictor: the solution with the Jacobian frozen at y (one linearly implicit step);
    // for the quadratic radical balance this is already close.
    let mut z = *y;
    for it in 0..15 {
        let g = z - y - kin.rhs(&z, i) * h;
        let a = Matrix4::identity() - kin.jacobian(&z, i) * h;
        let dz = a.lu().solve(&(-g))?;
        z += dz;
        stats.newton_iterations += 1;
        // Quadratic convergence: once the update is 1e-6 of the error tolerance the next
        // one is at round-off; the round-off floor 1e-14 |z| keeps very tight tolerances
        // reachable.
        let size = (0..4).map(|s| (dz[s].abs() - 1e-14 * z[s].abs()).max(0.0) / w[s]).fold(0.0, f64::max);
        if !size.is_finite() {
            return None;
        }
        if (size < 1e-6 && it > 0) || size == 0.0 {
            return Some(z);
        }
    }
    None
}

fn implicit<F: Fn(f64) -> f64>(
    kin: &Kinetics,
    p: &mut PointState,
    t0: f64,
    t1: f64,
    s: &ImplicitSettings,
    intensity: &F,
    stats: &mut Stats,
) -> Result<(), String> {
    // Local error of the half steps ∝ h²; grow at most 4× per step.
    let stepper =
        Stepper { name: "implicit", failures: "Newton failure or error test", root: f64::sqrt, max_grow: 4.0 };
    stepper.run(p, t0, t1, s, kin.scales(), stats, |y, t, step, w, stats| {
        let full = backward_euler(kin, y, step, intensity(t + step), w, stats);
        let half = backward_euler(kin, y, 0.5 * step, intensity(t + 0.5 * step), w, stats)
            .and_then(|m| backward_euler(kin, &m, 0.5 * step, intensity(t + step), w, stats));
        match (full, half) {
            (Some(f), Some(hf)) if (0..4).all(|k| hf[k] >= -1e-9 * w[k] && hf[k].is_finite()) => {
                let err = (0..4).map(|k| ((hf[k] - f[k]) / w[k]).abs()).fold(0.0, f64::max);
                if err > 1.0 {
                    return Attempt::Reject(step * (0.9 / err.sqrt()).clamp(0.2, 0.9));
                }
                let ex = hf * 2.0 - f;
                // The extrapolation can undershoot a species that is being exhausted
                // (oxygen); the two half steps are positive and first-order accurate.
                let next = if (0..4).all(|k| ex[k] >= 0.0) { ex } else { hf.map(|v| v.max(0.0)) };
                Attempt::Accept(next, err)
            }
            _ => Attempt::Reject(0.25 * step),
        }
    })
}

/// Integrates a single point under `intensity(t)` and returns its state at each of the
/// increasing `times` (t = 0 is the initial state).
pub fn integrate_point<F: Fn(f64) -> f64>(
    kin: &Kinetics,
    intensity: F,
    times: &[f64],
    integrator: &Integrator,
    stats: &mut Stats,
) -> Result<Vec<State>, String> {
    let _phase = crate::profile::scope(crate::profile::Phase::Kinetics);
    let mut p = PointState::new(kin);
    let mut out = Vec::with_capacity(times.len());
    let mut t = 0.0;
    for &ti in times {
        advance(kin, &mut p, t, ti, &intensity, integrator, stats)?;
        t = t.max(ti);
        out.push(p.y);
    }
    Ok(out)
}

/// Absorbance A = A_I C_I + A_pol ρ + A_mon (1 − ρ) (Eq. 5.11), 1/m.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Absorbance {
    /// Molar absorbance of the initiator A_I, m²/mol.
    pub a_i: f64,
    /// Absorbance of the fully cured polymer A_pol, 1/m.
    pub a_pol: f64,
    /// Absorbance of the uncured monomer A_mon, 1/m.
    pub a_mon: f64,
}

impl Absorbance {
    pub fn constant(a: f64) -> Self {
        Self { a_i: 0.0, a_pol: a, a_mon: a }
    }
    /// The thesis' variable case (sect. 5.5.1.3).
    pub fn variable() -> Self {
        Self { a_i: 30.0, a_pol: 2400.0, a_mon: 0.0 }
    }
    /// A independent of the state: light then never needs recomputing.
    pub fn is_constant(&self) -> bool {
        self.a_i == 0.0 && self.a_pol == self.a_mon
    }
    pub fn at(&self, kin: &Kinetics, y: &State) -> f64 {
        let rho = kin.rho(y);
        self.a_i * y[0] + self.a_pol * rho + self.a_mon * (1.0 - rho)
    }
    pub fn validate(&self) -> Result<(), String> {
        for (n, v) in [("A_I", self.a_i), ("A_pol", self.a_pol), ("A_mon", self.a_mon)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("absorbance: {n} = {v} must be ≥ 0"));
            }
        }
        Ok(())
    }
}

/// One row of the explicit-vs-implicit cost study.
#[derive(Clone, Debug, serde::Serialize)]
pub struct CostRow {
    pub method: &'static str,
    /// Δt (s) for explicit, tolerance for implicit.
    pub parameter: f64,
    pub wall_s: f64,
    pub steps: usize,
    pub newton_iterations: usize,
    /// |ρ(t_end) − ρ_ref(t_end)|, or NaN when the run failed.
    pub error_rho: f64,
    pub status: String,
}

/// Cost and error of ρ(t_end) for a point under constant intensity: explicit Euler at each
/// Δt in `dts`, the implicit integrator at each tolerance in `tols`, against an implicit
/// reference at tolerance 1e-10. Wall times are the mean over repetitions of ≥ 20 ms.
pub fn cost_study(
    kin: &Kinetics,
    intensity: f64,
    t_end: f64,
    dts: &[f64],
    tols: &[f64],
) -> Result<(f64, Vec<CostRow>), String> {
    let reference = Integrator::Implicit(ImplicitSettings::new(1e-10, t_end));
    let mut st = Stats::default();
    let y_ref = integrate_point(kin, |_| intensity, &[t_end], &reference, &mut st)?[0];
    let rho_ref = kin.rho(&y_ref);
    let mut rows = Vec::new();
    let mut measure = |method: &'static str, parameter: f64, integ: Integrator| {
        let start = std::time::Instant::now();
        let mut reps = 0usize;
        let (res, stats) = loop {
            let mut st = Stats::default();
            let r = integrate_point(kin, |_| intensity, &[t_end], &integ, &mut st);
            reps += 1;
            if r.is_err() || start.elapsed().as_secs_f64() > 0.02 {
                break (r, st);
            }
        };
        let wall = start.elapsed().as_secs_f64() / reps as f64;
        let (error_rho, status) = match res {
            Ok(y) => ((kin.rho(&y[0]) - rho_ref).abs(), "ok".to_string()),
            Err(e) => (f64::NAN, e),
        };
        rows.push(CostRow {
            method,
            parameter,
            wall_s: wall,
            steps: stats.steps,
            newton_iterations: stats.newton_iterations,
            error_rho,
            status,
        });
    };
    for &dt in dts {
        measure("explicit", dt, Integrator::Explicit { dt });
    }
    for &tol in tols {
        measure("implicit", tol, Integrator::Implicit(ImplicitSettings::new(tol, t_end)));
    }
    Ok((rho_ref, rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tight() -> Integrator {
        Integrator::Implicit(ImplicitSettings::new(1e-10, 1.0))
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        for kin in [Kinetics::pegda250(true), Kinetics { k_o: Some(50.0), ..Kinetics::thesis() }] {
            let y = State::new(12.0, 0.03, 0.55 * kin.c_m0, 0.4);
            let i = 80.0;
            let j = kin.jacobian(&y, i);
            for c in 0..4 {
                let h = 1e-6 * y[c].abs().max(1e-3);
                let (mut yp, mut ym) = (y, y);
                yp[c] += h;
                ym[c] -= h;
                let fd = (kin.rhs(&yp, i) - kin.rhs(&ym, i)) / (2.0 * h);
                for r in 0..4 {
                    let scale = j[(r, c)].abs().max(fd[r].abs()).max(1e-8);
                    assert!((j[(r, c)] - fd[r]).abs() < 1e-6 * scale, "J[{r},{c}] = {} vs {}", j[(r, c)], fd[r]);
                }
            }
        }
    }

    /// Fast termination, no oxygen, constant rates: quasi-steady radicals give
    /// ln(C_M0/C_M) = (2k_p/(k_pr I)) √(k_pr I C_I0/k_t)(1 − e^{−k_pr I t/2}) (docs/model.md §6).
    #[test]
    fn quasi_steady_radicals_closed_form() {
        let kin = Kinetics { rates: Rates::Constant { k_p: 5.0, k_t: 1e4 }, ..Kinetics::thesis() };
        let i = 150.0;
        let times = [0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 40.0];
        let mut st = Stats::default();
        let ys = integrate_point(&kin, |_| i, &times, &tight(), &mut st).unwrap();
        let a = kin.k_pr * i;
        for (t, y) in times.iter().zip(&ys) {
            let ln_exact = 2.0 * 5.0 / a * (a * kin.c_i0 / 1e4).sqrt() * (1.0 - (-a * t / 2.0).exp());
            let cm_exact = kin.c_m0 * (-ln_exact).exp();
            // C_M within 0.1 % from 0.5 s on (docs/model.md §6).
            assert!((y[2] - cm_exact).abs() < 1e-3 * cm_exact, "t = {t}: C_M {} vs {cm_exact}", y[2]);
            // The logarithm itself carries the radical build-up lag τ' ln 2 with
            // τ' = 1/(m k_t C_R,ss) ≈ 3.2 ms, i.e. 0.45 % at 0.5 s and < 0.1 % from 5 s on.
            let ln_num = (kin.c_m0 / y[2]).ln();
            let tol = if *t >= 5.0 { 1e-3 } else { 6e-3 };
            println!(
                "t {t}: ln(C_M0/C_M) {ln_num:.8} vs quasi-steady {ln_exact:.8}, rel {:.2e}",
                ln_num / ln_exact - 1.0
            );
            assert!((ln_num - ln_exact).abs() < tol * ln_exact, "t = {t}: ln {ln_num} vs {ln_exact}");
        }
    }

    /// d ln C_O/dt = −k_O C_R and d ln C_M/dt = −k_p C_R for any radical history, so
    /// C_O/C_O0 = (C_M/C_M0)^{k_O/k_p} with constant rates (docs/model.md §6).
    #[test]
    fn oxygen_identity() {
        let kin = Kinetics { rates: Rates::Constant { k_p: 1.0, k_t: 10.0 }, k_o: Some(50.0), ..Kinetics::thesis() };
        let times: Vec<f64> = (1..=20).map(|k| 0.5 * k as f64).collect();
        let mut st = Stats::default();
        let ys = integrate_point(&kin, |_| 100.0, &times, &tight(), &mut st).unwrap();
        let mut checked = 0;
        for y in &ys {
            let lhs = (y[3] / kin.c_o0).ln();
            let rhs = 50.0 * (y[2] / kin.c_m0).ln();
            if lhs > -30.0 {
                assert!((lhs - rhs).abs() < 1e-6 * lhs.abs().max(1e-3), "ln(C_O/C_O0) {lhs} vs {rhs}");
                checked += 1;
            }
        }
        // The inhibition phase must actually be covered (oxygen falls by orders of magnitude).
        assert!(checked >= 3 && (ys[checked - 1][3] / kin.c_o0) < 1e-3, "checked {checked}");
    }

    /// Explicit Euler converges to the implicit reference at first order as Δt → 0.
    #[test]
    fn explicit_converges_to_implicit_at_first_order() {
        let kin = Kinetics::thesis();
        let t_end = 10.0;
        let mut st = Stats::default();
        let reference = integrate_point(&kin, |_| 150.0, &[t_end], &tight(), &mut st).unwrap()[0];
        let mut errs = Vec::new();
        for dt in [0.04, 0.02, 0.01, 0.005] {
            let y = integrate_point(&kin, |_| 150.0, &[t_end], &Integrator::Explicit { dt }, &mut st).unwrap()[0];
            errs.push((kin.rho(&y) - kin.rho(&reference)).abs());
        }
        println!("explicit Euler vs implicit reference, |Δρ(10 s)| at Δt = 0.04, 0.02, 0.01, 0.005 s: {errs:?}");
        for w in errs.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!((order - 1.0).abs() < 0.1, "observed order {order}, errors {errs:?}");
        }
        assert!(errs[3] < 1e-3, "{errs:?}");
    }

    /// The stiff PEGDA system with oxygen: a loose tolerance and 1 s maximum step stay
    /// close to a tightly resolved reference; explicit Euler at a coarse step refuses.
    #[test]
    fn implicit_loose_matches_tight_on_pegda_with_oxygen() {
        let kin = Kinetics::pegda250(true);
        let times: Vec<f64> = (1..=60).map(|k| 0.5 * k as f64).collect();
        let mut st = Stats::default();
        let reference = integrate_point(&kin, |_| 100.0, &times, &tight(), &mut st).unwrap();
        let loose = Integrator::Implicit(ImplicitSettings::new(1e-4, 1.0));
        let mut st_loose = Stats::default();
        let ys = integrate_point(&kin, |_| 100.0, &times, &loose, &mut st_loose).unwrap();
        let worst = ys.iter().zip(&reference).map(|(a, b)| (kin.rho(a) - kin.rho(b)).abs()).fold(0.0, f64::max);
        assert!(worst < 5e-3, "max |Δρ| = {worst}");
        assert!(kin.rho(&reference[59]) > 0.5, "the reference must reach a high cure");
        // An independent check of the reference: explicit Euler at 2e-5 s.
        let fine = integrate_point(&kin, |_| 100.0, &times, &Integrator::Explicit { dt: 2e-5 }, &mut st).unwrap();
        let gap = fine.iter().zip(&reference).map(|(a, b)| (kin.rho(a) - kin.rho(b)).abs()).fold(0.0, f64::max);
        assert!(gap < 2e-3, "explicit 2e-5 s vs implicit 1e-10: {gap}");
        let e = integrate_point(&kin, |_| 100.0, &times, &Integrator::Explicit { dt: 0.01 }, &mut st).unwrap_err();
        assert!(e.contains("cannot resolve"), "{e}");
    }

    #[test]
    fn explicit_reports_negative_concentration() {
        // A huge initiation rate drives C_I negative in one Euler step before any
        // stability estimate on C_R could object.
        let kin = Kinetics { k_pr: 1.0, ..Kinetics::thesis() };
        let mut st = Stats::default();
        let e = integrate_point(&kin, |_| 1e6, &[1.0], &Integrator::Explicit { dt: 0.1 }, &mut st).unwrap_err();
        assert!(e.contains("cannot resolve") || e.contains("negative"), "{e}");
    }

    #[test]
    fn concentrations_stay_positive_and_bounded() {
        let kin = Kinetics::pegda250(true);
        let mut st = Stats::default();
        let times: Vec<f64> = (1..=40).map(|k| k as f64).collect();
        let ys = integrate_point(
            &kin,
            |t| if t < 20.0 { 200.0 } else { 0.0 },
            &times,
            &Integrator::Implicit(ImplicitSettings::new(1e-4, 0.5)),
            &mut st,
        )
        .unwrap();
        for y in &ys {
            assert!((0..4).all(|k| y[k] >= 0.0 && y[k].is_finite()), "{y:?}");
            assert!(y[0] <= kin.c_i0 && y[2] <= kin.c_m0);
        }
        // Dark cure continues but the initiator stops decomposing.
        assert_eq!(ys[25][0], ys[39][0]);
        assert!(kin.rho(&ys[39]) >= kin.rho(&ys[19]));
    }

    fn print_rows(title: &str, rho_ref: f64, rows: &[CostRow]) {
        println!("{title}, ρ_ref = {rho_ref:.6}");
        println!(
            "{:<9} {:>9} {:>11} {:>9} {:>9} {:>10}  status",
            "method", "Δt|tol", "wall (s)", "steps", "newton", "|Δρ|"
        );
        for r in rows {
            println!(
                "{:<9} {:>9.1e} {:>11.3e} {:>9} {:>9} {:>10.2e}  {}",
                r.method,
                r.parameter,
                r.wall_s,
                r.steps,
                r.newton_iterations,
                r.error_rho,
                r.status.chars().take(70).collect::<String>()
            );
        }
    }

    #[test]
    fn print_cost_study() {
        // The thesis' constant-rate resin (sect. 5.5) is not stiff: explicit Euler is cheap.
        let (rho_ref, rows) =
            cost_study(&Kinetics::thesis(), 150.0, 30.0, &[0.2, 0.1, 0.02, 0.005], &[1e-3, 1e-4, 1e-5]).unwrap();
        print_rows("thesis constant rates, I = 150 W/m², t_end = 30 s", rho_ref, &rows);
        assert!(rows.iter().all(|r| r.status == "ok"));
        let kin = Kinetics::pegda250(true);
        let (rho_ref, rows) =
            cost_study(&kin, 100.0, 30.0, &[1e-2, 2e-4, 1e-4, 5e-5, 2e-5], &[1e-3, 1e-4, 1e-5, 1e-6, 1e-7]).unwrap();
        print_rows("PEGDA-250 + O2, I = 100 W/m², t_end = 30 s", rho_ref, &rows);
        assert!(rows[0].error_rho.is_nan() && rows[0].status.contains("cannot resolve"));
        assert!(rows.iter().filter(|r| r.method == "implicit").all(|r| r.error_rho < 10.0 * r.parameter.max(1e-6)));
    }
}
