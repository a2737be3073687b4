//! Isotropic rubber laws of docs/model.md §2 beyond neo-Hookean, reduced to plane stress with
//! incompressibility exact: F = diag(F2, λ3), λ3 = 1/J, J = det F2, so the 3D right
//! Cauchy–Green tensor is C = diag(C2, J⁻²) and
//!
//!   I1 = tr C2 + J⁻²,   I2 = ½[(tr C)² − tr C²] = J⁻² tr C2 + J²   (det C2 = J²).
//!
//! The reduced energy is W2(F2) = W(I1(F2), I2(F2)); the out-of-plane pressure has been
//! eliminated analytically (σ33 = 0), which is why P2 = ∂W2/∂F2 carries no Lagrange
//! multiplier. Stress and tangent follow from the chain rule through the invariants with
//! exact first and second derivatives of I1, I2 with respect to F2 (see `Kinematics`).

use super::neo_classical::Tangent;
use super::{Inadmissible, Tensor2};

/// Largest admissible chain stretch ratio λch/√N of the Arruda–Boyce law. The 8-chain
/// network locks as λch → √N (β = L⁻¹ → ∞); states at or beyond 99 % of the locking
/// stretch are rejected with [`Inadmissible::ChainLocking`], so that a Newton iterate
/// overshooting towards locking is cut back instead of evaluating an energy that is
/// dominated by the singularity (at the limit W1 ≈ 17 G and ∂W1/∂I1 ≈ 280 G/N, still
/// finite; just below it everything stays finite, past it nothing is evaluated).
pub const LOCKING_LIMIT: f64 = 0.99;

/// Largest relative error of [`inverse_langevin`] against the exact inverse on
/// 0 < x < 1 (measured 2.753e-3 at x ≈ 0.78, see the tests).
pub const INVERSE_LANGEVIN_MAX_REL_ERROR: f64 = 2.8e-3;

/// Approximate inverse Langevin function β = L⁻¹(x), L(β) = coth β − 1/β, for 0 ≤ x < 1:
/// Kröger's (2015, J. Non-Newtonian Fluid Mech. 223) correction of Cohen's Padé form,
///
///   L⁻¹(x) ≈ x (3 − (6x² + x⁴ − 2x⁶)/5) / (1 − x²),
///
/// maximum relative error 0.28 % ([`INVERSE_LANGEVIN_MAX_REL_ERROR`]). Chosen over more
/// accurate fits because it is odd in x with a numerator polynomial in u = x², so the
/// Arruda–Boyce energy W ∝ ∫ L⁻¹ has a closed form (logarithm plus polynomial) and the
/// stress is the exact derivative of the energy actually evaluated. It matches the series
/// 3x + 9x³/5 + O(x⁵) and the pole 1/(1 − x) as x → 1, so the error vanishes at both ends.
pub fn inverse_langevin(x: f64) -> f64 {
    let u = x * x;
    x * kroger_p(u) / (1.0 - u)
}

/// Numerator polynomial P(u) of [`inverse_langevin`]: L⁻¹(x) ≈ x P(x²)/(1 − x²).
fn kroger_p(u: f64) -> f64 {
    3.0 - u * (6.0 + u * (1.0 - 2.0 * u)) / 5.0
}

/// Plane-stress incompressible Mooney–Rivlin: W = C1 (I1 − 3) + C2 (I2 − 3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MooneyRivlin {
    c1: f64,
    c2: f64,
}

impl MooneyRivlin {
    /// C1, C2 in Pa. Both must be ≥ 0 with C1 + C2 > 0: then W is polyconvex, so the
    /// reduced law stays elliptic at every admissible F2 (the FE tangent and Newton rely
    /// on it); a negative C2 fitted to a narrow data range can lose ellipticity.
    pub fn new(c1: f64, c2: f64) -> Result<Self, String> {
        if !(c1.is_finite() && c2.is_finite() && c1 >= 0.0 && c2 >= 0.0 && c1 + c2 > 0.0) {
            return Err(format!(
                "Mooney–Rivlin: C1 = {c1}, C2 = {c2}; allowed: finite C1 ≥ 0, C2 ≥ 0 with C1 + C2 > 0"
            ));
        }
        Ok(Self { c1, c2 })
    }
    pub fn c1(&self) -> f64 {
        self.c1
    }
    pub fn c2(&self) -> f64 {
        self.c2
    }

