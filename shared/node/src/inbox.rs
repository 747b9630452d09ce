//! A process's inbox: every subscriber's messages go into its [`Runner`]'s merge as their own
//! stream, end-of-stream and heartbeat messages become the stream's end and watermark, and each
//! data message is converted to the core's type (conversions at the edge) and stamped with its
//! arrival on the process's monotonic clock (live mode's budget).

use crate::{RunSpec, Runner, Sensor};
use strapnav_bus::{Bus, BusError, Sub};
use strapnav_msgs::{Message, flags};
use strapnav_nav::InputError;

/// Monotonic time since this process first asked (ns): the live mode's latency budget clock.
pub fn clock_ns() -> u64 {
    static START: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    let ns = START.get_or_init(std::time::Instant::now).elapsed().as_nanos();
    u64::try_from(ns).unwrap_or(u64::MAX)
}

/// A subscriber of `sensor`'s stream, when the run has that sensor (None otherwise).
pub fn sensor_subscriber<M: Message>(bus: &Bus, spec: &RunSpec, sensor: Sensor) -> Result<Option<Sub<M>>, BusError> {
    spec.sources.contains_key(&sensor).then(|| bus.subscriber()).transpose()
}

/// The most events of one stream a process holds in its merger. The rest stay in the
/// subscriber's queue, unacknowledged, so in `--fast` the publisher waits: memory is bounded
/// whatever the dataset's length. Far above what one correction delay holds (D × rate).
pub const STREAM_QUEUE_CAP: usize = 4096;

/// How many pops between two refills of the merger from the subscribers (below the cap, so a
/// stream held at the cap never runs dry while its publisher waits).
pub const REFILL_EVERY: usize = STREAM_QUEUE_CAP / 4;

/// Drain one subscriber (if the process has it) into the runner as stream `k`, up to
/// [`STREAM_QUEUE_CAP`] events queued there; returns how many messages it took.
pub fn feed<M: Message, E>(
    sub: Option<&Sub<M>>,
    runner: &mut Runner<E>,
    k: usize,
    wrap: fn(&M) -> E,
) -> Result<usize, BusError> {
    let Some(s) = sub else { return Ok(0) };
    let now = clock_ns();
    let merger = runner.merger_mut();
    let room = STREAM_QUEUE_CAP.saturating_sub(merger.queued(k));
    s.drain_up_to(room, |msg| {
        if msg.is_end() {
            merger.end(k);
        } else if msg.flags() & flags::HEARTBEAT != 0 {
            merger.heartbeat(k, msg.t_ns());
        } else {
            merger.push_at(k, msg.t_ns(), wrap(&msg), now);
        }
    })
}

/// Warn (at the end of a run) about messages a subscriber never received.
pub fn warn_lost<M: Message>(node: &str, sub: Option<&Sub<M>>) {
    if let Some(n) = sub.map(Sub::lost).filter(|n| *n > 0) {
        tracing::warn!("{node}: {n} messages on {} never arrived (the queue overflowed)", M::TOPIC);
    }
}

/// How many refused inputs a process logs one by one (all are counted, and the count is
/// logged at the end).
pub const REFUSALS_LOGGED: u64 = 20;

/// Log an input the stage refused: the first [`REFUSALS_LOGGED`] of the process.
pub fn warn_refused(node: &str, refused_so_far: u64, e: &InputError) {
    if refused_so_far <= REFUSALS_LOGGED {
        tracing::warn!("{node}: input refused: {e}");
    }
    if refused_so_far == REFUSALS_LOGGED {
        tracing::warn!("{node}: further refusals are counted, not logged");
    }
}
