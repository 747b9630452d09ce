//! `strapnav run`: start every process a launch profile names, watch them (restarting per
//! policy), stop them (SIGTERM, then SIGKILL), reap them, remove the run's shared memory, and
//! export the recorded log to `solution.csv`.

use crate::monitor::{Clock, Monitor};
use crate::procs::{Ended, Running, stop_all, stop_in_order, supervise};
use crate::profile::Profile;
use anyhow::{Context, Result, bail};
use core::time::Duration;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use strapnav_bus::{BusConfig, RootOwner};
use strapnav_msgs::topics;
use strapnav_node::run::{OutSection, RunSpec, Timing};
use strapnav_node::{Sensor, SourceSpec};

/// Options of one run.
pub struct RunOptions {
    pub profile: PathBuf,
    pub dataset: Option<PathBuf>,
    pub out: Option<PathBuf>,
    pub fast: bool,
    pub speed: f64,
    pub sets: Vec<String>,
    /// Build the process binaries first (`cargo strapnav`; see `build`).
    pub build_services: bool,
}

/// What the run produced.
pub struct RunOutcome {
    pub out: PathBuf,
    pub solution: PathBuf,
    /// The dataset to evaluate against (none for an interrupted run: the table would not
    /// describe the run the profile asked for, and writing it would delay the stop).
    pub reference: Option<PathBuf>,
    /// SIGINT or SIGTERM stopped the run before its sources ended.
    pub interrupted: Option<i32>,
    /// What the export wrote (rows, modes, the last row's time).
    pub export: strapnav_node::log::ExportSummary,
    /// The run's recording (`OUT/run.mcap`), unless it could not be made.
    pub recording: Option<PathBuf>,
    /// Event times of the first and last IMU sample of the sources, when known.
    pub span_s: Option<(f64, f64)>,
    /// Wall time from starting the processes to their end (s; building them is not in it).
    pub wall_s: f64,
}

/// Where the process binaries are: next to this executable.
fn binary_dir() -> Result<PathBuf> {
    let exe = std::env::current_exe().context("cannot find the strapnav executable")?;
    Ok(exe.parent().map(Path::to_path_buf).unwrap_or_default())
}

fn unique_prefix() -> String {
    let nanos =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.subsec_nanos()).unwrap_or(0);
    format!("sn{}x{}_", std::process::id(), nanos % 100_000)
}

/// The nodes alive in the run's prefix other than this launcher's probe (dead ones' resources
/// are removed on the way, by iceoryx2's stale-resource clean-up).
fn alive_nodes(bus: &BusConfig) -> Result<Vec<strapnav_bus::NodeInfo>> {
    // the launcher's own node name: not a process of a run, nor an outside one
    let probe = strapnav_bus::Bus::open(bus, crate::monitor::NODE)?;
    let nodes = probe.sweep_dead_nodes().into_iter().filter(|n| n.alive && n.name != crate::monitor::NODE).collect();
    drop(probe);
    Ok(nodes)
}

/// Make sure no live run holds the prefix in this root (a node of one of our process names is
/// alive; the prefix lock already refused one the launcher knows of); what a crashed run left
/// behind is removed, unless outside processes are attached (a consumer waiting for the run:
/// welcome, and its files are not ours to delete).
fn claim_prefix(bus: &BusConfig, root: RootOwner, profile: &Profile, path: &Path) -> Result<()> {
    if strapnav_bus::run_files(bus).is_empty() {
        return Ok(());
    }
    let alive = alive_nodes(bus)?;
    let ours: Vec<String> = alive
        .iter()
        .filter(|n| profile.processes.iter().any(|p| p.name == n.name))
        .map(|n| format!("{} (pid {})", n.name, n.pid))
        .collect();
    if !ours.is_empty() {
        bail!("{}: prefix {:?} is in use by a live run: {}", path.display(), bus.prefix, ours.join(", "));
    }
    if alive.is_empty() {
        let c = strapnav_bus::remove_run_files(bus, root)?;
        if !c.removed.is_empty() {
            tracing::warn!(
                "prefix {:?}: removed what an earlier run left behind ({} files)",
                bus.prefix,
                c.removed.len()
            );
        }
    }
    Ok(())
}

