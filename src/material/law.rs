//! The law stored at a quadrature point: one enum over the plane-stress laws, so a body
//! can mix them (LCE layers, neo-Hookean tiles, rubber blocks) in one contiguous vector
//! and the assembly dispatches with a `match` instead of a virtual call.

use super::isotropic::{ArrudaBoyce, MooneyRivlin};
use super::neo_classical::{NeoClassical, Tangent, det};
use super::{Inadmissible, Tensor2};

/// Common interface of the plane-stress laws, for code generic over the law type
/// (material-point solutions, tests). Storage uses [`Law`].
pub trait PlaneStressLaw {
    /// Energy per unit reference volume, `None` outside the law's domain.
    fn energy(&self, f: &Tensor2) -> Option<f64>;
    /// First Piola stress and, when `with_tangent`, ∂P/∂F (pairs (iJ) flattened 2i + J).
    fn stress_tangent(&self, f: &Tensor2, with_tangent: bool) -> Option<(Tensor2, Tangent)>;
    fn stress(&self, f: &Tensor2) -> Option<Tensor2> {
        self.stress_tangent(f, false).map(|(p, _)| p)
    }
    /// Small-strain shear modulus, Pa: the scale of tolerances and penalties.
    fn modulus(&self) -> f64;
    /// Why `f` is outside the domain (Ok when energy and stress exist).
    fn check(&self, f: &Tensor2) -> Result<(), Inadmissible>;
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Law {
    /// Neo-classical LCE law; with A = I the incompressible neo-Hookean solid.
    NeoClassical(NeoClassical),
    MooneyRivlin(MooneyRivlin),
    ArrudaBoyce(ArrudaBoyce),
}

impl From<NeoClassical> for Law {
    fn from(m: NeoClassical) -> Self {
        Law::NeoClassical(m)
    }
}
impl From<MooneyRivlin> for Law {
    fn from(m: MooneyRivlin) -> Self {
        Law::MooneyRivlin(m)
    }
}
impl From<ArrudaBoyce> for Law {
    fn from(m: ArrudaBoyce) -> Self {
        Law::ArrudaBoyce(m)
    }
}

impl Law {
    pub fn neo_hookean(g: f64) -> Self {
        Law::NeoClassical(NeoClassical::neo_hookean(g))
    }

    #[inline]
    pub fn energy(&self, f: &Tensor2) -> Option<f64> {
        match self {
            Law::NeoClassical(m) => m.energy(f),
            Law::MooneyRivlin(m) => m.energy(f),
            Law::ArrudaBoyce(m) => m.energy(f),
        }
    }

    #[inline]
    pub fn stress(&self, f: &Tensor2) -> Option<Tensor2> {
        self.stress_tangent(f, false).map(|(p, _)| p)
    }

    /// Same contract as [`NeoClassical::stress_tangent`]: `None` outside the domain
    /// (inverted, or locked for Arruda–Boyce); [`Law::check`] says which.
    #[inline]
    pub fn stress_tangent(&self, f: &Tensor2, with_tangent: bool) -> Option<(Tensor2, Tangent)> {
        match self {
            Law::NeoClassical(m) => m.stress_tangent(f, with_tangent),
            Law::MooneyRivlin(m) => m.stress_tangent(f, with_tangent),
            Law::ArrudaBoyce(m) => m.stress_tangent(f, with_tangent),
        }
    }

    /// Small-strain shear modulus: G of the neo-classical law (its prefactor; with
    /// A ≠ I the stiffness about the stress-free state differs by O(A − I)), 2(C1 + C2)
    /// for Mooney–Rivlin, μ0 = G (1 + 3/(5N) + …) for Arruda–Boyce.
    #[inline]
    pub fn modulus(&self) -> f64 {
        match self {
            Law::NeoClassical(m) => m.g,
            Law::MooneyRivlin(m) => m.modulus(),
            Law::ArrudaBoyce(m) => m.modulus(),
        }
    }

    pub fn check(&self, f: &Tensor2) -> Result<(), Inadmissible> {
        match self {
            Law::NeoClassical(_) => {
                let j = det(f);
                if j > 0.0 && j.is_finite() { Ok(()) } else { Err(Inadmissible::Inverted) }
            }
            Law::MooneyRivlin(m) => m.check(f),
            Law::ArrudaBoyce(m) => m.check(f),
        }
    }
}

impl PlaneStressLaw for Law {
    fn energy(&self, f: &Tensor2) -> Option<f64> {
        Law::energy(self, f)
    }
    fn stress_tangent(&self, f: &Tensor2, with_tangent: bool) -> Option<(Tensor2, Tangent)> {
        Law::stress_tangent(self, f, with_tangent)
    }
    fn modulus(&self) -> f64 {
        Law::modulus(self)
    }
    fn check(&self, f: &Tensor2) -> Result<(), Inadmissible> {
        Law::check(self, f)
    }
}

/// The concrete laws forward to [`Law`]'s dispatch (a copy of at most 40 bytes), so the
/// domain and modulus conventions live in one place.
macro_rules! via_law {
    ($t:ty) => {
        impl PlaneStressLaw for $t {
            fn energy(&self, f: &Tensor2) -> Option<f64> {
                <$t>::energy(self, f)
            }
            fn stress_tangent(&self, f: &Tensor2, with_tangent: bool) -> Option<(Tensor2, Tangent)> {
                <$t>::stress_tangent(self, f, with_tangent)
            }
            fn modulus(&self) -> f64 {
                Law::from(*self).modulus()
            }
            fn check(&self, f: &Tensor2) -> Result<(), Inadmissible> {
                Law::from(*self).check(f)
            }
        }
    };
}
via_law!(NeoClassical);
via_law!(MooneyRivlin);
via_law!(ArrudaBoyce);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::isotropic::LOCKING_LIMIT;

