//! Sleeping: the WaitSet event and timer loops, the monotonic clock, termination.

use super::*;
use std::sync::atomic::{AtomicI32, AtomicUsize, Ordering};

/// The first SIGINT or SIGTERM this process received (0: none). Sticky, unlike iceoryx2's own
/// flag, which the first look consumes: every later wait of the process sees it too.
static TERMINATION: AtomicI32 = AtomicI32::new(0);
/// iceoryx2's handlers of SIGINT and SIGTERM, called after ours.
static CHAINED: [AtomicUsize; 2] = [AtomicUsize::new(0), AtomicUsize::new(0)];

extern "C" fn on_termination(signal: libc::c_int) {
    // only async-signal-safe work here: atomics, and the handler iceoryx2 installed
    let _ = TERMINATION.compare_exchange(0, signal, Ordering::SeqCst, Ordering::SeqCst);
    let k = usize::from(signal == libc::SIGTERM);
    let previous = CHAINED[k].load(Ordering::SeqCst);
    if previous != libc::SIG_DFL && previous != libc::SIG_IGN {
        // SAFETY: `previous` is the plain (non-SA_SIGINFO) handler iceoryx2 installed for this
        // signal, a valid `extern "C" fn(c_int)` for the life of the process
        let f: extern "C" fn(libc::c_int) = unsafe { core::mem::transmute(previous) };
        f(signal);
    }
}

/// Remember which of SIGINT or SIGTERM ends this process ([`termination_signal`]), keeping
/// iceoryx2's handling (its WaitSets still return on them). Call once, early in `main`.
pub fn watch_termination() {
    static DONE: std::sync::Once = std::sync::Once::new();
    DONE.call_once(|| {
        // iceoryx2 installs its handlers when first asked: let it do so now, then chain ours
        let _ = iceoryx2_bb_posix::signal::SignalHandler::last_signal();
        for (k, signal) in [libc::SIGINT, libc::SIGTERM].into_iter().enumerate() {
            // SAFETY: sigaction(2) with zeroed, then filled, structs we own; the handler only
            // touches atomics and calls the previous handler
            unsafe {
                let mut old: libc::sigaction = core::mem::zeroed();
                if libc::sigaction(signal, core::ptr::null(), &mut old) != 0 || old.sa_flags & libc::SA_SIGINFO != 0 {
                    continue;
                }
                CHAINED[k].store(old.sa_sigaction, Ordering::SeqCst);
                let mut new: libc::sigaction = core::mem::zeroed();
                new.sa_sigaction = on_termination as extern "C" fn(libc::c_int) as usize;
                new.sa_flags = old.sa_flags;
                new.sa_mask = old.sa_mask;
                libc::sigaction(signal, &new, core::ptr::null_mut());
            }
        }
    });
}

/// SIGINT or SIGTERM, once one arrived (see [`watch_termination`]).
pub fn termination_signal() -> Option<i32> {
    match TERMINATION.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// Whether a wait's result ends the loop: a termination request does; an interrupted wait
/// (SIGCONT after a pause, another signal) does not, unless SIGINT/SIGTERM was the signal.
pub(crate) fn terminated(r: WaitSetRunResult) -> bool {
    r == WaitSetRunResult::TerminationRequest || termination_signal().is_some()
}

/// How an [`event_loop`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// The handler said it is done.
    Done,
    /// SIGINT or SIGTERM.
    Terminated,
}

/// What the handler wants next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    Continue,
    Stop,
}

/// Sleep until any listener fires (or `deadline` passes without one, or `tick` elapses), drain
/// every listener, call `handler` once, repeat. Returns on [`Flow::Stop`] or a termination request.
pub fn event_loop(
    listeners: &[&Listener<ipc::Service>],
    deadline: Duration,
    tick: Option<Duration>,
    mut handler: impl FnMut() -> Result<Flow, BusError>,
) -> Result<Exit, BusError> {
    if listeners.is_empty() && tick.is_none() {
        return Err(BusError::Loop("nothing to wait for: no listener and no tick".into()));
    }
    let ws = WaitSetBuilder::new().create::<ipc::Service>().map_err(|e| BusError::Loop(format!("{e:?}")))?;
    let mut guards = Vec::with_capacity(listeners.len());
    for l in listeners {
        guards.push(ws.attach_deadline(*l, deadline).map_err(|e| BusError::Loop(format!("{e:?}")))?);
    }
    let _tick = match tick {
        Some(t) => Some(ws.attach_interval(t).map_err(|e| BusError::Loop(format!("{e:?}")))?),
        None => None,
    };
    // the first call happens at once: inputs may already be queued
    if handler()? == Flow::Stop {
        return Ok(Exit::Done);
    }
    loop {
        let r = ws
            .wait_and_process_once(|_| CallbackProgression::Continue)
            .map_err(|e| BusError::Loop(format!("{e:?}")))?;
        if terminated(r) {
            return Ok(Exit::Terminated);
        }
        // drain every listener (an undrained one wakes the WaitSet again at once; and a
        // notification can be lost, so the deadline path drains too)
        for l in listeners {
            l.try_wait(|_| {}).map_err(|e| BusError::Loop(format!("{e:?}")))?;
        }
        if handler()? == Flow::Stop {
            return Ok(Exit::Done);
        }
    }
}

/// The host's monotonic clock (ns, CLOCK_MONOTONIC): one clock for every process of the host,
/// so a run's epoch and latencies measured across processes compare.
pub fn mono_ns() -> i64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes the timespec we own; CLOCK_MONOTONIC always exists on Linux
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    if rc != 0 {
        return 0;
    }
    ts.tv_sec.saturating_mul(1_000_000_000).saturating_add(ts.tv_nsec)
}

/// This process's peak resident memory so far (MiB; `getrusage`'s maximum RSS).
pub fn peak_rss_mib() -> f64 {
    // SAFETY: getrusage(2) fills the struct we own
    let mut u: libc::rusage = unsafe { core::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) } != 0 {
        return f64::NAN;
    }
    u.ru_maxrss as f64 / 1024.0
}

/// A timer's loop (a paced source with no inputs): call `handler`, sleep as long as it asks
/// (`None`: done), repeat. The sleep is a WaitSet's, so SIGINT/SIGTERM end it at once.
pub fn timer_loop(mut handler: impl FnMut() -> Result<Option<Duration>, BusError>) -> Result<Exit, BusError> {
    let ws = WaitSetBuilder::new().create::<ipc::Service>().map_err(|e| BusError::Loop(format!("{e:?}")))?;
    // a WaitSet needs an attachment; this one only bounds the longest sleep
    let _keepalive = ws.attach_interval(Duration::from_secs(1)).map_err(|e| BusError::Loop(format!("{e:?}")))?;
    loop {
        let Some(sleep) = handler()? else { return Ok(Exit::Done) };
        let r = ws
            .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, sleep)
            .map_err(|e| BusError::Loop(format!("{e:?}")))?;
        if terminated(r) {
            return Ok(Exit::Terminated);
        }
    }
}

/// True once SIGINT or SIGTERM arrived. For loops that do not sleep in a WaitSet (a `--fast`
/// driver streaming).
pub fn termination_requested() -> bool {
    termination_signal().is_some() || iceoryx2_bb_posix::signal::SignalHandler::termination_requested()
}
