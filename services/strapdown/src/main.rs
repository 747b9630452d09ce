//! The strapdown process: a thin loop around the core's strapdown stage. In `--fast` replay it
//! takes its inputs in event-time order (watermarks) and integrates IMU sample t only once the
//! filter is done through t − D, so it computes exactly what `strapnav solve` does; live, it
//! takes every input on arrival.

use core::time::Duration;
use strapnav_bus::{Bus, Flow, Pub, Sub, event_loop};
use strapnav_msgs::{self as m, Message, flags};
use strapnav_nav::pipeline::{is_published, solution_for};
use strapnav_nav::strapdown::Strapdown;
use strapnav_nav::strapdown::checkpoint::Checkpoint;
use strapnav_node::convert;
use strapnav_node::inbox::{REFILL_EVERY, clock_ns, feed, sensor_subscriber, warn_lost};
use strapnav_node::lifecycle::{Outlet, handshake, linger};
use strapnav_node::{LiveOrder, Merger, Sensor};

#[derive(Debug, Clone, Copy)]
enum Ev {
    Imu(m::ImuSample),
    Gps(m::GpsFix),
    Baro(m::BaroSample),
    Mag(m::MagSample),
}

/// Live, before the first position: how long an input waits (wall time) for the other
/// streams to reach its time. Nothing is published then, so waiting costs no latency.
const STARTUP_BUDGET_NS: u64 = 2_000_000_000;
/// Live: the strapdown's checkpoint is written this often (ns of event time): a restart bridges
/// the time since (as any IMU gap, up to 2 s).
const CHECKPOINT_EVERY_NS: i64 = 100_000_000;

/// Live: an idle strapdown (no IMU sample) says it is alive this often (wall time).
const IDLE_HEARTBEAT: Duration = Duration::from_millis(100);

