//! A run's recording: the recorder's log made into `OUT/run.mcap` when the run ends (and
//! `solution.csv` exported from that), and `strapnav export` from a run, a recording or a log.

use anyhow::{Context, Result, bail};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use strapnav_node::RunSpec;
use strapnav_node::log::ExportSummary;
use strapnav_record::export::Format;

/// The recording's file name in a run's output directory.
pub const RECORDING: &str = "run.mcap";

/// The run's description, as the recording's `strapnav.run` metadata.
fn metadata(spec: &RunSpec, name: &str) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("name".into(), name.to_string());
    m.insert("date".into(), spec.date.to_string());
    m.insert("strapnav_version".into(), env!("CARGO_PKG_VERSION").into());
    m.insert("prefix".into(), spec.bus.prefix.clone());
    m.insert("fast".into(), spec.timing.fast.to_string());
    m.insert("speed".into(), spec.timing.speed.to_string());
    m.insert(
        "time".into(),
        "log_time and publish_time are the run's event time (ns); each message's t_ns the same, signed".into(),
    );
    let sensors: Vec<&str> = spec.sensors().iter().map(|s| s.name()).collect();
    m.insert("sensors".into(), sensors.join(","));
    m
}

/// Make `OUT/run.mcap` from the recorder's log, then `solution.csv` from it. If the recording
/// cannot be made, `solution.csv` comes from the log (and the failure is said).
pub fn record_run(
    spec: &RunSpec,
    run_file: &Path,
    name: &str,
    solution: &Path,
) -> Result<(ExportSummary, Option<PathBuf>)> {
    let mcap = spec.out.dir.join(RECORDING);
    let attachments = match std::fs::read(run_file) {
        Ok(t) => vec![("run.toml", "application/toml", t)],
        Err(_) => Vec::new(),
    };
    let made = strapnav_record::from_log(&spec.out.log, &mcap, metadata(spec, name), &attachments)
        .and_then(|c| strapnav_record::export_solution(&mcap, solution).map(|s| (c, s)));
    match made {
        Ok((c, mut s)) => {
            s.frames = c.frames;
            s.corrupt = c.corrupt;
            s.truncated = c.truncated;
            if c.written.unknown > 0 {
                tracing::warn!(
                    "{}: {} frame(s) of no known message left out of {}",
                    spec.out.log.display(),
                    c.written.unknown,
                    mcap.display()
                );
            }
            Ok((s, Some(mcap)))
        }
        Err(e) => {
            tracing::warn!(
                "{}: the recording could not be made ({e}); solution.csv comes from the log",
                mcap.display()
            );
            let s = strapnav_node::log::export_solution(&spec.out.log, solution)?;
            Ok((s, None))
        }
    }
}

/// Where an export reads from.
enum Source {
    Mcap(PathBuf),
    Log { log: PathBuf, run_file: Option<PathBuf> },
}

fn source_of(src: &Path) -> Result<Source> {
    if src.is_dir() {
        let mcap = src.join(RECORDING);
        if mcap.exists() {
            return Ok(Source::Mcap(mcap));
        }
        let log = src.join("messages.log");
        if log.exists() {
            let run_file = Some(src.join("run.toml")).filter(|p| p.exists());
            return Ok(Source::Log { log, run_file });
        }
        bail!("{}: neither {RECORDING} nor messages.log is there: not a run's output directory", src.display());
    }
    match src.extension().and_then(|e| e.to_str()) {
        Some("mcap") => Ok(Source::Mcap(src.into())),
        Some("log") => {
            let run_file = src.parent().map(|d| d.join("run.toml")).filter(|p| p.exists());
            Ok(Source::Log { log: src.into(), run_file })
        }
        _ => {
            if !src.exists() {
                bail!("{}: no such file or directory", src.display());
            }
            bail!("{}: expected a run's output directory, a .mcap recording or a messages.log", src.display())
        }
    }
}