/// After the run: remove what its domain leaves, unless outside processes are still attached
/// (they release their part when they exit). Only the domain's own files go (see
/// `strapnav_bus::remove_run_files`); anything else is named, not deleted.
fn release_prefix(bus: &BusConfig, root: RootOwner) -> Result<()> {
    let alive = alive_nodes(bus)?;
    if alive.is_empty() {
        let c = strapnav_bus::remove_run_files(bus, root)?;
        if !c.left.is_empty() {
            let names: Vec<String> = c.left.iter().map(|p| p.display().to_string()).collect();
            tracing::warn!("prefix {:?}: left in place, not known to be this run's: {}", bus.prefix, names.join(", "));
        }
    } else {
        let who: Vec<String> = alive.iter().map(|n| format!("pid {}", n.pid)).collect();
        tracing::warn!(
            "prefix {:?}: {} outside process(es) still attached ({}): leaving the shared memory they use",
            bus.prefix,
            alive.len(),
            who.join(", ")
        );
    }
    Ok(())
}

/// Expected subscribers per topic, from the processes the profile runs.
fn subscribers(p: &Profile) -> BTreeMap<String, usize> {
    let n = |bins: &[&str]| bins.iter().filter(|b| p.has(b)).count();
    let (sd, ekf, sup, rec) = ("strapnav-strapdown", "strapnav-ekf", "strapnav-supervisor", "strapnav-recorder");
    let mut m = BTreeMap::new();
    m.insert(topics::IMU.to_string(), n(&[sd, rec]));
    m.insert(topics::GPS.to_string(), n(&[sd, ekf, sup, rec]));
    m.insert(topics::BARO.to_string(), n(&[sd, ekf, rec]));
    m.insert(topics::MAG.to_string(), n(&[sd, ekf, rec]));
    m.insert(topics::INS.to_string(), n(&[ekf, sup, rec]));
    m.insert(topics::EKF.to_string(), n(&[sd, sup, rec]));
    m.insert(topics::SOLUTION.to_string(), n(&[rec]));
    m.insert(topics::MODE.to_string(), n(&[rec]));
    m
}

/// Check the sources exist before anything starts (one clear error instead of a dead driver).
fn check_sources(sources: &BTreeMap<Sensor, SourceSpec>) -> Result<()> {
    for (s, spec) in sources {
        match spec {
            SourceSpec::Dataset { dir } => {
                let ds = strapnav_io::Dataset::open(dir)?;
                let file = format!("{}.csv", s.name());
                if !ds.dir.join(&file).is_file() {
                    bail!(
                        "{}: the {} source needs {file} (a dataset without a barometer or magnetometer: \
                         launch/replay-imu-gps.toml, or a profile without that source and its driver)",
                        ds.dir.display(),
                        s.name()
                    );
                }
            }
            SourceSpec::Sim { scenario, .. } => {
                strapnav_sim::Scenario::load(scenario)?;
            }
            // a device may be plugged in later: its driver keeps trying (and says so)
            SourceSpec::Serial { .. }
            | SourceSpec::Iio { .. }
            | SourceSpec::Bmp180 { .. }
            | SourceSpec::Bmp280 { .. } => {
                spec.check(*s).map_err(anyhow::Error::msg)?;
            }
        }
    }
    let devices: Vec<&str> = sources.iter().filter(|(_, x)| x.is_device()).map(|(s, _)| s.name()).collect();
    if !devices.is_empty() && devices.len() != sources.len() {
        let others: Vec<&str> = sources.iter().filter(|(_, x)| !x.is_device()).map(|(s, _)| s.name()).collect();
        bail!(
            "sources {} are devices and {} are not: a run reads devices (on the host's clock) or recorded/simulated \
             data (on theirs), not both (to test drivers without hardware: strapnav emulate)",
            devices.join(", "),
            others.join(", ")
        );
    }
    Ok(())
}

