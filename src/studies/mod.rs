//! Studies over the scenes: the accuracy/cost study of the fidelity presets
//! (`fidelity`), the benchmark (`bench`), the validation of the order law against the
//! measured inks (`inks`), and the timing of the candidates for the tangent's
//! factorization (`factorization`, `cargo run --release --example factorization_candidates`).

pub mod bench;
pub mod factorization;
pub mod fidelity;
pub mod inks;
