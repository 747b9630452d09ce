//! A driver reading a device: samples go out as they arrive, stamped on CLOCK_MONOTONIC (the
//! run's event time), heartbeats while the device is quiet; a device that goes away (unplugged,
//! failing reads, silent) is re-opened with back-off while the stream goes on with heartbeats,
//! so every consumer sees the sensor silent (the GPS's silence is an OUTAGE) and nothing else
//! restarts.

use crate::device::{self, Device};
use crate::driver::{DriverError, wait_for_start};
use crate::lifecycle::{Outlet, handshake, linger};
use crate::run::{RunSpec, Sensor, SourceSpec};
use crate::source::Sample;
use core::time::Duration;
use std::time::Instant;
use strapnav_bus::{Bus, Exit, Pub, mono_ns, termination_requested, timer_loop};
use strapnav_msgs::{Health, Message, flags, health_event};

/// Heartbeats say "nothing before this" this far behind the present: a sample may reach the
/// driver this much after it was taken (an IIO buffer's watermark, a serial line's frame).
const HEARTBEAT_LAG_NS: i64 = 250_000_000;
const BACKOFF_FIRST: Duration = Duration::from_millis(200);
const BACKOFF_MAX: Duration = Duration::from_secs(5);

/// Sleep `d` on a waitset; false: termination was requested.
fn pause(d: Duration) -> Result<bool, DriverError> {
    let mut first = true;
    let exit = timer_loop(|| Ok(if std::mem::take(&mut first) { Some(d) } else { None }))?;
    Ok(exit != Exit::Terminated)
}

pub(crate) fn drive<M: Message>(
    spec: &RunSpec,
    sensor: Sensor,
    name: &str,
    bus: &Bus,
    src: &SourceSpec,
    latency_ns: i64,
    extract: fn(Sample) -> Option<M>,
) -> Result<(), DriverError> {
    let mut publisher: Pub<M> = bus.publisher(spec.expected(M::TOPIC))?;
    // what becomes of the device, for the supervisor, the recorder and anyone watching
    let mut health: Pub<Health> = bus.publisher(0)?;
    let pid = std::process::id();
    if !handshake(&[], &mut [&mut publisher as &mut dyn Outlet], || Ok(()))? {
        return Ok(());
    }
    // the run's clock starts once every driver is connected; a device run's event time is
    // the host's monotonic clock itself
    let Some(start) = wait_for_start(bus)? else {
        publisher.send(M::marker(i64::MIN, 0, flags::END))?;
        return Ok(());
    };
    let speed = start.speed;
    // heartbeats as often in the run's time as a paced driver's
    let heartbeat = Duration::from_secs_f64(spec.timing.heartbeat_s.max(0.01) / speed.max(1e-3));
    let mut dev: Option<Box<dyn Device>> = None;
    // the back-off in the run's time (emulated devices at --speed X retry X times as often)
    let scaled = |d: Duration| d.div_f64(speed.max(1e-3));
    let (first, most) = (scaled(BACKOFF_FIRST), scaled(BACKOFF_MAX));
    let (mut backoff, mut next_try) = (first, Instant::now());
    let mut lost: Option<Instant> = None;
    let (mut attempts, mut count, mut late, mut losses) = (0u64, 0u64, 0u64, 0u64);
    let mut last_t = i64::MIN;
    let mut last_beat = Instant::now();
    let mut samples = Vec::new();
    loop {
        // a device never ends: the run does (SIGINT/SIGTERM from the launcher)
        if termination_requested() {
            break;
        }
        match &mut dev {
            Some(d) => {
                if let Err(e) = d.read(heartbeat, &mut samples) {
                    losses += 1;
                    tracing::warn!(
                        "{name}: {e}: the device is lost; re-opening it every {:.1}–{:.0} s (the {} stream goes on, silent)",
                        BACKOFF_FIRST.as_secs_f64(),
                        BACKOFF_MAX.as_secs_f64(),
                        sensor.name()
                    );
                    if let Some(defects) = d.defects().filter(|x| x.any()) {
                        tracing::info!("{name}: before it went: {defects}");
                    }
                    dev = None;
                    lost = Some(Instant::now());
                    health.send(Health::about(last_t.max(0), health_event::DEVICE_LOST, name, pid))?;
                    backoff = first;
                    next_try = Instant::now() + backoff;
                }
                for s in samples.drain(..) {
                    let Some(m) = extract(s) else { continue };
                    if m.t_ns() <= last_t {
                        late += 1;
                        continue;
                    }
                    publisher.send(m)?;
                    count += 1;
                    last_t = m.t_ns();
                    last_beat = Instant::now();
                }
            }
            None => {
                let now = Instant::now();
                if now >= next_try {
                    attempts += 1;
                    match device::open(sensor, src, latency_ns, speed) {
                        Ok(d) => {
                            match lost.take() {
                                Some(at) => {
                                    tracing::info!(
                                        "{name}: {} is back after {:.1} s",
                                        d.describe(),
                                        at.elapsed().as_secs_f64()
                                    );
                                    health.send(Health::about(last_t.max(0), health_event::DEVICE_BACK, name, pid))?;
                                }
                                None => tracing::info!("{name}: reading {}", d.describe()),
                            }
                            dev = Some(d);
                        }
                        Err(e) => {
                            // the first failure and then every tenth: a missing device is no flood
                            if attempts == 1 || attempts.is_multiple_of(10) {
                                tracing::warn!(
                                    "{name}: {e} (attempt {attempts}; retrying in {:.1} s)",
                                    backoff.as_secs_f64()
                                );
                            }
                            next_try = now + backoff;
                            backoff = (backoff * 2).min(most);
                        }
                    }
                } else if !pause((next_try - now).min(heartbeat))? {
                    break;
                }
            }
        }
        if last_beat.elapsed() >= heartbeat {
            let t = device::event_ns(mono_ns() - HEARTBEAT_LAG_NS, speed) - latency_ns;
            if t > last_t {
                publisher.send(M::marker(t, 0, flags::HEARTBEAT))?;
                last_t = t;
            }
            last_beat = Instant::now();
        }
    }
    publisher.send(M::marker(last_t, 0, flags::END))?;
    let defects = dev.as_ref().and_then(|d| d.defects()).map(|d| format!("; {d}")).unwrap_or_default();
    tracing::info!(
        "{name}: stopped; {count} samples sent{defects}; device lost {losses} times; {late} samples older than the stream's last time dropped"
    );
    linger(&[&publisher], Duration::from_secs(2))?;
    Ok(())
}
