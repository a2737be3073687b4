//! morphgen: forward finite-element simulations of programmable polymers (liquid crystal
//! elastomer morphing, photopolymerization) turned into machine-learning datasets.
//!
//! Layers, lowest first (docs/architecture.md): `params` (declared parameters) and the
//! instrumentation (`profile`, `alloc`), `atomic` file writes, the per-sample `budget` and `error`; `material` (constitutive laws, inks) and
//! `process` (photopolymerization physics); `fe` (the finite-element toolkit); `scene`
//! (the forward models), with `optimize` (minimisers) beside them; `dataset` (campaigns to Parquet), `output` (result folders,
//! plots, VTU) and `studies` (fidelity, bench, ink validation). A module imports only from
//! layers below it.

// Index loops mirror the tensor index notation of the equations they implement.
#![allow(clippy::needless_range_loop)]

pub mod alloc;
pub mod atomic;
pub mod budget;
pub mod build_info;
pub mod dataset;
pub mod error;
pub mod fe;
pub mod material;
pub mod optimize;
pub mod output;
pub mod params;
pub mod process;
pub mod profile;
pub mod scene;
pub mod studies;
