//! The bus: the only code of strapnav that touches iceoryx2 (0.10.0).
//!
//! * [`BusConfig`]: a run's service prefix and root path, so parallel runs (tests, several
//!   vehicles on one host) never see each other, and whether delivery is lossless (`--fast`
//!   replay: back-pressure) or drops the oldest sample (live: a slow consumer never stalls
//!   navigation).
//! * [`Bus::publisher`] / [`Bus::subscriber`]: a typed publish/subscribe service paired with an
//!   event service of the same name; every send is followed by a notification.
//! * [`Pub::handshake`]: 0.10 drops samples sent before a subscriber's first receive, so a
//!   publisher probes with HELLO markers until every expected subscriber is connected.
//! * [`event_loop`]: a WaitSet that sleeps on the listeners (each attached with a deadline, so
//!   a lost wake-up costs at most one deadline), drains them on every wake-up, and returns on
//!   SIGINT/SIGTERM. Nothing spins.
//! * [`Bus::sweep_dead_nodes`]: iceoryx2's dead-node detection, cleaning up what a crashed
//!   process left behind.

use core::time::Duration;
use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::PortFactory as _;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use iceoryx2::waitset::WaitSetRunResult;
use std::cell::{Cell, RefCell};
use std::collections::HashMap;
use std::path::{Path as StdPath, PathBuf};
use std::rc::Rc;
use std::time::Instant;
use strapnav_msgs::{Ack, Message, flags, topics};

/// Why a bus operation failed (iceoryx2's errors, named by what was being done).
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    #[error("invalid bus configuration: {0}")]
    Config(String),
    #[error("cannot create the node {node:?}: {message}")]
    Node { node: String, message: String },
    #[error("topic {topic}: cannot {what}: {message}")]
    Topic { topic: &'static str, what: &'static str, message: String },
    #[error("event loop: {0}")]
    Loop(String),
}

fn topic_err(topic: &'static str, what: &'static str) -> impl Fn(String) -> BusError {
    move |message| BusError::Topic { topic, what, message }
}

/// A run's isolation and delivery settings; every process of the run uses the same.
#[derive(Debug, Clone, PartialEq)]
pub struct BusConfig {
    /// iceoryx2 service prefix (a file-name-safe word, e.g. `sn_4711_`).
    pub prefix: String,
    /// Root folder of the run's iceoryx2 files (e.g. `/tmp/strapnav/4711/`).
    pub root: PathBuf,
    /// Lossless delivery with back-pressure (replay `--fast`); otherwise the oldest sample of a
    /// full queue is dropped.
    pub lossless: bool,
}

impl BusConfig {
    fn iceoryx(&self) -> Result<Config, BusError> {
        let mut cfg = Config::default();
        cfg.global.prefix = FileName::new(self.prefix.as_bytes())
            .map_err(|e| BusError::Config(format!("prefix {:?}: {e:?}", self.prefix)))?;
        let mut root = self.root.display().to_string();
        if !root.ends_with('/') {
            root.push('/');
        }
        cfg.global
            .set_root_path(&Path::new(root.as_bytes()).map_err(|e| BusError::Config(format!("root {root:?}: {e:?}")))?);
        Ok(cfg)
    }
}

/// A subscriber's wake-up handle, as [`event_loop`] takes it.
pub type ListenerRef = Listener<ipc::Service>;

/// Queue sizes: every subscriber keeps up to this many samples per topic.
pub const BUFFER: usize = 1024;
const MAX_PUBLISHERS: usize = 2;
const MAX_SUBSCRIBERS: usize = 8;
const MAX_NODES: usize = 16;
/// Event id of "data sent".
const EV_DATA: EventId = EventId::new(1);
/// Event id the service emits when a notifier's process died.
const EV_NOTIFIER_DEAD: EventId = EventId::new(2);

/// A process's connection to the run's bus.
pub struct Bus {
    node: Node<ipc::Service>,
    cfg: Config,
    lossless: bool,
    acker: Rc<Acker>,
}

