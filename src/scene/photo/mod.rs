//! Photopolymerization scenes, over the shared parameter sections (`params`): the point cure (`point`), the vat cured by the scanning
//! laser (`cure`), the cured part as an FE body (`part`), its mechanics (`mech`: cantilever
//! and tension) and the process optimisation over (v, I_m) (`optimize`).

pub mod cure;
pub mod mech;
pub mod optimize;
pub mod params;
pub mod part;
pub mod point;
