//! Liquid crystal elastomer law (docs/model.md §3): sigmoid order parameter, cross-link
//! effectiveness φ(G), the step-length ratios a∥, a⊥ of A(T) = ℓ_ref ℓ(Q_eff)⁻¹, and the
//! resulting plane-stress neo-classical law.

use super::neo_classical::NeoClassical;

/// Parameters of the nematic–isotropic transition (docs/model.md §3.1).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct OrderLaw {
    /// Initial (low-temperature) order parameter, in [0, 1).
    pub q0: f64,
    /// Nematic–isotropic transition temperature, °C.
    pub t_ni: f64,
    /// Width of the transition, °C (> 0).
    pub c: f64,
}

impl OrderLaw {
    /// s(T) = Q0 / (1 + exp((T − T_NI)/c)); written so that large |T − T_NI|/c never
    /// overflows to Inf/NaN.
    pub fn order(&self, t: f64) -> f64 {
        let z = (t - self.t_ni) / self.c;
        if z > 0.0 {
            let e = (-z).exp();
            self.q0 * e / (1.0 + e)
        } else {
            self.q0 / (1.0 + z.exp())
        }
    }

    /// ds/dT = −s (1 − s/Q0) / c.
    pub fn d_order(&self, t: f64) -> f64 {
        if self.q0 == 0.0 {
            return 0.0;
        }
        let s = self.order(t);
        -s * (1.0 - s / self.q0) / self.c
    }
}

/// Cross-link density effectiveness φ(G) (docs/model.md §3.4, Eqs. 4.12–4.13).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Effectiveness {
    /// Optimal shear modulus Ḡ, Pa.
    pub g_opt: f64,
    /// Shear modulus above which there is no actuation, G_t > Ḡ, Pa.
    pub g_t: f64,
    pub alpha_1: f64,
    pub alpha_2: f64,
}

impl Effectiveness {
    pub fn phi(&self, g: f64) -> f64 {
        if g <= 0.0 || g >= self.g_t {
            return 0.0;
        }
        if g < self.g_opt {
            let r = (self.g_opt - g) / g;
            1.0 / (1.0 + r.powf(self.alpha_1))
        } else {
            1.0 - ((g - self.g_opt) / (self.g_t - self.g_opt)).powf(self.alpha_2)
        }
    }
}

/// Nematic director carried by the material; only directions plane stress can represent.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum Director {
    /// In-plane director at angle θ (rad) from the x axis.
    InPlane(f64),
    /// Director along the out-of-plane axis e3.
    OutOfPlane,
}

/// a⊥ and a∥ of A = a⊥ (I − n0⊗n0) + a∥ n0⊗n0 (docs/model.md §3.2).
pub fn step_ratios(q_ref: f64, q_eff: f64) -> (f64, f64) {
    let a_perp = (1.0 - q_ref) / (1.0 - q_eff);
    let a_par = (1.0 + 2.0 * q_ref) / (1.0 + 2.0 * q_eff);
    (a_perp, a_par)
}

/// Warner–Terentjev spontaneous stretch along the director of a free strip.
pub fn spontaneous_stretch(q_ref: f64, q_eff: f64) -> f64 {
    let (a_perp, a_par) = step_ratios(q_ref, q_eff);
    (a_perp / a_par).powf(1.0 / 3.0)
}

/// An LCE material: order law, stiffness, optional cross-link effectiveness, director.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Lce {
    pub order: OrderLaw,
    /// Shear modulus G, Pa.
    pub g: f64,
    /// φ(G) scales the order change; `None` means φ = 1 (G at the optimum).
    pub effectiveness: Option<Effectiveness>,
    pub director: Director,
}

impl Lce {
    pub fn phi(&self) -> f64 {
        self.effectiveness.map_or(1.0, |e| e.phi(self.g))
    }

    /// Q_eff(T) = Q_ref + φ (s(T) − Q_ref), Q_ref = s(T_start).
    pub fn q_eff(&self, t_start: f64, t: f64) -> f64 {
        let q_ref = self.order.order(t_start);
        q_ref + self.phi() * (self.order.order(t) - q_ref)
    }

