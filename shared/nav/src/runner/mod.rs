//! The one scheduler every consuming stage runs on, in `solve` and in every service: a
//! [`Stage`] (the computation: one input in, some outputs out) behind a [`Runner`] (the
//! schedule: the event-time merge with watermarks, the rule that picks the next input, the
//! correction gate at t + D, flow control, progress). A service is then bus → runner → bus,
//! and the in-process [`Pipeline`](crate::pipeline::Pipeline) is three runners wired together
//! without a bus, so both compute the same thing by construction.
//!
//! The schedule's rules:
//! - **Replay** ([`Order::Replay`]): inputs in (event time, stream priority) order, an input at
//!   t handled only once every stream still waited for has reached t (its data or heartbeat);
//!   a gated stream's input at t only once the feedback (the filter's progress) has reached
//!   t − D; nothing handled while the consumers have no room (the caller's credit).
//! - **Live** ([`Order::Live`], [`Order::Arrival`]): no gate and no credit (a live source does
//!   not wait); the merger's live rules bound what a silent stream costs the others.

pub mod stages;

use crate::merge::{LiveOrder, Merger};
use crate::types::InputError;

/// A computation on one ordered input stream: what a service runs between its bus inputs and
/// its bus outputs.
pub trait Stage {
    /// One input (an enum of the stage's streams).
    type In;
    /// One output.
    type Out;
    /// Handle the input at event time `t_ns`, appending its outputs to `out`. An input it
    /// refuses (bad value, time going backwards) changes nothing and is reported.
    fn on(&mut self, t_ns: i64, input: Self::In, out: &mut Vec<Self::Out>) -> Result<(), InputError>;
}

/// How the next input is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Order {
    /// Replay: event-time order, the gate and the credit applied (deterministic).
    Replay,
    /// Live: the merger's live rule, an input that waited `budget_ns` of wall time going anyway.
    Live { order: LiveOrder, budget_ns: u64 },
    /// Live: on arrival (oldest queued first), waiting for nothing.
    Arrival,
}

/// Why [`Runner::step`] handled nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wait {
    /// No input is ready.
    Idle,
    /// The runner took its share of inputs since the last refill: feed it from the inputs
    /// (the merger holds a bounded share of each stream), then step on.
    Refill,
    /// Replay: the gated stream's next input, at `t_ns`, waits for the feedback to reach
    /// t − D. `announce`: once per such wait, when every other stream is known up to t, the
    /// time through which the gated stream has nothing more (send it on as a heartbeat: the
    /// feedback's producer may then finish through t − D).
    Gated { t_ns: i64, announce: Option<i64> },
    /// Replay: the consumers of the outputs have no room (flow control).
    NoCredit,
}

/// What [`Runner::step`] did.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    /// The input of `stream` at `t_ns` was handled; its outputs are in the caller's buffer.
    /// `Err`: the stage refused it (counted).
    Handled {
        stream: usize,
        t_ns: i64,
        result: Result<(), InputError>,
    },
    Wait(Wait),
}

#[derive(Debug, Clone, Copy)]
struct Gate {
    /// the gated streams, one bit each
    streams: u64,
    delay_ns: i64,
    /// the feedback's progress: done through this time (ns)
    feedback_ns: i64,
    /// the last time announced as the gated stream's heartbeat
    announced_ns: i64,
}

/// Counters of a runner.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RunnerStats {
    /// Inputs handled, per stream.
    pub handled: Vec<u64>,
    /// Inputs the stage refused, per stream.
    pub refused: Vec<u64>,
}

/// The schedule around one stage: see the module documentation.
#[derive(Debug)]
pub struct Runner<E> {
    merger: Merger<E>,
    gate: Option<Gate>,
    /// event time of the last input handled
    done_through: i64,
    /// inputs handled since the last refill, and how many make a share
    since_refill: usize,
    refill_every: usize,
    stats: RunnerStats,
}

impl<E> Runner<E> {
    /// A runner over `streams` input streams (index = priority at equal time).
    pub fn new(streams: usize) -> Self {
        Self {
            merger: Merger::new(streams),
            gate: None,
            done_through: i64::MIN,
            since_refill: 0,
            refill_every: usize::MAX,
            stats: RunnerStats { handled: vec![0; streams], refused: vec![0; streams] },
        }
    }

