//! The filter process: a thin loop around the core's EKF stage. It takes the strapdown's states
//! and the aiding sensors in event-time order (`--fast`) or on arrival (live), and publishes
//! every output with its progress ("done through t"), which paces the strapdown.

use core::time::Duration;
use strapnav_bus::{Bus, Flow, Pub, Sub, event_loop};
use strapnav_msgs::{self as m, Message, flags};
use strapnav_nav::ekf::Ekf;
use strapnav_nav::ekf::checkpoint::Checkpoint;

/// Live: the filter's checkpoint is written this often (ns of event time).
const CHECKPOINT_EVERY_NS: i64 = 1_000_000_000;
use strapnav_node::convert;
use strapnav_node::inbox::{REFILL_EVERY, clock_ns, feed, sensor_subscriber, warn_lost};
use strapnav_node::lifecycle::{Outlet, handshake, linger};
use strapnav_node::{LiveOrder, Merger, Sensor};

#[derive(Debug, Clone, Copy)]
enum Ev {
    Ins(m::InsState),
    Gps(m::GpsFix),
    Baro(m::BaroSample),
    Mag(m::MagSample),
}

pub fn run(args: &strapnav_service::Args) -> anyhow::Result<()> {
    let spec = args.spec()?;
    let bus = Bus::open(&spec.bus_config(), &args.name)?;
    let ins: Option<Sub<m::InsState>> = Some(bus.subscriber()?);
    let gps: Option<Sub<m::GpsFix>> = sensor_subscriber(&bus, &spec, Sensor::Gps)?;
    let baro: Option<Sub<m::BaroSample>> = sensor_subscriber(&bus, &spec, Sensor::Baro)?;
    let mag: Option<Sub<m::MagSample>> = sensor_subscriber(&bus, &spec, Sensor::Mag)?;
    let mut out: Pub<m::EkfOutput> = bus.publisher(spec.expected(m::topics::EKF))?;

    let mut merger: Merger<Ev> = Merger::new(4);
    for (k, s) in [Sensor::Gps, Sensor::Baro, Sensor::Mag].iter().enumerate() {
        if !spec.sources.contains_key(s) {
            merger.end(k + 1);
        }
    }
    let mut ekf = Ekf::new(&spec.nav, spec.date);
    let fast = spec.timing.fast;
    // live, a restart goes on from the last checkpoint (the strapdown never stopped); a
    // replay is deterministic and is run again instead
    let path = strapnav_node::checkpoint::path(&spec, &args.name);
    if !fast {
        strapnav_node::checkpoint::resume_from(&path, &args.name, |c: &Checkpoint| c.t_ns, |c| ekf.resume(c));
    }
    let mut checkpoints = strapnav_node::checkpoint::Writer::new(path, &args.name, CHECKPOINT_EVERY_NS);
    let budget_ns = (spec.timing.watermark_budget_ms * 1e6) as u64;
    let ack = out.ack_listener();
    let mut inputs = Vec::new();
    inputs.extend(ins.as_ref().map(|s| s.listener()));
    inputs.extend(gps.as_ref().map(|s| s.listener()));
    inputs.extend(baro.as_ref().map(|s| s.listener()));
    inputs.extend(mag.as_ref().map(|s| s.listener()));
    let mut listeners: Vec<_> = ack.as_deref().into_iter().collect();
    listeners.extend(&inputs);
    let drain = |merger: &mut Merger<Ev>| -> Result<(), strapnav_bus::BusError> {
        feed(ins.as_ref(), merger, 0, Ev::Ins)?;
        feed(gps.as_ref(), merger, 1, Ev::Gps)?;
        feed(baro.as_ref(), merger, 2, Ev::Baro)?;
        feed(mag.as_ref(), merger, 3, Ev::Mag)?;
        Ok(())
    };
    let mut outlets: [&mut dyn Outlet; 1] = [&mut out];
    if !handshake(&listeners, &mut outlets, || drain(&mut merger))? {
        return Ok(());
    }

    let mut progress_sent = i64::MIN;
    // live: the last event handled (the progress the heartbeats report)
    let mut done_through = i64::MIN;
    let mut refused = 0u64;
    let mut outputs = 0u64;
    // live, the acknowledgements serve the handshake only: the loop waits on the inputs
    let waits = if fast { &listeners } else { &inputs };
    event_loop(waits, Duration::from_millis(100), None, || {
        drain(&mut merger)?;
        let mut popped = 0usize;
        loop {
            // the merger holds a bounded share of each stream: refill it as it empties
            if popped >= REFILL_EVERY {
                popped = 0;
                drain(&mut merger)?;
            }
            // flow control: one event gives at most a few outputs
            if fast && !out.has_credit(8) {
                break;
            }
            // live: event-time order as in replay, a silent source costing at most the budget;
            // but a measurement waits for the strapdown's state of its time however long (a
            // stalled strapdown must not have fixes fused against a state from before them)
            let next =
                if fast { merger.pop() } else { merger.pop_live(LiveOrder::OrderedBehind(0), clock_ns(), budget_ns) };
            let Some((_, t, ev)) = next else { break };
            popped += 1;
            done_through = t;
            let r = match ev {
                Ev::Ins(s) => {
                    ekf.on_ins(&convert::ins_from_msg(&s));
                    Ok(())
                }
                Ev::Gps(f) => ekf.on_gps(&convert::gps_from_msg(&f)),
                Ev::Baro(b) => ekf.on_baro(&convert::baro_from_msg(&b)),
                Ev::Mag(x) => ekf.on_mag(&convert::mag_from_msg(&x)),
            };
            if let Err(e) = r {
                refused += 1;
                if refused <= 20 {
                    tracing::warn!("{}: input refused: {e}", args.name);
                }
            }
            // everything before t is done; this event's outputs are tagged t
            let mut emitted = false;
            for o in ekf.take_outputs() {
                out.send_quiet(convert::ekf_to_msg(&o, t - 1))?;
                outputs += 1;
                emitted = true;
            }
            // live: what a restart resumes from, once a second of event time, right after an
            // output (the estimate handed over)
            if !fast && emitted {
                checkpoints.offer(t, || ekf.checkpoint());
            }
        }
        // done through the low watermark, or up to the first event still queued there (flow
        // control stopped the loop: its outputs are still to come); live: whatever arrived
        let progress = if fast {
            let low = merger.low_watermark();
            match merger.peek_time() {
                Some((t, _)) if t <= low => t - 1,
                _ => low,
            }
        } else {
            // live: what was handled; the heartbeat that follows every wake-up with work done
            // is the filter's liveness (the supervisor watches it)
            done_through
        };
        tracing::debug!(
            "{}: progress {progress}, next {:?}, finished {}",
            args.name,
            merger.peek_time(),
            merger.finished()
        );
        if progress > progress_sent {
            out.send_quiet(m::EkfOutput {
                progress_ns: progress,
                ..m::EkfOutput::marker(progress.min(i64::MAX - 1), 0, flags::HEARTBEAT)
            })?;
            progress_sent = progress;
        }
        out.notify()?;
        Ok(if merger.finished() { Flow::Stop } else { Flow::Continue })
    })?;
    out.send(m::EkfOutput { progress_ns: i64::MAX, ..m::EkfOutput::marker(i64::MAX, 0, flags::END) })?;
    tracing::info!("{}: {outputs} outputs, {refused} inputs refused, stats {:?}", args.name, ekf.stats);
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