/// Sends this process's acknowledgements (one publisher for all its subscriptions).
struct Acker {
    node: u64,
    publisher: RefCell<Option<(Publisher<ipc::Service, Ack, ()>, Notifier<ipc::Service>)>>,
    seq: Cell<u64>,
}

impl Acker {
    fn ack(&self, topic: &'static str, received: u64) {
        if let Some((p, n)) = self.publisher.borrow().as_ref() {
            let topic = topics::ALL.iter().position(|t| *t == topic).unwrap_or(u32::MAX as usize) as u32;
            self.seq.set(self.seq.get() + 1);
            let a = Ack { seq: self.seq.get(), topic, node: self.node, received, ..Default::default() };
            if p.send_copy(a).is_ok() {
                let _ = n.notify();
            }
        }
    }
}

/// Messages a publisher may have in flight towards its slowest subscriber in lossless mode
/// (half a subscriber's queue: the queue never fills, so nothing relies on blocking sends).
pub const WINDOW: u64 = BUFFER as u64 / 2;
/// A subscriber silent this long with messages outstanding is taken as gone.
const ACK_STALE: core::time::Duration = core::time::Duration::from_secs(3);
/// Sequence numbers: a publisher instance in the high bits, a counter in the low 40.
const COUNTER_BITS: u32 = 40;

fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3))
}

/// A node seen by [`Bus::sweep_dead_nodes`] or [`Bus::nodes`].
#[derive(Debug, Clone, PartialEq)]
pub struct NodeInfo {
    pub name: String,
    pub pid: i32,
    pub alive: bool,
}

