//! The strapdown process: a thin loop around the core's strapdown stage. In `--fast` replay it
//! takes its inputs in event-time order (watermarks) and integrates IMU sample t only once the
//! filter is done through t − D, so it computes exactly what `strapnav solve` does; live, it
//! takes every input on arrival.

use core::time::Duration;
use strapnav_bus::{Bus, Flow, Pub, Sub, event_loop};
use strapnav_msgs::{self as m, Message, flags};
use strapnav_nav::runner::stages::{Input, StrapdownStage, strapdown_streams as streams};
use strapnav_nav::strapdown::Strapdown;
use strapnav_nav::strapdown::checkpoint::Checkpoint;
use strapnav_node::convert;
use strapnav_node::inbox::{REFILL_EVERY, clock_ns, feed, sensor_subscriber, warn_lost, warn_refused};
use strapnav_node::lifecycle::{Outlet, handshake, linger};
use strapnav_node::{LiveOrder, Order, Runner, Sensor, Step, Wait};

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

    // fast: IMU sample t only once the filter is done through t − D (the gate)
    let mut runner: Runner<Input> =
        Runner::new(streams::COUNT).refill_every(REFILL_EVERY).gated(streams::IMU, spec.nav.correction_delay_ns());
    for (k, s) in Sensor::ALL.iter().enumerate() {
        if !spec.sources.contains_key(s) {
            runner.merger_mut().end(k);
        }
    }
    let mut stage = StrapdownStage::new(Strapdown::new(&spec.nav, spec.date), spec.nav.output.decimation);
    let fast = spec.timing.fast;
    // live, a restart goes on navigating from the last checkpoint (no second alignment); a
    // replay is deterministic and is run again instead
    let path = strapnav_node::checkpoint::path(&spec, &args.name);
    if !fast {
        strapnav_node::checkpoint::resume_from(
            &path,
            &args.name,
            |c: &Checkpoint| c.t_ns,
            |c| stage.strapdown.resume(c),
        );
    }
    let mut checkpoints = strapnav_node::checkpoint::Writer::new(path, &args.name, CHECKPOINT_EVERY_NS);
    let mut trace = strapnav_node::trace::Trace::new(&spec, &args.name);
    let mut refused = 0u64;
    // live: the last state's time, and when this process last said anything (an idle
    // strapdown heartbeats, so the supervisor tells a stalled strapdown from a silent IMU)
    let mut last_state_t: Option<i64> = None;
    let mut last_said = std::time::Instant::now();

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

    // the sensors into the runner; the filter's outputs straight to the strapdown (applied at
    // their time + D) and its progress to the gate
    let drain = |runner: &mut Runner<Input>, strapdown: &mut Strapdown| -> Result<(), strapnav_bus::BusError> {
        feed(imu.as_ref(), runner, streams::IMU, |x| Input::Imu(convert::imu_from_msg(x)))?;
        feed(gps.as_ref(), runner, streams::GPS, |x| Input::Gps(convert::gps_from_msg(x)))?;
        feed(baro.as_ref(), runner, streams::BARO, |x| Input::Baro(convert::baro_from_msg(x)))?;
        feed(mag.as_ref(), runner, streams::MAG, |x| Input::Mag(convert::mag_from_msg(x)))?;
        ekf.drain(|o| {
            if o.is_end() {
                runner.feedback(i64::MAX);
            } else {
                if !o.is_marker() {
                    strapdown.on_ekf(&convert::ekf_from_msg(&o));
                }
                runner.feedback(o.progress_ns);
            }
        })?;
        Ok(())
    };

    let mut outlets: [&mut dyn Outlet; 2] = [&mut ins_pub, &mut sol_pub];
    let connected = handshake(&listeners, &mut outlets, || drain(&mut runner, &mut stage.strapdown))?;
    if !connected {
        return Ok(());
    }

    let mut epochs = Vec::new();
    // live, the acknowledgements serve the handshake only: the loop waits on the inputs
    let waits = if fast { &listeners } else { &inputs };
    event_loop(waits, Duration::from_millis(100), None, || {
        drain(&mut runner, &mut stage.strapdown)?;
        let mut sent = false;
        loop {
            let order = if fast {
                Order::Replay
            } else if !stage.strapdown.has_position() {
                // before a first position nothing can be published: take the inputs in event
                // time order (a late stream waited for up to STARTUP_BUDGET), so the first IMU
                // samples meet the first fix whatever order the drivers' processes ran in
                Order::Live { order: LiveOrder::Ordered, budget_ns: STARTUP_BUDGET_NS }
            } else {
                Order::Arrival
            };
            // flow control: an epoch sends one INS state and at most one solution
            let credit = |k| k != streams::IMU || (ins_pub.has_credit(1) && sol_pub.has_credit(1));
            match runner.step(&mut stage, order, clock_ns(), credit, &mut epochs) {
                Step::Handled { result: Err(e), .. } => {
                    refused += 1;
                    warn_refused(&args.name, refused, &e);
                }
                Step::Handled { .. } => {}
                // tell the filter there is no INS state before t: it may then finish
                // everything up to t − D (and so say)
                Step::Wait(Wait::Gated { announce: Some(t), .. }) => {
                    ins_pub.send(m::InsState::marker(t, 0, flags::HEARTBEAT))?;
                    break;
                }
                Step::Wait(Wait::Refill) => drain(&mut runner, &mut stage.strapdown)?,
                Step::Wait(_) => break,
            }
            for e in epochs.drain(..) {
                let epoch = stage.epochs();
                if epoch == 1000
                    && let Some(w) = &stage.strapdown.stats.imu_rate_mismatch
                {
                    tracing::warn!("{}: {w}", args.name);
                }
                if let Some(n) = e.first_after {
                    tracing::warn!(
                        "{}: first solution at t = {:.3} s: the {n} IMU samples before it came before any GPS \
                         position (nothing to publish without one)",
                        args.name,
                        e.state.t_ns as f64 / 1e9
                    );
                }
                // the solution first: it is what consumers wait for
                if let Some(sol) = e.solution {
                    sol_pub.send_quiet(convert::solution_to_msg(&sol, e.state.phase))?;
                    if let Some(tr) = &mut trace {
                        tr.sent(sol.t_ns);
                    }
                }
                ins_pub.send_quiet(convert::ins_to_msg(&e.state))?;
                last_state_t = Some(e.state.t_ns);
                sent = true;
                // live: what a restart resumes from, ten times a second of event time
                if !fast {
                    checkpoints.offer(e.state.t_ns, || stage.strapdown.checkpoint());
                }
                if epoch.is_multiple_of(16) {
                    sol_pub.notify()?;
                    if let Some(tr) = &mut trace {
                        tr.notified();
                    }
                    ins_pub.notify()?;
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
        Ok(if runner.finished() { Flow::Stop } else { Flow::Continue })
    })?;
    let last = stage.strapdown.stats.imu_samples;
    ins_pub.send(m::InsState::marker(i64::MAX, 0, flags::END))?;
    sol_pub.send(m::NavSolution::marker(i64::MAX, 0, flags::END))?;
    tracing::info!(
        "{}: {last} IMU samples, {refused} inputs refused, duplicates dropped {:?}, {:?}",
        args.name,
        runner.merger().duplicates(),
        stage.strapdown.stats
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