    /// Small-strain shear modulus 2 (C1 + C2).
    pub fn modulus(&self) -> f64 {
        2.0 * (self.c1 + self.c2)
    }

    pub fn check(&self, f: &Tensor2) -> Result<(), Inadmissible> {
        Kinematics::new(f).map(|_| ())
    }

    pub fn energy(&self, f: &Tensor2) -> Option<f64> {
        let k = Kinematics::new(f).ok()?;
        Some(self.c1 * k.i1_minus_3 + self.c2 * k.i2_minus_3)
    }

    pub fn stress(&self, f: &Tensor2) -> Option<Tensor2> {
        self.stress_tangent(f, false).map(|(p, _)| p)
    }

    /// First Piola stress and, when `with_tangent`, ∂P/∂F (pairs (iJ) flattened 2i + J).
    pub fn stress_tangent(&self, f: &Tensor2, with_tangent: bool) -> Option<(Tensor2, Tangent)> {
        let k = Kinematics::new(f).ok()?;
        let d = EnergyDerivatives { w1: self.c1, w2: self.c2, w11: 0.0, w12: 0.0, w22: 0.0 };
        Some(k.stress_tangent(&d, with_tangent))
    }
}

/// Plane-stress incompressible 8-chain (Arruda–Boyce) network, docs/model.md §2 / Eq. 2.30:
///
///   W = G √N [λch β + √N ln(β/sinh β)] − W(λch = 1),  λch = √(I1/3),  β = L⁻¹(λch/√N).
///
/// Normalisation: G (= n k_B T) is the prefactor of the printed formula, not the initial
/// shear modulus; the latter is μ0 = 2 ∂W/∂I1 at F = I = G (√N/3) L⁻¹(1/√N)
/// = G (1 + 3/(5N) + 99/(175N²) + …) and tends to G (neo-Hookean) as N → ∞.
///
/// With the exact L⁻¹, ∂W/∂λch = G √N β (the λch-derivative of β cancels because
/// L(β) = λch/√N), i.e. W = G N ∫ L⁻¹(s) ds from 1/√N to λch/√N. That integral form is
/// what is evaluated here, with L⁻¹ replaced by [`inverse_langevin`]: it is then exact in
/// closed form, and stress and tangent are the exact derivatives of the energy returned
/// (the printed formula with an approximate β would not be). In u = x² = I1/(3N):
///
///   ∂W/∂I1 = (G/6) P(u)/(1 − u),   W = (G N/2) ∫ P(v)/(1 − v) dv from 1/N to u,
///
/// with P(u) the numerator of [`inverse_langevin`]; the energy differs from the printed
/// formula with the exact β by at most [`INVERSE_LANGEVIN_MAX_REL_ERROR`] relative.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArrudaBoyce {
    g: f64,
    n: f64,
}

impl ArrudaBoyce {
    /// `g` in Pa (> 0), `n` the number of Kuhn segments per chain; the reference state
    /// itself must lie below the locking guard, 1/√N < [`LOCKING_LIMIT`] (N > 1.0203).
    pub fn new(g: f64, n: f64) -> Result<Self, String> {
        if !(g.is_finite() && g > 0.0) {
            return Err(format!("Arruda–Boyce: G = {g}; allowed: finite G > 0"));
        }
        let n_min = 1.0 / (LOCKING_LIMIT * LOCKING_LIMIT);
        if !(n.is_finite() && n > n_min) {
            return Err(format!(
                "Arruda–Boyce: N = {n}; allowed: finite N > {n_min:.4} (the undeformed chains must lie below the \
                 locking guard λch/√N < {LOCKING_LIMIT})"
            ));
        }
        Ok(Self { g, n })
    }
    pub fn g(&self) -> f64 {
        self.g
    }
    pub fn n(&self) -> f64 {
        self.n
    }

