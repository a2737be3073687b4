//! Minimisers kept apart from the problems they solve (argmin's split: problem, solver,
//! termination reason): the projected modified Newton search on a box (`box_newton`, used
//! by the process optimisation) with its stop reason [`Stop`].

pub mod box_newton;

pub use box_newton::Stop;
