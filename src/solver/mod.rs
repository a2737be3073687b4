//! Linear and nonlinear solvers.
pub mod linear;
