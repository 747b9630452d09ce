//! Live runs: whether the strapdown or the filter has stalled, judged from when each was last
//! heard (wall time, on the caller's monotonic clock) and how far it has got (event time). A
//! `--fast` replay never stalls in this sense (each stage waits for the other), so only live
//! runs use it. Pure: the caller says when it heard what, and asks at any time.

use crate::supervisor::Stage;

#[derive(Debug, Clone, Copy)]
struct Heard {
    /// wall time (ns, the caller's monotonic clock)
    wall_ns: i64,
    /// event time reached (ns)
    t_ns: i64,
}

/// What [`Liveness::check`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Change {
    /// The stage stalled; FAULT from this event time.
    Stalled(Stage, i64),
    /// The stage caught up at this event time.
    Resumed(Stage, i64),
}

#[derive(Debug, Clone)]
pub struct Liveness {
    bound_ns: i64,
    delay_ns: i64,
    ins: Option<Heard>,
    filter: Option<Heard>,
    ins_ended: bool,
    filter_ended: bool,
    stalled: [bool; 2],
}

fn k(stage: Stage) -> usize {
    match stage {
        Stage::Strapdown => 0,
        Stage::Filter => 1,
    }
}

impl Liveness {
    /// `bound_s`: silence (wall time) that is a stall; `delay_ns`: the correction delay D (the
    /// filter is that far behind the strapdown by design; `NavConfig::correction_delay_ns`).
    pub fn new(bound_s: f64, delay_ns: i64) -> Self {
        Self {
            bound_ns: crate::config::duration_ns(bound_s),
            delay_ns,
            ins: None,
            filter: None,
            ins_ended: false,
            filter_ended: false,
            stalled: [false; 2],
        }
    }

    /// The strapdown's states reached `t_ns`, heard at `wall_ns`.
    pub fn ins(&mut self, wall_ns: i64, t_ns: i64) {
        self.ins = Some(Heard { wall_ns, t_ns });
    }

    /// The filter is done through `t_ns` (an output or a heartbeat), heard at `wall_ns`.
    pub fn filter(&mut self, wall_ns: i64, t_ns: i64) {
        self.filter = Some(Heard { wall_ns, t_ns });
    }

    /// `stage` reached `t_ns` (its states, or its progress), heard at `wall_ns`.
    pub fn heard(&mut self, stage: Stage, wall_ns: i64, t_ns: i64) {
        match stage {
            Stage::Strapdown => self.ins(wall_ns, t_ns),
            Stage::Filter => self.filter(wall_ns, t_ns),
        }
    }

    /// The silence (wall time, s) that is a stall.
    pub fn bound_s(&self) -> f64 {
        self.bound_ns as f64 / 1e9
    }

    /// A stream ended (END): its silence from then on is not a stall.
    pub fn ended(&mut self, stage: Stage) {
        match stage {
            Stage::Strapdown => self.ins_ended = true,
            Stage::Filter => self.filter_ended = true,
        }
    }

    pub fn is_stalled(&self, stage: Stage) -> bool {
        self.stalled[k(stage)]
    }

    /// Stalls and resumptions as of `now_ns` (wall).
    pub fn check(&mut self, now_ns: i64) -> Vec<Change> {
        let mut out = Vec::new();
        let Some(ins) = self.ins else { return out };
        let silent = |h: Heard| now_ns.saturating_sub(h.wall_ns) > self.bound_ns;
        // the strapdown: its states stopped
        let sd = k(Stage::Strapdown);
        if !self.stalled[sd] && !self.ins_ended && silent(ins) {
            self.stalled[sd] = true;
            out.push(Change::Stalled(Stage::Strapdown, ins.t_ns.saturating_add(1)));
        } else if self.stalled[sd] && !silent(ins) {
            self.stalled[sd] = false;
            out.push(Change::Resumed(Stage::Strapdown, ins.t_ns));
        }
        // the filter: silent while the strapdown has states it has not done
        let f = k(Stage::Filter);
        // (times are i64::MIN before a stream has said where it is: saturating arithmetic)
        if let Some(filter) = self.filter {
            let lag = ins.t_ns.saturating_sub(filter.t_ns);
            let behind = lag > self.delay_ns;
            if !self.stalled[f] && !self.filter_ended && silent(filter) && !silent(ins) && behind {
                self.stalled[f] = true;
                // the first rows that lack a correction they should have had
                out.push(Change::Stalled(Stage::Filter, filter.t_ns.saturating_add(self.delay_ns).min(ins.t_ns)));
            } else if self.stalled[f] && !silent(filter) && lag <= self.delay_ns.saturating_mul(2) {
                self.stalled[f] = false;
                out.push(Change::Resumed(Stage::Filter, ins.t_ns));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: i64 = 1_000_000;

    #[test]
    fn a_silent_filter_behind_flowing_states_is_stalled_until_it_catches_up() {
        let mut l = Liveness::new(0.5, 50 * MS);
        // both flowing: 100 Hz states, the filter a few ms behind
        for i in 0..100 {
            l.ins(i * 10 * MS, i * 10 * MS);
            l.filter(i * 10 * MS, i * 10 * MS - 3 * MS);
            assert!(l.check(i * 10 * MS).is_empty());
        }
        // the filter stops at t = 0.987 s; the states go on
        let last = 990 * MS - 3 * MS;
        for i in 100..160 {
            l.ins(i * 10 * MS, i * 10 * MS);
            let c = l.check(i * 10 * MS);
            if i * 10 * MS - 990 * MS <= 500 * MS {
                assert!(c.is_empty(), "{i}: {c:?}");
            } else if !c.is_empty() {
                assert_eq!(c, vec![Change::Stalled(Stage::Filter, last + 50 * MS)]);
            }
        }
        assert!(l.is_stalled(Stage::Filter));
        // back, but still catching up: not yet
        l.filter(1600 * MS, 1000 * MS);
        assert!(l.check(1600 * MS).is_empty());
        l.filter(1610 * MS, 1590 * MS);
        l.ins(1610 * MS, 1600 * MS);
        assert_eq!(l.check(1610 * MS), vec![Change::Resumed(Stage::Filter, 1600 * MS)]);
    }

    #[test]
    fn silent_states_are_a_strapdown_stall_not_a_filter_one_and_an_end_is_neither() {
        let mut l = Liveness::new(0.5, 50 * MS);
        l.ins(0, 0);
        l.filter(0, 0);
        assert_eq!(l.check(600 * MS), vec![Change::Stalled(Stage::Strapdown, 1)]);
        l.ins(700 * MS, 10 * MS);
        assert_eq!(l.check(700 * MS), vec![Change::Resumed(Stage::Strapdown, 10 * MS)]);
        l.ended(Stage::Strapdown);
        l.ended(Stage::Filter);
        assert!(l.check(10_000 * MS).is_empty());
    }

    #[test]
    fn streams_that_have_not_said_where_they_are_do_not_overflow() {
        let mut l = Liveness::new(0.5, 50 * MS);
        l.ins(0, i64::MAX);
        l.filter(0, i64::MIN);
        assert!(l.check(i64::MAX).iter().all(|c| matches!(c, Change::Stalled(..))));
        l.ins(i64::MAX, i64::MIN);
        let _ = l.check(i64::MIN);
    }
}