/// Every source is a device (none given: not).
fn reads_devices(sources: &BTreeMap<Sensor, SourceSpec>) -> bool {
    !sources.is_empty() && sources.values().all(SourceSpec::is_device)
}

/// Run a profile to its end.
pub fn run(o: &RunOptions) -> Result<RunOutcome> {
    // no file of the run is world-writable, whatever the umask (the processes inherit it)
    // SAFETY: umask(2) only swaps the process's file-mode mask
    unsafe {
        let old = libc::umask(0o002);
        libc::umask(old | 0o002);
    }
    let (mut profile, nav_sets) = Profile::load(&o.profile, &o.sets)?;
    // --dataset points every replay source at one dataset
    if let Some(d) = &o.dataset {
        for spec in profile.sources.values_mut() {
            if let SourceSpec::Dataset { dir } = spec {
                *dir = d.clone();
            }
        }
    }
    for (s, spec) in &profile.sources {
        if let SourceSpec::Dataset { dir } = spec
            && dir.as_os_str().is_empty()
        {
            bail!("{}: the {} source has no dataset: give --dataset DIR", o.profile.display(), s.name());
        }
    }
    check_sources(&profile.sources)?;
    let devices = reads_devices(&profile.sources);
    if devices && o.fast {
        bail!(
            "{}: its sources are devices, read as they come: no --fast (--speed X only with the emulator at X)",
            o.profile.display()
        );
    }
    // every error names its key and where it was given (the profile's line, or the --set)
    let nav = strapnav_nav::NavConfig::default().with(&nav_sets)?;
    let bins = binary_dir()?;
    if o.build_services {
        let needed: Vec<String> = profile.processes.iter().map(|p| p.binary.clone()).collect();
        crate::build::build_services(&bins, &needed)?;
    }
    let out = o.out.clone().or(profile.run.out.clone()).unwrap_or_else(|| PathBuf::from("out").join(&profile.run.name));
    let prefix = profile.run.prefix.clone().unwrap_or_else(unique_prefix);
    // nothing is changed before the prefix and the output folder are ours
    let about = format!("launcher pid {}, out {}", std::process::id(), out.display());
    let _claim = crate::claim::claim(&prefix, &out, &about)
        .with_context(|| format!("{}: the run cannot start", o.profile.display()))?;
    for e in std::fs::read_dir(&out)?.flatten() {
        let n = e.file_name().to_string_lossy().to_string();
        // the last run's logs and checkpoints (messages.log too: a restarted recorder appends
        // to the log it finds, so a new run must not find one)
        if n.ends_with(".resume") || n.ends_with(".resume.tmp") || n.ends_with(".log") {
            let _ = std::fs::remove_file(e.path());
        }
    }
    let out = out.canonicalize()?;
    let root = profile.run.root.clone().unwrap_or_else(|| std::env::temp_dir().join("strapnav").join(&prefix));
    // the default root is the prefix's own (one a crashed run of it left is ours to remove); a
    // given one that exists is someone's (a user's folder, another domain's): it stays
    let root_owner = if profile.run.root.is_some() && root.exists() { RootOwner::Given } else { RootOwner::Run };
    std::fs::create_dir_all(&root).with_context(|| format!("run.root {}: cannot create", root.display()))?;
    let bus = BusConfig {
        prefix: prefix.clone(),
        root,
        lossless: o.fast,
        max_subscribers: profile.run.max_subscribers.unwrap_or(strapnav_bus::DEFAULT_MAX_SUBSCRIBERS),
    };
    claim_prefix(&bus, root_owner, &profile, &o.profile)?;
    let date = match profile.run.date {
        Some(d) => d,
        None => default_date(&profile.sources)?,
    };
    let first_imu_ns = if devices { 0 } else { first_imu_time(&profile.sources, nav.latencies_ns()[0])? };
    let spec = RunSpec {
        launcher_pid: std::process::id(),
        bus: bus.clone(),
        timing: Timing {
            fast: o.fast,
            speed: o.speed,
            watermark_budget_ms: strapnav_node::run::WATERMARK_BUDGET_MS,
            heartbeat_s: strapnav_node::run::HEARTBEAT_S,
            // live: the IMU's first sample is due when the launcher starts the clock (sys/start)
            origin_ns: if o.fast { 0 } else { first_imu_ns },
            // given on sys/start once every driver is connected
            epoch_mono_ns: 0,
            trace: profile.run.trace,
        },
        date,
        sources: profile.sources.clone(),
        faults: profile.faults.clone(),
        subscribers: subscribers(&profile),
        out: OutSection { dir: out.clone(), log: out.join("messages.log") },
        nav,
    };
    let run_file = out.join("run.toml");
    spec.save(&run_file)?;

    // consumers first, drivers last (their handshake waits for the consumers anyway)
    let mut order: Vec<_> = profile.processes.clone();
    order.sort_by_key(|p| match p.binary.as_str() {
        "strapnav-recorder" => 0,
        "strapnav-strapdown" | "strapnav-ekf" | "strapnav-supervisor" => 1,
        _ => 2,
    });
    let mut procs: Vec<Running> = Vec::new();
    for p in &order {
        let binary = bins.join(&p.binary);
        if !binary.is_file() {
            bail!(
                "{}: process {:?} needs {} next to strapnav: build the workspace (cargo build --release)",
                o.profile.display(),
                p.name,
                binary.display()
            );
        }
        procs.push(Running {
            name: p.name.clone(),
            binary,
            nice: p.nice,
            child: None,
            restarts: 0,
            restart_at: None,
            finished: false,
        });
    }
    let drivers = procs.iter().filter(|p| DRIVERS.contains(&binary_name(p))).count();
    let clock = (!o.fast).then_some(Clock { origin_ns: spec.timing.origin_ns, speed: o.speed, monotonic: devices });
    let span_s = if devices { None } else { imu_span(&profile.sources, first_imu_ns) };
    let mut monitor = Monitor::new(&bus, clock, drivers, span_s)?;
    // the monitor's node made the domain's management segment, world-writable: not ours to be
    strapnav_bus::restrict_global_mgmt(&bus).with_context(|| format!("prefix {:?}", bus.prefix))?;
    let started = std::time::Instant::now();
    let result = supervise(&profile, &mut procs, &run_file, &out, &mut monitor);
    monitor.finish();
    let interrupted = match &result {
        Ok(Ended::Interrupted(signal)) => {
            eprintln!(
                "strapnav: {}: stopping the run (drivers first; what was recorded is exported)",
                signal_name(*signal)
            );
            stop_in_order(&mut procs, |p| DRIVERS.contains(&binary_name(p)), Duration::from_secs(5));
            Some(*signal)
        }
        _ => {
            stop_all(&mut procs, Duration::from_secs(3));
            None
        }
    };
    let wall_s = started.elapsed().as_secs_f64();
    // every process has exited: now the run's files can go
    if let Err(e) = release_prefix(&bus, root_owner) {
        tracing::warn!("cannot remove the run's shared memory: {e:#}");
    }
    // what was recorded is exported however the run ended
    let solution = out.join("solution.csv");
    let exported = crate::record::record_run(&spec, &out.join("run.toml"), &profile.run.name, &solution);
    if let Err(failure) = result {
        return Err(match exported {
            Ok((x, _)) => failure.context(format!(
                "the run failed; what was recorded is exported: {} ({} rows, to t = {:.2} s)",
                solution.display(),
                x.rows,
                x.last_t_s.unwrap_or(0.0)
            )),
            Err(e) => failure.context(format!("the run failed, and nothing could be exported: {e:#}")),
        });
    }
    let (summary, recording) = exported?;
    tracing::debug!("launcher: peak memory {:.1} MiB (the run and its export)", strapnav_bus::peak_rss_mib());
    if summary.out_of_order > 0 {
        tracing::warn!(
            "{}: {} solution(s) not after the one before them were left out of {}",
            spec.out.log.display(),
            summary.out_of_order,
            solution.display()
        );
    }
    if summary.corrupt > 0 || summary.truncated {
        tracing::warn!(
            "{}: {} corrupt frame(s), truncated: {}",
            spec.out.log.display(),
            summary.corrupt,
            summary.truncated
        );
    }
    for p in &procs {
        report_warnings(&out.join(format!("{}.log", p.name)));
    }
    let reference = match interrupted {
        None => reference_dataset(&profile.sources, &out)?,
        Some(_) => None,
    };
    Ok(RunOutcome { out, solution, reference, interrupted, export: summary, recording, span_s, wall_s })
}

