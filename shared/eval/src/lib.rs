//! The evaluator: a solution against a dataset's truth (or its GPS where it has none), as the
//! paper's table of errors, a JSON report for machines, and plots for people.
//!
//! Definitions (the paper's, where it gives them):
//! * the **navigation period** starts at the first solution row that is not `ALIGN`;
//! * **outages** are the gaps in `gps.csv`'s valid fixes longer than 1.5 nominal periods,
//!   from the last fix before to the first fix after;
//! * **height relative to the start** (paper Fig. 3, "wrt a start position"): the height
//!   error minus the height error at the start of navigation;
//! * **outage drift**: the position error minus the error at the outage's last fix — what the
//!   prediction adds while GPS is away (the paper compares the prediction with the withheld
//!   GPS track, whose own error is common to both); the absolute error is reported too;
//! * **consistency**: the share of rows whose error lies inside the solution's own ±2σ.

pub mod allan;
mod metrics;
pub mod plots;
mod reference;
mod report;

pub use metrics::{EvalInput, Series, evaluate, outage_windows};
pub use report::{
    Attitude, Axes, AxisFigure, Bound, CheckpointError, Consistency, Figure, ModeCounts, OutageReport, PAPER, Paper,
    Report, TARGETS, Targets, Verdict,
};

use std::path::PathBuf;

/// Why an evaluation cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    #[error(transparent)]
    Dataset(#[from] strapnav_io::DatasetError),
    #[error(transparent)]
    Csv(#[from] strapnav_io::CsvError),
    #[error("{0}: the solution has no rows")]
    EmptySolution(PathBuf),
    #[error("the solution never leaves ALIGN: nothing to evaluate")]
    NeverNavigates,
    #[error("the dataset has neither truth.csv nor valid GPS fixes to compare with")]
    NoReference,
    #[error("{path}: cannot write: {message}")]
    Write { path: PathBuf, message: String },
}