impl Bus {
    /// Join the run's bus as node `name`.
    pub fn open(bc: &BusConfig, name: &str) -> Result<Self, BusError> {
        let cfg = bc.iceoryx()?;
        let node_name: NodeName =
            name.try_into().map_err(|e| BusError::Node { node: name.into(), message: format!("{e:?}") })?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&cfg)
            .create::<ipc::Service>()
            .map_err(|e| BusError::Node { node: name.into(), message: format!("{e:?}") })?;
        let id = fnv(format!("{name}/{}", std::process::id()).as_bytes());
        let bus = Self {
            node,
            cfg,
            lossless: bc.lossless,
            acker: Rc::new(Acker { node: id, publisher: RefCell::new(None), seq: Cell::new(0) }),
        };
        // acknowledgements: the credits of lossless runs, and in every run the start-up
        // handshake (a probe counts only once the subscriber says it got it)
        {
            let (pubsub, event) = bus.ack_service()?;
            let p = pubsub
                .publisher_builder()
                .max_loaned_samples(2)
                .backpressure_strategy(BackpressureStrategy::DiscardData)
                .create()
                .map_err(|e| topic_err(topics::ACK, "create the ack publisher")(format!("{e:?}")))?;
            let n = event
                .notifier_builder()
                .default_event_id(EV_DATA)
                .create()
                .map_err(|e| topic_err(topics::ACK, "create the ack notifier")(format!("{e:?}")))?;
            *bus.acker.publisher.borrow_mut() = Some((p, n));
        }
        Ok(bus)
    }

    #[allow(clippy::type_complexity)]
    fn ack_service(
        &self,
    ) -> Result<
        (PortFactory<ipc::Service, Ack, ()>, iceoryx2::service::port_factory::event::PortFactory<ipc::Service>),
        BusError,
    > {
        let name: ServiceName = topics::ACK.try_into().map_err(|e| BusError::Topic {
            topic: topics::ACK,
            what: "name the service",
            message: format!("{e:?}"),
        })?;
        let pubsub = self
            .node
            .service_builder(&name)
            .publish_subscribe::<Ack>()
            .history_size(0)
            .subscriber_max_buffer_size(256)
            .subscriber_max_borrowed_samples(4)
            .max_publishers(32)
            .max_subscribers(32)
            .max_nodes(32)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| BusError::Topic {
                topic: topics::ACK,
                what: "open the ack service",
                message: format!("{e:?}"),
            })?;
        let event = self
            .node
            .service_builder(&name)
            .event()
            .max_notifiers(32)
            .max_listeners(32)
            .max_nodes(32)
            .open_or_create()
            .map_err(|e| BusError::Topic {
                topic: topics::ACK,
                what: "open the ack event service",
                message: format!("{e:?}"),
            })?;
        Ok((pubsub, event))
    }

    fn service<M: Message>(
        &self,
    ) -> Result<
        (PortFactory<ipc::Service, M, ()>, iceoryx2::service::port_factory::event::PortFactory<ipc::Service>),
        BusError,
    > {
        let name: ServiceName = M::TOPIC.try_into().map_err(|e| BusError::Topic {
            topic: M::TOPIC,
            what: "name the service",
            message: format!("{e:?}"),
        })?;
        let pubsub = self
            .node
            .service_builder(&name)
            .publish_subscribe::<M>()
            .history_size(0)
            .subscriber_max_buffer_size(BUFFER)
            .subscriber_max_borrowed_samples(4)
            .max_publishers(MAX_PUBLISHERS)
            .max_subscribers(MAX_SUBSCRIBERS)
            .max_nodes(MAX_NODES)
            .enable_safe_overflow(!self.lossless)
            .open_or_create()
            .map_err(|e| BusError::Topic {
                topic: M::TOPIC,
                what: "open the publish-subscribe service",
                message: format!("{e:?}"),
            })?;
        // same name, event pattern: who sent what, and who died
        let event = self
            .node
            .service_builder(&name)
            .event()
            .max_notifiers(MAX_PUBLISHERS * 2)
            .max_listeners(MAX_SUBSCRIBERS)
            .max_nodes(MAX_NODES)
            .notifier_dead_event(EV_NOTIFIER_DEAD)
            .open_or_create()
            .map_err(|e| BusError::Topic {
                topic: M::TOPIC,
                what: "open the event service",
                message: format!("{e:?}"),
            })?;
        Ok((pubsub, event))
    }

    /// A publisher of `M` expecting `expected_subscribers` (for the handshake).
    pub fn publisher<M: Message>(&self, expected_subscribers: usize) -> Result<Pub<M>, BusError> {
        let (pubsub, event) = self.service::<M>()?;
        let strategy =
            if self.lossless { BackpressureStrategy::RetryUntilDelivered } else { BackpressureStrategy::DiscardData };
        let publisher = pubsub
            .publisher_builder()
            .max_loaned_samples(2)
            .backpressure_strategy(strategy)
            .create()
            .map_err(|e| topic_err(M::TOPIC, "create the publisher")(format!("{e:?}")))?;
        let notifier = event
            .notifier_builder()
            .default_event_id(EV_DATA)
            .create()
            .map_err(|e| topic_err(M::TOPIC, "create the notifier")(format!("{e:?}")))?;
        let acks = {
            let (ap, ae) = self.ack_service()?;
            let sub = ap
                .subscriber_builder()
                .buffer_size(256)
                .create()
                .map_err(|e| topic_err(topics::ACK, "create the ack subscriber")(format!("{e:?}")))?;
            let listener = ae
                .listener_builder()
                .create()
                .map_err(|e| topic_err(topics::ACK, "create the ack listener")(format!("{e:?}")))?;
            let _ = sub.receive();
            Some(AckSub { sub, listener: Rc::new(listener), acked: HashMap::new() })
        };
        let instance = (u64::from(std::process::id()) & 0xff_ffff) << COUNTER_BITS;
        Ok(Pub {
            publisher,
            notifier,
            pubsub,
            seq: instance,
            instance,
            expected: expected_subscribers,
            acks,
            lossless: self.lossless,
            budget: 0,
        })
    }

    /// A subscriber of `M`.
    pub fn subscriber<M: Message>(&self) -> Result<Sub<M>, BusError> {
        let (pubsub, event) = self.service::<M>()?;
        let subscriber = pubsub
            .subscriber_builder()
            .buffer_size(BUFFER)
            .create()
            .map_err(|e| topic_err(M::TOPIC, "create the subscriber")(format!("{e:?}")))?;
        let listener = event
            .listener_builder()
            .create()
            .map_err(|e| topic_err(M::TOPIC, "create the listener")(format!("{e:?}")))?;
        let sub = Sub {
            subscriber,
            listener,
            acker: Rc::clone(&self.acker),
            lossless: self.lossless,
            last_seq: Cell::new(None),
            lost: Cell::new(0),
        };
        // the first receive establishes this side of every connection (0.10)
        sub.receive_raw(|_| {})?;
        Ok(sub)
    }

    /// Nodes of this run, dead ones cleaned up (their shared memory released) on the way.
    pub fn sweep_dead_nodes(&self) -> Vec<NodeInfo> {
        let mut out = Vec::new();
        let _ = Node::<ipc::Service>::list(&self.cfg, |state| {
            match state {
                NodeState::Alive(v) => out.push(info(&v, true)),
                NodeState::Dead(v) => {
                    out.push(info(&v, false));
                    if let Err(e) = v.try_remove_stale_resources() {
                        tracing::warn!("cannot remove a dead node's resources: {e:?}");
                    }
                }
                _ => {}
            }
            CallbackProgression::Continue
        });
        out
    }
}