/// The drivers: the processes whose streams start the pipeline (stopped first on an interrupt).
const DRIVERS: [&str; 4] = ["strapnav-imu", "strapnav-gps", "strapnav-baro", "strapnav-mag"];

fn binary_name(p: &Running) -> &str {
    p.binary.file_name().and_then(|n| n.to_str()).unwrap_or("")
}

pub fn signal_name(signal: i32) -> &'static str {
    match signal {
        libc::SIGINT => "SIGINT",
        libc::SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}

/// Repeat a process's warnings and errors on the terminal (the first few; the rest are in its log).
fn report_warnings(log: &Path) {
    const SHOWN: usize = 3;
    let Ok(text) = std::fs::read_to_string(log) else { return };
    let lines: Vec<&str> = text.lines().filter(|l| l.contains(" WARN ") || l.contains(" ERROR ")).collect();
    for l in lines.iter().take(SHOWN) {
        eprintln!("{}", l.trim());
    }
    if lines.len() > SHOWN {
        eprintln!("… {} more in {}", lines.len() - SHOWN, log.display());
    }
}

/// Event times (s) of the IMU stream's first and last samples, when cheaply known (the
/// progress bar's length): a dataset's file, read at both ends, or a simulation's scenario.
fn imu_span(sources: &BTreeMap<Sensor, SourceSpec>, first_ns: i64) -> Option<(f64, f64)> {
    let first = first_ns as f64 / 1e9;
    let last = match sources.get(&Sensor::Imu)? {
        SourceSpec::Dataset { dir } => strapnav_io::last_time(&dir.join("imu.csv")).ok()??,
        SourceSpec::Sim { scenario, .. } => strapnav_sim::Scenario::load(scenario).ok()?.vehicle.end_s,
        _ => return None,
    };
    Some((first, last))
}

