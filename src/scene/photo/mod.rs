//! Photopolymerization scenes: the point cure (`point`), the vat cured by the scanning
//! laser (`cure`), the mechanics of the cured part (`mech`: cantilever and tension) and
//! the process optimisation over (v, I_m) (`optimize`).

pub mod cure;
pub mod mech;
pub mod optimize;
pub mod point;