fn info<V: NodeView>(v: &V, alive: bool) -> NodeInfo {
    match v.details() {
        Some(d) => NodeInfo { name: d.name().to_string(), pid: d.process_id().value(), alive },
        None => NodeInfo { name: String::new(), pid: 0, alive },
    }
}

/// A typed publisher with its notifier; fills in the sequence number.
pub struct Pub<M: Message> {
    publisher: Publisher<ipc::Service, M, ()>,
    notifier: Notifier<ipc::Service>,
    pubsub: PortFactory<ipc::Service, M, ()>,
    seq: u64,
    instance: u64,
    expected: usize,
    acks: Option<AckSub>,
    /// credits apply (lossless run); otherwise the acknowledgements serve the handshake only
    lossless: bool,
    /// credit known without reading the acknowledgements again
    budget: u64,
}

/// A publisher's view of its subscribers' acknowledgements.
struct AckSub {
    sub: Subscriber<ipc::Service, Ack, ()>,
    listener: Rc<Listener<ipc::Service>>,
    /// node → (counter received, when it said so)
    acked: HashMap<u64, (u64, Instant)>,
}

impl<M: Message> Pub<M> {
    /// Send `m` (its `seq` replaced by this publisher's next) and notify; returns how many
    /// subscribers received it. Lossless runs block while a subscriber's queue is full.
    pub fn send(&mut self, mut m: M) -> Result<usize, BusError> {
        self.budget = self.budget.saturating_sub(1);
        self.seq += 1;
        m.set_seq(self.seq);
        let n = self.publisher.send_copy(m).map_err(|e| topic_err(M::TOPIC, "send")(format!("{e:?}")))?;
        self.notifier.notify().map_err(|e| topic_err(M::TOPIC, "notify")(format!("{e:?}")))?;
        Ok(n)
    }

    /// Send without notifying (batching in `--fast` replay: notify every few samples, the
    /// subscribers' deadlines cover a lost one).
    pub fn send_quiet(&mut self, mut m: M) -> Result<usize, BusError> {
        self.budget = self.budget.saturating_sub(1);
        self.seq += 1;
        m.set_seq(self.seq);
        self.publisher.send_copy(m).map_err(|e| topic_err(M::TOPIC, "send")(format!("{e:?}")))
    }

    /// Wake the subscribers.
    pub fn notify(&self) -> Result<(), BusError> {
        self.notifier.notify().map(|_| ()).map_err(|e| topic_err(M::TOPIC, "notify")(format!("{e:?}")))
    }

