//! A process's node on the run's bus: topics, ports, acknowledgements, dead-node sweeps.

use super::ports::AckSub;
use super::*;

/// A process's connection to the run's bus.
pub struct Bus {
    pub(crate) node: Node<ipc::Service>,
    pub(crate) cfg: Config,
    pub(crate) lossless: bool,
    pub(crate) acker: Rc<Acker>,
}

/// Sends this process's acknowledgements (one publisher for all its subscriptions).
pub(crate) struct Acker {
    pub(crate) node: u64,
    pub(crate) publisher: RefCell<Option<(Publisher<ipc::Service, Ack, ()>, Notifier<ipc::Service>)>>,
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
/// A subscriber silent this long with messages outstanding is taken as gone.
pub(crate) const ACK_STALE: core::time::Duration = core::time::Duration::from_secs(3);
/// Sequence numbers: a publisher instance in the high bits, a counter in the low 40.
pub(crate) const COUNTER_BITS: u32 = 40;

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

pub(crate) fn info<V: NodeView>(v: &V, alive: bool) -> NodeInfo {
    match v.details() {
        Some(d) => NodeInfo { name: d.name().to_string(), pid: d.process_id().value(), alive },
        None => NodeInfo { name: String::new(), pid: 0, alive },
    }
}
