//! `strapnav`: the one command of the project (see the README).

mod allan;
mod build;
mod claim;
mod commands;
mod emulate;
mod monitor;
mod procs;
mod profile;
mod progress;
mod record;
mod run;
mod say;
mod watch;

use clap::{Parser, Subcommand};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "strapnav", version, about = "INS/GPS/baro/magnetometer navigation for vehicles")]
struct Cli {
    /// Build the process binaries `run` needs before running (the `cargo strapnav` alias
    /// passes it: cargo itself builds only this program).
    #[arg(long, global = true, hide = true)]
    build_services: bool,
    #[command(subcommand)]
    command: Command,
}

/// How a run goes: its pace and its overrides (`run`, `play`).
#[derive(clap::Args)]
struct Pace {
    /// Replay as fast as the pipeline can go (lossless, deterministic).
    #[arg(long, conflicts_with = "speed")]
    fast: bool,
    /// Pace the sources at X times real time.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Override a key: `nav.…` for the navigation configuration, others into the profile
    /// (e.g. `sources.gps.kind=dataset`).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a drive and write a dataset directory (truth included).
    Sim {
        /// `paper` (the paper's experiment) or the path of a scenario TOML file.
        #[arg(long, default_value = "paper")]
        scenario: String,
        /// Seed of every random process: the same seed gives the same dataset.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output dataset directory (created).
        #[arg(long)]
        out: PathBuf,
    },
    /// Run the navigation core in one process over a dataset (offline post-processing).
    Solve {
        /// Dataset directory.
        dataset: PathBuf,
        /// Output directory: solution.csv is written there.
        #[arg(long)]
        out: PathBuf,
        /// Filter: `eskf` (default) or `paper`.
        #[arg(long)]
        filter: Option<String>,
        /// Navigation configuration file (TOML); --set overrides it.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Override a configuration key, e.g. --set gps.lever_arm_m=[0,0,-1] (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Also write smoothed.csv: the solution through a forward-backward
        /// (Rauch-Tung-Striebel) smoother, each epoch informed by the data after it too.
        #[arg(long)]
        smooth: bool,
    },
    /// Run the distributed service: every process a launch profile names, over iceoryx2.
    Run {
        /// Launch profile (launch/paper.toml, launch/replay.toml, or your own).
        profile: PathBuf,
        /// Dataset for the profile's replay sources.
        #[arg(long)]
        dataset: Option<PathBuf>,
        /// Output directory (solution.csv, messages.log, run.toml, one log per process).
        #[arg(long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        pace: Pace,
    },
    /// Install strapnav and every process binary `run` needs into DIR (`cargo strapnav install
    /// /usr/local/bin` builds them first), and the launch profiles into DIR/../share/strapnav/.
    Install {
        /// Where the binaries go (e.g. /usr/local/bin, ~/.local/bin).
        dir: PathBuf,
    },
    /// Replay a recording's sensor streams through a new run (like `ros2 bag play`), with the
    /// recorded run's navigation configuration (`--set` applies after it).
    Play {
        /// A run's recording (OUT/run.mcap).
        recording: PathBuf,
        /// Launch profile with dataset sources (default: launch/replay.toml, or
        /// launch/replay-imu-gps.toml for a recording without barometer or magnetometer).
        #[arg(long)]
        profile: Option<PathBuf>,
        /// Output directory of the new run (the played dataset goes in OUT/played/).
        #[arg(long, default_value = "out/play")]
        out: PathBuf,
        #[command(flatten)]
        pace: Pace,
    },
    /// Print a topic of a running run, one message a line with units (like `ros2 topic echo`).
    Echo {
        /// imu, gps, baro, mag, ins, ekf, solution, mode, health, status or start (or the
        /// full name, e.g. strapnav/nav/solution).
        topic: String,
        /// The run's run.toml (written in its output directory when it starts).
        #[arg(long)]
        run: PathBuf,
        /// CSV: a header naming each column with its unit, then one row a message.
        #[arg(long)]
        csv: bool,
        /// Stop after this many messages.
        #[arg(long)]
        count: Option<u64>,
    },
    /// List a running run's topics: type, publishers, subscribers, measured rate.
    Topics {
        /// The run's run.toml (written in its output directory when it starts).
        #[arg(long)]
        run: PathBuf,
        /// Measure the rates over this many seconds of wall time.
        #[arg(long, default_value_t = 2.0)]
        window: f64,
    },
    /// Compare a solution with a dataset's truth (or its GPS) and print the paper's table.
    Eval {
        /// Dataset directory.
        dataset: PathBuf,
        /// Solution file (solution.csv).
        solution: PathBuf,
        /// Also write the report as JSON to this file.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Also write plots (SVG) into this directory.
        #[arg(long)]
        plots: Option<PathBuf>,
        /// Seconds to take from the solution's times to put them on the dataset's clock (a
        /// device run is on CLOCK_MONOTONIC: the emulator's clock.toml gives the offset).
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        time_offset: f64,
    },
    /// Play a dataset as the devices' own byte streams (UBX or NMEA and TCM2 on
    /// pseudo-terminals, an IIO capture, a BMP180 chip model on an I²C socket), so the device
    /// drivers run without hardware (launch/devices.toml reads them).
    Emulate {
        /// Dataset directory.
        dataset: PathBuf,
        /// Folder for the devices (gps, mag, imu/, baro.i2c, clock.toml).
        #[arg(long)]
        link: PathBuf,
        /// Play at X times real time.
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
        /// The receiver's protocol: ubx or nmea.
        #[arg(long, default_value = "ubx")]
        gps: String,
        /// The barometer on the I²C bus: bmp180 or bmp280.
        #[arg(long, default_value = "bmp180")]
        baro: String,
        /// Probability per frame of garbage bytes before it (and, half as often, of a
        /// corrupted frame).
        #[arg(long, default_value_t = 0.0)]
        garbage: f64,
        /// Probability per frame (and IMU record) of its loss.
        #[arg(long, default_value_t = 0.0)]
        drop: f64,
        /// Unplug a device: DEVICE:FROM_S:SECONDS in dataset time, e.g. gps:600:10
        /// (repeatable; gps, mag, imu, baro).
        #[arg(long)]
        unplug: Vec<emulate::Unplug>,
        /// Raise the compass's distortion flag (E001): FROM_S:SECONDS in dataset time
        /// (repeatable).
        #[arg(long, value_parser = emulate::window)]
        distort: Vec<(f64, f64)>,
        /// Seconds of wall time before the first sample (for the drivers to connect).
        #[arg(long, default_value_t = 1.0)]
        lead: f64,
    },
    /// Estimate the IMU's noise from a stationary recording (Allan deviation per axis): prints
    /// it, plots it (OUT/allan.svg) and writes the configuration that sets it (OUT/allan.toml).
    Allan {
        /// Dataset directory (its imu.csv; the vehicle still throughout the chosen span).
        dataset: PathBuf,
        /// Start of the stationary span (s of the dataset's time; default: the first row).
        #[arg(long)]
        from: Option<f64>,
        /// End of the stationary span (s; default: the last row).
        #[arg(long)]
        to: Option<f64>,
        /// Output directory for allan.toml and allan.svg (created).
        #[arg(long)]
        out: PathBuf,
    },
    /// Export a run (its output directory, its run.mcap, or a messages.log) as the solution's
    /// CSV, a track for maps and GIS (KML, GPX, GeoJSON), or a log as an MCAP recording.
    Export {
        /// A run's output directory, a .mcap recording, or a recorder's messages.log.
        src: PathBuf,
        /// csv (solution.csv), kml, gpx, geojson, or mcap (from a messages.log).
        #[arg(long)]
        format: String,
        /// Output file (default: beside the source: solution.csv, track.kml, run.mcap, …).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Tracks: one point per this many seconds of event time (0: every solution).
        #[arg(long, default_value_t = 1.0)]
        every: f64,
    },
    /// Import another format's recording as a dataset directory (docs/tools.md, "Importing
    /// recordings").
    Import {
        /// The recording's format: comma2k19 (a segment directory of comma.ai's dataset),
        /// rtklib-imu (an IMU CSV with RTKLIB time tags beside an RTKLIB .pos solution),
        /// ros2-bag (a rosbag2 MCAP bag: sensor_msgs Imu, NavSatFix, MagneticField,
        /// FluidPressure).
        format: String,
        /// The recording (file or directory, as the format has it).
        src: PathBuf,
        /// The dataset directory to write (created).
        out: PathBuf,
        /// The IMU's axes as body forward, right, down where the format does not say: a
        /// signed permutation of x, y, z (e.g. -x,y,-z).
        #[arg(long, allow_hyphen_values = true)]
        imu_axes: Option<String>,
        /// ros2-bag: the topic of a sensor (imu, gps, mag, baro) where the bag has several of
        /// its type, e.g. --topic imu=/imu/data (repeatable).
        #[arg(long = "topic", value_name = "SENSOR=TOPIC")]
        topics: Vec<String>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .with_target(false)
        .init();
    strapnav_bus::watch_termination();
    let result = match cli.command {
        Command::Sim { scenario, seed, out } => commands::sim(&scenario, seed, &out),
        Command::Solve { dataset, out, filter, config, sets, smooth } => {
            commands::solve(&dataset, &out, filter.as_deref(), config.as_deref(), &sets, smooth)
        }
        Command::Run { profile, dataset, out, pace: Pace { fast, speed, sets } } => {
            let build_services = cli.build_services;
            match commands::run(run::RunOptions { profile, dataset, out, fast, speed, sets, build_services }) {
                Ok(Some(signal)) => return signal_exit(signal),
                Ok(None) => Ok(()),
                Err(e) => Err(e),
            }
        }
        Command::Install { dir } => build::install(&dir, cli.build_services),
        Command::Play { recording, profile, out, pace: Pace { fast, speed, sets } } => {
            let build_services = cli.build_services;
            match record::play(record::PlayOptions { recording, profile, out, fast, speed, sets, build_services }) {
                Ok(Some(signal)) => return signal_exit(signal),
                Ok(None) => Ok(()),
                Err(e) => Err(e),
            }
        }
        Command::Echo { topic, run, csv, count } => {
            match watch::echo::echo(&watch::echo::EchoOptions { topic: &topic, run: &run, csv, count }) {
                Ok(watch::echo::Ended::Interrupted(signal)) => return signal_exit(signal),
                Ok(watch::echo::Ended::Done) => Ok(()),
                Err(e) => Err(e),
            }
        }
        Command::Topics { run, window } => match commands::topics(&run, window) {
            Ok(Some(signal)) => return signal_exit(signal),
            Ok(None) => Ok(()),
            Err(e) => Err(e),
        },
        Command::Eval { dataset, solution, json, plots, time_offset } => {
            commands::eval(&dataset, &solution, json.as_deref(), plots.as_deref(), time_offset)
        }
        Command::Emulate { dataset, link, speed, gps, baro, garbage, drop, unplug, distort, lead } => {
            emulate::emulate(&emulate::Options {
                dataset,
                link,
                speed,
                gps,
                baro,
                garbage,
                drop,
                unplug,
                distort,
                lead_s: lead,
            })
        }
        Command::Allan { dataset, from, to, out } => allan::allan(&dataset, from, to, &out),
        Command::Export { src, format, out, every } => record::export(&src, &format, out.as_deref(), every),
        Command::Import { format, src, out, imu_axes, topics } => {
            commands::import(&format, &src, &out, imu_axes.as_deref(), &topics)
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("strapnav: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// The shell's convention after a signal: 128 + its number (130 SIGINT, 143 SIGTERM).
fn signal_exit(signal: i32) -> ExitCode {
    ExitCode::from(128 + signal.clamp(1, 127) as u8)
}
