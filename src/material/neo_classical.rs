//! Plane-stress incompressible neo-classical law (docs/model.md §3.2):
//! W2(F2) = G/2 [tr(F2 A2 F2ᵀ) + A33 (det F2)⁻² − 3]. A = I is the incompressible
//! neo-Hookean solid (docs/model.md §2), so passive blocks, tiles and LCE share one law.

use super::Tensor2;

/// The law at one quadrature point: shear modulus and the (block-diagonal) tensor A.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NeoClassical {
    /// Shear modulus, Pa.
    pub g: f64,
    /// In-plane block of A, symmetric: [A11, A12, A22].
    pub a: [f64; 3],
    /// Out-of-plane entry A33.
    pub a33: f64,
}

/// ∂P/∂F with index pairs (iJ) flattened as 2i + J.
pub type Tangent = [[f64; 4]; 4];

impl NeoClassical {
    pub fn neo_hookean(g: f64) -> Self {
        Self { g, a: [1.0, 0.0, 1.0], a33: 1.0 }
    }

    fn a2(&self) -> Tensor2 {
        [[self.a[0], self.a[1]], [self.a[1], self.a[2]]]
    }

    /// Energy per unit reference volume; `None` for an inverted element (det F ≤ 0).
    pub fn energy(&self, f: &Tensor2) -> Option<f64> {
        let j = det(f);
        if j <= 0.0 || !j.is_finite() {
            return None;
        }
        let a = self.a2();
        let mut tr = 0.0;
        for i in 0..2 {
            for k in 0..2 {
                for l in 0..2 {
                    tr += f[i][k] * a[k][l] * f[i][l];
                }
            }
        }
        Some(0.5 * self.g * (tr + self.a33 / (j * j) - 3.0))
    }

    /// First Piola stress P2 = G [F2 A2 − A33 J⁻² F2⁻ᵀ].
    pub fn stress(&self, f: &Tensor2) -> Option<Tensor2> {
        self.stress_tangent(f, false).map(|(p, _)| p)
    }

    /// Stress and, when `with_tangent`, the exact tangent
    /// ∂P_iJ/∂F_kL = G [δ_ik A_LJ + A33 J⁻² (2 F⁻¹_Ji F⁻¹_Lk + F⁻¹_Jk F⁻¹_Li)].
    pub fn stress_tangent(&self, f: &Tensor2, with_tangent: bool) -> Option<(Tensor2, Tangent)> {
        let j = det(f);
        if j <= 0.0 || !j.is_finite() {
            return None;
        }
        let a = self.a2();
        let inv = [[f[1][1] / j, -f[0][1] / j], [-f[1][0] / j, f[0][0] / j]];
        let c = self.a33 / (j * j);
        let g = self.g;
        let mut p = [[0.0; 2]; 2];
        for i in 0..2 {
            for jj in 0..2 {
                let fa = f[i][0] * a[0][jj] + f[i][1] * a[1][jj];
                p[i][jj] = g * (fa - c * inv[jj][i]);
            }
        }
        let mut t = [[0.0; 4]; 4];
        if with_tangent {
            for i in 0..2 {
                for jj in 0..2 {
                    for k in 0..2 {
                        for l in 0..2 {
                            let d = if i == k { a[l][jj] } else { 0.0 };
                            t[2 * i + jj][2 * k + l] =
                                g * (d + c * (2.0 * inv[jj][i] * inv[l][k] + inv[jj][k] * inv[l][i]));
                        }
                    }
                }
            }
        }
        Some((p, t))
    }
}

pub fn det(f: &Tensor2) -> f64 {
    f[0][0] * f[1][1] - f[0][1] * f[1][0]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lce_like() -> NeoClassical {
        NeoClassical { g: 2.5e5, a: [1.3, 0.2, 0.8], a33: 1.1 }
    }

    fn sample_f() -> Tensor2 {
        [[1.2, 0.3], [-0.15, 0.85]]
    }

    #[test]
    fn stress_is_central_difference_of_energy() {
        let m = lce_like();
        let f = sample_f();
        let p = m.stress(&f).unwrap();
        let h = 1e-6;
        for i in 0..2 {
            for jj in 0..2 {
                let (mut fp, mut fm) = (f, f);
                fp[i][jj] += h;
                fm[i][jj] -= h;
                let fd = (m.energy(&fp).unwrap() - m.energy(&fm).unwrap()) / (2.0 * h);
                assert!((fd - p[i][jj]).abs() <= 1e-6 * m.g, "P[{i}][{jj}] {fd} vs {}", p[i][jj]);
            }
        }
    }

    #[test]
    fn tangent_is_central_difference_of_stress() {
        let m = lce_like();
        let f = sample_f();
        let (_, t) = m.stress_tangent(&f, true).unwrap();
        let h = 1e-6;
        let scale = t.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()));
        for k in 0..2 {
            for l in 0..2 {
                let (mut fp, mut fm) = (f, f);
                fp[k][l] += h;
                fm[k][l] -= h;
                let pp = m.stress(&fp).unwrap();
                let pm = m.stress(&fm).unwrap();
                for i in 0..2 {
                    for jj in 0..2 {
                        let fd = (pp[i][jj] - pm[i][jj]) / (2.0 * h);
                        let rel = (fd - t[2 * i + jj][2 * k + l]).abs() / scale;
                        assert!(rel < 1e-6, "dP{i}{jj}/dF{k}{l}: rel err {rel}");
                    }
                }
            }
        }
    }

    #[test]
    fn uniaxial_neo_hookean_nominal_stress() {
        // Plane stress, lateral face free: the in-plane lateral stretch equals λ3 = λ^-1/2,
        // and P11 = G (λ − λ⁻²) (docs/model.md §6).
        let m = NeoClassical::neo_hookean(1.0e6);
        let lam: f64 = 1.7;
        let f = [[lam, 0.0], [0.0, lam.powf(-0.5)]];
        let p = m.stress(&f).unwrap();
        assert!((p[0][0] - m.g * (lam - lam.powi(-2))).abs() < 1e-9 * m.g);
        assert!(p[1][1].abs() < 1e-9 * m.g);
    }

    #[test]
    fn superposed_rotation_rotates_stress_and_keeps_energy() {
        let m = lce_like();
        let f = sample_f();
        let th: f64 = 0.7;
        let r = [[th.cos(), -th.sin()], [th.sin(), th.cos()]];
        let rf = mul(&r, &f);
        let (w0, w1) = (m.energy(&f).unwrap(), m.energy(&rf).unwrap());
        assert!((w0 - w1).abs() < 1e-12 * w0.abs().max(m.g));
        let p = m.stress(&f).unwrap();
        let rp = mul(&r, &p);
        let p1 = m.stress(&rf).unwrap();
        for i in 0..2 {
            for jj in 0..2 {
                assert!((rp[i][jj] - p1[i][jj]).abs() < 1e-9 * m.g);
            }
        }
    }

    #[test]
    fn inverted_state_is_rejected_not_nan() {
        let m = lce_like();
        assert!(m.energy(&[[1.0, 0.0], [0.0, -0.1]]).is_none());
        assert!(m.stress(&[[0.0, 0.0], [0.0, 0.0]]).is_none());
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
}
