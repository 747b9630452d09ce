//! The event-time merge with watermarks: a consumer handles an input at time t only when
//! every live stream has reached t, and in (time, stream priority) order, so the result does
//! not depend on the order in which processes happened to deliver.

use std::collections::VecDeque;

#[derive(Debug)]
struct Stream<E> {
    /// (event time, arrival time on the caller's monotonic clock in ns, event)
    queue: VecDeque<(i64, u64, E)>,
    /// time of the last message received (data or heartbeat); every later one is newer
    watermark: i64,
    /// its END arrived (from its source, or sent in its place when the source was lost for
    /// good): no longer waited for
    ended: bool,
    duplicates: u64,
}

/// How a live consumer orders its inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LiveOrder {
    /// The stream's events go on arrival; another stream's event at t waits until the lead
    /// has reached t (a measurement meets the state of its time), the lead's latency untouched.
    Lead(usize),
    /// Event-time order as in replay (every stream reached t), within the budget.
    Ordered,
    /// As [`Ordered`](LiveOrder::Ordered), but the budget never takes an event past the
    /// stream's reach: a measurement waits for the state of its time however long (a filter
    /// cannot fuse a fix against a state from before it).
    OrderedBehind(usize),
}

/// Merges `n` FIFO streams; stream index = priority at equal time (lower first).
#[derive(Debug)]
pub struct Merger<E> {
    streams: Vec<Stream<E>>,
}

impl<E> Merger<E> {
    pub fn new(n: usize) -> Self {
        Self {
            streams: (0..n)
                .map(|_| Stream { queue: VecDeque::new(), watermark: i64::MIN, ended: false, duplicates: 0 })
                .collect(),
        }
    }

    /// A data message. One not newer than the stream's watermark (a restarted source sending
    /// again what was already delivered) is dropped and counted.
    pub fn push(&mut self, stream: usize, t_ns: i64, e: E) {
        self.push_at(stream, t_ns, e, 0);
    }

    /// [`push`](Self::push) noting when the event arrived (live mode's latency budget).
    pub fn push_at(&mut self, stream: usize, t_ns: i64, e: E, arrival_ns: u64) {
        let s = &mut self.streams[stream];
        if t_ns <= s.watermark {
            s.duplicates += 1;
            return;
        }
        s.watermark = t_ns;
        s.queue.push_back((t_ns, arrival_ns, e));
    }

    /// A heartbeat: the stream has nothing up to `t_ns`.
    pub fn heartbeat(&mut self, stream: usize, t_ns: i64) {
        let s = &mut self.streams[stream];
        s.watermark = s.watermark.max(t_ns);
    }

    /// The stream's END.
    pub fn end(&mut self, stream: usize) {
        self.streams[stream].ended = true;
    }

    fn waits_for(s: &Stream<E>) -> bool {
        !s.ended
    }

    /// Time up to which every stream is known: min watermark of the streams still waited for.
    pub fn low_watermark(&self) -> i64 {
        self.streams.iter().filter(|s| Self::waits_for(s)).map(|s| s.watermark).min().unwrap_or(i64::MAX)
    }

    fn head(&self) -> Option<(i64, usize)> {
        self.streams.iter().enumerate().filter_map(|(k, s)| s.queue.front().map(|(t, _, _)| (*t, k))).min()
    }

    /// The next event if it is ready: (stream, time, event).
    pub fn pop(&mut self) -> Option<(usize, i64, E)> {
        let (t, k) = self.head()?;
        if t > self.low_watermark() {
            return None;
        }
        self.pop_stream(k).map(|(t, e)| (k, t, e))
    }

    /// The next event even if some stream has not reached its time (live latency budget).
    pub fn pop_forced(&mut self) -> Option<(usize, i64, E)> {
        let (_, k) = self.head()?;
        self.pop_stream(k).map(|(t, e)| (k, t, e))
    }

    /// Time of the next queued event, ready or not.
    pub fn peek_time(&self) -> Option<(i64, usize)> {
        self.head()
    }

