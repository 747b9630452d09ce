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

/// Every process binary a launch profile may name (`services/`).
pub const SERVICES: [&str; 8] = [
    "strapnav-imu",
    "strapnav-gps",
    "strapnav-baro",
    "strapnav-mag",
    "strapnav-strapdown",
    "strapnav-ekf",
    "strapnav-supervisor",
    "strapnav-recorder",
];

/// `strapnav install DIR`: `strapnav` and every process binary into `DIR` (the launcher finds
/// them next to itself), built first under `cargo strapnav`; the launch profiles into
/// `DIR/../share/strapnav/`.
pub fn install(dir: &Path, build: bool) -> Result<()> {
    let exe = std::env::current_exe().context("cannot find the strapnav executable")?;
    let bins = exe.parent().map(Path::to_path_buf).unwrap_or_default();
    if build {
        let needed: Vec<String> = SERVICES.iter().map(|s| s.to_string()).collect();
        build_services(&bins, &needed)?;
    }
    let missing: Vec<&str> = SERVICES.iter().copied().filter(|b| !bins.join(b).is_file()).collect();
    if !missing.is_empty() {
        bail!(
            "{}: {} not built next to strapnav: install with `cargo strapnav install {}`",
            bins.display(),
            missing.join(", "),
            dir.display()
        );
    }
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    for name in std::iter::once("strapnav").chain(SERVICES) {
        let (from, to) = (bins.join(name), dir.join(name));
        // a running binary cannot be overwritten in place (ETXTBSY): write beside, then rename
        let tmp = dir.join(format!(".{name}.new"));
        std::fs::copy(&from, &tmp).with_context(|| format!("cannot copy {} to {}", from.display(), tmp.display()))?;
        std::fs::rename(&tmp, &to).with_context(|| format!("cannot install {}", to.display()))?;
    }
    println!("installed strapnav and its {} process binaries in {}", SERVICES.len(), dir.display());
    // the shipped profiles, when run from the repository
    let profiles = Path::new("launch");
    if profiles.is_dir() {
        let share = dir.parent().unwrap_or(dir).join("share/strapnav");
        std::fs::create_dir_all(&share).with_context(|| format!("{}: cannot create", share.display()))?;
        let mut n = 0;
        for e in std::fs::read_dir(profiles)?.flatten() {
            let p = e.path();
            if p.extension().is_some_and(|x| x == "toml") {
                std::fs::copy(&p, share.join(e.file_name()))?;
                n += 1;
            }
        }
        println!("and the {n} launch profiles in {}", share.display());
    }
    Ok(())
}
