//! Sleeping: the WaitSet event and timer loops, the monotonic clock, termination.

use super::*;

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
        if matches!(r, WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) {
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
        if matches!(r, WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) {
            return Ok(Exit::Terminated);
        }
    }
}

/// True once SIGINT or SIGTERM arrived (iceoryx2's handler, installed by the first WaitSet or
/// by this call). For loops that do not sleep in a WaitSet (a `--fast` driver streaming).
pub fn termination_requested() -> bool {
    iceoryx2_bb_posix::signal::SignalHandler::termination_requested()
}