    /// Live: the next event by `order`, where an event that has waited `budget_ns` since it
    /// arrived (and everything older) goes anyway, so a silent stream delays the rest by at most
    /// the budget. `now_ns` and the arrival times are on the caller's monotonic clock.
    pub fn pop_live(&mut self, order: LiveOrder, now_ns: u64, budget_ns: u64) -> Option<(usize, i64, E)> {
        // the newest event time that has waited out the budget (arrivals are in time order
        // within a stream, so the expired events of a stream are a prefix of its queue)
        let expired = self
            .streams
            .iter()
            .filter_map(|s| {
                let n = s.queue.partition_point(|(_, at, _)| now_ns.saturating_sub(*at) >= budget_ns);
                n.checked_sub(1).and_then(|i| s.queue.get(i)).map(|(t, _, _)| *t)
            })
            .max()
            .unwrap_or(i64::MIN);
        let k = match order {
            LiveOrder::Ordered => {
                let (t, k) = self.head()?;
                (t <= self.low_watermark().max(expired)).then_some(k)?
            }
            LiveOrder::OrderedBehind(lead) => {
                let (t, k) = self.head()?;
                let reach = if Self::waits_for(&self.streams[lead]) { self.streams[lead].watermark } else { i64::MAX };
                (t <= self.low_watermark().max(expired.min(reach))).then_some(k)?
            }
            LiveOrder::Lead(lead) => {
                let lead_reached =
                    if Self::waits_for(&self.streams[lead]) { self.streams[lead].watermark } else { i64::MAX };
                let threshold = lead_reached.max(expired);
                self.streams
                    .iter()
                    .enumerate()
                    .filter_map(|(k, s)| s.queue.front().map(|(t, _, _)| (*t, k)))
                    .filter(|(t, k)| *k == lead || *t <= threshold)
                    .min()?
                    .1
            }
        };
        self.pop_stream(k).map(|(t, e)| (k, t, e))
    }

    fn pop_stream(&mut self, k: usize) -> Option<(i64, E)> {
        self.streams[k].queue.pop_front().map(|(t, _, e)| (t, e))
    }

    /// Every stream ended and nothing is queued.
    pub fn finished(&self) -> bool {
        self.streams.iter().all(|s| !Self::waits_for(s) && s.queue.is_empty())
    }

    /// Event time the stream is known to have reached (its last data or heartbeat).
    pub fn watermark(&self, stream: usize) -> i64 {
        self.streams[stream].watermark
    }

    /// Events of the stream waiting in the merger.
    pub fn queued(&self, stream: usize) -> usize {
        self.streams[stream].queue.len()
    }

    /// Whether the stream sent its END.
    pub fn ended(&self, stream: usize) -> bool {
        self.streams[stream].ended
    }

