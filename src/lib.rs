//! morphgen: forward finite-element simulations of programmable polymers (liquid crystal
//! elastomer morphing, photopolymerization) turned into machine-learning datasets.
//!
//! Layers, lowest first (docs/architecture.md); a module imports only from layers below
//! it:
//! 1. the foundations, which import nothing of the crate: `params` (declared parameters),
//!    the instrumentation (`profile`, `alloc`), `error`, `atomic` file writes, the
//!    per-sample `budget` and `build_info`;
//! 2. `material` (constitutive laws, inks);
//! 3. `fe` (the finite-element toolkit);
//! 4. `process` (photopolymerization physics, its light and vat meshes on `fe`);
//! 5. `optimize` (minimisers apart from their problems) and `scene` (the forward models,
//!    which use them);
//! 6. `output` (result folders, plots, VTU);
//! 7. `dataset` (campaigns to Parquet);
//! 8. `studies` (fidelity, bench, ink validation).

// Index loops mirror the tensor index notation of the equations they implement.
#![allow(clippy::needless_range_loop)]

// The declarations follow the layers, lowest first (one group per layer, so that rustfmt
// keeps the order).
// 1. Foundations.
pub mod alloc;
pub mod atomic;
pub mod budget;
pub mod build_info;
pub mod error;
pub mod params;
pub mod profile;
// 2.
pub mod material;
// 3.
pub mod fe;
// 4.
pub mod process;
// 5.
pub mod optimize;
pub mod scene;
// 6.
pub mod output;
// 7.
pub mod dataset;
// 8.
pub mod studies;
