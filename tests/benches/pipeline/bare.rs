//! The baseline: a bare iceoryx2 chain with strapnav's processes, topics, hops and rates, and
//! no navigation in it. Each role is this bench binary started again with `--role NAME`.
//! Every topic is a publish-subscribe service with an event service of the same name; a
//! publisher notifies after it sends; a subscriber sleeps in a WaitSet on its listeners and
//! drains them all on each wake-up, as strapnav's bus does. The
//! sources sleep in a WaitSet until their next sample is due on a shared epoch, like strapnav's
//! drivers. Message types are strapnav's, so the copies are the same size.
//!
//! | role | publishes | subscribes |
//! |---|---|---|
//! | imu, gps, baro, mag | their sample at the sensor's rate | – |
//! | strapdown | solution, then ins, per IMU sample | imu, gps, baro, mag, ekf |
//! | ekf | an output per 10th ins and per gps/baro/mag sample | ins, gps, baro, mag |
//! | supervisor | – | gps, ins, ekf |
//! | recorder | – | all eight |
//!
//! The recorder and the supervisor run at niceness 10, as in strapnav's launch profiles.

use core::time::Duration;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use std::io::Write;
use strapnav_msgs::{self as m, Message};

pub const ROLES: [&str; 8] = ["recorder", "strapdown", "ekf", "supervisor", "imu", "gps", "baro", "mag"];

/// What a role is told (all on its command line).
pub struct RoleArgs {
    pub role: String,
    pub prefix: String,
    pub root: String,
    pub imu_rate_hz: u32,
    /// CLOCK_MONOTONIC ns at which the sources start (sample k is due at epoch + k/rate)
    pub epoch_ns: i64,
    pub duration_s: f64,
    pub out: String,
}

impl RoleArgs {
    pub fn to_args(&self) -> Vec<String> {
        vec![
            "--role".into(),
            self.role.clone(),
            self.prefix.clone(),
            self.root.clone(),
            self.imu_rate_hz.to_string(),
            self.epoch_ns.to_string(),
            self.duration_s.to_string(),
            self.out.clone(),
        ]
    }

    pub fn parse(a: &[String]) -> Result<Self, String> {
        if a.len() != 7 {
            return Err(format!("--role needs 7 values, got {a:?}"));
        }
        let num = |i: usize| a[i].parse::<f64>().map_err(|e| format!("{}: {e}", a[i]));
        Ok(Self {
            role: a[0].clone(),
            prefix: a[1].clone(),
            root: a[2].clone(),
            imu_rate_hz: num(3)? as u32,
            epoch_ns: num(4)? as i64,
            duration_s: num(5)?,
            out: a[6].clone(),
        })
    }
}

type Err = Box<dyn std::error::Error>;

fn node(a: &RoleArgs) -> Result<Node<ipc::Service>, Err> {
    let mut cfg = Config::default();
    cfg.global.prefix = FileName::new(a.prefix.as_bytes()).map_err(|e| format!("prefix: {e:?}"))?;
    let mut root = a.root.clone();
    if !root.ends_with('/') {
        root.push('/');
    }
    cfg.global.set_root_path(&Path::new(root.as_bytes()).map_err(|e| format!("root: {e:?}"))?);
    let name: NodeName = format!("bare_{}", a.role).as_str().try_into()?;
    Ok(NodeBuilder::new().name(&name).config(&cfg).create::<ipc::Service>()?)
}

/// A topic's publish-subscribe service and its event service.
type Services<M> = (
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, M, ()>,
    iceoryx2::service::port_factory::event::PortFactory<ipc::Service>,
);

fn services<M: Message>(node: &Node<ipc::Service>) -> Result<Services<M>, Err> {
    let name: ServiceName = M::TOPIC.try_into()?;
    let ps = node
        .service_builder(&name)
        .publish_subscribe::<M>()
        .history_size(0)
        .subscriber_max_buffer_size(64)
        .max_publishers(4)
        .max_subscribers(8)
        .max_nodes(16)
        .enable_safe_overflow(true)
        .open_or_create()?;
    let ev = node.service_builder(&name).event().max_notifiers(8).max_listeners(8).max_nodes(16).open_or_create()?;
    Ok((ps, ev))
}

struct Out<M: Message> {
    publisher: Publisher<ipc::Service, M, ()>,
    notifier: Notifier<ipc::Service>,
    seq: u64,
}

impl<M: Message> Out<M> {
    fn new(node: &Node<ipc::Service>) -> Result<Self, Err> {
        let (ps, ev) = services::<M>(node)?;
        Ok(Self { publisher: ps.publisher_builder().create()?, notifier: ev.notifier_builder().create()?, seq: 0 })
    }