    /// Initial shear modulus μ0 = (G/3) P(1/N)/(1 − 1/N) of the law as implemented
    /// (= G (1 + 3/(5N) + 8/(15N²) + …) with the approximate L⁻¹).
    pub fn modulus(&self) -> f64 {
        let u0 = 1.0 / self.n;
        self.g * kroger_p(u0) / (3.0 * (1.0 - u0))
    }

    /// λch/√N at F2, or why F2 is inadmissible.
    pub fn chain_stretch_ratio(&self, f: &Tensor2) -> Result<f64, Inadmissible> {
        let k = Kinematics::new(f)?;
        self.ratio_of(&k)
    }

    fn ratio_of(&self, k: &Kinematics) -> Result<f64, Inadmissible> {
        let ratio = ((k.i1_minus_3 + 3.0) / (3.0 * self.n)).sqrt();
        if ratio.is_nan() || ratio >= LOCKING_LIMIT {
            return Err(Inadmissible::ChainLocking { ratio, limit: LOCKING_LIMIT });
        }
        Ok(ratio)
    }

    pub fn check(&self, f: &Tensor2) -> Result<(), Inadmissible> {
        self.chain_stretch_ratio(f).map(|_| ())
    }

    pub fn energy(&self, f: &Tensor2) -> Option<f64> {
        let k = Kinematics::new(f).ok()?;
        self.ratio_of(&k).ok()?;
        let u0 = 1.0 / self.n;
        // Measured from the reference through du = (I1 − 3)/(3N), so small strains do not
        // lose digits to the O(1) values of the antiderivative at u and u0.
        let du = k.i1_minus_3 / (3.0 * self.n);
        let u = u0 + du;
        // ∫ P/(1 − v) = ∫ [2/(1 − v) − Q(v)],  P(v) = 2 + (v − 1) Q(v),  Q = (2v² + v − 5)/5.
        let log_part = -2.0 * (-du / (1.0 - u0)).ln_1p();
        let poly_part = du * ((2.0 / 15.0) * (u * u + u * u0 + u0 * u0) + 0.1 * (u + u0) - 1.0);
        Some(0.5 * self.g * self.n * (log_part - poly_part))
    }

    pub fn stress(&self, f: &Tensor2) -> Option<Tensor2> {
        self.stress_tangent(f, false).map(|(p, _)| p)
    }

    /// First Piola stress and, when `with_tangent`, ∂P/∂F (pairs (iJ) flattened 2i + J).
    pub fn stress_tangent(&self, f: &Tensor2, with_tangent: bool) -> Option<(Tensor2, Tangent)> {
        let k = Kinematics::new(f).ok()?;
        self.ratio_of(&k).ok()?;
        let u = (k.i1_minus_3 + 3.0) / (3.0 * self.n);
        let w1 = self.g * kroger_p(u) / (6.0 * (1.0 - u));
        // d/du [P/(1 − u)] = [P'(u)(1 − u) + P(u)]/(1 − u)², numerator expanded; positive on
        // [0, 1), so W is convex in I1.
        let num = 1.8 + u * (-0.4 + u * (1.4 - 0.8 * u));
        let w11 = self.g * num / (18.0 * self.n * (1.0 - u) * (1.0 - u));
        let d = EnergyDerivatives { w1, w2: 0.0, w11, w12: 0.0, w22: 0.0 };
        Some(k.stress_tangent(&d, with_tangent))
    }
}

/// ∂W/∂I1, ∂W/∂I2 and the second derivatives at one state.
struct EnergyDerivatives {
    w1: f64,
    w2: f64,
    w11: f64,
    w12: f64,
    w22: f64,
}

