//! The run's processes: spawn one (with its log file and niceness), watch them all and
//! restart per policy, stop them (SIGTERM, then SIGKILL after a grace period) and reap them.

use crate::profile::{Profile, Restart};
use anyhow::{Context, Result};
use core::time::Duration;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Instant;
use strapnav_bus::{Flow, event_loop};

/// A process of the run as the launcher tracks it: its child, restarts, and whether it ended.
pub(crate) struct Running {
    pub(crate) name: String,
    pub(crate) binary: PathBuf,
    pub(crate) nice: i32,
    pub(crate) child: Option<Child>,
    pub(crate) restarts: u32,
    pub(crate) restart_at: Option<Instant>,
    pub(crate) finished: bool,
}

pub(crate) fn send_signal(child: &Child, sig: i32) {
    if let Ok(pid) = i32::try_from(child.id()) {
        // SAFETY: kill(2) on our own child's pid with a valid signal number has no memory effects
        unsafe {
            libc::kill(pid, sig);
        }
    }
}

/// SIGTERM everyone still running, wait up to `grace`, SIGKILL the rest, reap all.
pub(crate) fn stop_all(procs: &mut [Running], grace: Duration) {
    for p in procs.iter() {
        if let Some(c) = &p.child {
            send_signal(c, libc::SIGTERM);
        }
    }
    let start = Instant::now();
    loop {
        let mut alive = 0;
        for p in procs.iter_mut() {
            if let Some(c) = &mut p.child {
                match c.try_wait() {
                    Ok(Some(_)) => p.child = None,
                    _ => alive += 1,
                }
            }
        }
        if alive == 0 {
            return;
        }
        if start.elapsed() > grace {
            for p in procs.iter_mut() {
                if let Some(c) = &mut p.child {
                    tracing::warn!("{} did not stop on SIGTERM: SIGKILL", p.name);
                    let _ = c.kill();
                    let _ = c.wait();
                    p.child = None;
                }
            }
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

pub(crate) fn spawn(binary: &Path, run_file: &Path, name: &str, nice: i32, out: &Path) -> Result<Child> {
    use std::os::unix::process::CommandExt;
    let log = std::fs::File::options()
        .create(true)
        .append(true)
        .open(out.join(format!("{name}.log")))
        .with_context(|| format!("{}: cannot create the log of {name}", out.display()))?;
    let mut cmd = Command::new(binary);
    if nice != 0 {
        // SAFETY: runs in the child between fork and exec and only makes one syscall
        // (setpriority is async-signal-safe); a failure leaves the default priority
        unsafe {
            cmd.pre_exec(move || {
                libc::setpriority(libc::PRIO_PROCESS, 0, nice);
                Ok(())
            });
        }
    }
    cmd.arg("--run")
        .arg(run_file)
        .arg("--name")
        .arg(name)
        .stdin(Stdio::null())
        .stdout(log.try_clone()?)
        .stderr(log)
        .spawn()
        .with_context(|| format!("cannot start {}", binary.display()))
}

/// Start everyone, then watch: restart per policy, stop on a failure beyond it, end when all
/// have exited cleanly or on SIGINT/SIGTERM.
pub(crate) fn supervise(profile: &Profile, procs: &mut [Running], run_file: &Path, out: &Path) -> Result<()> {
    for p in procs.iter_mut() {
        p.child = Some(spawn(&p.binary, run_file, &p.name, p.nice, out)?);
    }
    let policy: BTreeMap<&str, &crate::profile::Process> =
        profile.processes.iter().map(|p| (p.name.as_str(), p)).collect();
    let mut failure: Option<anyhow::Error> = None;
    let exit = event_loop(&[], Duration::from_millis(100), Some(Duration::from_millis(50)), || {
        for p in procs.iter_mut() {
            if let Some(at) = p.restart_at
                && Instant::now() >= at
            {
                p.restart_at = None;
                match spawn(&p.binary, run_file, &p.name, p.nice, out) {
                    Ok(c) => {
                        tracing::warn!("restarted {} (restart {})", p.name, p.restarts);
                        p.child = Some(c);
                    }
                    Err(e) => {
                        failure = Some(e);
                        return Ok(Flow::Stop);
                    }
                }
            }
            let Some(c) = &mut p.child else { continue };
            let Ok(Some(status)) = c.try_wait() else { continue };
            p.child = None;
            if status.success() {
                p.finished = true;
                continue;
            }
            let pol = policy.get(p.name.as_str());
            let can_restart = pol.is_some_and(|q| q.restart == Restart::OnFailure && p.restarts < q.max_restarts);
            if can_restart {
                p.restarts += 1;
                let delay = pol.map(|q| q.restart_delay_s).unwrap_or(0.5);
                tracing::warn!("{} exited ({status}); restarting in {delay} s", p.name);
                p.restart_at = Some(Instant::now() + Duration::from_secs_f64(delay.max(0.0)));
            } else {
                let tail = std::fs::read_to_string(out.join(format!("{}.log", p.name))).unwrap_or_default();
                let last = tail.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("").to_string();
                failure = Some(anyhow::anyhow!("process {} failed ({status}): {last}", p.name));
                return Ok(Flow::Stop);
            }
        }
        Ok(if procs.iter().all(|p| p.finished) { Flow::Stop } else { Flow::Continue })
    })?;
    if let Some(e) = failure {
        return Err(e);
    }
    if exit == strapnav_bus::Exit::Terminated {
        tracing::info!("termination requested: stopping the run");
    }
    Ok(())
}
