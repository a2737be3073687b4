//! Validation against measured data.
pub mod inks;
