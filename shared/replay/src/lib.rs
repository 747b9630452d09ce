//! Dataset directories as inputs of the navigation core, and the core's solutions as rows of
//! `solution.csv`: the conversions at the edge (degrees ↔ radians, seconds ↔ nanoseconds),
//! the event-time merge of the sensor files, and [`solve`], the offline pipeline.

pub mod convert;
pub mod merge;
pub mod solve;

pub use convert::{solution_row, to_input};
pub use merge::DatasetInputs;
pub use solve::{SMOOTHED_FILE, SolveError, SolveOptions, SolveSummary, solve};
