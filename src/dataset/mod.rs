//! The dataset engine: campaigns, samplers, parallel fan-out, Parquet shards, resume,
//! manifests, statistics, the dataset card and its pictures.

pub mod campaign;
pub mod design;
pub mod generate;
pub mod history;
pub mod levels;
pub mod links;
pub mod merge;
pub mod pictures;
pub mod publish;
pub mod query;
pub mod row;
pub mod stats;
pub mod table;
pub mod writer;
