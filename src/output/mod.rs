//! Result writers: VTU for ParaView, PNG plots.
pub mod plot;
pub mod vtu;
