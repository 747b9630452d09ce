//! The event-time merge with watermarks: a consumer handles an input at time t only when
//! every live stream has reached t, and in (time, stream priority) order, so the result does
//! not depend on the order in which processes happened to deliver.

use std::collections::VecDeque;

#[derive(Debug)]
struct Stream<E> {
    queue: VecDeque<(i64, E)>,
    /// time of the last message received (data or heartbeat); every later one is newer
    watermark: i64,
    ended: bool,
    /// declared absent (dead): no longer waited for
    dropped: bool,
    duplicates: u64,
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
                .map(|_| Stream {
                    queue: VecDeque::new(),
                    watermark: i64::MIN,
                    ended: false,
                    dropped: false,
                    duplicates: 0,
                })
                .collect(),
        }
    }

    /// A data message. One not newer than the stream's watermark (a restarted source sending
    /// again what was already delivered) is dropped and counted.
    pub fn push(&mut self, stream: usize, t_ns: i64, e: E) {
        let s = &mut self.streams[stream];
        if t_ns <= s.watermark {
            s.duplicates += 1;
            return;
        }
        s.watermark = t_ns;
        s.queue.push_back((t_ns, e));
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

    /// Stop waiting for a stream (its source was declared absent).
    pub fn drop_stream(&mut self, stream: usize) {
        self.streams[stream].dropped = true;
    }

    fn waits_for(s: &Stream<E>) -> bool {
        !s.ended && !s.dropped
    }

    /// Time up to which every stream is known: min watermark of the streams still waited for.
    pub fn low_watermark(&self) -> i64 {
        self.streams.iter().filter(|s| Self::waits_for(s)).map(|s| s.watermark).min().unwrap_or(i64::MAX)
    }

    fn head(&self) -> Option<(i64, usize)> {
        self.streams.iter().enumerate().filter_map(|(k, s)| s.queue.front().map(|(t, _)| (*t, k))).min()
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

    fn pop_stream(&mut self, k: usize) -> Option<(i64, E)> {
        self.streams[k].queue.pop_front()
    }

    /// Every stream ended (or dropped) and nothing is queued.
    pub fn finished(&self) -> bool {
        self.streams.iter().all(|s| !Self::waits_for(s) && s.queue.is_empty())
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

    proptest! {
        /// Whatever the delivery interleaving, the merged order is the (time, stream) order.
        #[test]
        fn the_order_does_not_depend_on_delivery(times in proptest::collection::vec(proptest::collection::btree_set(0i64..200, 1..20), 3), seed in any::<u64>()) {
            let streams: Vec<Vec<i64>> = times.iter().map(|s| s.iter().copied().collect()).collect();
            let mut expected: Vec<(i64, usize)> = streams.iter().enumerate().flat_map(|(k, v)| v.iter().map(move |t| (*t, k))).collect();
            expected.sort();
            // deliver in a pseudo-random interleaving, popping whatever is ready
            let mut next = vec![0usize; 3];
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