    /// How many more messages may go out now without any subscriber's queue filling (lossless
    /// mode; unlimited otherwise). Reads the acknowledgements that arrived.
    pub fn credit(&mut self) -> u64 {
        let counter = self.seq - self.instance;
        let Some(a) = &mut self.acks else { return u64::MAX };
        let topic = topics::ALL.iter().position(|t| *t == M::TOPIC).unwrap_or(usize::MAX) as u32;
        let instance = self.instance;
        while let Ok(Some(s)) = a.sub.receive() {
            if s.topic == topic && s.received >> COUNTER_BITS == instance >> COUNTER_BITS {
                let c = s.received & ((1 << COUNTER_BITS) - 1);
                let e = a.acked.entry(s.node).or_insert((0, Instant::now()));
                if c >= e.0 {
                    *e = (c, Instant::now());
                }
            }
        }
        let _ = a.listener.try_wait(|_| {});
        if !self.lossless {
            return u64::MAX;
        }
        // a subscriber silent for a long time while behind has gone away
        a.acked.retain(|_, (c, at)| *c >= counter || at.elapsed() < ACK_STALE);
        let mut slowest = a.acked.values().map(|(c, _)| *c).min().unwrap_or(0);
        if a.acked.len() < self.expected {
            // some expected subscriber has not acknowledged anything yet
            slowest = 0;
        }
        WINDOW.saturating_sub(counter.saturating_sub(slowest))
    }

    /// True when `n` more messages may go out now (reads the acknowledgements only when the
    /// credit known so far is used up).
    pub fn has_credit(&mut self, n: u64) -> bool {
        if self.budget >= n {
            return true;
        }
        self.budget = self.credit();
        self.budget >= n
    }

    /// Sleep until there is credit (or SIGINT/SIGTERM: `Ok(false)`), for a publisher with
    /// nothing else to do meanwhile.
    pub fn wait_for_credit(&mut self) -> Result<bool, BusError> {
        if self.has_credit(1) {
            return Ok(true);
        }
        let ws = WaitSetBuilder::new().create::<ipc::Service>().map_err(|e| BusError::Loop(format!("{e:?}")))?;
        let Some(listener) = self.acks.as_ref().map(|a| Rc::clone(&a.listener)) else { return Ok(true) };
        let guard =
            ws.attach_deadline(&*listener, Duration::from_millis(10)).map_err(|e| BusError::Loop(format!("{e:?}")))?;
        loop {
            let r = ws
                .wait_and_process_once(|_| CallbackProgression::Continue)
                .map_err(|e| BusError::Loop(format!("{e:?}")))?;
            if matches!(r, WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) {
                return Ok(false);
            }
            let _ = &guard;
            if self.has_credit(1) {
                return Ok(true);
            }
        }
    }

    /// Wake-up handle of the acknowledgements (credits in lossless runs; the handshake in all).
    pub fn ack_listener(&self) -> Option<Rc<Listener<ipc::Service>>> {
        self.acks.as_ref().map(|a| Rc::clone(&a.listener))
    }

    /// Subscribers currently attached to the topic.
    pub fn subscribers(&self) -> usize {
        self.pubsub.dynamic_config().number_of_subscribers()
    }

    /// The expected number of subscribers.
    pub fn expected(&self) -> usize {
        self.expected
    }

    /// One handshake probe: a HELLO marker; true once it reached every expected subscriber
    /// (then every later sample reaches them too).
    pub fn probe(&mut self, t_ns: i64) -> Result<bool, BusError> {
        let n = self.send(M::marker(t_ns, 0, flags::HELLO))?;
        // delivered is not enough (a subscriber's side of a fresh connection may not be set up
        // yet and drop what it holds): wait until each has said it received a probe
        self.credit();
        let confirmed = match &self.acks {
            Some(a) => a.acked.len(),
            None => n,
        };
        tracing::debug!(
            "{}: handshake probe reached {n}, confirmed by {confirmed}, of {} subscribers",
            M::TOPIC,
            self.expected
        );
        Ok(n >= self.expected && confirmed >= self.expected)
    }

