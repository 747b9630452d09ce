//! The supervisor process: the core's mode machine over the strapdown's states, the GPS stream
//! and the filter's outputs (in event-time order in `--fast` replay), publishing every
//! transition with its reason; and, once a second, iceoryx2's view of which processes of the
//! run are alive (a dead one is reported on `sys/health` and its resources are cleaned up).

mod deaths;

use core::time::Duration;
use deaths::Deaths;
use strapnav_bus::{Bus, Flow, Pub, Sub, event_loop};
use strapnav_msgs::{self as m, Message, flags};
use strapnav_nav::ModeChange;
use strapnav_nav::liveness::{Change, Liveness};
use strapnav_nav::runner::stages::{SupervisorInput, supervisor_streams as streams};
use strapnav_nav::supervisor::checkpoint::Checkpoint;
use strapnav_nav::supervisor::{GpsState, Stage, Supervisor};
use strapnav_node::checkpoint::Writer;
use strapnav_node::convert;
use strapnav_node::inbox::{REFILL_EVERY, clock_ns, feed, sensor_subscriber, warn_lost};
use strapnav_node::lifecycle::{Outlet, handshake, linger};
use strapnav_node::{LiveOrder, Merger, Order, Runner, Sensor, Step, Wait};

/// Replay flow control: the room one input needs on the mode topic.
const CHANGES_PER_INPUT: u64 = 4;

fn name_bytes(s: &str) -> [u8; 32] {
    let mut b = [0u8; 32];
    for (d, c) in b.iter_mut().zip(s.bytes()) {
        *d = c;
    }
    b
}

/// The run's status goes out this often (wall time): progress displays, dashboards.
const STATUS_EVERY: Duration = Duration::from_millis(250);
/// iceoryx2's list of the run's processes is looked at this often (wall time).
const SWEEP_EVERY: Duration = Duration::from_secs(1);
/// Live: the mode machine's checkpoint is written this often (ns of event time), and after
/// every change it publishes.
const CHECKPOINT_EVERY_NS: i64 = 500_000_000;

fn status(sup: &Supervisor, t_ns: i64, has_gps: bool) -> m::RunStatus {
    let gps = if !has_gps {
        m::gps_state::NONE
    } else {
        match sup.gps_state(t_ns) {
            GpsState::Waiting => m::gps_state::WAITING,
            GpsState::Valid => m::gps_state::VALID,
            GpsState::Lost => m::gps_state::LOST,
            GpsState::Rejected => m::gps_state::REJECTED,
        }
    };
    m::RunStatus {
        t_ns,
        mode: convert::mode_code(sup.mode()),
        gps,
        last_fix_ns: sup.last_good_fix_ns().unwrap_or(i64::MIN),
        ..Default::default()
    }
}

/// Live: what was heard from the strapdown and the filter since the last look (any message, a
/// heartbeat too: `heard`, counts of each) → their stalls and resumptions, into the mode machine.
fn watch(l: &mut Liveness, merger: &Merger<SupervisorInput>, heard: (usize, usize), sup: &mut Supervisor, name: &str) {
    let now = strapnav_bus::mono_ns();
    // heard, and it has said how far it is (a heartbeat before any progress has not)
    for (n, k, stage) in [(heard.0, streams::INS, Stage::Strapdown), (heard.1, streams::EKF, Stage::Filter)] {
        if n > 0 && merger.watermark(k) > i64::MIN {
            l.heard(stage, now, merger.watermark(k));
        }
        if merger.ended(k) {
            l.ended(stage);
        }
    }
    for c in l.check(now) {
        match c {
            Change::Stalled(stage, t) => {
                tracing::warn!("{name}: {stage:?} stalled (silent for over {} s of wall time)", l.bound_s());
                sup.on_stalled(t, stage)
            }
            Change::Resumed(stage, t) => {
                tracing::warn!("{name}: {stage:?} resumed");
                sup.on_resumed(t, stage)
            }
        }
    }
}

/// Log and publish mode transitions.
fn publish_changes(
    changes: impl IntoIterator<Item = ModeChange>,
    mode_pub: &mut Pub<m::ModeChange>,
    name: &str,
) -> Result<(), strapnav_bus::BusError> {
    for c in changes {
        tracing::info!("{name}: {:?} at {:.2} s: {}", c.mode, c.t_ns as f64 / 1e9, c.reason.describe());
        mode_pub.send(convert::mode_to_msg(&c))?;
    }
    Ok(())
}

