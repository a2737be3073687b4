//! Result writers: the result folder of one run (`folder`: summary.json, CSV, pictures,
//! VTU), VTU/PVD files for ParaView, PNG plots of one run (`plot`) and of many samples
//! (`figures`: pair plots, histogram grids, fans).
//!
//! Every writer produces its file through `crate::atomic` (a temporary sibling renamed at
//! the end), so an interrupted run never leaves a truncated file under the final name.
pub mod figures;
pub mod folder;
pub mod plot;
pub mod vtu;
