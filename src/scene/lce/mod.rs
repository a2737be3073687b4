//! Liquid crystal elastomer scenes: free strips (material point), the printed bilayer
//! hinge, the architected and cross-link beams, the voxel beam, and the thermo-mechanical
//! driver they share (`thermo`: heating schedule, heat solve, temperature-dependent laws).

pub mod beam;
pub mod hinge;
pub mod strip;
pub mod thermo;
pub mod voxel;
