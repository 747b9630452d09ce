//! The supervisor's mode machine, as a pure state transition: STARTUP → ALIGN → NAV ⇄ OUTAGE,
//! and FAULT. It follows the strapdown (alignment), the GPS stream (validity, accuracy,
//! timeout) and the filter (rejections, divergence), all in event time: a GPS timeout is
//! stamped at the last fix's time plus the timeout, whenever it is noticed.

pub mod checkpoint;

use crate::config::NavConfig;
use crate::messages::{EkfOutput, InsPhase, InsState, Mode, ModeChange, Reason};
use crate::types::GpsFix;

pub struct Supervisor {
    cfg: NavConfig,
    timeout_ns: i64,
    stale_ns: i64,
    rejections_for_outage: u32,
    mode: Mode,
    align_epoch: u32,
    last_good_fix_ns: Option<i64>,
    consecutive_rejections: u32,
    last_ins_ns: Option<i64>,
    /// mode to return to when a fault clears
    before_fault: Option<Mode>,
    /// why the mode is FAULT (which decides what clears it)
    fault: Option<Fault>,
    /// event time of the last transition: transitions never go back in time, even when a
    /// late input (a fix delayed past a deadline already declared, in live runs) causes one
    last_change_ns: i64,
    changes: Vec<ModeChange>,
    /// a valid fix has been seen (even one too inaccurate to use)
    seen_gps: bool,
    /// the filter came back from a stall and has not fused a fix since: the solution is its
    /// prediction, so OUTAGE until it has (a good fix alone does not make NAV then)
    awaiting_fusion: bool,
    /// event time of the last filter output that fused a fix
    last_fused_ns: Option<i64>,
    /// resumed from a checkpoint and no input since: the deadlines start again at the next
    /// input (the time it was away is not judged: it saw nothing of it)
    rebase_deadlines: bool,
}

/// A stage of the navigation whose liveness the supervisor watches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Stage {
    Strapdown,
    Filter,
}

/// Why the mode is FAULT.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Fault {
    /// No IMU sample for `imu_stale_s` of event time: cleared by the next state.
    ImuStale,
    /// A stage stopped making progress (live): cleared when it catches up.
    Stalled(Stage),
    /// The filter diverged: not cleared.
    Diverged,
}

/// The GPS stream's state, as the supervisor judges it (the run's status).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GpsState {
    /// No good fix yet.
    Waiting,
    /// Good fixes within the timeout.
    Valid,
    /// Timed out, no fix reported, or accuracy too poor.
    Lost,
    /// The filter rejects its fixes repeatedly.
    Rejected,
}

impl Supervisor {
    pub fn new(cfg: &NavConfig) -> Self {
        Self {
            cfg: cfg.clone(),
            timeout_ns: cfg.gps_timeout_ns(),
            stale_ns: crate::config::duration_ns(cfg.supervisor.imu_stale_s),
            rejections_for_outage: cfg.supervisor.rejections_for_outage.max(1),
            mode: Mode::Startup,
            align_epoch: 0,
            last_good_fix_ns: None,
            consecutive_rejections: 0,
            last_ins_ns: None,
            before_fault: None,
            fault: None,
            last_change_ns: i64::MIN,
            changes: Vec::new(),
            seen_gps: false,
            awaiting_fusion: false,
            last_fused_ns: None,
            rebase_deadlines: false,
        }
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The GPS stream as the mode machine sees it at `t_ns`.
    pub fn gps_state(&self, t_ns: i64) -> GpsState {
        match self.last_good_fix_ns {
            None if self.seen_gps => GpsState::Lost,
            None => GpsState::Waiting,
            Some(_) if self.consecutive_rejections >= self.rejections_for_outage => GpsState::Rejected,
            Some(_) if self.gps_good(t_ns) => GpsState::Valid,
            Some(_) => GpsState::Lost,
        }
    }

    /// Event time of the last good fix.
    pub fn last_good_fix_ns(&self) -> Option<i64> {
        self.last_good_fix_ns
    }

    /// Transitions since the last call.
    pub fn take_changes(&mut self) -> std::vec::Drain<'_, ModeChange> {
        self.changes.drain(..)
    }

