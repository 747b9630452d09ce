//! `cargo strapnav run …` builds only the `strapnav` binary; the alias passes
//! `--build-services`, and then the process binaries a run needs are built here first, in the
//! same profile and target directory, so the first command on a fresh clone just works and an
//! edited service is never run stale.

use anyhow::{Context, Result, bail};
use std::path::Path;
use std::process::Command;

/// `cargo build --workspace --bins` in the profile of the running `strapnav` (its folder's
/// name: `release`, `debug` or a custom profile), verbose when a binary is missing (the first
/// run on a fresh clone takes minutes), quiet otherwise (usually nothing to do).
pub fn build_services(bins: &Path, needed: &[String]) -> Result<()> {
    // set by `cargo run` for the program it runs
    let (Some(cargo), Some(manifest)) = (std::env::var_os("CARGO"), std::env::var_os("CARGO_MANIFEST_PATH")) else {
        bail!("--build-services: not started by cargo (use `cargo strapnav …`, or build with `cargo build --release`)");
    };
    let mut cmd = Command::new(cargo);
    cmd.arg("build").arg("--manifest-path").arg(&manifest).args(["--workspace", "--bins"]);
    match bins.file_name().and_then(|n| n.to_str()) {
        Some("release") => {
            cmd.arg("--release");
        }
        Some("debug") | None => {}
        Some(profile) => {
            cmd.args(["--profile", profile]);
        }
    }
    let missing: Vec<&String> = needed.iter().filter(|b| !bins.join(b.as_str()).is_file()).collect();
    if missing.is_empty() {
        cmd.arg("--quiet");
    } else {
        eprintln!(
            "strapnav: building the run's process binaries ({} missing; the first build takes a few minutes)",
            missing.len()
        );
    }
    let status = cmd.status().context("cannot start cargo to build the process binaries")?;
    if !status.success() {
        bail!("building the process binaries failed ({status})");
    }
    Ok(())
}