/// `strapnav export SRC --format F [--out FILE] [--every S]`.
pub fn export(src: &Path, format: &str, out: Option<&Path>, every_s: f64) -> Result<()> {
    if !(every_s >= 0.0 && every_s.is_finite()) {
        bail!("--every {every_s}: expected seconds ≥ 0 (0: every row)");
    }
    let source = source_of(src)?;
    let base = if src.is_dir() { src.to_path_buf() } else { src.parent().map(Path::to_path_buf).unwrap_or_default() };
    let name = src.file_stem().and_then(|n| n.to_str()).unwrap_or("strapnav").to_string();
    let default_out = |file: &str| base.join(file);
    match format {
        "mcap" => {
            let Source::Log { log, run_file } = source else {
                bail!("{}: already a recording; --format mcap converts a messages.log", src.display());
            };
            let dest = out.map(Path::to_path_buf).unwrap_or_else(|| default_out(RECORDING));
            let spec = run_file.as_deref().map(RunSpec::load).transpose().context("the run file beside the log")?;
            let attachments = match &run_file {
                Some(p) => vec![("run.toml", "application/toml", std::fs::read(p)?)],
                None => Vec::new(),
            };
            let meta = spec.as_ref().map(|s| metadata(s, &name)).unwrap_or_default();
            let c = strapnav_record::from_log(&log, &dest, meta, &attachments)?;
            let n: u64 = c.written.messages.values().sum();
            println!(
                "{}: {n} messages on {} channels from {} frames of {}",
                dest.display(),
                c.written.messages.len(),
                c.frames,
                log.display()
            );
            if c.corrupt > 0 || c.truncated {
                println!("  the log ends early: {} corrupt frame(s), cut off: {}", c.corrupt, c.truncated);
            }
        }
        "csv" | "kml" | "gpx" | "geojson" => {
            let tmp;
            let csv = if format == "csv" {
                out.map(Path::to_path_buf).unwrap_or_else(|| default_out("solution.csv"))
            } else {
                tmp = tempdir_file(&base, "solution.export.csv");
                tmp.clone()
            };
            let s = match &source {
                Source::Mcap(m) => strapnav_record::export_solution(m, &csv)?,
                Source::Log { log, .. } => strapnav_node::log::export_solution(log, &csv)?,
            };
            if format == "csv" {
                println!("{}: {} rows to t = {:.2} s", csv.display(), s.rows, s.last_t_s.unwrap_or(0.0));
                return Ok(());
            }
            let (rows, bad) = strapnav_io::CsvReader::<strapnav_io::SolutionRow>::open(&csv)?.read_all()?;
            let _ = std::fs::remove_file(&csv);
            if bad.bad > 0 {
                bail!("{}: {} rows did not read back", csv.display(), bad.bad);
            }
            let f = match format {
                "kml" => Format::Kml,
                "gpx" => Format::Gpx,
                _ => Format::GeoJson,
            };
            let dest = out.map(Path::to_path_buf).unwrap_or_else(|| default_out(&format!("track.{}", f.extension())));
            strapnav_record::export::write(&rows, f, &name, every_s, &dest)?;
            println!("{}: the track of {} rows, one point per {every_s} s", dest.display(), rows.len());
        }
        other => bail!("--format {other:?}: expected csv, kml, gpx, geojson or mcap"),
    }
    Ok(())
}

fn tempdir_file(base: &Path, name: &str) -> PathBuf {
    let dir = if base.as_os_str().is_empty() { std::env::temp_dir() } else { base.to_path_buf() };
    dir.join(format!(".{}.{name}", std::process::id()))
}

/// `strapnav play RUN.mcap`: the recording's sensor streams through a new run, as the drivers
/// would publish them (like `ros2 bag play`): they are written out as a dataset directory
/// (`OUT/played/`) that the profile's dataset drivers replay, live at `--speed` or `--fast`.
/// The navigation runs with the recorded run's configuration (its attached `run.toml`), the
/// sensors' latencies set to 0 (the recorded times have them taken off already), then `sets`.
pub struct PlayOptions {
    pub recording: PathBuf,
    pub profile: Option<PathBuf>,
    pub out: PathBuf,
    pub fast: bool,
    pub speed: f64,
    pub sets: Vec<String>,
    pub build_services: bool,
}

pub fn play(o: PlayOptions) -> Result<Option<i32>> {
    let rec = strapnav_record::Recorded::open(&o.recording)?;
    let played = o.out.join("played");
    if played.exists() {
        std::fs::remove_dir_all(&played).with_context(|| format!("{}: cannot replace", played.display()))?;
    }
    let name = o.recording.file_stem().and_then(|n| n.to_str()).unwrap_or("played").to_string();
    let x = strapnav_record::play::to_dataset(&rec, &played, &name)?;
    crate::say::say!(
        "{}: {} IMU, {} GPS, {} barometer, {} magnetometer messages to play{}",
        o.recording.display(),
        x.imu,
        x.gps,
        x.baro,
        x.mag,
        if x.mag_flagged > 0 {
            format!(" ({} magnetometer readings the compass flagged left out)", x.mag_flagged)
        } else {
            String::new()
        }
    );
    if x.undecodable > 0 {
        tracing::warn!(
            "{}: {} sensor messages did not read as their type and are not played",
            o.recording.display(),
            x.undecodable
        );
    }
    let profile = match o.profile {
        Some(p) => p,
        None if x.baro > 0 && x.mag > 0 => PathBuf::from("launch/replay.toml"),
        None => PathBuf::from("launch/replay-imu-gps.toml"),
    };
    // the recorded run's navigation configuration, latencies off, then the command line's
    let mut sets = Vec::new();
    if let Some(text) = rec.attachment("run.toml")? {
        let spec: RunSpec = toml::from_str(&String::from_utf8_lossy(&text))
            .with_context(|| format!("{}: its run.toml does not read", o.recording.display()))?;
        let table = toml::Table::try_from(&spec.nav).context("the recorded navigation configuration")?;
        for (k, v) in strapnav_nav::config::keys::flatten(&table) {
            sets.push(format!("nav.{k}={v}"));
        }
    } else {
        tracing::warn!(
            "{}: no run.toml attached: the navigation runs at the profile's configuration",
            o.recording.display()
        );
    }
    for s in ["imu", "gps", "baro", "mag"] {
        sets.push(format!("nav.{s}.latency_s=0"));
    }
    sets.extend(o.sets);
    crate::commands::run(crate::run::RunOptions {
        profile,
        dataset: Some(played),
        out: Some(o.out),
        fast: o.fast,
        speed: o.speed,
        sets,
        build_services: o.build_services,
    })
}
