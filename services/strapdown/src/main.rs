//! The strapdown process: a thin loop around the core's strapdown stage. In `--fast` replay it
//! takes its inputs in event-time order (watermarks) and integrates IMU sample t only once the
//! filter is done through t − D, so it computes exactly what `strapnav solve` does; live, it
//! takes every input on arrival.

mod outputs;

use core::time::Duration;
use outputs::Outputs;
use strapnav_bus::{Bus, Flow, Sub, event_loop};
use strapnav_msgs::{self as m, Message};
use strapnav_nav::runner::stages::{Epoch, Input, StrapdownStage, strapdown_streams as streams};
use strapnav_nav::strapdown::Strapdown;
use strapnav_nav::strapdown::checkpoint::Checkpoint;
use strapnav_node::checkpoint::Writer;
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

/// What the first epochs have to say: an IMU rate unlike the configured one (after 1 000
/// samples), and the first solution's time when IMU samples came before any position.
fn warn_epoch(name: &str, stage: &StrapdownStage, e: &Epoch) {
    if stage.epochs() == 1000
        && !e.bridged
        && let Some(w) = &stage.strapdown.stats.imu_rate_mismatch
    {
        tracing::warn!("{name}: {w}");
    }
    if let Some(n) = e.first_after {
        tracing::warn!(
            "{name}: first solution at t = {:.3} s: the {n} IMU samples before it came before any GPS position \
             (nothing to publish without one)",
            e.state.t_ns as f64 / 1e9
        );
    }
}

pub fn run(args: &strapnav_service::Args) -> anyhow::Result<()> {
    let spec = args.spec()?;
    let bus = Bus::open(&spec.bus_config(), &args.name)?;
    let imu: Option<Sub<m::ImuSample>> = sensor_subscriber(&bus, &spec, Sensor::Imu)?;
    let gps: Option<Sub<m::GpsFix>> = sensor_subscriber(&bus, &spec, Sensor::Gps)?;
    let baro: Option<Sub<m::BaroSample>> = sensor_subscriber(&bus, &spec, Sensor::Baro)?;
    let mag: Option<Sub<m::MagSample>> = sensor_subscriber(&bus, &spec, Sensor::Mag)?;
    let ekf: Sub<m::EkfOutput> = bus.subscriber()?;
    let mut out = Outputs::new(
        bus.publisher(spec.expected(m::topics::INS))?,
        bus.publisher(spec.expected(m::topics::SOLUTION))?,
        strapnav_node::trace::Trace::new(&spec, &args.name),
    );

    // fast: IMU sample t only once the filter is done through t − D (the gate)
    let mut runner: Runner<Input> = Runner::new(streams::COUNT)
        .refill_every(REFILL_EVERY)
        .gated(&[streams::IMU, streams::GPS, streams::BARO, streams::MAG], spec.nav.correction_delay_ns());
    for (k, s) in Sensor::ALL.iter().enumerate() {
        if !spec.sources.contains_key(s) {
            runner.merger_mut().end(k);
        }
    }
    let mut stage = StrapdownStage::new(Strapdown::new(&spec.nav, spec.date), spec.nav.output.decimation);
    if !spec.timing.fast {
        stage = stage.taking_inputs_as_they_arrive();
    }
    let fast = spec.timing.fast;
    // live, a restart goes on navigating from the last checkpoint (no second alignment)
    let mut checkpoints =
        Writer::open(&spec, &args.name, CHECKPOINT_EVERY_NS, |c: &Checkpoint| c.t_ns, |c| stage.strapdown.resume(c));
    let mut refused = 0u64;

    let ack_ins = out.ins.ack_listener();
    let ack_sol = out.sol.ack_listener();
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

    let mut outlets: [&mut dyn Outlet; 2] = [&mut out.ins, &mut out.sol];
    let connected = handshake(&listeners, &mut outlets, || drain(&mut runner, &mut stage.strapdown))?;
    if !connected {
        return Ok(());
    }

    let mut epochs = Vec::new();
    // live, the acknowledgements serve the handshake only: the loop waits on the inputs
    let waits = if fast { &listeners } else { &inputs };
    event_loop(waits, Duration::from_millis(100), None, || {
        drain(&mut runner, &mut stage.strapdown)?;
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
            // every stream's input may give an epoch (the IMU's always, the others' in a gap)
            let credit = |_| out.have_room();
            match runner.step(&mut stage, order, clock_ns(), credit, &mut epochs) {
                Step::Handled { result: Err(e), .. } => {
                    refused += 1;
                    warn_refused(&args.name, refused, &e);
                }
                Step::Handled { .. } => {}
                // tell the filter there is no INS state before t: it may then finish
                // everything up to t − D (and so say)
                Step::Wait(Wait::Gated { announce: Some(t), .. }) => {
                    out.no_state_through(t)?;
                    break;
                }
                Step::Wait(Wait::Refill) => drain(&mut runner, &mut stage.strapdown)?,
                Step::Wait(_) => break,
            }
            for e in epochs.drain(..) {
                warn_epoch(&args.name, &stage, &e);
                out.epoch(&e)?;
                // live: what a restart resumes from, ten times a second of event time
                checkpoints.offer(e.state.t_ns, || stage.strapdown.checkpoint());
            }
        }
        out.end_of_wakeup(!fast)?;
        Ok(if runner.finished() { Flow::Stop } else { Flow::Continue })
    })?;
    let last = stage.strapdown.stats.imu_samples;
    out.end()?;
    if let Some(w) = stage.strapdown.stats.repeated_note() {
        tracing::warn!("{}: {w}", args.name);
    }
    tracing::info!(
        "{}: {last} IMU samples, {refused} inputs refused, duplicates dropped {:?}, {:?}",
        args.name,
        runner.merger().duplicates(),
        stage.strapdown.stats()
    );
    // nothing more to read: let go of the inputs, then wait for our subscribers
    warn_lost(&args.name, imu.as_ref());
    warn_lost(&args.name, gps.as_ref());
    warn_lost(&args.name, baro.as_ref());
    warn_lost(&args.name, mag.as_ref());
    drop(listeners);
    drop((imu, gps, baro, mag, ekf));
    linger(&[&out.ins, &out.sol], Duration::from_secs(30))?;
    Ok(())
}

fn main() -> std::process::ExitCode {
    strapnav_service::main("strapdown", run)
}