    /// The plane-stress law at temperature `t` with the body stress-free at `t_start`.
    pub fn law(&self, t_start: f64, t: f64) -> NeoClassical {
        let q_ref = self.order.order(t_start);
        let (a_perp, a_par) = step_ratios(q_ref, self.q_eff(t_start, t));
        match self.director {
            Director::InPlane(theta) => {
                let (s, c) = theta.sin_cos();
                let d = a_par - a_perp;
                NeoClassical { g: self.g, a: [a_perp + d * c * c, d * c * s, a_perp + d * s * s], a33: a_perp }
            }
            Director::OutOfPlane => NeoClassical { g: self.g, a: [a_perp, 0.0, a_perp], a33: a_par },
        }
    }
}

/// Material at a quadrature point of a thermo-mechanical LCE body: an LCE, or passive
/// material (printed tiles, passive blocks).
#[derive(Clone, Copy, Debug)]
pub enum Material {
    Lce(Lce),
    /// Incompressible neo-Hookean, shear modulus in Pa.
    Passive(f64),
}

impl Material {
    pub fn law(&self, t_start: f64, t: f64) -> super::Law {
        match self {
            Material::Lce(m) => m.law(t_start, t).into(),
            Material::Passive(g) => super::Law::neo_hookean(*g),
        }
    }
    /// Effective order parameter, or NaN-free 0 for passive material.
    pub fn q_eff(&self, t_start: f64, t: f64) -> f64 {
        match self {
            Material::Lce(m) => m.q_eff(t_start, t),
            Material::Passive(_) => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sigmoid_is_finite_and_monotone_far_from_transition() {
        let o = OrderLaw { q0: 0.46, t_ni: 86.0, c: 1e-3 };
        for t in [-1e6, -100.0, 85.999, 86.0, 86.001, 1e6] {
            assert!(o.order(t).is_finite());
        }
        assert!((o.order(-1e6) - 0.46).abs() < 1e-15);
        assert_eq!(o.order(1e6), 0.0);
        assert!((o.order(86.0) - 0.23).abs() < 1e-15);
        // Monotone: non-increasing on a fine grid through and far from the transition, for
        // sharp and wide transitions, and strictly decreasing where s is not yet 0 or Q0.
        for c in [1e-3, 1.0, 20.0, 1e3] {
            let o = OrderLaw { q0: 0.46, t_ni: 86.0, c };
            let ts: Vec<f64> = (-4000..=4000).map(|k| 86.0 + k as f64 * c / 400.0).chain([-1e6, 1e6]).collect();
            let mut ts = ts;
            ts.sort_by(f64::total_cmp);
            for w in ts.windows(2) {
                let (a, b) = (o.order(w[0]), o.order(w[1]));
                assert!(b <= a, "c = {c}: s({}) = {b} > s({}) = {a}", w[1], w[0]);
                if (w[0] - 86.0).abs() < 5.0 * c && (w[1] - 86.0).abs() < 5.0 * c {
                    assert!(b < a, "c = {c}: s flat between {} and {}", w[0], w[1]);
                }
            }
        }
    }

    #[test]
    fn d_order_matches_central_difference() {
        let o = OrderLaw { q0: 0.3, t_ni: 50.0, c: 10.0 };
        for t in [20.0, 45.0, 50.0, 63.0, 120.0] {
            let h = 1e-4;
            let fd = (o.order(t + h) - o.order(t - h)) / (2.0 * h);
            assert!((fd - o.d_order(t)).abs() < 1e-9, "T={t}");
        }
    }

    #[test]
    fn effectiveness_limits() {
        let e = Effectiveness { g_opt: 1e6, g_t: 5e6, alpha_1: 1.0, alpha_2: 0.65 };
        assert_eq!(e.phi(0.0), 0.0);
        assert_eq!(e.phi(1e6), 1.0);
        assert_eq!(e.phi(5e6), 0.0);
        assert!((e.phi(0.5e6) - 0.5).abs() < 1e-12);
        assert!((e.phi(3e6) - (1.0 - 0.5f64.powf(0.65))).abs() < 1e-12);
    }

    #[test]
    fn cooling_an_isotropic_strip_elongates_it_by_about_one_and_a_half() {
        // docs/model.md §3.3: 120 → 25 °C, T_NI 86, Q0 0.46, c 10 gives λ∥ ≈ 1.50.
        let o = OrderLaw { q0: 0.46, t_ni: 86.0, c: 10.0 };
        let l = spontaneous_stretch(o.order(120.0), o.order(25.0));
        assert!((l - 1.50).abs() < 0.01, "λ∥ = {l}");
    }
}