    fn send(&mut self, t_ns: i64) -> Result<(), Err> {
        self.seq += 1;
        let msg = M::marker(t_ns, self.seq, 0);
        self.publisher.send_copy(msg)?;
        Ok(())
    }

    fn notify(&self) -> Result<(), Err> {
        self.notifier.notify()?;
        Ok(())
    }
}

struct In<M: Message> {
    subscriber: Subscriber<ipc::Service, M, ()>,
    listener: Listener<ipc::Service>,
}

impl<M: Message> In<M> {
    fn new(node: &Node<ipc::Service>) -> Result<Self, Err> {
        let (ps, ev) = services::<M>(node)?;
        Ok(Self {
            subscriber: ps.subscriber_builder().buffer_size(64).create()?,
            listener: ev.listener_builder().create()?,
        })
    }

    /// Drain the listener, then the queue: the times received.
    fn drain(&self, got: &mut Vec<i64>) -> Result<(), Err> {
        self.listener.try_wait(|_| {})?;
        while let Some(s) = self.subscriber.receive()? {
            got.push(s.t_ns());
        }
        Ok(())
    }
}

/// CLOCK_MONOTONIC (ns), the clock strapnav's traces use.
pub fn mono_ns() -> i64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes the timespec we own
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec * 1_000_000_000 + ts.tv_nsec
}

fn write_trace(path: &str, stamps: &[(i64, i64)]) -> Result<(), Err> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(w, "t_ns,mono_ns")?;
    for (t, m) in stamps {
        writeln!(w, "{t},{m}")?;
    }
    w.flush()?;
    Ok(())
}

/// A source: sample k (t = k / rate) at epoch + t, until the duration ends.
fn source<M: Message>(a: &RoleArgs, node: &Node<ipc::Service>, rate_hz: u32, trace: bool) -> Result<(), Err> {
    let mut out = Out::<M>::new(node)?;
    let ws = WaitSetBuilder::new().create::<ipc::Service>()?;
    let _keepalive = ws.attach_interval(Duration::from_secs(1))?;
    let period_ns = 1_000_000_000 / i64::from(rate_hz);
    let end_ns = (a.duration_s * 1e9) as i64;
    let mut stamps = Vec::new();
    let mut k = 1i64;
    loop {
        let t = k * period_ns;
        if t > end_ns {
            break;
        }
        let due = a.epoch_ns + t;
        let now = mono_ns();
        if now >= due {
            if trace {
                stamps.push((t, mono_ns()));
            }
            out.send(t)?;
            out.notify()?;
            k += 1;
            continue;
        }
        let sleep = Duration::from_nanos((due - now + 20_000) as u64);
        if matches!(
            ws.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, sleep)?,
            WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt
        ) {
            break;
        }
    }
    if trace {
        write_trace(&format!("{}/imu.trace.csv", a.out), &stamps)?;
    }
    Ok(())
}

/// Sleep on the listeners until the run's end (plus a second), calling `on_wake` (which
/// drains every listener and queue) after each wake-up. Draining every listener, not only the
/// ones that fired, measured faster here: a notification that lands between the wake-up and
/// the reads is cleared with the data it announced instead of waking the process again.
fn sink(
    a: &RoleArgs,
    listeners: &[&Listener<ipc::Service>],
    mut on_wake: impl FnMut() -> Result<(), Err>,
) -> Result<(), Err> {
    let ws = WaitSetBuilder::new().create::<ipc::Service>()?;
    let mut guards = Vec::new();
    for l in listeners {
        guards.push(ws.attach_deadline(*l, Duration::from_millis(100))?);
    }
    let stop = a.epoch_ns + ((a.duration_s + 1.0) * 1e9) as i64;
    while mono_ns() < stop {
        let r = ws.wait_and_process_once(|_| CallbackProgression::Continue)?;
        if matches!(r, WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) {
            break;
        }
        on_wake()?;
    }
    Ok(())
}

/// Niceness per role, as the launch profiles give strapnav's processes (the recorder and the
/// supervisor yield the cores to the navigation), so the comparison is like for like.
fn nice(role: &str) -> i32 {
    if matches!(role, "recorder" | "supervisor") { 10 } else { 0 }
}

