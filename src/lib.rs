//! morphgen: forward finite-element simulations of programmable polymers (liquid crystal
//! elastomer morphing, photopolymerization) turned into machine-learning datasets.

// Index loops mirror the tensor index notation of the equations they implement.
#![allow(clippy::needless_range_loop)]

pub mod alloc;
pub mod assembly;
pub mod bench;
pub mod dataset;
pub mod element;
pub mod fidelity;
pub mod heat;
pub mod material;
pub mod mesh;
pub mod output;
pub mod params;
pub mod process;
pub mod profile;
pub mod reissner;
pub mod run;
pub mod scene;
pub mod solid;
pub mod solver;
pub mod validation;