/// Invariants of the plane-stress incompressible state and their first derivatives with
/// respect to F2 (flattened 2i + J). With a = tr C2 = F:F, g = J⁻² and cof = ∂J/∂F = J F⁻ᵀ:
///
///   ∂I1/∂F = 2F + g' cof,   ∂I2/∂F = 2g F + (2J + a g') cof,   g' = −2J⁻³, g'' = 6J⁻⁴.
struct Kinematics {
    j: f64,
    a: f64,
    g: f64,
    i1_minus_3: f64,
    i2_minus_3: f64,
    f: [f64; 4],
    cof: [f64; 4],
    d1: [f64; 4],
    d2: [f64; 4],
}

/// ∂²J/∂F_α∂F_β = ε_ik ε_JL for α = (iJ), β = (kL): J is bilinear in 2D.
const HESS_J: [[f64; 4]; 4] =
    [[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, -1.0, 0.0], [0.0, -1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]];

impl Kinematics {
    #[inline]
    fn new(f: &Tensor2) -> Result<Self, Inadmissible> {
        let j = f[0][0] * f[1][1] - f[0][1] * f[1][0];
        // A non-finite F2 (NaN included) is no admissible state either.
        if !j.is_finite() || j <= 0.0 {
            return Err(Inadmissible::Inverted);
        }
        let ff = [f[0][0], f[0][1], f[1][0], f[1][1]];
        let a = ff.iter().map(|v| v * v).sum::<f64>();
        let g = 1.0 / (j * j);
        if !(a.is_finite() && g.is_finite()) {
            return Err(Inadmissible::Inverted);
        }
        let gp = -2.0 * g / j;
        let cof = [f[1][1], -f[1][0], -f[0][1], f[0][0]];
        let mut d1 = [0.0; 4];
        let mut d2 = [0.0; 4];
        for al in 0..4 {
            d1[al] = 2.0 * ff[al] + gp * cof[al];
            d2[al] = 2.0 * g * ff[al] + (2.0 * j + a * gp) * cof[al];
        }
        Ok(Self { j, a, g, i1_minus_3: a + g - 3.0, i2_minus_3: j * j + a * g - 3.0, f: ff, cof, d1, d2 })
    }