pub fn role(a: &RoleArgs) -> Result<(), Err> {
    let n = nice(&a.role);
    if n != 0 {
        // SAFETY: setpriority on this process, no memory involved
        unsafe { libc::setpriority(libc::PRIO_PROCESS, 0, n) };
    }
    let node = node(a)?;
    match a.role.as_str() {
        "imu" => source::<m::ImuSample>(a, &node, a.imu_rate_hz, true),
        "gps" => source::<m::GpsFix>(a, &node, 1, false),
        "baro" => source::<m::BaroSample>(a, &node, 25, false),
        "mag" => source::<m::MagSample>(a, &node, 10, false),
        "strapdown" => {
            let (imu, gps, baro, mag, ekf) = (
                In::<m::ImuSample>::new(&node)?,
                In::<m::GpsFix>::new(&node)?,
                In::<m::BaroSample>::new(&node)?,
                In::<m::MagSample>::new(&node)?,
                In::<m::EkfOutput>::new(&node)?,
            );
            let mut ins = Out::<m::InsState>::new(&node)?;
            let mut sol = Out::<m::NavSolution>::new(&node)?;
            let (mut got, mut other, mut stamps) = (Vec::new(), Vec::new(), Vec::new());
            sink(a, &[&imu.listener, &gps.listener, &baro.listener, &mag.listener, &ekf.listener], || {
                got.clear();
                imu.drain(&mut got)?;
                gps.drain(&mut other)?;
                baro.drain(&mut other)?;
                mag.drain(&mut other)?;
                ekf.drain(&mut other)?;
                other.clear();
                for &t in &got {
                    sol.send(t)?;
                    ins.send(t)?;
                }
                if !got.is_empty() {
                    sol.notify()?;
                    let now = mono_ns();
                    stamps.extend(got.iter().map(|&t| (t, now)));
                    ins.notify()?;
                }
                Ok(())
            })?;
            write_trace(&format!("{}/strapdown.trace.csv", a.out), &stamps)
        }
        "ekf" => {
            let (ins, gps, baro, mag) = (
                In::<m::InsState>::new(&node)?,
                In::<m::GpsFix>::new(&node)?,
                In::<m::BaroSample>::new(&node)?,
                In::<m::MagSample>::new(&node)?,
            );
            let mut out = Out::<m::EkfOutput>::new(&node)?;
            let (mut states, mut meas, mut n) = (Vec::new(), Vec::new(), 0u64);
            sink(a, &[&ins.listener, &gps.listener, &baro.listener, &mag.listener], || {
                states.clear();
                meas.clear();
                ins.drain(&mut states)?;
                gps.drain(&mut meas)?;
                baro.drain(&mut meas)?;
                mag.drain(&mut meas)?;
                let mut sent = false;
                for &t in &states {
                    n += 1;
                    if n % 10 == 0 {
                        out.send(t)?;
                        sent = true;
                    }
                }
                for &t in &meas {
                    out.send(t)?;
                    sent = true;
                }
                if sent {
                    out.notify()?;
                }
                Ok(())
            })
        }
        "supervisor" => {
            let (gps, ins, ekf) =
                (In::<m::GpsFix>::new(&node)?, In::<m::InsState>::new(&node)?, In::<m::EkfOutput>::new(&node)?);
            let mut got = Vec::new();
            sink(a, &[&gps.listener, &ins.listener, &ekf.listener], || {
                got.clear();
                gps.drain(&mut got)?;
                ins.drain(&mut got)?;
                ekf.drain(&mut got)
            })
        }
        "recorder" => {
            let (imu, gps, baro, mag) = (
                In::<m::ImuSample>::new(&node)?,
                In::<m::GpsFix>::new(&node)?,
                In::<m::BaroSample>::new(&node)?,
                In::<m::MagSample>::new(&node)?,
            );
            let (ins, ekf, sol, mode) = (
                In::<m::InsState>::new(&node)?,
                In::<m::EkfOutput>::new(&node)?,
                In::<m::NavSolution>::new(&node)?,
                In::<m::ModeChange>::new(&node)?,
            );
            let mut got = Vec::new();
            let ls = [
                &imu.listener,
                &gps.listener,
                &baro.listener,
                &mag.listener,
                &ins.listener,
                &ekf.listener,
                &sol.listener,
                &mode.listener,
            ];
            sink(a, &ls, || {
                got.clear();
                imu.drain(&mut got)?;
                gps.drain(&mut got)?;
                baro.drain(&mut got)?;
                mag.drain(&mut got)?;
                ins.drain(&mut got)?;
                ekf.drain(&mut got)?;
                sol.drain(&mut got)?;
                mode.drain(&mut got)
            })
        }
        other => Err(format!("unknown role {other:?}").into()),
    }
}
