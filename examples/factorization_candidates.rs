//! The timing of the candidates for the tangent's factorization
//! (`morphgen::studies::factorization`): `cargo run --release --example factorization_candidates`.

fn main() {
    morphgen::studies::factorization::factorization_candidates();
}
