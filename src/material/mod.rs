//! Constitutive laws, all reduced to plane-stress incompressible 2D energies (docs/model.md §1).

pub mod isotropic;
pub mod law;
pub mod lce;
pub mod neo_classical;
pub mod point;

pub use isotropic::{ArrudaBoyce, MooneyRivlin};
pub use law::{Inadmissible, Law, PlaneStressLaw};
pub use neo_classical::{NeoClassical, Tangent};

/// A 2×2 tensor, row-major: `t[i][J]`.
pub type Tensor2 = [[f64; 2]; 2];