    fn laws() -> Vec<(&'static str, Law)> {
        vec![
            ("neo-classical", NeoClassical { g: 2.5e5, a: [1.3, 0.2, 0.8], a33: 1.1 }.into()),
            ("neo-Hookean", Law::neo_hookean(4e5)),
            ("Mooney–Rivlin", MooneyRivlin::new(1.5e5, 0.6e5).unwrap().into()),
            ("Arruda–Boyce", ArrudaBoyce::new(3e5, 2.5).unwrap().into()),
        ]
    }

    fn rot(th: f64) -> Tensor2 {
        [[th.cos(), -th.sin()], [th.sin(), th.cos()]]
    }

    fn mul(a: &Tensor2, b: &Tensor2) -> Tensor2 {
        let mut c = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                c[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j];
            }
        }
        c
    }

    /// The enum dispatch returns exactly what the wrapped law returns.
    #[test]
    fn dispatch_is_the_wrapped_law() {
        let f = [[1.2, 0.3], [-0.15, 0.85]];
        let nc = NeoClassical { g: 2.5e5, a: [1.3, 0.2, 0.8], a33: 1.1 };
        let law = Law::from(nc);
        assert_eq!(law.stress_tangent(&f, true), nc.stress_tangent(&f, true));
        assert_eq!(law.energy(&f), nc.energy(&f));
        assert_eq!(law.modulus(), nc.g);
        let mr = MooneyRivlin::new(1.5e5, 0.6e5).unwrap();
        assert_eq!(Law::from(mr).stress_tangent(&f, true), mr.stress_tangent(&f, true));
        assert_eq!(Law::from(mr).modulus(), 2.0 * (1.5e5 + 0.6e5));
    }

    /// The stored law stays small: the enum adds at most its (aligned) tag to the
    /// neo-classical law, so no variant bloats the per-quadrature-point vector.
    #[test]
    fn law_is_compact() {
        let (nc, law) = (std::mem::size_of::<NeoClassical>(), std::mem::size_of::<Law>());
        assert!(law <= nc + 8, "Law {law} bytes vs NeoClassical {nc}");
    }

    /// Small-strain simple shear F = [[1, γ], [0, 1]]: P12 = μ0 γ + O(γ³), with μ0 the
    /// value `modulus()` reports; γ = 1e-4 gives 1e-8 relative, tolerance 1e-6.
    #[test]
    fn modulus_is_the_small_strain_shear_stiffness() {
        for (name, law) in laws().into_iter().skip(1) {
            let gamma = 1e-4;
            let p = law.stress(&[[1.0, gamma], [0.0, 1.0]]).unwrap();
            let mu = p[0][1] / gamma;
            assert!((mu - law.modulus()).abs() < 1e-6 * law.modulus(), "{name}: {mu} vs {}", law.modulus());
        }
    }

    /// Energy and (rotated) stress are unchanged by a superposed rotation, all laws.
    #[test]
    fn superposed_rotation_for_every_law() {
        let f = [[1.15, 0.25], [-0.1, 0.9]];
        for (name, law) in laws() {
            for th in [0.3, 1.7, -2.9] {
                let r = rot(th);
                let rf = mul(&r, &f);
                let (w0, w1) = (law.energy(&f).unwrap(), law.energy(&rf).unwrap());
                assert!((w0 - w1).abs() <= 1e-12 * law.modulus(), "{name}: {w0} vs {w1}");
                let rp = mul(&r, &law.stress(&f).unwrap());
                let p1 = law.stress(&rf).unwrap();
                for i in 0..2 {
                    for j in 0..2 {
                        assert!((rp[i][j] - p1[i][j]).abs() <= 1e-10 * law.modulus(), "{name}");
                    }
                }
            }
        }
    }

    /// Outside the domain every law answers None and says why; never NaN.
    #[test]
    fn inadmissible_states_are_statuses() {
        for (name, law) in laws() {
            for f in [[[1.0, 0.0], [0.0, -0.1]], [[0.0, 0.0], [0.0, 0.0]], [[f64::NAN, 0.0], [0.0, 1.0]]] {
                assert!(law.energy(&f).is_none() && law.stress_tangent(&f, true).is_none(), "{name}");
                assert_eq!(law.check(&f), Err(Inadmissible::Inverted), "{name}");
            }
            assert_eq!(law.check(&[[1.1, 0.0], [0.0, 0.95]]), Ok(()));
        }
        let ab = Law::from(ArrudaBoyce::new(3e5, 2.5).unwrap());
        let f = [[2.5, 0.0], [0.0, 0.4]];
        match ab.check(&f) {
            Err(Inadmissible::ChainLocking { ratio, limit }) => {
                // I1 = 6.25 + 0.16 + 1 = 7.41, λch/√N = √(7.41/7.5).
                assert!((ratio - (7.41f64 / 7.5).sqrt()).abs() < 1e-12);
                assert_eq!(limit, LOCKING_LIMIT);
                let msg = ab.check(&f).unwrap_err().to_string();
                assert!(msg.contains("chain locking"), "{msg}");
            }
            other => panic!("expected chain locking, got {other:?}"),
        }
        assert!(ab.energy(&f).is_none() && ab.stress_tangent(&f, true).is_none());
    }
}