/// Event time of the IMU stream's first sample (the live run's clock starts there).
fn first_imu_time(sources: &BTreeMap<Sensor, SourceSpec>, latency_ns: i64) -> Result<i64> {
    let Some(spec) = sources.get(&Sensor::Imu) else { return Ok(0) };
    let mut src = strapnav_node::source::open(Sensor::Imu, spec, latency_ns)?;
    Ok(src.next_sample()?.map(|s| s.t_ns()).unwrap_or(0))
}

fn default_date(sources: &BTreeMap<Sensor, SourceSpec>) -> Result<strapnav_earth::magnetic::CivilDate> {
    for spec in sources.values() {
        match spec {
            SourceSpec::Dataset { dir } => {
                if let Some(d) = strapnav_io::Dataset::open(dir)?.meta.date {
                    return Ok(d);
                }
            }
            SourceSpec::Sim { scenario, .. } => return Ok(strapnav_sim::Scenario::load(scenario)?.scenario.date),
            // devices measure today's field
            _ => {}
        }
    }
    Ok(crate::commands::today())
}

/// The dataset to evaluate against: the replayed one, or the simulated scenario written out.
fn reference_dataset(sources: &BTreeMap<Sensor, SourceSpec>, out: &Path) -> Result<Option<PathBuf>> {
    match sources.get(&Sensor::Imu) {
        Some(SourceSpec::Dataset { dir }) => Ok(Some(dir.clone())),
        Some(SourceSpec::Sim { scenario, seed }) => {
            let dir = out.join("reference");
            strapnav_sim::write_dataset(&strapnav_sim::Scenario::load(scenario)?, *seed, &dir, |_, _| {})?;
            Ok(Some(dir))
        }
        // a device run has no truth (the emulator's dataset has: strapnav eval --time-offset)
        _ => Ok(None),
    }
}