pub fn run(args: &strapnav_service::Args) -> anyhow::Result<()> {
    let spec = args.spec()?;
    let bus = Bus::open(&spec.bus_config(), &args.name)?;
    let ins: Option<Sub<m::InsState>> = Some(bus.subscriber()?);
    let gps: Option<Sub<m::GpsFix>> = sensor_subscriber(&bus, &spec, Sensor::Gps)?;
    // the filter's outputs: after GPS at equal time (they answer it)
    let ekf: Option<Sub<m::EkfOutput>> = Some(bus.subscriber()?);
    let mut mode_pub: Pub<m::ModeChange> = bus.publisher(spec.expected(m::topics::MODE))?;
    let mut health_pub: Pub<m::Health> = bus.publisher(0)?;
    let mut status_pub: Pub<m::RunStatus> = bus.publisher(0)?;

    let mut runner: Runner<SupervisorInput> = Runner::new(streams::COUNT).refill_every(REFILL_EVERY);
    if gps.is_none() {
        runner.merger_mut().end(streams::GPS);
    }
    let mut sup = Supervisor::new(&spec.nav);
    let fast = spec.timing.fast;
    // live, a restart goes on from the mode it published (not STARTUP, not a second ALIGN)
    let mut checkpoints =
        Writer::open(&spec, &args.name, CHECKPOINT_EVERY_NS, |c: &Checkpoint| c.t_ns, |c| sup.resume(c));
    let order = if fast {
        Order::Replay
    } else {
        Order::Live { order: LiveOrder::Ordered, budget_ns: spec.timing.watermark_budget_ns() }
    };
    let ack = mode_pub.ack_listener();
    let mut inputs = Vec::new();
    inputs.extend(ins.as_ref().map(|s| s.listener()));
    inputs.extend(gps.as_ref().map(|s| s.listener()));
    inputs.extend(ekf.as_ref().map(|s| s.listener()));
    let mut listeners: Vec<_> = ack.as_deref().into_iter().collect();
    listeners.extend(&inputs);
    // what was heard from the strapdown and the filter (any message: a heartbeat says alive)
    let heard = std::cell::Cell::new((0usize, 0usize));
    let drain = |runner: &mut Runner<SupervisorInput>| -> Result<(), strapnav_bus::BusError> {
        let n_ins = feed(ins.as_ref(), runner, streams::INS, |x| SupervisorInput::Ins(convert::ins_from_msg(x)))?;
        feed(gps.as_ref(), runner, streams::GPS, |x| SupervisorInput::Gps(convert::gps_from_msg(x)))?;
        let n_ekf = feed(ekf.as_ref(), runner, streams::EKF, |x| SupervisorInput::Ekf(convert::ekf_from_msg(x)))?;
        let (a, b) = heard.get();
        heard.set((a + n_ins, b + n_ekf));
        Ok(())
    };
    let mut outlets: [&mut dyn Outlet; 1] = [&mut mode_pub];
    if !handshake(&listeners, &mut outlets, || drain(&mut runner))? {
        return Ok(());
    }

    let mut deaths = Deaths::default();
    let mut changes = Vec::new();
    let mut last_sweep = std::time::Instant::now();
    let mut last_status: Option<std::time::Instant> = None;
    let has_gps = gps.is_some();
    // live: a stage silent while its inputs keep coming has stalled (a replay cannot stall)
    let mut liveness = (!fast).then(|| Liveness::new(spec.nav.supervisor.stall_s, spec.nav.correction_delay_ns()));

    // live, the acknowledgements serve the handshake only: the loop waits on the inputs
    let waits = if fast { &listeners } else { &inputs };
    event_loop(waits, Duration::from_millis(100), Some(STATUS_EVERY), || {
        drain(&mut runner)?;
        if let Some(l) = &mut liveness {
            watch(l, runner.merger(), heard.replace((0, 0)), &mut sup, &args.name);
            let stalls: Vec<ModeChange> = sup.take_changes().collect();
            if !stalls.is_empty() {
                publish_changes(stalls, &mut mode_pub, &args.name)?;
                let t = runner.done_through();
                checkpoints.write_now(t, || Some(sup.checkpoint(t)));
            }
        }
        // a process that subscribes to the mode or health late learns the last one at once
        mode_pub.serve_late_joiners()?;
        health_pub.serve_late_joiners()?;
        loop {
            match runner.step(&mut sup, order, clock_ns(), |_| mode_pub.has_credit(CHANGES_PER_INPUT), &mut changes) {
                Step::Handled { t_ns, .. } => {
                    let changed = !changes.is_empty();
                    publish_changes(changes.drain(..), &mut mode_pub, &args.name)?;
                    // live: what a restart resumes from, after every change and twice a second
                    // of event time
                    if changed {
                        checkpoints.write_now(t_ns, || Some(sup.checkpoint(t_ns)));
                    } else {
                        checkpoints.offer(t_ns, || Some(sup.checkpoint(t_ns)));
                    }
                }
                Step::Wait(Wait::Refill) => drain(&mut runner)?,
                Step::Wait(_) => break,
            }
        }
        let last_t = runner.done_through();
        if last_status.is_none_or(|at| at.elapsed() >= STATUS_EVERY) && last_t > i64::MIN {
            last_status = Some(std::time::Instant::now());
            status_pub.send(status(&sup, last_t, has_gps))?;
        }
        if last_sweep.elapsed() >= SWEEP_EVERY {
            last_sweep = std::time::Instant::now();
            for fate in deaths.look(bus.sweep_dead_nodes()) {
                if let Some((name, pid)) = fate.report(&args.name) {
                    let node = name_bytes(name);
                    health_pub.send(m::Health {
                        t_ns: last_t,
                        event: m::health_event::DIED,
                        pid: pid as u32,
                        node,
                        ..Default::default()
                    })?;
                }
            }
        }
        Ok(if runner.finished() { Flow::Stop } else { Flow::Continue })
    })?;
    let last_t = runner.done_through();
    if last_t > i64::MIN {
        status_pub.send(status(&sup, last_t, has_gps))?;
    }
    status_pub.send(m::RunStatus::marker(i64::MAX, 0, flags::END))?;
    mode_pub.send(m::ModeChange::marker(i64::MAX, 0, flags::END))?;
    health_pub.send(m::Health::marker(i64::MAX, 0, flags::END))?;
    warn_lost(&args.name, ins.as_ref());
    warn_lost(&args.name, gps.as_ref());
    warn_lost(&args.name, ekf.as_ref());
    drop(listeners);
    drop((ins, gps, ekf));
    linger(&[&mode_pub], Duration::from_secs(30))?;
    Ok(())
}

fn main() -> std::process::ExitCode {
    strapnav_service::main("supervisor", run)
}
