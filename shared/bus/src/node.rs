//! A process's node on the run's bus: topics, ports, acknowledgements, dead-node sweeps.

use super::ports::AckSub;
use super::*;
use iceoryx2::port::listener::ListenerCreateError;
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::service::builder::event::{EventOpenError, EventOpenOrCreateError};
use iceoryx2::service::builder::publish_subscribe::{PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError};

/// A topic's publish-subscribe and event services.
pub(crate) type Services<M> =
    (PortFactory<ipc::Service, M, ()>, iceoryx2::service::port_factory::event::PortFactory<ipc::Service>);

/// How a topic's services are sized.
pub(crate) struct Shape {
    /// each subscriber's queue (messages)
    buffer: usize,
    /// subscribers and listeners (and, for the acknowledgement topic, publishers)
    ports: usize,
    nodes: usize,
    /// drop the oldest when a queue is full (live) instead of holding the publisher back
    safe_overflow: bool,
    /// a data topic: at most MAX_PUBLISHERS publishers, and an event when one dies
    dead_event: bool,
    /// samples kept for late joiners
    history: usize,
}

/// A process's connection to the run's bus.
pub struct Bus {
    pub(crate) node: Node<ipc::Service>,
    pub(crate) cfg: Config,
    pub(crate) lossless: bool,
    /// Subscribers each data topic admits (`run.max_subscribers`).
    pub(crate) max_subscribers: usize,
    pub(crate) acker: Rc<Acker>,
}

/// The acknowledgement topic's publisher and its event notifier, once opened.
pub(crate) type AckPort = (Publisher<ipc::Service, Ack, ()>, Notifier<ipc::Service>);

/// Sends this process's acknowledgements (one publisher for all its subscriptions).
pub(crate) struct Acker {
    pub(crate) node: u64,
    pub(crate) publisher: RefCell<Option<AckPort>>,
    pub(crate) seq: Cell<u64>,
}

