//! Photopolymerization process physics (docs/model.md §4): laser, light, kinetics, cure.

pub mod cure;
pub mod kinetics;
pub mod laser;
pub mod light;
pub mod vat;
