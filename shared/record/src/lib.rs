//! Recordings the field's tools open. A run's messages as **MCAP** (the container of rosbag2
//! and Foxglove): one channel per topic, each message a JSON object with its C layout's fields
//! by name and the type's JSON Schema beside it, the solution also as Foxglove's
//! `LocationFix` and `PoseInFrame`, the run's description as a metadata record. Read back for
//! `solution.csv`, exported to maps and GIS (CSV, KML, GPX, GeoJSON).
//!
//! The recorder keeps writing its crash-safe log (`messages.log`, `strapnav_node::log`); the
//! launcher makes the recording from it when the run ends, and `strapnav export` makes one from
//! a log that a crashed launcher left.

pub mod export;
pub mod foxglove;
pub mod import;
pub mod json;
pub mod play;
pub mod read;
pub mod write;

pub use read::{Recorded, export_solution};
pub use write::{Converted, Recording, Written, from_log};

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{path}: {error}")]
    Io { path: PathBuf, error: std::io::Error },
    #[error("{path}: MCAP: {message}")]
    Mcap { path: PathBuf, message: String },
    #[error("{path}: JSON: {message}")]
    Json { path: PathBuf, message: String },
    #[error("{path}: {count} messages do not read as their type; the first: {first}")]
    Decode { path: PathBuf, count: u64, first: String },
    #[error("{0}")]
    Log(String),
    #[error("{0}")]
    Export(String),
}