impl Acker {
    pub(crate) fn ack(&self, topic: &'static str, received: u64) {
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
/// An idle lossless subscriber repeats its last acknowledgement this often. Every process
/// acknowledges on one topic, and iceoryx2 keeps one queue per connection, so a node's
/// acknowledgements of all its topics share the queue towards each publisher, which drops its
/// oldest entries when that publisher reads late (a loaded machine): the last acknowledgement
/// of the publisher's own topic could be among them, and it would then wait for credit that
/// nobody sends again.
pub(crate) const REACK: core::time::Duration = core::time::Duration::from_millis(50);
/// Queue of the acknowledgement topic, per subscriber.
const ACK_BUFFER: usize = 1024;
/// A subscriber silent this long with messages outstanding is taken as gone.
pub(crate) const ACK_STALE: core::time::Duration = core::time::Duration::from_secs(3);
/// Sequence numbers: a publisher instance in the high bits, a counter in the low 40.
pub(crate) const COUNTER_BITS: u32 = strapnav_msgs::SEQ_COUNTER_BITS;

pub(crate) fn fnv(bytes: &[u8]) -> u64 {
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
            max_subscribers: bc.max_subscribers,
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

    /// The acknowledgement topic: every process of the run publishes and subscribes it.
    fn ack_service(&self) -> Result<Services<Ack>, BusError> {
        // every process of the run and every watcher of it that subscribes with this crate
        let ports = self.data_topic_nodes();
        self.open_services::<Ack>(Shape {
            buffer: ACK_BUFFER,
            ports,
            nodes: ports,
            safe_overflow: true,
            dead_event: false,
            history: 0,
        })
    }

    /// Nodes a data topic admits: its subscribers' and [`MAX_NODES`] more (publishers, watchers).
    pub(crate) fn data_topic_nodes(&self) -> usize {
        self.max_subscribers + MAX_NODES
    }

    /// Whether `M`'s topic delivers losslessly in this run (`--fast`, and not a topic that
    /// never blocks).
    pub(crate) fn lossless_for<M: Message>(&self) -> bool {
        self.lossless && !M::NEVER_BLOCKS
    }

    /// A data topic of the run.
    fn service<M: Message>(&self) -> Result<Services<M>, BusError> {
        self.open_services::<M>(Shape {
            buffer: BUFFER,
            ports: self.max_subscribers,
            nodes: self.data_topic_nodes(),
            safe_overflow: !self.lossless_for::<M>(),
            dead_event: true,
            history: M::HISTORY,
        })
    }

    /// The publish-subscribe service of `M` and the event service of the same name.
    fn open_services<M: Message>(&self, shape: Shape) -> Result<Services<M>, BusError> {
        let err = |what: &'static str| move |e: String| BusError::Topic { topic: M::TOPIC, what, message: e };
        let name: ServiceName = M::TOPIC.try_into().map_err(|e| err("name the service")(format!("{e:?}")))?;
        let publishers = if shape.dead_event { M::MAX_PUBLISHERS.max(MAX_PUBLISHERS) } else { shape.ports };
        let pubsub = self
            .node
            .service_builder(&name)
            .publish_subscribe::<M>()
            .history_size(shape.history)
            .subscriber_max_buffer_size(shape.buffer)
            .subscriber_max_borrowed_samples(4)
            .max_publishers(publishers)
            .max_subscribers(shape.ports)
            .max_nodes(shape.nodes)
            .enable_safe_overflow(shape.safe_overflow)
            .open_or_create()
            .map_err(|e| match e {
                PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                    PublishSubscribeOpenError::ExceedsMaxNumberOfNodes,
                ) => BusError::Full { topic: M::TOPIC, what: "node", max: shape.nodes },
                e => err("open the publish-subscribe service")(format!("{e:?}")),
            })?;
        // same name, event pattern: who sent what (and, for data topics, who died)
        let builder = self
            .node
            .service_builder(&name)
            .event()
            .max_notifiers(publishers * 2)
            .max_listeners(shape.ports)
            .max_nodes(shape.nodes);
        let builder = if shape.dead_event { builder.notifier_dead_event(EV_NOTIFIER_DEAD) } else { builder };
        let event = builder.open_or_create().map_err(|e| match e {
            EventOpenOrCreateError::EventOpenError(EventOpenError::ExceedsMaxNumberOfNodes) => {
                BusError::Full { topic: M::TOPIC, what: "node", max: shape.nodes }
            }
            e => err("open the event service")(format!("{e:?}")),
        })?;
        Ok((pubsub, event))
    }

    /// A publisher of `M` expecting `expected_subscribers` (for the handshake).
    pub fn publisher<M: Message>(&self, expected_subscribers: usize) -> Result<Pub<M>, BusError> {
        let (pubsub, event) = self.service::<M>()?;
        let lossless = self.lossless_for::<M>();
        let strategy =
            if lossless { BackpressureStrategy::RetryUntilDelivered } else { BackpressureStrategy::DiscardData };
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
                .buffer_size(ACK_BUFFER)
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
            lossless,
            budget: 0,
            seen_subscribers: 0,
        })
    }

    /// A subscriber of `M`.
    pub fn subscriber<M: Message>(&self) -> Result<Sub<M>, BusError> {
        let (pubsub, event) = self.service::<M>()?;
        self.subscribe_to(&pubsub, &event, BUFFER)
    }

    /// A subscriber and its listener on a topic's services, connected: its first receive
    /// establishes this side of every connection (0.10), and keeps what it finds.
    pub(crate) fn subscribe_to<M: Message>(
        &self,
        pubsub: &PortFactory<ipc::Service, M, ()>,
        event: &iceoryx2::service::port_factory::event::PortFactory<ipc::Service>,
        buffer: usize,
    ) -> Result<Sub<M>, BusError> {
        let subscriber = pubsub.subscriber_builder().buffer_size(buffer).create().map_err(|e| match e {
            SubscriberCreateError::ExceedsMaxSupportedSubscribers => {
                BusError::Full { topic: M::TOPIC, what: "subscriber", max: pubsub.static_config().max_subscribers() }
            }
            e => topic_err(M::TOPIC, "create the subscriber")(format!("{e:?}")),
        })?;
        let listener = event.listener_builder().create().map_err(|e| match e {
            ListenerCreateError::ExceedsMaxSupportedListeners => {
                BusError::Full { topic: M::TOPIC, what: "listener", max: event.static_config().max_listeners() }
            }
            e => topic_err(M::TOPIC, "create the listener")(format!("{e:?}")),
        })?;
        let sub = Sub {
            subscriber,
            listener,
            acker: Rc::clone(&self.acker),
            lossless: self.lossless_for::<M>(),
            last_seq: Cell::new(None),
            last_ack: Cell::new(None),
            lost: Cell::new(0),
            early: RefCell::new(Vec::new()),
        };
        sub.connect()?;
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

pub(crate) fn info<V: NodeView>(v: &V, alive: bool) -> NodeInfo {
    match v.details() {
        Some(d) => NodeInfo { name: d.name().to_string(), pid: d.process_id().value(), alive },
        None => NodeInfo { name: String::new(), pid: 0, alive },
    }
}
