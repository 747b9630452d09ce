//! The subcommands: thin wrappers around the library crates.

use crate::progress;
use anyhow::{Context, Result};
use std::path::Path;
use strapnav_eval::{EvalInput, evaluate};
use strapnav_sim::{Scenario, write_dataset};

/// `strapnav sim`
pub fn sim(scenario: &str, seed: u64, out: &Path) -> Result<()> {
    let s = Scenario::load(scenario)?;
    let started = std::time::Instant::now();
    let bar = progress::bar(1, "simulating");
    let summary = write_dataset(&s, seed, out, |done, total| {
        bar.set_length(total);
        bar.set_position(done);
    })
    .with_context(|| format!("simulating scenario {scenario:?} into {}", out.display()))?;
    bar.finish_and_clear();
    println!(
        "{}: scenario {:?}, seed {seed}: {} IMU, {} GPS ({} fixes), {} baro, {} mag rows, {} check points in {:.1} s",
        out.display(),
        s.scenario.name,
        summary.imu_rows,
        summary.gps_rows,
        summary.gps_fixes,
        summary.baro_rows,
        summary.mag_rows,
        summary.checkpoints,
        started.elapsed().as_secs_f64()
    );
    println!(
        "drive: {:.0} m, height {:+.1} .. {:+.1} m (end {:+.2} m), largest yaw rate {:.1} °/s",
        summary.distance_m,
        summary.min_height_m,
        summary.max_height_m,
        summary.end_height_m,
        summary.max_yaw_rate_deg_s
    );
    Ok(())
}

/// `strapnav eval`
pub fn eval(dataset: &Path, solution: &Path, json: Option<&Path>, plots: Option<&Path>) -> Result<()> {
    let input = EvalInput::load(dataset, solution)
        .with_context(|| format!("evaluating {} against {}", solution.display(), dataset.display()))?;
    let (report, series) = evaluate(&input)?;
    print!("{}", report.table());
    if let Some(path) = json {
        std::fs::write(path, report.to_json()).with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(dir) = plots {
        let files = strapnav_eval::plots::write_plots(&input, &series, dir)?;
        for f in files {
            println!("plot: {}", f.display());
        }
    }
    Ok(())
}
