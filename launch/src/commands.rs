//! The subcommands: thin wrappers around the library crates.

use crate::progress;
use crate::say::{say, say_raw};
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
    say!(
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
    say!(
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
pub fn eval(
    dataset: &Path,
    solution: &Path,
    json: Option<&Path>,
    plots: Option<&Path>,
    time_offset_s: f64,
) -> Result<()> {
    if !time_offset_s.is_finite() {
        anyhow::bail!("--time-offset {time_offset_s}: seconds, finite");
    }
    let mut input = EvalInput::load(dataset, solution)
        .with_context(|| format!("evaluating {} against {}", solution.display(), dataset.display()))?;
    for r in &mut input.solution {
        r.t -= time_offset_s;
    }
    let (report, series) = evaluate(&input)?;
    say_raw!("{}", report.table());
    if let Some(path) = json {
        std::fs::write(path, report.to_json()).with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(dir) = plots {
        let files = strapnav_eval::plots::write_plots(&input, &series, dir)?;
        for f in files {
            say!("plot: {}", f.display());
        }
    }
    Ok(())
}

/// The navigation configuration: defaults, then a file, then `--filter`, then `--set`s.
pub fn nav_config(filter: Option<&str>, config: Option<&Path>, sets: &[String]) -> Result<strapnav_nav::NavConfig> {
    let mut cfg = match config {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("{}: cannot read", p.display()))?;
            strapnav_nav::NavConfig::from_toml(&text, &p.display().to_string())?
        }
        None => strapnav_nav::NavConfig::default(),
    };
    if let Some(f) = filter {
        cfg.filter = f.parse()?;
    }
    Ok(cfg.with_overrides(sets)?)
}

/// The dataset's date, or today (UTC) when it has none.
pub fn dataset_date(ds: &strapnav_io::Dataset) -> strapnav_earth::magnetic::CivilDate {
    ds.meta.date.unwrap_or_else(today)
}

pub fn today() -> strapnav_earth::magnetic::CivilDate {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    strapnav_earth::magnetic::CivilDate::from_days_since_1970((secs / 86_400) as i64)
}

/// `strapnav solve`
/// Above this, `solve --smooth` says beforehand how much memory its record will hold (bytes).
const SMOOTHING_NOTED_BYTES: f64 = 1e9;

pub fn solve(
    dataset: &Path,
    out: &Path,
    filter: Option<&str>,
    config: Option<&Path>,
    sets: &[String],
    smooth: bool,
) -> Result<()> {
    let cfg = nav_config(filter, config, sets)?;
    let ds = strapnav_io::Dataset::open(dataset)?;
    let date = dataset_date(&ds);
    let total = count_lines(&ds.path_of::<strapnav_io::ImuRow>());
    if smooth {
        // the forward record is held in memory: say so before a long log fills it
        let bytes = strapnav_nav::smoother::expected_bytes(&cfg, total as f64 / cfg.imu.rate_hz);
        if bytes > SMOOTHING_NOTED_BYTES {
            eprintln!(
                "strapnav: note: smoothing {:.1} h of data holds about {:.1} GB in memory (about 12 KB per \
                 filter epoch, one every ekf.predict_interval_s = {} s)",
                total as f64 / cfg.imu.rate_hz / 3600.0,
                bytes / 1e9,
                cfg.ekf.predict_interval_s
            );
        }
    }
    let bar = progress::bar(total, "solving");
    let started = std::time::Instant::now();
    let options = strapnav_replay::SolveOptions { smooth };
    let summary = strapnav_replay::solve(&ds, &cfg, date, out, options, |n| bar.set_position(n))
        .with_context(|| format!("solving {}", dataset.display()))?;
    bar.finish_and_clear();
    let secs = started.elapsed().as_secs_f64();
    let s = &summary.stats;
    say!(
        "{}: {} rows from {} IMU samples ({:?} filter) in {:.2} s ({:.0} IMU samples/s)",
        out.join("solution.csv").display(),
        summary.rows,
        summary.imu_samples,
        cfg.filter,
        secs,
        summary.imu_samples as f64 / secs.max(1e-9)
    );
    if let Some(w) = &s.strapdown.imu_rate_mismatch {
        eprintln!("strapnav: warning: {w}");
    }
    if let Some(w) = s.strapdown.repeated_note() {
        eprintln!("strapnav: warning: {w}");
    }
    for b in summary.bad_rows.iter().filter(|b| b.bad > 0) {
        say!("{}: {} bad rows skipped", b.file, b.bad);
    }
    let refused: u64 = s.refused.iter().sum();
    if refused > 0 {
        say!(
            "inputs refused (imu, gps, baro, mag): {:?}; first: {}",
            s.refused,
            s.refusals.first().map(|e| e.to_string()).unwrap_or_default()
        );
    }
    let e = &s.ekf;
    say!(
        "filter: GPS fused {} rejected {} (re-anchored {}), baro {} / {}, mag {} / {}, NHC {} / {}, ZUPT {} / {}",
        e.gps_fused,
        e.gps_rejected,
        e.gps_resets,
        e.baro_fused,
        e.baro_rejected,
        e.mag_fused,
        e.mag_rejected,
        e.nhc_fused,
        e.nhc_rejected,
        e.zupt_fused,
        e.zupt_rejected
    );
    let [mr, mp, my] = e.mounting_deg;
    say!(
        "estimated: GPS stamps {:+.3} s from the IMU's clock (gps.time_offset_sigma_s), GPS velocity {:+.3} s behind \
         its position (gps.velocity_latency_sigma_s), IMU mounting roll/pitch/yaw {mr:.1}/{mp:.1}/{my:.1}° from the \
         vehicle (nhc.mounting_sigma_deg), suspension pitch {:.2}° per m/s² (nhc.pitch_per_accel_sigma_deg_s2)",
        e.gps_time_offset_s,
        e.gps_velocity_latency_s,
        e.pitch_per_accel_deg_s2
    );
    if e.mag_fused > 0 && e.mag_noise_ut.iter().any(|v| *v > 0.0) {
        let [x, y, z] = e.mag_noise_ut;
        say!(
            "magnetometer: noise {x:.2}/{y:.2}/{z:.2} µT (x/y/z, from its readings: mag.adapt_noise; mag.noise_ut is the \
             least it is weighted with)"
        );
    }
    if let Some(line) = clock_note(e.gps_time_offset_s) {
        say!("strapnav: note: {line}");
    }
    if let Some(line) = faults_line(s) {
        say!("{line}");
    }
    for c in &s.mode_changes {
        say!("mode {:>9.2} s {:?}: {}", strapnav_nav::time::ns_to_s(c.t_ns), c.mode, c.reason.describe());
    }
    if let Some(m) = &summary.smoothed {
        say!(
            "{}: smoothed over {} filter epochs ({:.0} MB recorded) in {} stretch(es){}",
            out.join(strapnav_replay::SMOOTHED_FILE).display(),
            m.epochs,
            m.bytes as f64 / 1e6,
            m.segments,
            if m.failures > 0 {
                format!("; {} epochs kept forward (covariance not positive definite)", m.failures)
            } else {
                String::new()
            }
        );
    }
    Ok(())
}

/// `strapnav import FORMAT SRC OUT`: another format's recording as a dataset.
pub fn import(format: &str, src: &Path, out: &Path, imu_axes: Option<&str>, topics: &[String]) -> Result<()> {
    use strapnav_io::import::{AxisMap, Format, import};
    use strum::VariantNames;
    const ROS2: &str = "ros2-bag";
    let f: Option<Format> = format.parse().ok();
    if f.is_none() && format != ROS2 {
        anyhow::bail!("unknown format {format:?}: the importers read {}, {ROS2}", Format::VARIANTS.join(", "));
    }
    if !topics.is_empty() && format != ROS2 {
        anyhow::bail!("--topic is for {ROS2} (a {format} recording names its own streams)");
    }
    if out.exists() && std::fs::read_dir(out).map(|mut d| d.next().is_some()).unwrap_or(true) {
        anyhow::bail!("{}: exists and is not empty: import into a new directory", out.display());
    }
    let axes = imu_axes.map(|a| a.parse::<AxisMap>().map_err(|e| anyhow::anyhow!("--imu-axes {e}"))).transpose()?;
    let s = match f {
        Some(f) => import(f, src, out, axes).with_context(|| format!("importing {} as {format}", src.display()))?,
        None => {
            let mut o = strapnav_record::import::ros2::Ros2Options { axes, ..Default::default() };
            for t in topics {
                let (k, v) = t
                    .split_once('=')
                    .ok_or_else(|| anyhow::anyhow!("--topic {t:?}: expected SENSOR=TOPIC, e.g. imu=/imu/data"))?;
                o.topics.insert(k.trim().to_string(), v.trim().to_string());
            }
            strapnav_record::import::ros2::import(src, out, &o)
                .with_context(|| format!("importing {} as {format}", src.display()))?
        }
    };
    say!(
        "{}: imu {} rows, gps {}, mag {}, baro {}, truth {}",
        out.display(),
        s.imu_rows,
        s.gps_rows,
        s.mag_rows,
        s.baro_rows,
        s.truth_rows
    );
    for n in &s.notes {
        say!("  {n}");
    }
    Ok(())
}

/// From this estimated offset between the GPS stamps and the IMU's clock on (s), `solve` says
/// which latency to configure: the solution is on the IMU's clock, and at 15 m/s 0.05 s is
/// 0.75 m along the track against anything on the GPS's.
const CLOCK_OFFSET_NOTED_S: f64 = 0.05;

/// What to configure for an estimated GPS time offset (s, + = the GPS stamps later than the
/// IMU's clock), when it is large enough to matter.
fn clock_note(offset_s: f64) -> Option<String> {
    if offset_s.is_nan() || offset_s.abs() < CLOCK_OFFSET_NOTED_S {
        return None;
    }
    let d = offset_s.abs();
    Some(if offset_s < 0.0 {
        format!(
            "the GPS stamps are {d:.3} s earlier than the IMU's clock (estimated): the IMU's stamps taken as late, the \
             solution is carried {d:.3} s ahead onto the GPS's clock; if they are (a logger's delay), raise \
             `imu.latency_s` by {d:.3} s to take it out at the source (and the barometer's and magnetometer's if they \
             share the logger)"
        )
    } else {
        format!(
            "the GPS stamps are {d:.3} s later than the IMU's clock (estimated): if they are late (a receiver's or a \
             logger's delay), raise `gps.latency_s` by {d:.3} s"
        )
    })
}

/// What the fault detection saw, when it saw anything: rows flagged per input and why.
fn faults_line(s: &strapnav_nav::PipelineStats) -> Option<String> {
    let (d, e) = (&s.strapdown, &s.ekf);
    let held = if d.held_channels.is_empty() {
        "IMU samples with a channel held (rail or stuck)".to_string()
    } else {
        format!("IMU samples with a channel held (rail or stuck: {})", d.held_channels)
    };
    let causes = [
        (d.held_samples, held.as_str()),
        (d.gaps, "IMU gaps bridged"),
        (e.gps_rejected, "GPS fixes rejected"),
        (e.gps_velocity_frozen, "GPS velocities frozen"),
        (e.baro_frozen, "baro readings frozen"),
        (e.baro_rebiased, "baro steps re-biased"),
        (e.height_reopened, "INS heights re-opened to the baro"),
        (e.mag_disturbed, "magnetic readings disturbed (WMM strength or dip)"),
        (e.mag_imu_held, "magnetic readings left out while the IMU was distrusted"),
    ];
    let why: Vec<String> = causes.iter().filter(|(n, _)| *n > 0).map(|(n, what)| format!("{n} {what}")).collect();
    if why.is_empty() && s.flagged.iter().all(|&n| n == 0) {
        return None;
    }
    let [imu, gps, baro, mag] = s.flagged;
    Some(format!("faults: rows flagged imu {imu}, gps {gps}, baro {baro}, mag {mag}; {}", why.join(", ")))
}

/// One line on how a run went: how far it got, how fast, its rows by mode, where it wrote.
fn summary_line(o: &crate::run::RunOutcome, wall_s: f64) -> String {
    let e = &o.export;
    let first = o.span_s.map(|(a, _)| a).unwrap_or(0.0);
    let covered = e.last_t_s.map(|t| t - first);
    let of_total = match o.span_s {
        Some((a, b)) => format!(" of {:.1} s", b - a),
        None => String::new(),
    };
    let pace = covered.filter(|_| wall_s > 0.0).map(|c| format!(" (×{:.2})", c / wall_s)).unwrap_or_default();
    let [align, nav, outage, fault] = e.mode_rows;
    let rows = format!(
        "{} rows (ALIGN {align}, NAV {nav}, OUTAGE {outage}, FAULT {fault}), {} mode change{}",
        e.rows,
        e.mode_changes,
        if e.mode_changes == 1 { "" } else { "s" }
    );
    match o.interrupted {
        Some(signal) => format!(
            "run interrupted by {} at event time t = {}{of_total}, after {wall_s:.1} s: {rows} recorded and exported to {}",
            crate::run::signal_name(signal),
            e.last_t_s.map(|t| format!("{t:.2} s")).unwrap_or_else(|| "its start (nothing recorded)".into()),
            o.solution.display()
        ),
        None => format!(
            "run finished: {} of event time in {wall_s:.1} s{pace}; {rows}; output in {}{}",
            covered.map(|c| format!("{c:.1} s")).unwrap_or_else(|| "no solution".into()),
            o.out.display(),
            if o.recording.is_some() { " (recording: run.mcap)" } else { "" }
        ),
    }
}

fn count_lines(path: &Path) -> u64 {
    use std::io::BufRead;
    std::fs::File::open(path).map(|f| std::io::BufReader::new(f).split(b'\n').count() as u64).unwrap_or(0)
}

/// `strapnav run`: the distributed service, then the accuracy table when there is a reference.
/// Returns the signal that interrupted the run, if one did.
pub fn run(o: crate::run::RunOptions) -> Result<Option<i32>> {
    if !(o.speed > 0.0 && o.speed.is_finite()) {
        anyhow::bail!("--speed {} must be a positive number", o.speed);
    }
    let outcome = crate::run::run(&o)?;
    say!("{}", summary_line(&outcome, outcome.wall_s));
    if let Some(signal) = outcome.interrupted {
        return Ok(Some(signal));
    }
    if let Some(reference) = outcome.reference
        && let Ok(input) = EvalInput::load(&reference, &outcome.solution)
    {
        match evaluate(&input) {
            Ok((report, _)) => say_raw!("{}", report.table()),
            Err(e) => say!("no accuracy table: {e}"),
        }
    }
    Ok(None)
}

/// `strapnav topics`; the signal that interrupted it, if one did.
pub fn topics(run: &Path, window_s: f64) -> Result<Option<i32>> {
    if !(window_s > 0.0 && window_s <= 3600.0) {
        anyhow::bail!("--window {window_s}: give a number of seconds in (0, 3600]");
    }
    let window = std::time::Duration::from_secs_f64(window_s);
    match crate::watch::topics::measure(run, window)? {
        Some(rows) => {
            say_raw!("{}", crate::watch::topics::table(&rows, window));
            Ok(None)
        }
        None => Ok(Some(strapnav_bus::termination_signal().unwrap_or(libc::SIGTERM))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clock_offset_worth_saying_names_the_latency_to_raise() {
        assert_eq!(clock_note(0.02), None);
        assert_eq!(clock_note(f64::NAN), None);
        let late_imu = clock_note(-0.134).unwrap_or_default();
        assert!(late_imu.contains("raise `imu.latency_s` by 0.134 s"), "{late_imu}");
        let late_gps = clock_note(0.2).unwrap_or_default();
        assert!(late_gps.contains("raise `gps.latency_s` by 0.200 s"), "{late_gps}");
    }
}