    /// P = W1 ∂I1/∂F + W2 ∂I2/∂F and, with the second derivatives
    ///   ∂²I1 = 2 𝟙 + g'' cof⊗cof + g' H,
    ///   ∂²I2 = 2g 𝟙 + (2 + a g'') cof⊗cof + 2g' (F⊗cof + cof⊗F) + (2J + a g') H
    /// (H = ∂²J/∂F∂F), the tangent
    ///   W1 ∂²I1 + W2 ∂²I2 + W11 dI1⊗dI1 + W12 (dI1⊗dI2 + dI2⊗dI1) + W22 dI2⊗dI2.
    #[inline]
    fn stress_tangent(&self, d: &EnergyDerivatives, with_tangent: bool) -> (Tensor2, Tangent) {
        let mut pf = [0.0; 4];
        for al in 0..4 {
            pf[al] = d.w1 * self.d1[al] + d.w2 * self.d2[al];
        }
        let p = [[pf[0], pf[1]], [pf[2], pf[3]]];
        let mut t = [[0.0; 4]; 4];
        if with_tangent {
            let (j, a, g) = (self.j, self.a, self.g);
            let gp = -2.0 * g / j;
            let gpp = 6.0 * g * g;
            let (f, cof, d1, d2) = (&self.f, &self.cof, &self.d1, &self.d2);
            for al in 0..4 {
                for be in 0..4 {
                    let id = if al == be { 1.0 } else { 0.0 };
                    let cc = cof[al] * cof[be];
                    let h = HESS_J[al][be];
                    let h1 = 2.0 * id + gpp * cc + gp * h;
                    let h2 = 2.0 * g * id
                        + (2.0 + a * gpp) * cc
                        + 2.0 * gp * (f[al] * cof[be] + cof[al] * f[be])
                        + (2.0 * j + a * gp) * h;
                    t[al][be] = d.w1 * h1
                        + d.w2 * h2
                        + d.w11 * d1[al] * d1[be]
                        + d.w12 * (d1[al] * d2[be] + d2[al] * d1[be])
                        + d.w22 * d2[al] * d2[be];
                }
            }
        }
        (p, t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Langevin function L(β) = coth β − 1/β; the series below β = 0.05 avoids the
    /// cancellation of the closed form (truncation < 1e-16 relative there).
    fn langevin(b: f64) -> f64 {
        if b < 0.05 {
            let b2 = b * b;
            b * (1.0 / 3.0 - b2 * (1.0 / 45.0 - b2 * (2.0 / 945.0 - b2 / 4725.0)))
        } else {
            1.0 / b.tanh() - 1.0 / b
        }
    }

    fn langevin_prime(b: f64) -> f64 {
        if b < 0.05 {
            let b2 = b * b;
            1.0 / 3.0 - b2 * (1.0 / 15.0 - b2 * 2.0 / 189.0)
        } else {
            1.0 / (b * b) - 1.0 / b.sinh().powi(2)
        }
    }

    /// Reference inverse: Newton on L(β) = x from Cohen's Padé form (not the
    /// approximation under test), safeguarded by the bracket it maintains.
    fn inverse_langevin_exact(x: f64) -> f64 {
        let (mut lo, mut hi) = (0.0, 1.0 / (1.0 - x) + 1.0);
        let mut b = (x * (3.0 - x * x) / (1.0 - x * x)).clamp(lo, hi);
        for _ in 0..200 {
            let r = langevin(b) - x;
            if r > 0.0 {
                hi = b;
            } else {
                lo = b;
            }
            let mut next = b - r / langevin_prime(b);
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            let done = (next - b).abs() <= 1e-15 * b;
            b = next;
            if done {
                break;
            }
        }
        b
    }

    fn ab_grid() -> Vec<f64> {
        let mut x: Vec<f64> = (1..10000).map(|k| k as f64 / 10000.0).collect();
        x.extend((4..=8).map(|m| 1.0 - 10f64.powi(-m)));
        x
    }

    /// The reference inverse itself: L(β) reproduces x to 1e-12 relative (the closed form
    /// of L loses ~3/β² ulps to cancellation just above the series range), nine orders
    /// below the errors it is used to measure.
    #[test]
    fn reference_inverse_langevin_is_exact() {
        for x in ab_grid() {
            let b = inverse_langevin_exact(x);
            assert!((langevin(b) - x).abs() <= 1e-12 * x, "x = {x}: L(β) − x = {:e}", langevin(b) - x);
        }
        // L⁻¹ series 3x + 9x³/5 + 297x⁵/175 at small x.
        let x: f64 = 1e-3;
        let series = 3.0 * x + 1.8 * x.powi(3) + 297.0 / 175.0 * x.powi(5);
        assert!((inverse_langevin_exact(x) - series).abs() < 1e-14 * series);
    }

    /// Maximum relative error of the approximation on the grid 1e-4 … 1 − 1e-8 is the
    /// stated one (2.753e-3, attained near x = 0.78), and it vanishes at both ends.
    #[test]
    fn inverse_langevin_error_is_as_stated() {
        let (mut worst, mut at) = (0.0f64, 0.0);
        for x in ab_grid() {
            let rel = (inverse_langevin(x) / inverse_langevin_exact(x) - 1.0).abs();
            if rel > worst {
                (worst, at) = (rel, x);
            }
        }
        eprintln!("inverse Langevin: max relative error {worst:.4e} at x = {at}");
        assert!(worst <= INVERSE_LANGEVIN_MAX_REL_ERROR, "{worst:e}");
        assert!(worst > 2.7e-3 && (0.76..0.80).contains(&at), "stated bound is not tight: {worst:e} at {at}");
        for x in [1e-3, 1.0 - 1e-6] {
            let rel = (inverse_langevin(x) / inverse_langevin_exact(x) - 1.0).abs();
            assert!(rel < 1e-6, "x = {x}: {rel:e}");
        }
    }

    fn mr() -> MooneyRivlin {
        MooneyRivlin::new(1.5e5, 0.6e5).unwrap()
    }
    fn ab() -> ArrudaBoyce {
        ArrudaBoyce::new(3e5, 2.5).unwrap()
    }

    fn states() -> Vec<Tensor2> {
        vec![[[1.2, 0.3], [-0.15, 0.85]], [[0.7, -0.2], [0.1, 1.1]], [[1.6, 0.05], [0.4, 0.8]]]
    }

    type Energy<'a> = &'a dyn Fn(&Tensor2) -> Option<f64>;
    type StressTangent<'a> = &'a dyn Fn(&Tensor2, bool) -> Option<(Tensor2, Tangent)>;

    /// P = central difference of W and ∂P/∂F = central difference of P (h = 1e-6), to
    /// 1e-6 relative to the largest entry.
    fn check_derivatives(name: &str, energy: Energy, st: StressTangent, f: &Tensor2) {
        let (p, t) = st(f, true).unwrap();
        let h = 1e-6;
        let ps = p.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()));
        let ts = t.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()));
        for k in 0..2 {
            for l in 0..2 {
                let (mut fp, mut fm) = (*f, *f);
                fp[k][l] += h;
                fm[k][l] -= h;
                let fd = (energy(&fp).unwrap() - energy(&fm).unwrap()) / (2.0 * h);
                let rel = (fd - p[k][l]).abs() / ps;
                assert!(rel < 1e-6, "{name} {f:?}: P{k}{l} {} vs FD {fd} (rel {rel:e})", p[k][l]);
                let (pp, _) = st(&fp, false).unwrap();
                let (pm, _) = st(&fm, false).unwrap();
                for i in 0..2 {
                    for jj in 0..2 {
                        let fd = (pp[i][jj] - pm[i][jj]) / (2.0 * h);
                        let rel = (fd - t[2 * i + jj][2 * k + l]).abs() / ts;
                        assert!(rel < 1e-6, "{name} {f:?}: dP{i}{jj}/dF{k}{l} rel err {rel:e}");
                    }
                }
            }
        }
        // Hyperelastic: the tangent is symmetric.
        for a in 0..4 {
            for b in 0..4 {
                assert!((t[a][b] - t[b][a]).abs() <= 1e-12 * ts, "{name}: tangent not symmetric");
            }
        }
    }

    #[test]
    fn mooney_rivlin_stress_and_tangent_are_derivatives() {
        let m = mr();
        for f in states() {
            check_derivatives("MR", &|f| m.energy(f), &|f, w| m.stress_tangent(f, w), &f);
        }
    }

    #[test]
    fn arruda_boyce_stress_and_tangent_are_derivatives() {
        let m = ab();
        let mut fs = states();
        // Close to the guard: λch/√N ≈ 0.97 (uniaxial λ = 2.5, lateral λ^-1/2).
        let lam: f64 = 2.5;
        fs.push([[lam, 0.0], [0.0, lam.powf(-0.5)]]);
        assert!((m.chain_stretch_ratio(&fs[3]).unwrap() - 0.97).abs() < 0.01);
        for f in fs {
            check_derivatives("AB", &|f| m.energy(f), &|f, w| m.stress_tangent(f, w), &f);
        }
        // Larger N: the same checks with a softer nonlinearity.
        let m = ArrudaBoyce::new(1e5, 25.0).unwrap();
        for f in states() {
            check_derivatives("AB N=25", &|f| m.energy(f), &|f, w| m.stress_tangent(f, w), &f);
        }
    }

    /// The invariants: I2 = J⁻² tr C2 + J² equals ½[(tr C)² − tr C²] of C = diag(C2, J⁻²),
    /// formed here from the 3D C directly; energies vanish at F = I.
    #[test]
    fn invariants_match_the_3d_definition() {
        for f in states() {
            let k = Kinematics::new(&f).unwrap();
            let mut c = [[0.0; 3]; 3];
            for i in 0..2 {
                for j in 0..2 {
                    c[i][j] = f[0][i] * f[0][j] + f[1][i] * f[1][j];
                }
            }
            c[2][2] = 1.0 / (k.j * k.j);
            let tr = c[0][0] + c[1][1] + c[2][2];
            let tr2 = (0..3).flat_map(|i| (0..3).map(move |j| (i, j))).map(|(i, j)| c[i][j] * c[j][i]).sum::<f64>();
            assert!((k.i1_minus_3 + 3.0 - tr).abs() < 1e-14 * tr);
            assert!((k.i2_minus_3 + 3.0 - 0.5 * (tr * tr - tr2)).abs() < 1e-13 * tr * tr);
        }
        let id = [[1.0, 0.0], [0.0, 1.0]];
        assert_eq!(mr().energy(&id), Some(0.0));
        assert!(ab().energy(&id).unwrap().abs() < 1e-20);
        assert!(mr().stress(&id).unwrap().iter().flatten().all(|v| v.abs() < 1e-9));
        assert!(ab().stress(&id).unwrap().iter().flatten().all(|v| v.abs() < 1e-9));
    }

    /// Uniaxial tension/compression, lateral face free: the in-plane lateral stretch is
    /// λ^(-1/2) (= λ3), and P11 = 2(λ − λ⁻²)(C1 + C2/λ), P22 = 0, to 1e-12 relative.
    #[test]
    fn mooney_rivlin_uniaxial_nominal_stress() {
        let m = mr();
        for lam in [0.6f64, 0.95, 1.3, 2.5] {
            let p = m.stress(&[[lam, 0.0], [0.0, lam.powf(-0.5)]]).unwrap();
            let exact = 2.0 * (lam - lam.powi(-2)) * (m.c1() + m.c2() / lam);
            assert!((p[0][0] - exact).abs() < 1e-12 * m.modulus(), "λ = {lam}: {} vs {exact}", p[0][0]);
            assert!(p[1][1].abs() < 1e-12 * m.modulus() && p[0][1] == 0.0 && p[1][0] == 0.0);
        }
    }

    /// Uniaxial 8-chain: P11 = (G √N / (3 λch)) L⁻¹(λch/√N) (λ − λ⁻²), λch² = (λ² + 2/λ)/3,
    /// with the exact L⁻¹: agreement within the approximation's error bound; P22 = 0.
    #[test]
    fn arruda_boyce_uniaxial_nominal_stress() {
        let m = ab();
        let mut worst = 0.0f64;
        for lam in [0.5f64, 0.8, 1.01, 1.5, 2.0, 2.35] {
            let p = m.stress(&[[lam, 0.0], [0.0, lam.powf(-0.5)]]).unwrap();
            let lch = ((lam * lam + 2.0 / lam) / 3.0).sqrt();
            let rn = m.n().sqrt();
            let exact = m.g() * rn / (3.0 * lch) * inverse_langevin_exact(lch / rn) * (lam - lam.powi(-2));
            let rel = (p[0][0] - exact).abs() / exact.abs();
            worst = worst.max(rel);
            assert!(rel <= INVERSE_LANGEVIN_MAX_REL_ERROR, "λ = {lam}: {} vs {exact} ({rel:e})", p[0][0]);
            assert!(p[1][1].abs() < 1e-12 * m.modulus());
        }
        // The comparison is not vacuous: the approximation error shows.
        assert!(worst > 1e-5, "{worst:e}");
    }

    /// The energy against the printed Eq. 2.30, W = G √N [λch β + √N ln(β/sinh β)] − W(1),
    /// with the exact β: within the approximation's relative error.
    #[test]
    fn arruda_boyce_energy_matches_printed_formula() {
        let m = ab();
        let rn = m.n().sqrt();
        let printed = |lch: f64| {
            let b = inverse_langevin_exact(lch / rn);
            m.g() * rn * (lch * b + rn * (b / b.sinh()).ln())
        };
        for f in states().into_iter().chain([[[2.2, 0.0], [0.0, 0.6]]]) {
            let i1 = Kinematics::new(&f).unwrap().i1_minus_3 + 3.0;
            let exact = printed((i1 / 3.0).sqrt()) - printed(1.0);
            let w = m.energy(&f).unwrap();
            assert!((w - exact).abs() <= INVERSE_LANGEVIN_MAX_REL_ERROR * exact, "{w} vs {exact}");
        }
    }

    /// Normalisation: μ0 = G (√N/3) L⁻¹(1/√N) (exact L⁻¹: within the approximation
    /// error), = G (1 + 3/(5N)) + O(N⁻²) (checked to 1/N² for N ≥ 10), → G as N → ∞,
    /// where the stress tends to the neo-Hookean one with shear modulus G.
    #[test]
    fn arruda_boyce_small_strain_limit_is_neo_hookean() {
        for n in [1.5, 2.5, 10.0, 100.0, 1e3, 1e4] {
            let m = ArrudaBoyce::new(2e5, n).unwrap();
            let exact = m.g() * n.sqrt() / 3.0 * inverse_langevin_exact(1.0 / n.sqrt());
            assert!((m.modulus() - exact).abs() <= INVERSE_LANGEVIN_MAX_REL_ERROR * exact, "N = {n}");
            if n >= 10.0 {
                let series = m.g() * (1.0 + 3.0 / (5.0 * n));
                assert!((m.modulus() - series).abs() < m.g() / (n * n), "N = {n}: {} vs {series}", m.modulus());
            }
        }
        let (g, n) = (2e5, 1e6);
        let m = ArrudaBoyce::new(g, n).unwrap();
        let nh = crate::material::NeoClassical::neo_hookean(g);
        for f in states() {
            let (p, q) = (m.stress(&f).unwrap(), nh.stress(&f).unwrap());
            for i in 0..2 {
                for j in 0..2 {
                    // Leading correction is (3/5) I1/(3N) ≈ 1e-6 of the stress.
                    assert!((p[i][j] - q[i][j]).abs() < 1e-5 * g, "{p:?} vs {q:?}");
                }
            }
        }
    }

    /// Sweeping uniaxial stretch through locking: every answer is finite or None, the
    /// switch happens at λch/√N = LOCKING_LIMIT, and nothing past it is evaluated.
    #[test]
    fn arruda_boyce_locking_is_a_status_never_nan() {
        let m = ab();
        let mut locked_at = None;
        for k in 0..4000 {
            let lam = 1.0 + k as f64 * 5e-4;
            let f = [[lam, 0.0], [0.0, lam.powf(-0.5)]];
            let ratio = ((lam * lam + 2.0 / lam) / (3.0 * m.n())).sqrt();
            match (m.energy(&f), m.stress_tangent(&f, true)) {
                (Some(w), Some((p, t))) => {
                    assert!(locked_at.is_none(), "admissible again past locking at λ = {lam}");
                    assert!(ratio < LOCKING_LIMIT + 1e-12);
                    assert!(w.is_finite() && p.iter().flatten().chain(t.iter().flatten()).all(|v| v.is_finite()));
                }
                (None, None) => {
                    assert!(ratio >= LOCKING_LIMIT - 1e-12, "rejected below the guard at λ = {lam}");
                    assert!(matches!(m.check(&f), Err(Inadmissible::ChainLocking { .. })));
                    locked_at.get_or_insert(lam);
                }
                other => panic!("energy and stress disagree at λ = {lam}: {other:?}"),
            }
        }
        assert!(locked_at.is_some(), "sweep never reached locking");
    }

    #[test]
    fn invalid_parameters_are_rejected() {
        assert!(MooneyRivlin::new(-1.0, 2.0).is_err());
        assert!(MooneyRivlin::new(1.0, -0.1).is_err());
        assert!(MooneyRivlin::new(0.0, 0.0).is_err());
        assert!(MooneyRivlin::new(f64::NAN, 1.0).is_err());
        assert!(MooneyRivlin::new(0.0, 1.0).is_ok());
        assert!(ArrudaBoyce::new(0.0, 5.0).is_err());
        assert!(ArrudaBoyce::new(1e5, 1.0).is_err());
        assert!(ArrudaBoyce::new(1e5, 1.02).is_err());
        assert!(ArrudaBoyce::new(1e5, f64::INFINITY).is_err());
        assert!(ArrudaBoyce::new(1e5, 1.03).is_ok());
    }
}
