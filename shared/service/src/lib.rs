//! What every strapnav process binary shares: `--run FILE --name NAME`, logging to stderr
//! (`RUST_LOG`, `info` by default: the launcher keeps one log file per process), and a `main` that turns `run`'s error into one line and a failure exit code.

use clap::Parser;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

/// The arguments of every process of a run (the launcher passes them).
#[derive(Debug, Clone, Parser)]
pub struct Args {
    /// The run file written by `strapnav run`.
    #[arg(long)]
    pub run: PathBuf,
    /// This process's name in the launch profile (its node name on the bus).
    #[arg(long)]
    pub name: String,
}

impl Args {
    pub fn spec(&self) -> anyhow::Result<strapnav_node::RunSpec> {
        Ok(strapnav_node::RunSpec::load(&self.run)?)
    }
}

/// Parse the arguments, set up logging, run, report.
pub fn main(what: &str, run: fn(&Args) -> anyhow::Result<()>) -> ExitCode {
    let args = Args::parse();
    strapnav_bus::watch_termination();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .with_target(false)
        .init();
    let result = run(&args);
    // what a long run costs: bounded by design, whatever the dataset's length
    tracing::info!("{}: peak memory {:.1} MiB", args.name, strapnav_bus::peak_rss_mib());
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("strapnav-{what} ({}): error: {e:#}", args.name);
            ExitCode::FAILURE
        }
    }
}
