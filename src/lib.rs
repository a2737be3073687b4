//! morphgen: forward finite-element simulations of programmable polymers (liquid crystal
//! elastomer morphing, photopolymerization) turned into machine-learning datasets.

pub mod material;
pub mod mesh;
pub mod output;
pub mod validation;
pub mod assembly;
pub mod element;
pub mod solver;
pub mod scene;
pub mod solid;
pub mod heat;
pub mod params;
pub mod run;