    fn set(&mut self, t_ns: i64, mode: Mode, reason: Reason) {
        let t_ns = t_ns.max(self.last_change_ns);
        self.last_change_ns = t_ns;
        self.mode = mode;
        self.changes.push(ModeChange { t_ns, mode, reason });
    }

    fn gps_good(&self, t_ns: i64) -> bool {
        self.cfg.gps_present(self.last_good_fix_ns, t_ns) && self.consecutive_rejections < self.rejections_for_outage
    }

    /// Deadlines reached by `t_ns`: GPS timeout, IMU silence. A deadline counts at its instant,
    /// so an event at exactly that time sees it (and the row of that time carries it, in the
    /// in-process and the distributed pipeline alike).
    pub fn advance(&mut self, t_ns: i64) {
        if std::mem::take(&mut self.rebase_deadlines) {
            if let Some(l) = &mut self.last_ins_ns {
                *l = (*l).max(t_ns);
            }
            if let Some(f) = &mut self.last_good_fix_ns {
                *f = (*f).max(t_ns);
            }
        }
        if self.mode == Mode::Nav
            && let Some(f) = self.last_good_fix_ns
            && !self.cfg.gps_present(Some(f), t_ns)
        {
            self.set(f + self.timeout_ns, Mode::Outage, Reason::GpsTimeout);
        }
        if let Some(last) = self.last_ins_ns
            && t_ns - last >= self.stale_ns
            && self.fault.is_none()
            && self.mode != Mode::Startup
        {
            self.enter_fault(last + self.stale_ns, Fault::ImuStale, Reason::ImuStale);
        }
    }

    fn enter_fault(&mut self, t_ns: i64, fault: Fault, reason: Reason) {
        self.before_fault = Some(self.mode);
        self.fault = Some(fault);
        self.set(t_ns, Mode::Fault, reason);
    }

    /// Leave a fault for the mode it interrupted (NAV or OUTAGE as the GPS now is).
    fn leave_fault(&mut self, t_ns: i64, reason: Reason) {
        let back = match self.before_fault.take().unwrap_or(Mode::Align) {
            Mode::Nav | Mode::Outage if self.gps_good(t_ns) && !self.awaiting_fusion => Mode::Nav,
            Mode::Nav | Mode::Outage => Mode::Outage,
            m => m,
        };
        self.fault = None;
        self.set(t_ns, back, reason);
    }

    /// Live: `stage` stopped making progress; FAULT from `t_ns` (the first event time its
    /// silence left wrong) until [`on_resumed`](Self::on_resumed). A fault already declared
    /// stays the one reported.
    pub fn on_stalled(&mut self, t_ns: i64, stage: Stage) {
        // the IMU's silence, seen in event time first, was the strapdown's: say so
        if stage == Stage::Strapdown && self.fault == Some(Fault::ImuStale) {
            self.fault = Some(Fault::Stalled(stage));
            self.set(t_ns, Mode::Fault, Reason::StrapdownStalled);
            return;
        }
        if self.fault.is_none() && self.mode != Mode::Startup {
            let reason = match stage {
                Stage::Strapdown => Reason::StrapdownStalled,
                Stage::Filter => Reason::FilterStalled,
            };
            self.enter_fault(t_ns, Fault::Stalled(stage), reason);
        }
    }