    /// Ask for a refill ([`Wait::Refill`]) after this many inputs handled.
    pub fn refill_every(mut self, inputs: usize) -> Self {
        self.refill_every = inputs.max(1);
        self
    }

    /// Replay: the input at t of each of `streams` waits for the feedback to reach
    /// t − `delay_ns`.
    pub fn gated(mut self, streams: &[usize], delay_ns: i64) -> Self {
        let streams = streams.iter().filter(|&&k| k < 64).fold(0u64, |m, &k| m | (1 << k));
        self.gate = Some(Gate { streams, delay_ns, feedback_ns: i64::MIN, announced_ns: i64::MIN });
        self
    }

    /// The merge of the inputs (watermarks, queues).
    pub fn merger(&self) -> &Merger<E> {
        &self.merger
    }

    /// The merge, to feed: data, heartbeats, END. Feeding counts as the refill.
    pub fn merger_mut(&mut self) -> &mut Merger<E> {
        self.since_refill = 0;
        &mut self.merger
    }

    /// The feedback's producer is done through `progress_ns` (the gate opens up to it + D).
    pub fn feedback(&mut self, progress_ns: i64) {
        if let Some(g) = &mut self.gate {
            g.feedback_ns = g.feedback_ns.max(progress_ns);
        }
    }

    /// Handle the next input by `order` (see the module documentation). `credit(stream)`:
    /// whether the outputs of an input of that stream have room (replay only). The stage's
    /// outputs are appended to `out`.
    pub fn step<S: Stage<In = E>>(
        &mut self,
        stage: &mut S,
        order: Order,
        now_ns: u64,
        credit: impl FnOnce(usize) -> bool,
        out: &mut Vec<S::Out>,
    ) -> Step {
        if self.since_refill >= self.refill_every {
            return Step::Wait(Wait::Refill);
        }
        let next = match order {
            Order::Replay => match self.merger.peek_time() {
                None => None,
                Some((t, k)) => {
                    if let Some(g) = &mut self.gate
                        && k < 64
                        && g.streams & (1 << k) != 0
                        && g.feedback_ns < t.saturating_sub(g.delay_ns)
                    {
                        let announce = (g.announced_ns < t - 1 && self.merger.low_watermark() >= t).then(|| {
                            g.announced_ns = t - 1;
                            t - 1
                        });
                        return Step::Wait(Wait::Gated { t_ns: t, announce });
                    }
                    if !credit(k) {
                        return Step::Wait(Wait::NoCredit);
                    }
                    self.merger.pop()
                }
            },
            Order::Live { order, budget_ns } => self.merger.pop_live(order, now_ns, budget_ns),
            Order::Arrival => self.merger.pop_forced(),
        };
        let Some((stream, t_ns, input)) = next else { return Step::Wait(Wait::Idle) };
        self.since_refill += 1;
        self.done_through = t_ns;
        self.stats.handled[stream] += 1;
        let result = stage.on(t_ns, input, out);
        if result.is_err() {
            self.stats.refused[stream] += 1;
        }
        Step::Handled { stream, t_ns, result }
    }

    /// How far the stage is done (ns): replay, through the low watermark, or up to the first
    /// input still queued there (the credit or the gate held it: its outputs are still to
    /// come); live, through the last input handled.
    pub fn progress(&self, order: Order) -> i64 {
        match order {
            Order::Replay => {
                let low = self.merger.low_watermark();
                match self.merger.peek_time() {
                    Some((t, _)) if t <= low => t - 1,
                    _ => low,
                }
            }
            Order::Live { .. } | Order::Arrival => self.done_through,
        }
    }

    /// Event time of the last input handled (`i64::MIN` before any).
    pub fn done_through(&self) -> i64 {
        self.done_through
    }

    /// Every stream ended and every input handled.
    pub fn finished(&self) -> bool {
        self.merger.finished()
    }

