//! Studies over the scenes: the accuracy/cost study of the fidelity presets
//! (`fidelity`), the benchmark (`bench`) and the validation of the order law against the
//! measured inks (`inks`).

pub mod bench;
pub mod fidelity;
pub mod inks;
