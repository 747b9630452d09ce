//! Typed publishers and subscribers: sequence numbers, credits, the start-up handshake, loss counting.

use super::node::{ACK_STALE, Acker, COUNTER_BITS, REACK};
use super::*;

/// A typed publisher with its notifier; fills in the sequence number.
pub struct Pub<M: Message> {
    pub(crate) publisher: Publisher<ipc::Service, M, ()>,
    pub(crate) notifier: Notifier<ipc::Service>,
    pub(crate) pubsub: PortFactory<ipc::Service, M, ()>,
    pub(crate) seq: u64,
    pub(crate) instance: u64,
    pub(crate) expected: usize,
    pub(crate) acks: Option<AckSub>,
    /// credits apply (lossless run); otherwise the acknowledgements serve the handshake only
    pub(crate) lossless: bool,
    /// credit known without reading the acknowledgements again
    pub(crate) budget: u64,
    /// subscribers at the last [`Pub::serve_late_joiners`]
    pub(crate) seen_subscribers: usize,
}

/// A publisher's view of its subscribers' acknowledgements.
pub(crate) struct AckSub {
    pub(crate) sub: Subscriber<ipc::Service, Ack, ()>,
    pub(crate) listener: Rc<Listener<ipc::Service>>,
    /// node → (counter received, when it said so)
    pub(crate) acked: HashMap<u64, (u64, Instant)>,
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

    /// Connect subscribers that joined since the last send, delivering the topic's history to
    /// them (a publisher that sends rarely calls this on every wake-up, so a late joiner learns
    /// the last message at once).
    pub fn update_connections(&self) -> Result<(), BusError> {
        use iceoryx2::port::update_connections::UpdateConnections as _;
        self.publisher.update_connections().map_err(|e| topic_err(M::TOPIC, "update its connections")(format!("{e:?}")))
    }

    /// Give subscribers that joined since the last call the topic's history at once, and wake
    /// them (for a publisher of rare messages, called on every wake-up; cheap otherwise).
    pub fn serve_late_joiners(&mut self) -> Result<(), BusError> {
        let n = self.subscribers();
        if n != self.seen_subscribers {
            self.seen_subscribers = n;
            self.update_connections()?;
            self.notify()?;
        }
        Ok(())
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
            if super::waiting::terminated(r) {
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
            if super::waiting::terminated(r) {
                return Ok(false);
            }
        }
    }
}

/// A typed subscriber with its listener.
pub struct Sub<M: Message> {
    pub(crate) subscriber: Subscriber<ipc::Service, M, ()>,
    pub(crate) listener: Listener<ipc::Service>,
    pub(crate) acker: Rc<Acker>,
    pub(crate) lossless: bool,
    pub(crate) last_seq: Cell<Option<u64>>,
    /// when this subscriber last acknowledged
    pub(crate) last_ack: Cell<Option<Instant>>,
    /// messages of the current publisher instance that never arrived (a live queue overflowed)
    pub(crate) lost: Cell<u64>,
    /// what the first receive (the one that connects) found: a topic's history, kept for the
    /// first drain
    pub(crate) early: RefCell<Vec<M>>,
}

impl<M: Message> Sub<M> {
    pub(crate) fn receive_raw(&self, max: usize, mut f: impl FnMut(M)) -> Result<usize, BusError> {
        let mut n = 0;
        let mut hello = false;
        while n < max
            && let Some(s) = self.subscriber.receive().map_err(|e| topic_err(M::TOPIC, "receive")(format!("{e:?}")))?
        {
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
        // lossless: tell the publisher how far we got (its flow control), and when idle say it
        // again now and then (an acknowledgement can be lost: see REACK); live, only that a
        // start-up probe arrived (its handshake)
        let repeat = n == 0 && self.lossless && self.last_ack.get().is_none_or(|t| t.elapsed() >= REACK);
        if ((n > 0 && (self.lossless || hello)) || repeat)
            && let Some(seq) = self.last_seq.get()
        {
            self.acker.ack(M::TOPIC, seq);
            self.last_ack.set(Some(Instant::now()));
        }
        Ok(n)
    }

    /// The first receive, which establishes this side of every connection (iceoryx2 0.10);
    /// what it finds (a topic's history delivered already) waits for the first drain.
    pub(crate) fn connect(&self) -> Result<(), BusError> {
        let mut early = Vec::new();
        self.receive_raw(usize::MAX, |m| early.push(m))?;
        *self.early.borrow_mut() = early;
        Ok(())
    }

    /// Everything queued, oldest first; HELLO probes are dropped here.
    pub fn drain(&self, f: impl FnMut(M)) -> Result<usize, BusError> {
        self.drain_up_to(usize::MAX, f)
    }

    /// At most `max` of what is queued, oldest first (HELLO probes dropped, not counted). In
    /// lossless mode what is left is not acknowledged, so its publisher waits: how a consumer
    /// bounds what it holds.
    pub fn drain_up_to(&self, max: usize, mut f: impl FnMut(M)) -> Result<usize, BusError> {
        let early = self.early.take();
        let mut n = 0;
        for m in early.into_iter().filter(|m| m.flags() & flags::HELLO == 0) {
            f(m);
            n += 1;
        }
        Ok(n + self.receive_raw(max.saturating_sub(n), |m| {
            if m.flags() & flags::HELLO == 0 {
                f(m)
            }
        })?)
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
