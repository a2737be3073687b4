//! Photopolymerization process physics (MODEL §4): laser, light, kinetics, cure.

pub mod cure;
pub mod kinetics;
pub mod laser;
pub mod light;
pub mod vat;