    /// Duplicates dropped per stream.
    pub fn duplicates(&self) -> Vec<u64> {
        self.streams.iter().map(|s| s.duplicates).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn waits_for_the_slowest_stream_and_breaks_ties_by_priority() {
        let mut m = Merger::new(2);
        m.push(1, 10, "gps@10");
        assert!(m.pop().is_none(), "the IMU has not reached 10 yet");
        m.push(0, 10, "imu@10");
        assert_eq!(m.pop(), Some((0, 10, "imu@10")));
        assert_eq!(m.pop(), Some((1, 10, "gps@10")));
        m.push(0, 20, "imu@20");
        assert!(m.pop().is_none(), "GPS may still send something before 20");
        m.heartbeat(1, 25);
        assert_eq!(m.pop(), Some((0, 20, "imu@20")));
        m.end(0);
        m.end(1);
        assert!(m.finished());
    }

    #[test]
    fn live_lead_goes_at_once_and_a_measurement_waits_for_its_state_or_the_budget() {
        let mut m = Merger::new(2);
        m.push_at(1, 10, "gps@10", 0);
        assert!(m.pop_live(LiveOrder::Lead(0), 5, 100).is_none(), "the INS has not reached 10");
        m.push_at(0, 9, "ins@9", 6);
        assert_eq!(m.pop_live(LiveOrder::Lead(0), 6, 100), Some((0, 9, "ins@9")), "the lead does not wait");
        assert!(m.pop_live(LiveOrder::Lead(0), 7, 100).is_none());
        m.push_at(0, 10, "ins@10", 8);
        assert_eq!(m.pop_live(LiveOrder::Lead(0), 8, 100), Some((0, 10, "ins@10")));
        assert_eq!(m.pop_live(LiveOrder::Lead(0), 8, 100), Some((1, 10, "gps@10")));
        // a silent lead holds a measurement back only for the budget
        m.push_at(1, 20, "gps@20", 50);
        assert!(m.pop_live(LiveOrder::Lead(0), 149, 100).is_none());
        assert_eq!(m.pop_live(LiveOrder::Lead(0), 150, 100), Some((1, 20, "gps@20")));
    }

    #[test]
    fn live_ordered_keeps_event_time_order_and_a_silent_stream_costs_at_most_the_budget() {
        let mut m = Merger::new(2);
        m.push_at(0, 10, "ins@10", 0);
        m.push_at(0, 20, "ins@20", 10);
        assert!(m.pop_live(LiveOrder::Ordered, 10, 100).is_none(), "GPS may still send something before 10");
        m.push_at(1, 15, "gps@15", 20);
        assert_eq!(m.pop_live(LiveOrder::Ordered, 20, 100), Some((0, 10, "ins@10")));
        assert_eq!(m.pop_live(LiveOrder::Ordered, 20, 100), Some((1, 15, "gps@15")));
        assert!(m.pop_live(LiveOrder::Ordered, 20, 100).is_none(), "GPS has reached only 15");
        // GPS silent: ins@20 (arrived at 10) goes once it has waited 100
        assert!(m.pop_live(LiveOrder::Ordered, 109, 100).is_none());
        assert_eq!(m.pop_live(LiveOrder::Ordered, 110, 100), Some((0, 20, "ins@20")));
        // a late GPS message older than what went is still delivered, not lost
        m.push_at(1, 18, "gps@18", 120);
        assert_eq!(m.pop_live(LiveOrder::Ordered, 120, 100), Some((1, 18, "gps@18")));
        assert!(m.pop_live(LiveOrder::Ordered, 120, 100).is_none());
    }

    #[test]
    fn live_ordered_behind_a_lead_never_takes_a_measurement_past_the_lead() {
        let mut m = Merger::new(2);
        m.push_at(0, 10, "ins@10", 0);
        m.push_at(1, 15, "gps@15", 0);
        m.push_at(1, 25, "gps@25", 0);
        // GPS reached 25, the states 10: ins@10 goes; gps@15 waits for the states however long
        assert_eq!(m.pop_live(LiveOrder::OrderedBehind(0), 0, 100), Some((0, 10, "ins@10")));
        assert!(m.pop_live(LiveOrder::OrderedBehind(0), 10_000, 100).is_none(), "the states are silent");
        m.push_at(0, 20, "ins@20", 10_000);
        assert_eq!(m.pop_live(LiveOrder::OrderedBehind(0), 10_000, 100), Some((1, 15, "gps@15")));
        assert_eq!(m.pop_live(LiveOrder::OrderedBehind(0), 10_000, 100), Some((0, 20, "ins@20")));
        assert!(m.pop_live(LiveOrder::OrderedBehind(0), 20_000, 100).is_none());
        // a silent measurement stream still costs the states at most the budget
        m.push_at(0, 30, "ins@30", 20_000);
        m.push_at(0, 40, "ins@40", 20_000);
        assert_eq!(m.pop_live(LiveOrder::OrderedBehind(0), 20_000, 100), Some((1, 25, "gps@25")));
        assert!(m.pop_live(LiveOrder::OrderedBehind(0), 20_050, 100).is_none(), "GPS may still send before 30");
        assert_eq!(m.pop_live(LiveOrder::OrderedBehind(0), 20_100, 100), Some((0, 30, "ins@30")));
    }

    proptest! {
        /// Whatever the delivery interleaving, the merged order is the (time, stream) order.
        #[test]
        fn the_order_does_not_depend_on_delivery(times in proptest::collection::vec(proptest::collection::btree_set(0i64..200, 1..20), 3), seed in any::<u64>()) {
            let streams: Vec<Vec<i64>> = times.iter().map(|s| s.iter().copied().collect()).collect();
            let mut expected: Vec<(i64, usize)> = streams.iter().enumerate().flat_map(|(k, v)| v.iter().map(move |t| (*t, k))).collect();
            expected.sort();
            // deliver in a pseudo-random interleaving, popping whatever is ready
            let mut next = [0usize; 3];
            let mut m = Merger::new(3);
            let mut out = Vec::new();
            let mut x = seed;
            while next.iter().zip(&streams).any(|(n, s)| *n < s.len()) {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let k = (x >> 33) as usize % 3;
                if next[k] < streams[k].len() {
                    let t = streams[k][next[k]];
                    m.push(k, t, ());
                    next[k] += 1;
                    if next[k] == streams[k].len() {
                        m.end(k);
                    }
                }
                while let Some((k, t, _)) = m.pop() {
                    out.push((t, k));
                }
            }
            while let Some((k, t, _)) = m.pop() {
                out.push((t, k));
            }
            prop_assert_eq!(out, expected);
        }
    }
}
