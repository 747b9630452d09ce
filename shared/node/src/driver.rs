//! A sensor driver: a [`Source`](crate::source::Source) feeding a publisher. `--fast`: as fast
//! as the subscribers take it (lossless back-pressure), notifying every few samples; paced:
//! each sample at its time × speed, with heartbeats while there is nothing to say. A restarted
//! driver resumes after the last sample it checkpointed; consumers drop what they already had.

use crate::lifecycle::{Outlet, handshake, linger};
use crate::run::{RunSpec, Sensor};
use crate::source::{self, Sample, SourceError};
use core::time::Duration;
use std::path::{Path, PathBuf};
use strapnav_bus::{Bus, BusError, Flow, Pub, Sub, event_loop, mono_ns, termination_requested, timer_loop};
use strapnav_msgs::{BaroSample, GpsFix, ImuSample, MagSample, Message, RunStart, flags};

#[derive(Debug, thiserror::Error)]
pub enum DriverError {
    #[error(transparent)]
    Bus(#[from] BusError),
    #[error(transparent)]
    Source(#[from] SourceError),
    #[error("no source configured for the {0} stream")]
    NoSource(&'static str),
}

/// Notify the subscribers every this many samples in `--fast` replay.
const NOTIFY_EVERY: u64 = 16;
/// Checkpoint the last published time every this many samples.
const CHECKPOINT_EVERY: u64 = 1000;

/// The file where a driver notes how far it got (for a restart).
pub fn checkpoint_path(spec: &RunSpec, name: &str) -> PathBuf {
    crate::checkpoint::path(spec, name)
}

fn read_checkpoint(path: &Path) -> Option<i64> {
    std::fs::read_to_string(path).ok()?.trim().parse().ok()
}

fn write_checkpoint(path: &Path, t_ns: i64) {
    let tmp = crate::checkpoint::temporary(path);
    if std::fs::write(&tmp, t_ns.to_string()).is_ok() {
        let _ = std::fs::rename(&tmp, path);
    }
}

/// A live run's start: sleep until the launcher publishes the run's clock (at once for a
/// restarted driver: the topic keeps it). `None`: terminated first.
pub(crate) fn wait_for_start(bus: &Bus) -> Result<Option<RunStart>, BusError> {
    let sub: Sub<RunStart> = bus.subscriber()?;
    let mut start = None;
    event_loop(&[sub.listener()], Duration::from_millis(100), None, || {
        sub.drain(|m| {
            if !m.is_marker() && !m.is_end() && start.is_none() {
                start = Some(m);
            }
        })?;
        Ok(if start.is_some() { Flow::Stop } else { Flow::Continue })
    })?;
    Ok(start)
}

/// Run the driver of `sensor` as node `name`.
pub fn run(spec: &RunSpec, sensor: Sensor, name: &str) -> Result<(), DriverError> {
    let src = spec.sources.get(&sensor).ok_or(DriverError::NoSource(sensor.name()))?;
    let k = Sensor::ALL.iter().position(|s| *s == sensor).unwrap_or(0);
    let latency_ns = spec.nav.latencies_ns()[k];
    if src.is_device() {
        let bus = Bus::open(&spec.bus_config(), name)?;
        return match sensor {
            Sensor::Imu => crate::device_driver::drive::<ImuSample>(spec, sensor, name, &bus, src, latency_ns, |s| {
                if let Sample::Imu(m) = s { Some(m) } else { None }
            }),
            Sensor::Gps => crate::device_driver::drive::<GpsFix>(spec, sensor, name, &bus, src, latency_ns, |s| {
                if let Sample::Gps(m) = s { Some(m) } else { None }
            }),
            Sensor::Baro => crate::device_driver::drive::<BaroSample>(spec, sensor, name, &bus, src, latency_ns, |s| {
                if let Sample::Baro(m) = s { Some(m) } else { None }
            }),
            Sensor::Mag => crate::device_driver::drive::<MagSample>(spec, sensor, name, &bus, src, latency_ns, |s| {
                if let Sample::Mag(m) = s { Some(m) } else { None }
            }),
        };
    }
    let source = source::open(sensor, src, latency_ns)?;
    let bus = Bus::open(&spec.bus_config(), name)?;
    match sensor {
        Sensor::Imu => {
            drive::<ImuSample>(
                spec,
                sensor,
                name,
                &bus,
                source,
                |s| if let Sample::Imu(m) = s { Some(m) } else { None },
            )
        }
        Sensor::Gps => {
            drive::<GpsFix>(spec, sensor, name, &bus, source, |s| if let Sample::Gps(m) = s { Some(m) } else { None })
        }
        Sensor::Baro => {
            drive::<BaroSample>(
                spec,
                sensor,
                name,
                &bus,
                source,
                |s| if let Sample::Baro(m) = s { Some(m) } else { None },
            )
        }
        Sensor::Mag => {
            drive::<MagSample>(
                spec,
                sensor,
                name,
                &bus,
                source,
                |s| if let Sample::Mag(m) = s { Some(m) } else { None },
            )
        }
    }
}

fn drive<M: Message>(
    spec: &RunSpec,
    sensor: Sensor,
    name: &str,
    bus: &Bus,
    mut source: Box<dyn source::Source>,
    extract: fn(Sample) -> Option<M>,
) -> Result<(), DriverError> {
    let mut publisher: Pub<M> = bus.publisher(spec.expected(M::TOPIC))?;
    if !handshake(&[], &mut [&mut publisher as &mut dyn Outlet], || Ok(()))? {
        return Ok(());
    }
    let checkpoint = checkpoint_path(spec, name);
    let resume_after = read_checkpoint(&checkpoint);
    if let Some(t) = resume_after {
        tracing::info!("{name}: resuming after t = {:.3} s", t as f64 / 1e9);
    }
    let faults = spec.faults.get(&sensor).cloned().unwrap_or_default();
    let mut withheld = 0u64;
    let mut next = || -> Result<Option<M>, DriverError> {
        while let Some(s) = source.next_sample()? {
            if let Some(m) = extract(s) {
                if faults.withholds(m.t_ns()) {
                    withheld += 1;
                    continue;
                }
                if resume_after.is_none_or(|r| m.t_ns() > r) {
                    return Ok(Some(m));
                }
            }
        }
        Ok(None)
    };
    let mut count = 0u64;
    let mut last_t = i64::MIN;
    let mut trace = crate::trace::Trace::new(spec, name).filter(|_| sensor == Sensor::Imu);
    // SIGINT/SIGTERM ends the stream as its source's end would: END after the last sample
    // sent, so every stage downstream finishes what it has and the run ends cleanly
    let mut terminated = false;
    if spec.timing.fast {
        while let Some(m) = next()? {
            if !publisher.has_credit(1) {
                publisher.notify()?;
                if !publisher.wait_for_credit()? {
                    terminated = true;
                    break;
                }
            }
            if let Some(tr) = &mut trace {
                tr.stamp(m.t_ns());
            }
            publisher.send_quiet(m)?;
            count += 1;
            last_t = m.t_ns();
            if count.is_multiple_of(NOTIFY_EVERY) {
                publisher.notify()?;
                if termination_requested() {
                    terminated = true;
                    break;
                }
            }
            if count.is_multiple_of(CHECKPOINT_EVERY) {
                write_checkpoint(&checkpoint, last_t);
            }
        }
    } else {
        // paced: sample t goes out when the run's clock reaches it; between samples the driver
        // sleeps until the next one is due, or the next heartbeat. A restarted driver skips
        // what fell due while it was down (a live sensor delivers the present, not a backlog).
        // The clock starts once every driver is connected (the launcher says when).
        let Some(start) = wait_for_start(bus)? else {
            publisher.send(M::marker(last_t, 0, flags::END))?;
            return Ok(());
        };
        let mut timing = spec.timing.clone();
        timing.epoch_mono_ns = start.epoch_mono_ns;
        timing.origin_ns = start.t_ns;
        timing.speed = start.speed;
        let heartbeat_ns = ((timing.heartbeat_s * 1e9) as i64).max(1);
        let stale_after_ns = timing.event_ns(timing.epoch_mono_ns + 500_000_000) - timing.origin_ns;
        let mut pending = next()?;
        let mut last_sent_event = i64::MIN;
        let mut failed = None;
        let mut skipped = 0u64;
        let exit = timer_loop(|| {
            // what precedes the run's origin (the IMU's first sample) goes at once: before
            // that first sample, whatever the speed, so the strapdown has a position for it
            let now = timing.event_ns(mono_ns()).max(timing.origin_ns - 1);
            while let Some(m) = pending.filter(|m| m.t_ns() <= now) {
                if resume_after.is_some() && now - m.t_ns() > stale_after_ns {
                    skipped += 1;
                } else {
                    if let Some(tr) = &mut trace {
                        tr.stamp(m.t_ns());
                    }
                    publisher.send(m)?;
                    count += 1;
                    last_t = m.t_ns();
                    last_sent_event = now;
                    if count.is_multiple_of(CHECKPOINT_EVERY) {
                        write_checkpoint(&checkpoint, last_t);
                    }
                }
                pending = match next() {
                    Ok(p) => p,
                    Err(e) => {
                        failed = Some(e);
                        return Ok(None);
                    }
                };
            }
            let Some(due) = pending.map(|m| m.t_ns()) else { return Ok(None) };
            if now.saturating_sub(last_sent_event) >= heartbeat_ns && now > last_t {
                publisher.send(M::marker(now, 0, flags::HEARTBEAT))?;
                last_sent_event = now;
                // a slow sensor is checkpointed at its heartbeats too
                if last_t > i64::MIN {
                    write_checkpoint(&checkpoint, last_t);
                }
            }
            let wake = due.min(last_sent_event.saturating_add(heartbeat_ns));
            // (a little past the due time, so rounding cannot wake it early)
            let sleep_ns = timing.due_mono_ns(wake) - mono_ns() + 20_000;
            Ok(Some(Duration::from_nanos(sleep_ns.max(0) as u64)))
        })?;
        if skipped > 0 {
            tracing::warn!("{name}: {skipped} samples skipped: they fell due while the driver was down");
        }
        if let Some(e) = failed {
            return Err(e);
        }
        terminated = exit == strapnav_bus::Exit::Terminated;
    }
    publisher.send(M::marker(last_t, 0, flags::END))?;
    if terminated {
        // not the source's end: a restart of this run's driver would go on from the checkpoint
        tracing::info!(
            "{name}: stopped by a termination request after {count} samples (t = {:.3} s)",
            last_t as f64 / 1e9
        );
        if last_t > i64::MIN {
            write_checkpoint(&checkpoint, last_t);
        }
        return Ok(());
    }
    write_checkpoint(&checkpoint, i64::MAX);
    if withheld > 0 {
        tracing::info!("{name}: {count} samples sent, {withheld} withheld by blackout windows {:?}", faults.blackout_s);
    } else {
        tracing::info!("{name}: {count} samples sent");
    }
    linger(&[&publisher], Duration::from_secs(30))?;
    Ok(())
}