pub fn run(args: &strapnav_service::Args) -> anyhow::Result<()> {
    let spec = args.spec()?;
    let bus = Bus::open(&spec.bus_config(), &args.name)?;
    let imu: Option<Sub<m::ImuSample>> = sensor_subscriber(&bus, &spec, Sensor::Imu)?;
    let gps: Option<Sub<m::GpsFix>> = sensor_subscriber(&bus, &spec, Sensor::Gps)?;
    let baro: Option<Sub<m::BaroSample>> = sensor_subscriber(&bus, &spec, Sensor::Baro)?;
    let mag: Option<Sub<m::MagSample>> = sensor_subscriber(&bus, &spec, Sensor::Mag)?;
    let ekf: Sub<m::EkfOutput> = bus.subscriber()?;
    let mut ins_pub: Pub<m::InsState> = bus.publisher(spec.expected(m::topics::INS))?;
    let mut sol_pub: Pub<m::NavSolution> = bus.publisher(spec.expected(m::topics::SOLUTION))?;

    let mut merger: Merger<Ev> = Merger::new(4);
    for (k, s) in Sensor::ALL.iter().enumerate() {
        if !spec.sources.contains_key(s) {
            merger.end(k);
        }
    }
    let mut strapdown = Strapdown::new(&spec.nav, spec.date);
    let delay_ns = spec.nav.correction_delay_ns();
    let decimation = spec.nav.output.decimation;
    let fast = spec.timing.fast;
    // live, a restart goes on navigating from the last checkpoint (no second alignment); a
    // replay is deterministic and is run again instead
    let path = strapnav_node::checkpoint::path(&spec, &args.name);
    if !fast {
        strapnav_node::checkpoint::resume_from(&path, &args.name, |c: &Checkpoint| c.t_ns, |c| strapdown.resume(c));
    }
    let mut checkpoints = strapnav_node::checkpoint::Writer::new(path, &args.name, CHECKPOINT_EVERY_NS);
    let mut trace = strapnav_node::trace::Trace::new(&spec, &args.name);
    let mut ekf_progress = i64::MIN;
    let mut epoch = 0u64;
    let mut refused = 0u64;
    let mut heartbeat_sent = i64::MIN;
    // live: the last state's time, and when this process last said anything (an idle
    // strapdown heartbeats, so the supervisor tells a stalled strapdown from a silent IMU)
    let mut last_state_t: Option<i64> = None;
    let mut last_said = std::time::Instant::now();
    // IMU samples before the first solution (no position yet), and solutions published
    let (mut unpublished, mut published) = (0u64, 0u64);

    let ack_ins = ins_pub.ack_listener();
    let ack_sol = sol_pub.ack_listener();
    let mut inputs = vec![ekf.listener()];
    inputs.extend(imu.as_ref().map(|s| s.listener()));
    inputs.extend(gps.as_ref().map(|s| s.listener()));
    inputs.extend(baro.as_ref().map(|s| s.listener()));
    inputs.extend(mag.as_ref().map(|s| s.listener()));
    let mut listeners = inputs.clone();
    listeners.extend(ack_ins.as_deref());
    listeners.extend(ack_sol.as_deref());

    let drain = |merger: &mut Merger<Ev>, strapdown: &mut Strapdown, ekf_progress: &mut i64| -> anyhow::Result<()> {
        feed(imu.as_ref(), merger, 0, Ev::Imu)?;
        feed(gps.as_ref(), merger, 1, Ev::Gps)?;
        feed(baro.as_ref(), merger, 2, Ev::Baro)?;
        feed(mag.as_ref(), merger, 3, Ev::Mag)?;
        ekf.drain(|o| {
            if o.is_end() {
                *ekf_progress = i64::MAX;
            } else {
                if !o.is_marker() {
                    strapdown.on_ekf(&convert::ekf_from_msg(&o));
                }
                *ekf_progress = (*ekf_progress).max(o.progress_ns);
            }
        })?;
        Ok(())
    };

    let mut outlets: [&mut dyn Outlet; 2] = [&mut ins_pub, &mut sol_pub];
    let connected = handshake(&listeners, &mut outlets, || {
        drain(&mut merger, &mut strapdown, &mut ekf_progress).map_err(|e| strapnav_bus::BusError::Loop(e.to_string()))
    })?;
    if !connected {
        return Ok(());
    }

    let mut failure: Option<anyhow::Error> = None;
    // live, the acknowledgements serve the handshake only: the loop waits on the inputs
    let waits = if fast { &listeners } else { &inputs };
    event_loop(waits, Duration::from_millis(100), None, || {
        if let Err(e) = drain(&mut merger, &mut strapdown, &mut ekf_progress) {
            failure = Some(e);
            return Ok(Flow::Stop);
        }
        let mut sent = false;
        let mut popped = 0usize;
        loop {
            // the merger holds a bounded share of each stream: refill it as it empties
            if popped >= REFILL_EVERY {
                popped = 0;
                if let Err(e) = drain(&mut merger, &mut strapdown, &mut ekf_progress) {
                    failure = Some(e);
                    return Ok(Flow::Stop);
                }
            }
            // fast: in event-time order, IMU t only once the filter is done through t − D
            let next = if fast {
                match merger.peek_time() {
                    Some((t, 0)) if ekf_progress < t.saturating_sub(delay_ns) => {
                        // tell the filter there is no INS state before t: it may then finish
                        // everything up to t − D (and so say)
                        if heartbeat_sent < t - 1 && merger.low_watermark() >= t {
                            ins_pub.send(m::InsState::marker(t - 1, 0, flags::HEARTBEAT))?;
                            heartbeat_sent = t - 1;
                        }
                        None
                    }
                    // flow control: an epoch sends one INS state and at most one solution
                    Some((_, 0)) if !(ins_pub.has_credit(1) && sol_pub.has_credit(1)) => None,
                    Some(_) => merger.pop(),
                    None => None,
                }
            } else if !strapdown.has_position() {
                // before a first position nothing can be published: take the inputs in event
                // time order (a late stream waited for up to STARTUP_BUDGET), so the first IMU
                // samples meet the first fix whatever order the drivers' processes ran in
                merger.pop_live(LiveOrder::Ordered, clock_ns(), STARTUP_BUDGET_NS)
            } else {
                merger.pop_forced()
            };
            let Some((_, _, ev)) = next else { break };
            popped += 1;
            let result = match ev {
                Ev::Imu(s) => match strapdown.on_imu(&convert::imu_from_msg(&s)) {
                    Ok(state) => {
                        epoch += 1;
                        if epoch == 1000
                            && let Some(w) = &strapdown.stats.imu_rate_mismatch
                        {
                            tracing::warn!("{}: {w}", args.name);
                        }
                        // the solution first: it is what consumers wait for
                        let sol = solution_for(&strapdown, &state);
                        match (&sol, published) {
                            (None, 0) => unpublished += 1,
                            (Some(sol), 0) if unpublished > 0 => tracing::warn!(
                                "{}: first solution at t = {:.3} s: the {unpublished} IMU samples before it came \
                                 before any GPS position (nothing to publish without one)",
                                args.name,
                                sol.t_ns as f64 / 1e9
                            ),
                            _ => {}
                        }
                        if is_published(epoch, decimation)
                            && let Some(sol) = sol
                        {
                            published += 1;
                            sol_pub.send_quiet(convert::solution_to_msg(&sol, state.phase))?;
                            if let Some(tr) = &mut trace {
                                tr.sent(sol.t_ns);
                            }
                        }
                        ins_pub.send_quiet(convert::ins_to_msg(&state))?;
                        last_state_t = Some(state.t_ns);
                        sent = true;
                        // live: what a restart resumes from, ten times a second of event time
                        if !fast {
                            checkpoints.offer(state.t_ns, || strapdown.checkpoint());
                        }
                        if epoch.is_multiple_of(16) {
                            sol_pub.notify()?;
                            if let Some(tr) = &mut trace {
                                tr.notified();
                            }
                            ins_pub.notify()?;
                        }
                        Ok(())
                    }
                    Err(e) => Err(e),
                },
                Ev::Gps(f) => strapdown.on_gps(&convert::gps_from_msg(&f)),
                Ev::Baro(b) => strapdown.on_baro(&convert::baro_from_msg(&b)),
                Ev::Mag(x) => strapdown.on_mag(&convert::mag_from_msg(&x)),
            };
            if let Err(e) = result {
                refused += 1;
                if refused <= 20 {
                    tracing::warn!("{}: input refused: {e}", args.name);
                }
            }
        }
        if sent {
            last_said = std::time::Instant::now();
        } else if !fast
            && let Some(t) = last_state_t
            && last_said.elapsed() >= IDLE_HEARTBEAT
        {
            ins_pub.send(m::InsState::marker(t, 0, flags::HEARTBEAT))?;
            last_said = std::time::Instant::now();
        }
        if sent {
            sol_pub.notify()?;
            if let Some(tr) = &mut trace {
                tr.notified();
            }
            ins_pub.notify()?;
        }
        Ok(if merger.finished() { Flow::Stop } else { Flow::Continue })
    })?;
    if let Some(e) = failure {
        return Err(e);
    }
    let last = strapdown.stats.imu_samples;
    ins_pub.send(m::InsState::marker(i64::MAX, 0, flags::END))?;
    sol_pub.send(m::NavSolution::marker(i64::MAX, 0, flags::END))?;
    tracing::info!(
        "{}: {last} IMU samples, {refused} inputs refused, duplicates dropped {:?}, {:?}",
        args.name,
        merger.duplicates(),
        strapdown.stats
    );
    // nothing more to read: let go of the inputs, then wait for our subscribers
    warn_lost(&args.name, imu.as_ref());
    warn_lost(&args.name, gps.as_ref());
    warn_lost(&args.name, baro.as_ref());
    warn_lost(&args.name, mag.as_ref());
    drop(listeners);
    drop((imu, gps, baro, mag, ekf));
    linger(&[&ins_pub, &sol_pub], Duration::from_secs(30))?;
    Ok(())
}

fn main() -> std::process::ExitCode {
    strapnav_service::main("strapdown", run)
}