    /// Probe every `period` until all expected subscribers are connected, sleeping in a WaitSet
    /// meanwhile; `Ok(false)` when a termination was requested first.
    pub fn handshake(&mut self, period: Duration) -> Result<bool, BusError> {
        if self.probe(i64::MIN)? {
            return Ok(true);
        }
        let ws = WaitSetBuilder::new().create::<ipc::Service>().map_err(|e| BusError::Loop(format!("{e:?}")))?;
        let tick = ws.attach_interval(period).map_err(|e| BusError::Loop(format!("{e:?}")))?;
        let mut done = false;
        let mut error = None;
        loop {
            let r = ws
                .wait_and_process_once(|id| {
                    if id.has_event_from(&tick) {
                        match self.probe(i64::MIN) {
                            Ok(true) => done = true,
                            Ok(false) => {}
                            Err(e) => error = Some(e),
                        }
                    }
                    CallbackProgression::Continue
                })
                .map_err(|e| BusError::Loop(format!("{e:?}")))?;
            if let Some(e) = error {
                return Err(e);
            }
            if done {
                return Ok(true);
            }
            if matches!(r, WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) {
                return Ok(false);
            }
        }
    }
}

/// A typed subscriber with its listener.
pub struct Sub<M: Message> {
    subscriber: Subscriber<ipc::Service, M, ()>,
    listener: Listener<ipc::Service>,
    acker: Rc<Acker>,
    lossless: bool,
    last_seq: Cell<Option<u64>>,
    /// messages of the current publisher instance that never arrived (a live queue overflowed)
    lost: Cell<u64>,
}

impl<M: Message> Sub<M> {
    fn receive_raw(&self, mut f: impl FnMut(M)) -> Result<usize, BusError> {
        let mut n = 0;
        let mut hello = false;
        while let Some(s) = self.subscriber.receive().map_err(|e| topic_err(M::TOPIC, "receive")(format!("{e:?}")))? {
            hello |= s.flags() & flags::HELLO != 0;
            if let Some(prev) = self.last_seq.get() {
                // same publisher instance, sequence jumped: the queue overflowed in between
                if s.seq() >> COUNTER_BITS == prev >> COUNTER_BITS && s.seq() > prev + 1 {
                    self.lost.set(self.lost.get() + (s.seq() - prev - 1));
                }
            }
            self.last_seq.set(Some(s.seq()));
            f(*s);
            n += 1;
        }
        // lossless: tell the publisher how far we got (its flow control); live, only that a
        // start-up probe arrived (its handshake)
        if n > 0 && (self.lossless || hello) {
            if let Some(seq) = self.last_seq.get() {
                self.acker.ack(M::TOPIC, seq);
            }
        }
        Ok(n)
    }

    /// Everything queued, oldest first; HELLO probes are dropped here.
    pub fn drain(&self, mut f: impl FnMut(M)) -> Result<usize, BusError> {
        self.receive_raw(|m| {
            if m.flags() & flags::HELLO == 0 {
                f(m)
            }
        })
    }

    pub fn listener(&self) -> &Listener<ipc::Service> {
        &self.listener
    }

    /// Messages that never arrived: sequence numbers skipped by the current publisher (a live
    /// subscriber's queue overflowed; never in lossless mode).
    pub fn lost(&self) -> u64 {
        self.lost.get()
    }
}

/// How an [`event_loop`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// The handler said it is done.
    Done,
    /// SIGINT or SIGTERM.
    Terminated,
}

/// What the handler wants next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    Continue,
    Stop,
}

