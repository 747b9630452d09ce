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

/// Reap whoever has exited; true when nobody is left running.
fn reap(procs: &mut [Running]) -> bool {
    let mut alive = 0;
    for p in procs.iter_mut() {
        if let Some(c) = &mut p.child {
            match c.try_wait() {
                Ok(Some(_)) => p.child = None,
                _ => alive += 1,
            }
        }
    }
    alive == 0
}

/// How often a stopping launcher looks whether its children have exited.
const REAP_EVERY: Duration = Duration::from_millis(20);

/// Stop a run that was interrupted: SIGTERM the drivers (their streams end as a dataset's
/// would: END after the last sample sent), give the other stages up to `drain` to finish what
/// they have and exit by themselves, then [`stop_all`].
pub(crate) fn stop_in_order(procs: &mut [Running], is_driver: impl Fn(&Running) -> bool, drain: Duration) {
    for p in procs.iter_mut().filter(|p| is_driver(p)) {
        p.restart_at = None;
        if let Some(c) = &p.child {
            send_signal(c, libc::SIGTERM);
        }
    }
    let start = Instant::now();
    while !reap(procs) && start.elapsed() < drain {
        std::thread::sleep(REAP_EVERY);
    }
    stop_all(procs, Duration::from_secs(3));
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
        if reap(procs) {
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
        std::thread::sleep(REAP_EVERY);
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
    let launcher = std::process::id();
    // SAFETY: runs in the child between fork and exec and only makes async-signal-safe
    // syscalls (prctl, getppid, kill, setpriority)
    unsafe {
        cmd.pre_exec(move || {
            // the launcher's death (even SIGKILL) ends the run's processes: no orphans
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
            if libc::getppid() as u32 != launcher {
                // the launcher died before prctl took effect
                libc::kill(libc::getpid(), libc::SIGTERM);
            }
            if nice != 0 {
                // a failure leaves the default priority
                libc::setpriority(libc::PRIO_PROCESS, 0, nice);
            }
            Ok(())
        });
    }
    // its own process group: a terminal's Ctrl-C reaches the launcher only, which then stops
    // the run in order (drivers first, so everything recorded up to then is exported)
    cmd.process_group(0);
    let child = cmd
        .arg("--run")
        .arg(run_file)
        .arg("--name")
        .arg(name)
        .stdin(Stdio::null())
        .stdout(log.try_clone()?)
        .stderr(log)
        .spawn()
        .with_context(|| format!("cannot start {}", binary.display()))?;
    // spawn returns after the exec, so the niceness is set (or refused) by now
    if nice < 0 && niceness(child.id()).is_some_and(|n| n != nice) {
        tracing::warn!(
            "process {name}: nice = {nice} is not permitted here (needs CAP_SYS_NICE or RLIMIT_NICE; the systemd unit \
             grants it): it runs at the default priority"
        );
    }
    Ok(child)
}

/// A process's niceness (field 19 of /proc/PID/stat).
fn niceness(pid: u32) -> Option<i32> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    stat.rsplit_once(')')?.1.split_whitespace().nth(16)?.parse().ok()
}

/// What ended a process, in words: the signal that killed it, or its exit code with the error
/// it reported (its log's last error line: the service's own one-line error), if any.
fn why_it_ended(status: std::process::ExitStatus, log: &Path) -> String {
    use std::os::unix::process::ExitStatusExt;
    if let Some(sig) = status.signal() {
        // SAFETY: strsignal returns a pointer to a static, NUL-terminated description (or null)
        let name = unsafe {
            let p = libc::strsignal(sig);
            if p.is_null() { String::new() } else { std::ffi::CStr::from_ptr(p).to_string_lossy().into_owned() }
        };
        return format!("was killed by signal {sig} ({name})");
    }
    let code = status.code().unwrap_or(-1);
    let text = std::fs::read_to_string(log).unwrap_or_default();
    match text.lines().rev().find(|l| l.contains(": error: ") || l.contains(" ERROR ")) {
        Some(l) => format!("failed (exit code {code}): {}", l.trim()),
        None => format!("failed (exit code {code}); its log: {}", log.display()),
    }
}

/// How a supervised run ended (a failure is an error).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Ended {
    /// Every process exited cleanly: the sources ran out.
    Finished,
    /// SIGINT or SIGTERM (the signal number) reached the launcher.
    Interrupted(i32),
}

/// What the launcher does on the run's bus while it supervises.
pub(crate) trait Watch {
    /// Every 50 ms or so.
    fn tick(&mut self) -> Result<()>;
    /// A process failed and will not be restarted (its binary's file name): whether the run
    /// goes on without it (an aiding sensor's driver: its stream is ended on its behalf).
    fn lost(&mut self, binary: &str) -> Result<bool>;
}

/// Start everyone, then watch: restart per policy; past it, go on without an aiding sensor's
/// driver (said), stop on any other failure; end when all have exited cleanly or on
/// SIGINT/SIGTERM.
pub(crate) fn supervise(
    profile: &Profile,
    procs: &mut [Running],
    run_file: &Path,
    out: &Path,
    watch: &mut dyn Watch,
) -> Result<Ended> {
    for p in procs.iter_mut() {
        p.child = Some(spawn(&p.binary, run_file, &p.name, p.nice, out)?);
    }
    let policy: BTreeMap<&str, &crate::profile::Process> =
        profile.processes.iter().map(|p| (p.name.as_str(), p)).collect();
    let mut failure: Option<anyhow::Error> = None;
    let exit = event_loop(&[], Duration::from_millis(100), Some(Duration::from_millis(50)), || {
        if let Err(e) = watch.tick() {
            failure = Some(e);
            return Ok(Flow::Stop);
        }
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
                let why = why_it_ended(status, &out.join(format!("{}.log", p.name)));
                let binary = p.binary.file_name().and_then(|n| n.to_str()).unwrap_or("");
                match watch.lost(binary) {
                    Ok(true) => {
                        // its stream has ended: the stages stop waiting for it
                        tracing::warn!(
                            "process {} {why}, past its restarts: the run goes on without it (its stream is ended on its behalf)",
                            p.name
                        );
                        p.finished = true;
                        continue;
                    }
                    Ok(false) => failure = Some(anyhow::anyhow!("process {} {why}", p.name)),
                    Err(e) => failure = Some(e.context(format!("process {} {why}", p.name))),
                }
                return Ok(Flow::Stop);
            }
        }
        Ok(if procs.iter().all(|p| p.finished) { Flow::Stop } else { Flow::Continue })
    })?;
    if let Some(e) = failure {
        return Err(e);
    }
    if exit == strapnav_bus::Exit::Terminated {
        return Ok(Ended::Interrupted(strapnav_bus::termination_signal().unwrap_or(libc::SIGTERM)));
    }
    Ok(Ended::Finished)
}
