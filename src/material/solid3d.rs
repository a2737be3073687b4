//! Laws of the 3-D body: F (3 × 3) → energy, first Piola stress P and ∂P/∂F, beside the
//! plane-stress reductions the 2-D body uses. The body is generic over [`Law3D`], so each
//! law is monomorphised into the element kernel.

/// A 3 × 3 tensor, row-major: `t[i][J]`.
pub type Tensor3 = [[f64; 3]; 3];
/// ∂P_iJ/∂F_kL with index pairs (iJ) flattened as 3i + J.
pub type Tangent3 = [[f64; 9]; 9];

pub trait Law3D {
    /// Energy per unit reference volume, `None` outside the domain (det F ≤ 0).
    fn energy(&self, f: &Tensor3) -> Option<f64>;
    /// First Piola stress and, when `with_tangent`, ∂P/∂F; `None` outside the domain.
    fn stress_tangent(&self, f: &Tensor3, with_tangent: bool) -> Option<(Tensor3, Tangent3)>;
    /// Small-strain shear modulus, Pa.
    fn modulus(&self) -> f64;
}

pub fn det3(f: &Tensor3) -> f64 {
    f[0][0] * (f[1][1] * f[2][2] - f[1][2] * f[2][1]) - f[0][1] * (f[1][0] * f[2][2] - f[1][2] * f[2][0])
        + f[0][2] * (f[1][0] * f[2][1] - f[1][1] * f[2][0])
}

/// F⁻¹ and det F.
pub fn inverse3(f: &Tensor3) -> (Tensor3, f64) {
    let j = det3(f);
    let mut inv = [[0.0; 3]; 3];
    for (r, row) in inv.iter_mut().enumerate() {
        for (s, v) in row.iter_mut().enumerate() {
            let (s1, s2, r1, r2) = ((s + 1) % 3, (s + 2) % 3, (r + 1) % 3, (r + 2) % 3);
            *v = (f[s1][r1] * f[s2][r2] - f[s1][r2] * f[s2][r1]) / j;
        }
    }
    (inv, j)
}

/// Compressible neo-Hookean solid (docs/model.md §1, the 3-D body):
/// W = μ/2 (tr FᵀF − 3) − μ ln J + λ/2 (ln J)², so P = μ (F − F⁻ᵀ) + λ ln J F⁻ᵀ and
/// ∂P_iJ/∂F_kL = μ δ_ik δ_JL + (μ − λ ln J) F⁻¹_Jk F⁻¹_Li + λ F⁻¹_Ji F⁻¹_Lk.
/// Near-incompressibility is a large λ/μ (a penalty on ln J); the volume error is then
/// O(p/λ).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompressibleNeoHookean {
    /// Shear modulus μ, Pa.
    pub mu: f64,
    /// Lamé's first parameter λ, Pa.
    pub lambda: f64,
}

impl CompressibleNeoHookean {
    /// From the shear modulus and Poisson's ratio ν ∈ (−1, 0.5).
    pub fn from_poisson(mu: f64, nu: f64) -> Self {
        Self { mu, lambda: 2.0 * mu * nu / (1.0 - 2.0 * nu) }
    }
}

impl Law3D for CompressibleNeoHookean {
    fn energy(&self, f: &Tensor3) -> Option<f64> {
        let j = det3(f);
        if j <= 0.0 || !j.is_finite() {
            return None;
        }
        let i1: f64 = f.iter().flatten().map(|v| v * v).sum();
        let l = j.ln();
        Some(0.5 * self.mu * (i1 - 3.0) - self.mu * l + 0.5 * self.lambda * l * l)
    }

    fn stress_tangent(&self, f: &Tensor3, with_tangent: bool) -> Option<(Tensor3, Tangent3)> {
        let (fi, j) = inverse3(f);
        if j <= 0.0 || !j.is_finite() {
            return None;
        }
        let l = j.ln();
        let mut p = [[0.0; 3]; 3];
        for i in 0..3 {
            for jj in 0..3 {
                p[i][jj] = self.mu * (f[i][jj] - fi[jj][i]) + self.lambda * l * fi[jj][i];
            }
        }
        let mut c = [[0.0; 9]; 9];
        if with_tangent {
            let a = self.mu - self.lambda * l;
            for i in 0..3 {
                for jj in 0..3 {
                    for k in 0..3 {
                        for ll in 0..3 {
                            let d = if i == k && jj == ll { self.mu } else { 0.0 };
                            c[3 * i + jj][3 * k + ll] =
                                d + a * fi[jj][k] * fi[ll][i] + self.lambda * fi[jj][i] * fi[ll][k];
                        }
                    }
                }
            }
        }
        Some((p, c))
    }

    fn modulus(&self) -> f64 {
        self.mu
    }
}

/// The neo-classical LCE law in 3-D with incompressibility by a penalty on ln J:
/// W = G/2 [tr(F A Fᵀ) − 3] − G ln J + κ/2 (ln J)², so
/// P = G (F A − F⁻ᵀ) + κ ln J F⁻ᵀ and
/// ∂P_iJ/∂F_kL = G δ_ik A_LJ + (G − κ ln J) F⁻¹_Jk F⁻¹_Li + κ F⁻¹_Ji F⁻¹_Lk.
/// On J = 1 it is the incompressible law G/2 [tr(F A Fᵀ) − 3] (the −G ln J term only
/// makes F = I stress free for A = I); the volume error is O(G/κ), so κ = 10³ G keeps
/// J within about 10⁻³ of 1. With A = I it is [`CompressibleNeoHookean`] with λ = κ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NeoClassical3D {
    /// Shear modulus G, Pa.
    pub g: f64,
    /// The step-length tensor A, symmetric.
    pub a: Tensor3,
    /// Bulk penalty κ, Pa.
    pub kappa: f64,
}

impl Law3D for NeoClassical3D {
    fn energy(&self, f: &Tensor3) -> Option<f64> {
        let j = det3(f);
        if j <= 0.0 || !j.is_finite() {
            return None;
        }
        let mut tr = 0.0;
        for row in f {
            for k in 0..3 {
                for l in 0..3 {
                    tr += row[k] * self.a[k][l] * row[l];
                }
            }
        }
        let lj = j.ln();
        Some(0.5 * self.g * (tr - 3.0) - self.g * lj + 0.5 * self.kappa * lj * lj)
    }

    fn stress_tangent(&self, f: &Tensor3, with_tangent: bool) -> Option<(Tensor3, Tangent3)> {
        let (fi, j) = inverse3(f);
        if j <= 0.0 || !j.is_finite() {
            return None;
        }
        let lj = j.ln();
        let mut p = [[0.0; 3]; 3];
        for i in 0..3 {
            for jj in 0..3 {
                let fa: f64 = (0..3).map(|k| f[i][k] * self.a[k][jj]).sum();
                p[i][jj] = self.g * (fa - fi[jj][i]) + self.kappa * lj * fi[jj][i];
            }
        }
        let mut c = [[0.0; 9]; 9];
        if with_tangent {
            let b = self.g - self.kappa * lj;
            for i in 0..3 {
                for jj in 0..3 {
                    for k in 0..3 {
                        for l in 0..3 {
                            let d = if i == k { self.g * self.a[l][jj] } else { 0.0 };
                            c[3 * i + jj][3 * k + l] = d + b * fi[jj][k] * fi[l][i] + self.kappa * fi[jj][i] * fi[l][k];
                        }
                    }
                }
            }
        }
        Some((p, c))
    }

    fn modulus(&self) -> f64 {
        self.g
    }
}
