//! What a restarted supervisor needs to go on from the mode it published instead of STARTUP:
//! the mode machine's whole state (it is small). Its changes still to publish are not part of
//! it: a checkpoint is taken after they went out.

use super::{Fault, Supervisor};
use crate::messages::Mode;
use serde::{Deserialize, Serialize};

/// The mode machine after the input at `t_ns`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    pub t_ns: i64,
    pub mode: Mode,
    pub align_epoch: u32,
    pub last_good_fix_ns: Option<i64>,
    pub consecutive_rejections: u32,
    pub last_ins_ns: Option<i64>,
    pub before_fault: Option<Mode>,
    pub fault: Option<Fault>,
    pub last_change_ns: i64,
    pub seen_gps: bool,
    pub awaiting_fusion: bool,
    pub last_fused_ns: Option<i64>,
}

/// Why a checkpoint cannot be resumed from.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ResumeError {
    #[error("the checkpoint's mode is {0:?} with no fault")]
    FaultWithoutReason(Mode),
}

impl Supervisor {
    /// The mode machine's state, after the input at `t_ns`.
    pub fn checkpoint(&self, t_ns: i64) -> Checkpoint {
        Checkpoint {
            t_ns,
            mode: self.mode,
            align_epoch: self.align_epoch,
            last_good_fix_ns: self.last_good_fix_ns,
            consecutive_rejections: self.consecutive_rejections,
            last_ins_ns: self.last_ins_ns,
            before_fault: self.before_fault,
            fault: self.fault,
            last_change_ns: self.last_change_ns,
            seen_gps: self.seen_gps,
            awaiting_fusion: self.awaiting_fusion,
            last_fused_ns: self.last_fused_ns,
        }
    }

    /// Go on from `c` (a restart): the mode and everything that decides the next change. The
    /// time the supervisor was away is not judged (it saw none of it: the states and fixes of
    /// that time went by): the IMU's and the GPS's deadlines start again at its next input, so
    /// its absence raises neither IMU_STALE nor a GPS timeout it could not see. (Its death and
    /// restart are reported on `sys/health`.)
    pub fn resume(&mut self, c: &Checkpoint) -> Result<(), ResumeError> {
        if c.mode == Mode::Fault && c.fault.is_none() {
            return Err(ResumeError::FaultWithoutReason(c.mode));
        }
        self.mode = c.mode;
        self.align_epoch = c.align_epoch;
        self.last_good_fix_ns = c.last_good_fix_ns;
        self.consecutive_rejections = c.consecutive_rejections;
        self.last_ins_ns = c.last_ins_ns;
        self.before_fault = c.before_fault;
        self.fault = c.fault;
        self.last_change_ns = c.last_change_ns;
        self.seen_gps = c.seen_gps;
        self.awaiting_fusion = c.awaiting_fusion;
        self.last_fused_ns = c.last_fused_ns;
        self.changes.clear();
        self.rebase_deadlines = true;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::NavConfig;
    use crate::messages::{InsPhase, InsState, Reason};
    use crate::types::GpsFix;

    fn ins(t_s: f64) -> InsState {
        InsState { phase: InsPhase::Navigating, align_epoch: 1, dt_s: 0.01, ..InsState::waiting((t_s * 1e9) as i64) }
    }

    fn fix(t_s: f64) -> GpsFix {
        GpsFix { valid: true, hacc_m: Some(2.0), ..GpsFix::no_fix((t_s * 1e9) as i64) }
    }

    #[test]
    fn a_resumed_supervisor_goes_on_from_its_mode_and_judges_the_time_it_was_away() {
        let cfg = NavConfig::default();
        let mut a = Supervisor::new(&cfg);
        a.on_gps(&fix(0.5));
        a.on_ins(&ins(1.0));
        assert_eq!(a.mode(), Mode::Nav);
        let c = a.checkpoint(1_000_000_000);
        // a fresh one says nothing more than STARTUP; the resumed one is navigating
        let mut b = Supervisor::new(&cfg);
        b.resume(&c).unwrap();
        assert_eq!(b.mode(), Mode::Nav);
        b.on_ins(&ins(1.1));
        assert_eq!(b.take_changes().count(), 0, "no second alignment, no change");
        // away for 4 s: not judged (neither IMU silence nor a GPS timeout it could not see)
        let mut c2 = Supervisor::new(&cfg);
        c2.resume(&c).unwrap();
        c2.on_ins(&ins(5.0));
        assert_eq!(c2.take_changes().count(), 0, "the time away is not judged");
        // the deadlines start again there: no fix for 1.5 s after → OUTAGE at 6.5 s
        for k in 1..20 {
            c2.on_ins(&ins(5.0 + f64::from(k) * 0.1));
        }
        let changes: Vec<_> = c2.take_changes().collect();
        assert_eq!(changes.len(), 1, "{changes:?}");
        assert_eq!(
            (changes[0].mode, changes[0].reason, changes[0].t_ns),
            (Mode::Outage, Reason::GpsTimeout, 6_500_000_000)
        );
        // a checkpoint that is not one is refused and changes nothing
        let mut bad = c.clone();
        bad.mode = Mode::Fault;
        let mut d = Supervisor::new(&cfg);
        assert!(d.resume(&bad).is_err());
        assert_eq!(d.mode(), Mode::Startup);
    }
}
