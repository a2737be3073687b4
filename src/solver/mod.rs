//! Linear and nonlinear solvers.
pub mod linear;
pub mod newton;
pub mod stepping;