    /// Live: `stage` has caught up at `t_ns`. A filter back from a stall that has not fused a
    /// fix within the GPS timeout before `t_ns` (what it missed while stopped may have been lost
    /// on the way) has corrected nothing yet: OUTAGE, its prediction, until its first fused fix
    /// makes NAV. (Its catching up may have fused fixes already: their outputs can arrive
    /// before the supervisor sees it caught up.)
    pub fn on_resumed(&mut self, t_ns: i64, stage: Stage) {
        if self.fault == Some(Fault::Stalled(stage)) {
            match stage {
                Stage::Strapdown => self.leave_fault(t_ns, Reason::StrapdownResumed),
                Stage::Filter => {
                    let navigating = matches!(self.before_fault, Some(Mode::Nav | Mode::Outage));
                    let fused = self.last_fused_ns.is_some_and(|f| t_ns - f < self.timeout_ns);
                    if navigating && fused {
                        self.leave_fault(t_ns, Reason::FilterCorrected);
                    } else {
                        // OUTAGE until a fused fix (leave_fault sees it awaited)
                        self.awaiting_fusion = navigating;
                        self.leave_fault(t_ns, Reason::FilterResumed);
                    }
                }
            }
        }
    }

    /// An INS state (the strapdown's alignment phase; the IMU's heartbeat).
    pub fn on_ins(&mut self, s: &InsState) {
        // a restarted strapdown's first state: the states missing since were its absence, so a
        // silence long enough for IMU_STALE is the strapdown's (the IMU went on)
        // (declared as such, or an IMU_STALE already declared by another input said to be it)
        if s.resumed
            && let Some(last) = self.last_ins_ns
            && s.t_ns - last >= self.stale_ns
        {
            self.on_stalled(last + self.stale_ns, Stage::Strapdown);
        }
        self.advance(s.t_ns);
        self.last_ins_ns = Some(s.t_ns);
        match self.fault {
            Some(Fault::ImuStale) => self.leave_fault(s.t_ns, Reason::ImuRecovered),
            Some(Fault::Stalled(Stage::Strapdown)) => self.leave_fault(s.t_ns, Reason::StrapdownResumed),
            _ => {}
        }
        match s.phase {
            InsPhase::Waiting | InsPhase::Coarse | InsPhase::Fine => {
                if matches!(self.mode, Mode::Nav | Mode::Outage)
                    || (self.mode == Mode::Align && s.align_epoch != self.align_epoch && self.align_epoch != 0)
                {
                    self.set(s.t_ns, Mode::Align, Reason::AlignmentRestarted);
                } else if self.mode == Mode::Startup && s.phase != InsPhase::Waiting {
                    self.set(s.t_ns, Mode::Align, Reason::AlignmentStarted);
                }
                if s.phase != InsPhase::Waiting {
                    self.align_epoch = s.align_epoch;
                }
            }
            InsPhase::Navigating => {
                if matches!(self.mode, Mode::Align | Mode::Startup) {
                    if self.gps_good(s.t_ns) {
                        self.set(s.t_ns, Mode::Nav, Reason::Aligned);
                    } else {
                        self.set(s.t_ns, Mode::Outage, Reason::AlignedWithoutGps);
                    }
                }
            }
        }
    }

    /// A GPS report.
    pub fn on_gps(&mut self, f: &GpsFix) {
        self.advance(f.t_ns);
        self.seen_gps |= f.valid;
        if self.cfg.gps_usable(f) {
            self.last_good_fix_ns = Some(f.t_ns);
            if self.mode == Mode::Outage
                && !self.awaiting_fusion
                && self.consecutive_rejections < self.rejections_for_outage
            {
                self.set(f.t_ns, Mode::Nav, Reason::GpsRecovered);
            }
        } else if self.mode == Mode::Nav {
            let reason = if f.valid { Reason::GpsPoorAccuracy } else { Reason::GpsInvalid };
            self.last_good_fix_ns = None;
            self.set(f.t_ns, Mode::Outage, reason);
        }
    }