    pub fn stats(&self) -> &RunnerStats {
        &self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Echoes its input's time; refuses odd values.
    struct Echo;
    impl Stage for Echo {
        type In = i64;
        type Out = i64;
        fn on(&mut self, t_ns: i64, input: i64, out: &mut Vec<i64>) -> Result<(), InputError> {
            if input % 2 == 1 {
                return Err(InputError::NonFinite { sensor: "test", t_ns, what: "odd value" });
            }
            out.push(t_ns);
            Ok(())
        }
    }

    fn drain(r: &mut Runner<i64>, order: Order) -> (Vec<i64>, Wait) {
        let mut out = Vec::new();
        loop {
            match r.step(&mut Echo, order, 0, |_| true, &mut out) {
                Step::Handled { .. } => {}
                Step::Wait(w) => return (out, w),
            }
        }
    }

    #[test]
    fn replay_waits_for_every_stream_and_reports_progress() {
        let mut r = Runner::new(2);
        r.merger_mut().push(0, 10, 0);
        r.merger_mut().push(0, 20, 0);
        assert_eq!(drain(&mut r, Order::Replay), (vec![], Wait::Idle), "stream 1 has not reached 10");
        assert_eq!(r.progress(Order::Replay), i64::MIN);
        r.merger_mut().heartbeat(1, 15);
        assert_eq!(drain(&mut r, Order::Replay), (vec![10], Wait::Idle));
        assert_eq!(r.progress(Order::Replay), 15, "nothing more can come before 15");
        r.merger_mut().end(1);
        assert_eq!(drain(&mut r, Order::Replay).0, vec![20]);
        r.merger_mut().end(0);
        assert!(r.finished());
    }

    #[test]
    fn the_gate_holds_a_stream_until_the_feedback_reaches_t_minus_d_and_announces_once() {
        let mut r = Runner::new(2).gated(&[0], 5);
        r.merger_mut().push(0, 10, 0);
        r.merger_mut().push(1, 12, 0);
        let (out, w) = drain(&mut r, Order::Replay);
        assert!(out.is_empty());
        assert_eq!(w, Wait::Gated { t_ns: 10, announce: Some(9) }, "every stream reached 10: say so");
        assert_eq!(drain(&mut r, Order::Replay).1, Wait::Gated { t_ns: 10, announce: None }, "said once");
        assert_eq!(r.progress(Order::Replay), 9, "the gated input is still to come");
        r.feedback(4);
        assert!(drain(&mut r, Order::Replay).0.is_empty(), "feedback through 4 < 10 − 5");
        r.feedback(5);
        assert_eq!(drain(&mut r, Order::Replay).0, vec![10], "then only the gated stream's input at 10");
        // live: no gate
        r.merger_mut().push(0, 30, 0);
        assert_eq!(drain(&mut r, Order::Arrival).0, vec![12, 30]);
    }

    #[test]
    fn no_credit_holds_the_input_and_a_refill_is_asked_for_after_a_share() {
        let mut r = Runner::new(1).refill_every(2);
        for t in [2, 4, 6] {
            r.merger_mut().push(0, t, 0);
        }
        r.merger_mut().end(0);
        let mut out = Vec::new();
        assert_eq!(r.step(&mut Echo, Order::Replay, 0, |_| false, &mut out), Step::Wait(Wait::NoCredit));
        assert!(out.is_empty());
        assert_eq!(drain(&mut r, Order::Replay), (vec![2, 4], Wait::Refill));
        r.merger_mut();
        assert_eq!(drain(&mut r, Order::Replay), (vec![6], Wait::Idle), "fed again: the rest");
    }

    #[test]
    fn a_refused_input_is_counted_per_stream_and_changes_nothing() {
        let mut r = Runner::new(2);
        r.merger_mut().push(0, 1, 1);
        r.merger_mut().push(1, 2, 2);
        r.merger_mut().end(0);
        r.merger_mut().end(1);
        let mut out = Vec::new();
        assert!(matches!(
            r.step(&mut Echo, Order::Replay, 0, |_| true, &mut out),
            Step::Handled { stream: 0, t_ns: 1, result: Err(_) }
        ));
        assert!(out.is_empty());
        assert!(matches!(
            r.step(&mut Echo, Order::Replay, 0, |_| true, &mut out),
            Step::Handled { stream: 1, t_ns: 2, result: Ok(()) }
        ));
        assert_eq!(out, vec![2]);
        assert_eq!(r.stats().refused, vec![1, 0]);
        assert_eq!(r.stats().handled, vec![1, 1]);
        assert_eq!(r.progress(Order::Arrival), 2);
    }
}
