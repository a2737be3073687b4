//! Minimisers kept apart from the problems they solve (argmin's split: problem, solver,
//! termination reason): the projected modified Newton search on a box (`box_newton`, used
//! by the process optimisation) and Levenberg–Marquardt (`levenberg_marquardt`, used by the
//! ink fit), both ending with one stop reason [`Stop`].

pub mod box_newton;
pub mod levenberg_marquardt;

pub use box_newton::Stop;
