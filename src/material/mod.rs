//! Constitutive laws: the plane-stress incompressible 2D energies of the plane body
//! (docs/model.md §1), and the 3-D laws of the solid body (`solid3d`).

pub mod inks;
pub mod isotropic;
pub mod law;
pub mod lce;
pub mod neo_classical;
pub mod point;
pub mod solid3d;

pub use isotropic::{ArrudaBoyce, MooneyRivlin};
pub use law::{Law, PlaneStressLaw};
pub use neo_classical::{NeoClassical, Tangent};

/// A 2×2 tensor, row-major: `t[i][J]`.
pub type Tensor2 = [[f64; 2]; 2];

/// Why a deformation gradient is outside a law's domain. Callers turn it into a step
/// cut-back, never into a NaN.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Inadmissible {
    /// det F2 ≤ 0, or a non-finite F2.
    Inverted,
    /// Arruda–Boyce chain locking: λch/√N = `ratio` ≥ `limit`.
    ChainLocking { ratio: f64, limit: f64 },
}

impl std::fmt::Display for Inadmissible {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Inadmissible::Inverted => write!(f, "inverted state (det F ≤ 0)"),
            Inadmissible::ChainLocking { ratio, limit } => {
                write!(f, "chain locking: λch/√N = {ratio:.4} ≥ limit {limit}")
            }
        }
    }
}
