//! Offline solving: a dataset directory through the in-process pipeline into `solution.csv`.

use crate::convert::solution_row;
use crate::merge::DatasetInputs;
use std::path::Path;
use strapnav_earth::magnetic::CivilDate;
use strapnav_io::{BadRowSummary, CsvError, CsvWriter, Dataset, DatasetError, SolutionRow};
use strapnav_nav::pipeline::{Input, Pipeline, PipelineStats};
use strapnav_nav::smoother::{SmoothedTrack, SmootherStats};
use strapnav_nav::{ConfigError, NavConfig, Solution};

#[derive(Debug, thiserror::Error)]
pub enum SolveError {
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    #[error(transparent)]
    Csv(#[from] CsvError),
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("{0}")]
    CannotSmooth(String),
    #[error("{path}: cannot create: {source}")]
    Create { path: String, source: std::io::Error },
}

/// What a solve did.
#[derive(Debug, Clone)]
pub struct SolveSummary {
    pub inputs: u64,
    pub imu_samples: u64,
    pub rows: u64,
    pub bad_rows: Vec<BadRowSummary>,
    pub unrepresentable_times: u64,
    pub stats: PipelineStats,
    /// What the smoother did, when asked for (`smoothed.csv`).
    pub smoothed: Option<SmootherStats>,
}

/// How to solve.
#[derive(Debug, Clone, Copy, Default)]
pub struct SolveOptions {
    /// Also write `smoothed.csv`: the forward solution through a Rauch–Tung–Striebel
    /// smoother (see `strapnav_nav::smoother`).
    pub smooth: bool,
}

/// The name of the smoothed solution beside `solution.csv`.
pub const SMOOTHED_FILE: &str = "smoothed.csv";

/// Solve `ds` with `cfg` on `date`, writing `out/solution.csv` (and `out/smoothed.csv` with
/// [`SolveOptions::smooth`]); `progress(imu_samples)` is called every 10 000 IMU samples.
pub fn solve(
    ds: &Dataset,
    cfg: &NavConfig,
    date: CivilDate,
    out: &Path,
    options: SolveOptions,
    mut progress: impl FnMut(u64),
) -> Result<SolveSummary, SolveError> {
    if options.smooth
        && let Some(why) = strapnav_nav::smoother::unsmoothable(cfg, ds.has::<strapnav_io::MagRow>())
    {
        return Err(SolveError::CannotSmooth(why));
    }
    std::fs::create_dir_all(out).map_err(|source| SolveError::Create { path: out.display().to_string(), source })?;
    let mut pipeline = Pipeline::new(cfg, date)?;
    if options.smooth {
        pipeline.record_for_smoothing();
    }
    let mut forward: Vec<Solution> = Vec::new();
    let mut inputs = DatasetInputs::open(ds)?.with_latencies(cfg.latencies_ns());
    let mut writer = CsvWriter::<SolutionRow>::create(&out.join("solution.csv"))?;
    let (mut n, mut imu, mut rows) = (0u64, 0u64, 0u64);
    while let Some(input) = inputs.next_input()? {
        n += 1;
        if matches!(input, Input::Imu(_)) {
            imu += 1;
            if imu % 10_000 == 0 {
                progress(imu);
            }
        }
        pipeline.push(&input);
        for s in pipeline.take_solutions() {
            writer.write(&solution_row(&s))?;
            rows += 1;
            if options.smooth {
                forward.push(s);
            }
        }
    }
    for s in pipeline.finish() {
        writer.write(&solution_row(&s))?;
        rows += 1;
        if options.smooth {
            forward.push(s);
        }
    }
    writer.finish()?;
    let smoothed = match pipeline.take_smoother_log() {
        Some(log) => {
            let track = SmoothedTrack::new(log);
            let mut w = CsvWriter::<SolutionRow>::create(&out.join(SMOOTHED_FILE))?;
            for s in &forward {
                w.write(&solution_row(&track.apply(s)))?;
            }
            w.finish()?;
            Some(track.stats)
        }
        None => None,
    };
    progress(imu);
    Ok(SolveSummary {
        inputs: n,
        imu_samples: imu,
        rows,
        bad_rows: inputs.summaries(),
        unrepresentable_times: inputs.unrepresentable(),
        stats: pipeline.stats(),
        smoothed,
    })
}