/// Sleep until any listener fires (or `deadline` passes without one, or `tick` elapses), drain
/// every listener, call `handler` once, repeat. Returns on [`Flow::Stop`] or a termination request.
pub fn event_loop(
    listeners: &[&Listener<ipc::Service>],
    deadline: Duration,
    tick: Option<Duration>,
    mut handler: impl FnMut() -> Result<Flow, BusError>,
) -> Result<Exit, BusError> {
    if listeners.is_empty() && tick.is_none() {
        return Err(BusError::Loop("nothing to wait for: no listener and no tick".into()));
    }
    let ws = WaitSetBuilder::new().create::<ipc::Service>().map_err(|e| BusError::Loop(format!("{e:?}")))?;
    let mut guards = Vec::with_capacity(listeners.len());
    for l in listeners {
        guards.push(ws.attach_deadline(*l, deadline).map_err(|e| BusError::Loop(format!("{e:?}")))?);
    }
    let _tick = match tick {
        Some(t) => Some(ws.attach_interval(t).map_err(|e| BusError::Loop(format!("{e:?}")))?),
        None => None,
    };
    // the first call happens at once: inputs may already be queued
    if handler()? == Flow::Stop {
        return Ok(Exit::Done);
    }
    loop {
        let r = ws
            .wait_and_process_once(|_| CallbackProgression::Continue)
            .map_err(|e| BusError::Loop(format!("{e:?}")))?;
        if matches!(r, WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) {
            return Ok(Exit::Terminated);
        }
        // drain every listener (an undrained one wakes the WaitSet again at once; and a
        // notification can be lost, so the deadline path drains too)
        for l in listeners {
            l.try_wait(|_| {}).map_err(|e| BusError::Loop(format!("{e:?}")))?;
        }
        if handler()? == Flow::Stop {
            return Ok(Exit::Done);
        }
    }
}

/// The host's monotonic clock (ns, CLOCK_MONOTONIC): one clock for every process of the host,
/// so a run's epoch and latencies measured across processes compare.
pub fn mono_ns() -> i64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes the timespec we own; CLOCK_MONOTONIC always exists on Linux
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    if rc != 0 {
        return 0;
    }
    ts.tv_sec.saturating_mul(1_000_000_000).saturating_add(ts.tv_nsec)
}

/// A timer's loop (a paced source with no inputs): call `handler`, sleep as long as it asks
/// (`None`: done), repeat. The sleep is a WaitSet's, so SIGINT/SIGTERM end it at once.
pub fn timer_loop(mut handler: impl FnMut() -> Result<Option<Duration>, BusError>) -> Result<Exit, BusError> {
    let ws = WaitSetBuilder::new().create::<ipc::Service>().map_err(|e| BusError::Loop(format!("{e:?}")))?;
    // a WaitSet needs an attachment; this one only bounds the longest sleep
    let _keepalive = ws.attach_interval(Duration::from_secs(1)).map_err(|e| BusError::Loop(format!("{e:?}")))?;
    loop {
        let Some(sleep) = handler()? else { return Ok(Exit::Done) };
        let r = ws
            .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, sleep)
            .map_err(|e| BusError::Loop(format!("{e:?}")))?;
        if matches!(r, WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) {
            return Ok(Exit::Terminated);
        }
    }
}

/// True once SIGINT or SIGTERM arrived (iceoryx2's handler, installed by the first WaitSet or
/// by this call). For loops that do not sleep in a WaitSet (a `--fast` driver streaming).
pub fn termination_requested() -> bool {
    iceoryx2_bb_posix::signal::SignalHandler::termination_requested()
}

/// Remove a finished run's files: `/dev/shm/<prefix>*` and its root folder. Call only when
/// every process of the run has exited.
pub fn remove_run_files(bc: &BusConfig) -> std::io::Result<usize> {
    let mut removed = 0;
    if let Ok(dir) = std::fs::read_dir("/dev/shm") {
        for e in dir.flatten() {
            if e.file_name().to_string_lossy().starts_with(&bc.prefix) {
                std::fs::remove_file(e.path())?;
                removed += 1;
            }
        }
    }
    if StdPath::new(&bc.root).exists() {
        std::fs::remove_dir_all(&bc.root)?;
        removed += 1;
    }
    Ok(removed)
}

/// The run's leftover files (for tests): `/dev/shm/<prefix>*` and the root folder if present.
pub fn run_files(bc: &BusConfig) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(dir) = std::fs::read_dir("/dev/shm") {
        for e in dir.flatten() {
            if e.file_name().to_string_lossy().starts_with(&bc.prefix) {
                out.push(e.path());
            }
        }
    }
    if StdPath::new(&bc.root).exists() {
        out.push(bc.root.clone());
    }
    out
}
