//! The dataset engine: campaigns, samplers, parallel fan-out, Parquet shards, resume,
//! manifests, statistics and the dataset card.

pub mod campaign;
pub mod design;
pub mod generate;
pub mod merge;
pub mod query;
pub mod row;
pub mod stats;
pub mod table;
pub mod writer;
