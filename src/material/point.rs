//! Homogeneous (material-point) solutions of the plane-stress law: a free strip and a
//! strip blocked along x. Used by homogeneous scenes instead of a mesh, and as the
//! reference the FE solution is checked against.

use super::{PlaneStressLaw, Tensor2};

/// The status of a failed evaluation, for the error message.
fn inadmissible(law: &impl PlaneStressLaw, f: &Tensor2) -> String {
    match law.check(f) {
        Err(why) => format!("material point: {why}"),
        Ok(()) => "material point: law not evaluable".into(),
    }
}

/// Stretches (λx, λy) of a free strip: P11 = P22 = 0 with F2 = diag(λx, λy), for a law
/// whose stress is diagonal there (isotropic, or a director along x, y or e3). Newton from `guess`.
pub fn free_stretches(law: &impl PlaneStressLaw, guess: [f64; 2]) -> Result<[f64; 2], String> {
    let mut l = guess;
    for _ in 0..50 {
        let f = [[l[0], 0.0], [0.0, l[1]]];
        let (p, c) = law.stress_tangent(&f, true).ok_or_else(|| inadmissible(law, &f))?;
        let r = [p[0][0], p[1][1]];
        if r[0].abs().max(r[1].abs()) <= 1e-13 * law.modulus() {
            return Ok(l);
        }
        let (a, b, cc, d) = (c[0][0], c[0][3], c[3][0], c[3][3]);
        let det = a * d - b * cc;
        if det.abs() < f64::MIN_POSITIVE || !det.is_finite() {
            return Err("material point: singular tangent".into());
        }
        let dl = [-(d * r[0] - b * r[1]) / det, -(-cc * r[0] + a * r[1]) / det];
        // Stay in the admissible cone λ > 0.
        let mut s = 1.0;
        while l[0] + s * dl[0] <= 0.0 || l[1] + s * dl[1] <= 0.0 {
            s *= 0.5;
        }
        l = [l[0] + s * dl[0], l[1] + s * dl[1]];
    }
    Err("material point: Newton did not converge".into())
}

/// Strip held at λx = 1, free across (P22 = 0): returns (λy, P11).
pub fn blocked_x(law: &impl PlaneStressLaw) -> Result<(f64, f64), String> {
    let mut ly = 1.0f64;
    for _ in 0..50 {
        let f = [[1.0, 0.0], [0.0, ly]];
        let (p, c) = law.stress_tangent(&f, true).ok_or_else(|| inadmissible(law, &f))?;
        if p[1][1].abs() <= 1e-13 * law.modulus() {
            return Ok((ly, p[0][0]));
        }
        let step = -p[1][1] / c[3][3];
        let mut s = 1.0;
        while ly + s * step <= 0.0 {
            s *= 0.5;
        }
        ly += s * step;
    }
    Err("material point: Newton did not converge".into())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::lce::{Director, Lce, OrderLaw, spontaneous_stretch, step_ratios};

    fn lce(director: Director) -> Lce {
        Lce { order: OrderLaw { q0: 0.46, t_ni: 86.0, c: 10.0 }, g: 1e5, effectiveness: None, director }
    }

    #[test]
    fn free_strip_reaches_warner_terentjev_stretch() {
        for (director, along) in [(Director::InPlane(0.0), 0), (Director::InPlane(std::f64::consts::FRAC_PI_2), 1)] {
            let m = lce(director);
            let law = m.law(120.0, 25.0);
            let l = free_stretches(&law, [1.0, 1.0]).unwrap();
            let exact = spontaneous_stretch(m.order.order(120.0), m.order.order(25.0));
            assert!((l[along] - exact).abs() < 1e-12, "{l:?} vs {exact}");
            assert!((l[1 - along] - exact.powf(-0.5)).abs() < 1e-12);
        }
    }

    /// The solvers take any law: an isotropic one relaxes to the undeformed state from a
    /// distorted guess, and a guess past chain locking fails with that status.
    #[test]
    fn isotropic_laws_through_the_enum() {
        use crate::material::{ArrudaBoyce, Law, MooneyRivlin};
        for law in [Law::from(MooneyRivlin::new(1e5, 4e4).unwrap()), Law::from(ArrudaBoyce::new(1e5, 2.5).unwrap())] {
            let l = free_stretches(&law, [1.3, 0.8]).unwrap();
            assert!((l[0] - 1.0).abs() < 1e-12 && (l[1] - 1.0).abs() < 1e-12, "{law:?}: {l:?}");
        }
        let locked = Law::from(ArrudaBoyce::new(1e5, 2.5).unwrap());
        let err = free_stretches(&locked, [3.0, 3.0]).unwrap_err();
        assert!(err.contains("chain locking"), "{err}");
    }

    #[test]
    fn blocked_strip_stress_is_g_times_a_par_minus_a_perp() {
        let m = lce(Director::InPlane(0.0));
        let law = m.law(25.0, 100.0);
        let (ly, p) = blocked_x(&law).unwrap();
        let (ap, apar) = step_ratios(m.order.order(25.0), m.order.order(100.0));
        assert!((ly - 1.0).abs() < 1e-12);
        assert!((p - m.g * (apar - ap)).abs() < 1e-9 * m.g);
        assert!(p > 0.0, "heating a blocked strip gives tension");
    }
}