    /// A filter output (rejections, divergence).
    pub fn on_ekf(&mut self, o: &EkfOutput) {
        self.advance(o.t_ns);
        if o.gps_rejected {
            self.consecutive_rejections += 1;
            if self.consecutive_rejections >= self.rejections_for_outage && self.mode == Mode::Nav {
                self.set(o.t_ns, Mode::Outage, Reason::GpsRejected);
            }
        } else if o.gps_fused {
            self.consecutive_rejections = 0;
            self.last_fused_ns = Some(self.last_fused_ns.map_or(o.t_ns, |f| f.max(o.t_ns)));
            let awaited = std::mem::take(&mut self.awaiting_fusion);
            if self.mode == Mode::Outage && self.gps_good(o.t_ns) {
                let reason = if awaited { Reason::FilterCorrected } else { Reason::GpsRecovered };
                self.set(o.t_ns, Mode::Nav, reason);
            }
        }
        if o.diverged && self.fault != Some(Fault::Diverged) {
            self.fault = Some(Fault::Diverged);
            self.before_fault = None;
            self.set(o.t_ns, Mode::Fault, Reason::FilterDiverged);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::InsPhase;

    fn ins(t_s: f64, phase: InsPhase) -> InsState {
        InsState { phase, align_epoch: 1, dt_s: 0.01, ..InsState::waiting((t_s * 1e9) as i64) }
    }

    fn fix(t_s: f64) -> GpsFix {
        GpsFix { valid: true, hacc_m: Some(2.0), ..GpsFix::no_fix((t_s * 1e9) as i64) }
    }

    /// Aligning at 0 s, a fix at 0.5 s, navigating (NAV) at 1 s; the changes so far taken.
    fn navigating_at_1s() -> Supervisor {
        let mut s = Supervisor::new(&NavConfig::default());
        s.on_ins(&ins(0.0, InsPhase::Coarse));
        s.on_gps(&fix(0.5));
        s.on_ins(&ins(1.0, InsPhase::Navigating));
        assert_eq!(s.mode(), Mode::Nav);
        s.take_changes().for_each(drop);
        s
    }

    #[test]
    fn outage_is_declared_at_the_deadline_and_ends_at_the_first_good_fix() {
        let mut s = Supervisor::new(&NavConfig::default());
        s.on_ins(&ins(0.0, InsPhase::Coarse));
        s.on_gps(&fix(0.5));
        s.on_ins(&ins(1.0, InsPhase::Navigating));
        assert_eq!(s.mode(), Mode::Nav);
        for k in 1..40 {
            s.on_ins(&ins(1.0 + k as f64 * 0.1, InsPhase::Navigating));
        }
        assert_eq!(s.mode(), Mode::Outage);
        s.on_gps(&fix(5.0));
        assert_eq!(s.mode(), Mode::Nav);
        let changes: Vec<ModeChange> = s.take_changes().collect();
        let outage = changes.iter().find(|c| c.mode == Mode::Outage).unwrap();
        assert_eq!(outage.t_ns, 2_000_000_000, "0.5 s + 1.5 s");
        assert_eq!(outage.reason, Reason::GpsTimeout);
        assert_eq!(changes.last().unwrap().reason, Reason::GpsRecovered);
    }

    #[test]
    fn the_gps_state_follows_the_fixes_the_timeout_and_the_rejections() {
        let mut s = Supervisor::new(&NavConfig::default());
        assert_eq!(s.gps_state(0), GpsState::Waiting);
        s.on_gps(&fix(1.0));
        assert_eq!(s.gps_state(2_000_000_000), GpsState::Valid);
        assert_eq!(s.gps_state(2_500_000_000), GpsState::Lost, "1.5 s after the last fix");
        s.on_gps(&GpsFix::no_fix(3_000_000_000));
        s.on_gps(&fix(4.0));
        for k in 0..NavConfig::default().supervisor.rejections_for_outage {
            s.on_ekf(&EkfOutput { gps_rejected: true, ..ekf_at(4.0 + f64::from(k) * 0.01) });
        }
        assert_eq!(s.gps_state(4_100_000_000), GpsState::Rejected);
    }

    fn ekf_at(t_s: f64) -> EkfOutput {
        EkfOutput { t_ns: (t_s * 1e9) as i64, ..Default::default() }
    }

    #[test]
    fn a_restarted_strapdowns_gap_is_its_stall_not_the_imus_silence() {
        let mut s = navigating_at_1s();
        // 0.8 s without states, then the restarted strapdown's first
        s.on_gps(&fix(1.5));
        s.on_ins(&InsState { resumed: true, ..ins(1.8, InsPhase::Navigating) });
        let changes: Vec<ModeChange> = s.take_changes().collect();
        let reasons: Vec<Reason> = changes.iter().map(|c| c.reason).collect();
        // the fix at 1.5 s saw the states overdue first (the IMU's, as far as it knew)
        assert_eq!(reasons, [Reason::ImuStale, Reason::StrapdownStalled, Reason::StrapdownResumed], "{changes:?}");
        let stale = crate::config::duration_ns(NavConfig::default().supervisor.imu_stale_s);
        assert_eq!(changes[1].t_ns, 1_000_000_000 + stale, "from when the states were overdue");
        assert_eq!((changes[2].mode, changes[2].t_ns), (Mode::Nav, 1_800_000_000));
        // no other input in the gap: said as the strapdown's at once
        let mut s = navigating_at_1s();
        s.on_ins(&InsState { resumed: true, ..ins(1.8, InsPhase::Navigating) });
        let reasons: Vec<Reason> = s.take_changes().map(|c| c.reason).collect();
        assert_eq!(reasons, [Reason::StrapdownStalled, Reason::StrapdownResumed]);
        // the same gap without the flag is the IMU's
        let mut s = navigating_at_1s();
        s.on_gps(&fix(1.5));
        s.on_ins(&ins(1.8, InsPhase::Navigating));
        assert!(s.take_changes().any(|c| c.reason == Reason::ImuStale));
    }

    #[test]
    fn a_no_fix_report_is_an_outage_at_once() {
        let mut s = Supervisor::new(&NavConfig::default());
        s.on_gps(&fix(0.0));
        s.on_ins(&ins(0.1, InsPhase::Navigating));
        s.on_gps(&GpsFix::no_fix(200_000_000));
        assert_eq!(s.mode(), Mode::Outage);
        assert_eq!(s.take_changes().next_back().unwrap().reason, Reason::GpsInvalid);
    }

    #[test]
    fn a_fix_arriving_after_its_deadline_was_declared_never_moves_the_mode_back_in_time() {
        let mut s = Supervisor::new(&NavConfig::default());
        s.on_ins(&ins(0.0, InsPhase::Coarse));
        s.on_gps(&fix(1.0));
        s.on_ins(&ins(1.0, InsPhase::Navigating));
        // the next fix (t = 2 s) is late: the IMU stream reaches 3.5 s first
        for k in 1..=25 {
            s.on_ins(&ins(1.0 + k as f64 * 0.1, InsPhase::Navigating));
        }
        assert_eq!(s.mode(), Mode::Outage);
        s.on_gps(&fix(2.0));
        assert_eq!(s.mode(), Mode::Nav);
        let changes: Vec<ModeChange> = s.take_changes().collect();
        for w in changes.windows(2) {
            assert!(w[1].t_ns >= w[0].t_ns, "{:?} after {:?}", w[1], w[0]);
        }
        let back = changes.last().unwrap();
        assert_eq!((back.mode, back.t_ns), (Mode::Nav, 2_500_000_000), "NAV from the outage's instant on");
    }

    #[test]
    fn a_stalled_filter_is_a_fault_then_outage_until_it_fuses_a_fix_and_only_then_nav() {
        let mut s = Supervisor::new(&NavConfig::default());
        s.on_ins(&ins(0.0, InsPhase::Coarse));
        s.on_gps(&fix(0.5));
        s.on_ins(&ins(1.0, InsPhase::Navigating));
        assert_eq!(s.mode(), Mode::Nav);
        s.on_stalled(1_050_000_000, Stage::Filter);
        assert_eq!(s.mode(), Mode::Fault);
        // states and fixes go on; neither clears a stalled filter, and no second fault is said
        for k in 11..=16 {
            s.on_ins(&ins(f64::from(k) * 0.1, InsPhase::Navigating));
        }
        s.on_gps(&fix(1.5));
        s.on_stalled(1_600_000_000, Stage::Strapdown);
        s.on_resumed(1_600_000_000, Stage::Strapdown);
        assert_eq!(s.mode(), Mode::Fault);
        s.on_resumed(1_700_000_000, Stage::Filter);
        // back, but nothing corrected yet: its prediction, whatever the GPS says
        assert_eq!(s.mode(), Mode::Outage);
        for k in 17..20 {
            s.on_ins(&ins(f64::from(k) * 0.1, InsPhase::Navigating));
        }
        s.on_gps(&fix(2.0));
        assert_eq!(s.mode(), Mode::Outage, "a good fix the filter has not fused is not NAV");
        // an output that did not fuse one changes nothing; the first that did is NAV
        s.on_ekf(&EkfOutput { t_ns: 1_900_000_000, ..Default::default() });
        assert_eq!(s.mode(), Mode::Outage);
        s.on_ekf(&EkfOutput { t_ns: 2_000_000_000, gps_fused: true, ..Default::default() });
        assert_eq!(s.mode(), Mode::Nav);
        let changes: Vec<ModeChange> = s.take_changes().collect();
        let said: Vec<(Mode, Reason)> = changes.iter().map(|c| (c.mode, c.reason)).collect();
        assert_eq!(
            said[said.len() - 3..],
            [
                (Mode::Fault, Reason::FilterStalled),
                (Mode::Outage, Reason::FilterResumed),
                (Mode::Nav, Reason::FilterCorrected)
            ]
        );
        // after that, fixes alone make NAV again as before
        for k in 20..=45 {
            s.on_ins(&ins(f64::from(k) * 0.1, InsPhase::Navigating));
        }
        assert_eq!(s.mode(), Mode::Outage, "timed out");
        s.on_gps(&fix(4.5));
        assert_eq!(s.mode(), Mode::Nav);
        // a stall that outlasts the GPS timeout returns to OUTAGE too
        s.on_stalled(5_000_000_000, Stage::Filter);
        for k in 46..=70 {
            s.on_ins(&ins(f64::from(k) * 0.1, InsPhase::Navigating));
        }
        s.on_resumed(7_000_000_000, Stage::Filter);
        assert_eq!(s.mode(), Mode::Outage);
    }

    #[test]
    fn a_filter_that_fused_fixes_while_catching_up_is_nav_when_it_has_caught_up() {
        let mut s = Supervisor::new(&NavConfig::default());
        s.on_ins(&ins(0.0, InsPhase::Coarse));
        s.on_gps(&fix(0.5));
        s.on_ins(&ins(1.0, InsPhase::Navigating));
        s.on_stalled(1_050_000_000, Stage::Filter);
        for k in 11..=40 {
            s.on_ins(&ins(f64::from(k) * 0.1, InsPhase::Navigating));
            if k % 10 == 0 {
                s.on_gps(&fix(f64::from(k) * 0.1));
            }
        }
        // its catching up fused fixes, and the supervisor heard so before it saw it caught up
        s.on_ekf(&EkfOutput { t_ns: 3_500_000_000, gps_fused: true, ..Default::default() });
        assert_eq!(s.mode(), Mode::Fault);
        s.on_resumed(4_000_000_000, Stage::Filter);
        assert_eq!(s.mode(), Mode::Nav, "corrected within the GPS timeout: NAV at once");
        assert_eq!(s.take_changes().next_back().map(|c| c.reason), Some(Reason::FilterCorrected));
    }
}
