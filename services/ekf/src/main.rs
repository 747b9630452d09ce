//! The filter process: a thin loop around the core's EKF stage. It takes the strapdown's states
//! and the aiding sensors in event-time order (`--fast`) or on arrival (live), and publishes
//! every output with its progress ("done through t"), which paces the strapdown.

use core::time::Duration;
use strapnav_bus::{Bus, Flow, Pub, Sub, event_loop};
use strapnav_msgs::{self as m, Message, flags};
use strapnav_nav::ekf::Ekf;
use strapnav_nav::ekf::checkpoint::Checkpoint;
use strapnav_nav::runner::stages::{FilterInput, filter_streams as streams};
use strapnav_node::checkpoint::Writer;
use strapnav_node::convert;
use strapnav_node::inbox::{REFILL_EVERY, clock_ns, feed, sensor_subscriber, warn_lost, warn_refused};
use strapnav_node::lifecycle::{Outlet, handshake, linger};
use strapnav_node::{LiveOrder, Order, Runner, Sensor, Step, Wait};

/// Live: the filter's checkpoint is written this often (ns of event time).
const CHECKPOINT_EVERY_NS: i64 = 1_000_000_000;

/// Replay flow control: the room one input needs on the output topic (a GPS fix gives the
/// output and, rarely, a re-anchoring's).
const OUTPUTS_PER_INPUT: u64 = 8;

pub fn run(args: &strapnav_service::Args) -> anyhow::Result<()> {
    let spec = args.spec()?;
    let bus = Bus::open(&spec.bus_config(), &args.name)?;
    let ins: Option<Sub<m::InsState>> = Some(bus.subscriber()?);
    let gps: Option<Sub<m::GpsFix>> = sensor_subscriber(&bus, &spec, Sensor::Gps)?;
    let baro: Option<Sub<m::BaroSample>> = sensor_subscriber(&bus, &spec, Sensor::Baro)?;
    let mag: Option<Sub<m::MagSample>> = sensor_subscriber(&bus, &spec, Sensor::Mag)?;
    let mut out: Pub<m::EkfOutput> = bus.publisher(spec.expected(m::topics::EKF))?;

    let mut runner: Runner<FilterInput> = Runner::new(streams::COUNT).refill_every(REFILL_EVERY);
    for (k, s) in [(streams::GPS, Sensor::Gps), (streams::BARO, Sensor::Baro), (streams::MAG, Sensor::Mag)] {
        if !spec.sources.contains_key(&s) {
            runner.merger_mut().end(k);
        }
    }
    let mut ekf = Ekf::new(&spec.nav, spec.date);
    let fast = spec.timing.fast;
    // live, a restart goes on from the last checkpoint (the strapdown never stopped)
    let mut checkpoints =
        Writer::open(&spec, &args.name, CHECKPOINT_EVERY_NS, |c: &Checkpoint| c.t_ns, |c| ekf.resume(c));
    // live: event-time order as in replay, a silent source costing at most the budget; but a
    // measurement waits for the strapdown's state of its time however long (a stalled
    // strapdown must not have fixes fused against a state from before them)
    let order = if fast {
        Order::Replay
    } else {
        Order::Live { order: LiveOrder::OrderedBehind(streams::INS), budget_ns: spec.timing.watermark_budget_ns() }
    };
    let ack = out.ack_listener();
    let mut inputs = Vec::new();
    inputs.extend(ins.as_ref().map(|s| s.listener()));
    inputs.extend(gps.as_ref().map(|s| s.listener()));
    inputs.extend(baro.as_ref().map(|s| s.listener()));
    inputs.extend(mag.as_ref().map(|s| s.listener()));
    let mut listeners: Vec<_> = ack.as_deref().into_iter().collect();
    listeners.extend(&inputs);
    let drain = |runner: &mut Runner<FilterInput>| -> Result<(), strapnav_bus::BusError> {
        feed(ins.as_ref(), runner, streams::INS, |x| FilterInput::Ins(convert::ins_from_msg(x)))?;
        feed(gps.as_ref(), runner, streams::GPS, |x| FilterInput::Gps(convert::gps_from_msg(x)))?;
        feed(baro.as_ref(), runner, streams::BARO, |x| FilterInput::Baro(convert::baro_from_msg(x)))?;
        feed(mag.as_ref(), runner, streams::MAG, |x| FilterInput::Mag(convert::mag_from_msg(x)))?;
        Ok(())
    };
    let mut outlets: [&mut dyn Outlet; 1] = [&mut out];
    if !handshake(&listeners, &mut outlets, || drain(&mut runner))? {
        return Ok(());
    }

    let mut progress_sent = i64::MIN;
    let mut refused = 0u64;
    let mut outputs = 0u64;
    let mut batch = Vec::new();
    // live, the acknowledgements serve the handshake only: the loop waits on the inputs
    let waits = if fast { &listeners } else { &inputs };
    event_loop(waits, Duration::from_millis(100), None, || {
        drain(&mut runner)?;
        loop {
            match runner.step(&mut ekf, order, clock_ns(), |_| out.has_credit(OUTPUTS_PER_INPUT), &mut batch) {
                Step::Handled { t_ns, result, .. } => {
                    if let Err(e) = result {
                        refused += 1;
                        warn_refused(&args.name, refused, &e);
                    }
                    // everything before t is done; this input's outputs are tagged t
                    let emitted = !batch.is_empty();
                    for o in batch.drain(..) {
                        out.send_quiet(convert::ekf_to_msg(&o, t_ns - 1))?;
                        outputs += 1;
                    }
                    // live: what a restart resumes from, once a second of event time, right
                    // after an output (the estimate handed over)
                    if emitted {
                        checkpoints.offer(t_ns, || ekf.checkpoint());
                    }
                }
                Step::Wait(Wait::Refill) => drain(&mut runner)?,
                Step::Wait(_) => break,
            }
        }
        // live, the heartbeat that follows every wake-up with work done is the filter's
        // liveness (the supervisor watches it)
        let progress = runner.progress(order);
        if progress > progress_sent {
            out.send_quiet(m::EkfOutput {
                progress_ns: progress,
                ..m::EkfOutput::marker(progress.min(i64::MAX - 1), 0, flags::HEARTBEAT)
            })?;
            progress_sent = progress;
        }
        out.notify()?;
        Ok(if runner.finished() { Flow::Stop } else { Flow::Continue })
    })?;
    out.send(m::EkfOutput { progress_ns: i64::MAX, ..m::EkfOutput::marker(i64::MAX, 0, flags::END) })?;
    tracing::info!(
        "{}: {outputs} outputs, {refused} inputs refused, duplicates dropped {:?}, stats {:?}",
        args.name,
        runner.merger().duplicates(),
        ekf.stats
    );
    warn_lost(&args.name, ins.as_ref());
    warn_lost(&args.name, gps.as_ref());
    warn_lost(&args.name, baro.as_ref());
    warn_lost(&args.name, mag.as_ref());
    drop(listeners);
    drop((ins, gps, baro, mag));
    linger(&[&out], Duration::from_secs(30))?;
    Ok(())
}

fn main() -> std::process::ExitCode {
    strapnav_service::main("ekf", run)
}
