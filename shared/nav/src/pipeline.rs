//! The in-process pipeline: strapdown, filter and supervisor on exactly the distributed
//! service's schedule. Inputs must come in event-time order, ties broken IMU, GPS, baro, mag
//! ([`Input::priority`]); each stage sees its inputs in that order, filter outputs reach the
//! strapdown at their time plus D, and a solution row takes the mode the supervisor holds at
//! the row's time once every input up to that time has been seen.

use crate::config::{ConfigError, NavConfig};
use crate::ekf::{Ekf, EkfStats};
use crate::messages::{EkfOutput, Faults, InsPhase, InsState, Mode, ModeChange, OutputLead};
use crate::runner::stages::{
    Epoch, FilterInput, StrapdownStage, SupervisorInput, filter_streams, strapdown_streams, supervisor_streams,
};
use crate::runner::{Order, Runner, Step, Wait};
use crate::stale::{self, Sigmas};
use crate::strapdown::{Strapdown, StrapdownStats};
use crate::supervisor::Supervisor;
use crate::types::InputError;
use nalgebra::{UnitQuaternion, Vector3};
use std::collections::VecDeque;
use strapnav_earth::Geodetic;
use strapnav_earth::magnetic::CivilDate;

pub use crate::runner::stages::Input;

/// A published navigation solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solution {
    pub t_ns: i64,
    pub pos: Geodetic,
    pub vel_ned: Vector3<f64>,
    pub q_bn: UnitQuaternion<f64>,
    pub mode: Mode,
    /// Filter 1-σ, NED (m, m/s); `None` before the filter runs.
    pub std_pos_ned: Option<Vector3<f64>>,
    pub std_vel_ned: Option<Vector3<f64>>,
    /// Filter 1-σ of the attitude error as a NED rotation vector (rad); `None` before the
    /// filter runs.
    pub std_att_ned: Option<Vector3<f64>>,
    /// The inputs distrusted at this epoch: the strapdown's IMU checks and the filter's last
    /// applied output's aiding-sensor faults.
    pub faults: Faults,
}

impl Solution {
    /// The attitude 1-σ as roll, pitch, yaw (rad): the NED tilt σ turned into the body's
    /// roll and pitch axes by the heading (small roll and pitch; the north and east tilt
    /// errors taken as uncorrelated), the heading σ as the yaw's.
    pub fn std_roll_pitch_yaw(&self) -> Option<Vector3<f64>> {
        let s = self.std_att_ned?;
        let (_, _, yaw) = self.q_bn.euler_angles();
        let (sy, cy) = yaw.sin_cos();
        Some(Vector3::new((cy * s.x).hypot(sy * s.y), (sy * s.x).hypot(cy * s.y), s.z))
    }
}

/// The solution the strapdown publishes at the epoch of `s` (its state, the last applied filter
/// output's offset and 1-σ); its mode is settled later, from the supervisor. None while the
/// strapdown knows no position yet (no GPS fix before the alignment): there is nothing to say.
pub fn solution_for(strapdown: &Strapdown, s: &InsState) -> Option<Solution> {
    if !strapdown.has_position() {
        return None;
    }
    let out = strapdown.last_output();
    let (pos, vel, q) = match out {
        Some(o) => carried(strapdown.corrected(s, &o.output_offset), &o.lead),
        None => (s.pos, s.vel_ned, s.q_bn),
    };
    let navigating = matches!(s.phase, InsPhase::Fine | InsPhase::Navigating);
    // an output later than the filter's cadence (a stalled filter, live): the solution is
    // uncorrected inertial navigation since, and its σ grows as such (see [`crate::stale`])
    let sigma = out.filter(|_| navigating).map(|o| {
        let last = Sigmas::of(o);
        let late_ns = s.t_ns.saturating_sub(o.t_ns).saturating_sub(stale::allowed_age_ns(strapdown.config()));
        stale::grown(&last, crate::time::dt_s(0, late_ns), strapdown.config())
    });
    Some(Solution {
        t_ns: s.t_ns,
        pos,
        vel_ned: vel,
        q_bn: q,
        mode: Mode::Align,
        std_pos_ned: sigma.map(|g| g.pos_ned),
        std_vel_ned: sigma.map(|g| g.vel_ned),
        std_att_ned: sigma.map(|g| g.att),
        faults: s.faults | out.map_or(Faults::NONE, |o| o.faults.without(Faults::IMU)),
    })
}

/// The state `lead.s` seconds on (see [`OutputLead`]): the position moved by the velocity and
/// half the velocity's change over the lead, the velocity and attitude by their changes.
fn carried(
    (pos, vel, q): (Geodetic, Vector3<f64>, UnitQuaternion<f64>),
    lead: &OutputLead,
) -> (Geodetic, Vector3<f64>, UnitQuaternion<f64>) {
    if lead.s <= 0.0 {
        return (pos, vel, q);
    }
    (
        crate::strapdown::offset_geodetic_small(&pos, &((vel + lead.d_vel_ned * 0.5) * lead.s)),
        vel + lead.d_vel_ned,
        crate::attitude::rotation(&lead.d_att) * q,
    )
}

/// Whether the `epoch`-th accepted IMU sample (1-based) is published under `decimation`.
pub fn is_published(epoch: u64, decimation: u32) -> bool {
    (epoch - 1).is_multiple_of(u64::from(decimation.max(1)))
}

/// Counters of the whole pipeline.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PipelineStats {
    /// Inputs refused (bad value, time going backwards), per sensor: imu, gps, baro, mag.
    pub refused: [u64; 4],
    /// The first few refusals, with their reasons.
    pub refusals: Vec<InputError>,
    pub solutions: u64,
    /// Solutions flagging each input (imu, gps, baro, mag) in their `faults`.
    pub flagged: [u64; 4],
    pub strapdown: StrapdownStats,
    pub ekf: EkfStats,
    pub mode_changes: Vec<ModeChange>,
}

/// The three stages on three [`Runner`]s in replay order, wired as the processes are by the
/// bus: the strapdown's states go to the filter and the supervisor, the filter's outputs and
/// progress back to the strapdown (its gate) and on to the supervisor, and every stream's
/// heartbeats and END as the services send them. So this computes what the processes compute,
/// by construction; `tests/runner.rs` of the replay crate checks it against the plain
/// sequential schedule.
pub struct Pipeline {
    strapdown: Runner<Input>,
    strapdown_stage: StrapdownStage,
    filter: Runner<FilterInput>,
    ekf: Ekf,
    supervision: Runner<SupervisorInput>,
    supervisor: Supervisor,
    /// the filter's progress last passed on (its heartbeat)
    filter_progress: i64,
    /// the state and filter streams' END passed on
    states_ended: bool,
    outputs_ended: bool,
    last_t: [Option<i64>; 4],
    /// rows waiting for the supervisor to pass their time
    pending: VecDeque<Solution>,
    ready: Vec<Solution>,
    modes: Vec<ModeChange>,
    last_state: Option<InsState>,
    stats: PipelineStats,
    // reused output buffers
    epochs: Vec<Epoch>,
    outputs: Vec<EkfOutput>,
    changes: Vec<ModeChange>,
}

impl Pipeline {
    /// `date`: the day of the data (magnetic model).
    pub fn new(cfg: &NavConfig, date: CivilDate) -> Result<Self, ConfigError> {
        cfg.validate()?;
        Ok(Self {
            strapdown: Runner::new(strapdown_streams::COUNT).gated(
                &[strapdown_streams::IMU, strapdown_streams::GPS, strapdown_streams::BARO, strapdown_streams::MAG],
                cfg.correction_delay_ns(),
            ),
            strapdown_stage: StrapdownStage::new(Strapdown::new(cfg, date), cfg.output.decimation),
            filter: Runner::new(filter_streams::COUNT),
            ekf: Ekf::new(cfg, date),
            supervision: Runner::new(supervisor_streams::COUNT),
            supervisor: Supervisor::new(cfg),
            filter_progress: i64::MIN,
            states_ended: false,
            outputs_ended: false,
            last_t: [None; 4],
            pending: VecDeque::new(),
            ready: Vec::new(),
            modes: Vec::new(),
            last_state: None,
            stats: PipelineStats::default(),
            epochs: Vec::new(),
            outputs: Vec::new(),
            changes: Vec::new(),
        })
    }

    fn refuse(&mut self, sensor: usize, e: InputError) {
        self.stats.refused[sensor] += 1;
        if self.stats.refusals.len() < 100 {
            self.stats.refusals.push(e);
        }
    }

    /// Take one input. Inputs must come in event-time order (any stream order at equal
    /// time); one out of time order (on its own stream, or older than another stream's latest),
    /// or invalid, is refused (counted, reported) and changes nothing.
    pub fn push(&mut self, input: &Input) {
        let t = input.t_ns();
        let k = input.stream();
        if let Some(prev) = self.last_t[k]
            && t <= prev
        {
            let sensor = ["imu", "gps", "baro", "mag"][k];
            self.refuse(k, InputError::TimeNotIncreasing { sensor, t_ns: t, previous_ns: prev });
            return;
        }
        // every other stream was told it has nothing more before the latest input: one older
        // than that would be taken for a duplicate, so it is refused, and said so
        if let Some(latest) = self.last_t.iter().flatten().max().copied()
            && t < latest
        {
            let sensor = ["imu", "gps", "baro", "mag"][k];
            self.refuse(k, InputError::OutOfOrder { sensor, t_ns: t, latest_ns: latest });
            return;
        }
        self.last_t[k] = Some(t);
        // as the drivers publish: the input on its stream; every other stream is known to
        // have nothing more before t (its next input comes at t or later)
        let m = self.strapdown.merger_mut();
        for j in 0..strapdown_streams::COUNT {
            if j == k {
                m.push(k, t, *input);
            } else {
                m.heartbeat(j, t - 1);
            }
        }
        let aiding = match input {
            Input::Imu(_) => None,
            Input::Gps(f) => Some(FilterInput::Gps(*f)),
            Input::Baro(b) => Some(FilterInput::Baro(*b)),
            Input::Mag(x) => Some(FilterInput::Mag(*x)),
        };
        let m = self.filter.merger_mut();
        for j in [filter_streams::GPS, filter_streams::BARO, filter_streams::MAG] {
            match aiding {
                Some(a) if j == k => m.push(j, t, a),
                _ => m.heartbeat(j, t - 1),
            }
        }
        let m = self.supervision.merger_mut();
        match input {
            Input::Gps(f) => m.push(supervisor_streams::GPS, t, SupervisorInput::Gps(*f)),
            _ => m.heartbeat(supervisor_streams::GPS, t - 1),
        }
        self.run();
    }

    /// Run the three stages until none can go on, then settle the rows the supervisor has
    /// passed.
    fn run(&mut self) {
        loop {
            let moved = self.run_strapdown() | self.run_filter() | self.run_supervisor();
            if !moved {
                break;
            }
        }
        let through = self.supervision.progress(Order::Replay);
        self.release_through(through);
    }

    fn run_strapdown(&mut self) -> bool {
        let mut moved = false;
        loop {
            match self.strapdown.step(&mut self.strapdown_stage, Order::Replay, 0, |_| true, &mut self.epochs) {
                Step::Handled { stream, result, .. } => {
                    moved = true;
                    if let Err(e) = result {
                        self.refuse(stream, e);
                    }
                    for e in self.epochs.drain(..) {
                        if let Some(row) = e.solution {
                            self.pending.push_back(row);
                        }
                        let t = e.state.t_ns;
                        self.filter.merger_mut().push(filter_streams::INS, t, FilterInput::Ins(e.state));
                        self.supervision.merger_mut().push(supervisor_streams::INS, t, SupervisorInput::Ins(e.state));
                        self.last_state = Some(e.state);
                    }
                }
                Step::Wait(Wait::Gated { announce: Some(t), .. }) => {
                    self.filter.merger_mut().heartbeat(filter_streams::INS, t);
                    self.supervision.merger_mut().heartbeat(supervisor_streams::INS, t);
                    return true;
                }
                Step::Wait(_) => break,
            }
        }
        if self.strapdown.finished() && !self.states_ended {
            self.states_ended = true;
            self.filter.merger_mut().end(filter_streams::INS);
            self.supervision.merger_mut().end(supervisor_streams::INS);
            moved = true;
        }
        moved
    }

    fn run_filter(&mut self) -> bool {
        let mut moved = false;
        while let Step::Handled { t_ns, .. } =
            self.filter.step(&mut self.ekf, Order::Replay, 0, |_| true, &mut self.outputs)
        {
            moved = true;
            // each output says "done through t − 1" (the service's progress field)
            self.strapdown.feedback(t_ns - 1);
            for o in self.outputs.drain(..) {
                self.strapdown_stage.strapdown.on_ekf(&o);
                self.supervision.merger_mut().push(supervisor_streams::EKF, o.t_ns, SupervisorInput::Ekf(o));
            }
        }
        let progress = self.filter.progress(Order::Replay);
        if progress > self.filter_progress {
            self.filter_progress = progress;
            self.strapdown.feedback(progress);
            self.supervision.merger_mut().heartbeat(supervisor_streams::EKF, progress);
            moved = true;
        }
        if self.filter.finished() && !self.outputs_ended {
            self.outputs_ended = true;
            self.strapdown.feedback(i64::MAX);
            self.supervision.merger_mut().end(supervisor_streams::EKF);
            moved = true;
        }
        moved
    }

    fn run_supervisor(&mut self) -> bool {
        let mut moved = false;
        while let Step::Handled { .. } =
            self.supervision.step(&mut self.supervisor, Order::Replay, 0, |_| true, &mut self.changes)
        {
            moved = true;
            self.modes.append(&mut self.changes);
        }
        moved
    }

    /// Mode at time `t` (the last change at or before it).
    fn mode_at(&self, t_ns: i64) -> Mode {
        let i = self.modes.partition_point(|c| c.t_ns <= t_ns);
        match i {
            0 => Mode::Startup,
            i => self.modes[i - 1].mode,
        }
    }

    /// Rows up to `t_ns` get their mode: the supervisor has handled everything up to then.
    fn release_through(&mut self, t_ns: i64) {
        while self.pending.front().is_some_and(|r| r.t_ns <= t_ns) {
            if let Some(mut r) = self.pending.pop_front() {
                r.mode = self.mode_at(r.t_ns);
                for (k, f) in [Faults::IMU, Faults::GPS, Faults::BARO, Faults::MAG].into_iter().enumerate() {
                    self.stats.flagged[k] += u64::from(r.faults.contains(f));
                }
                self.ready.push(r);
            }
        }
    }

    /// Solutions whose mode is settled, in time order.
    pub fn take_solutions(&mut self) -> Vec<Solution> {
        self.stats.solutions += self.ready.len() as u64;
        std::mem::take(&mut self.ready)
    }

    /// End of input: every stream ends, the stages finish, the remaining rows are settled.
    pub fn finish(&mut self) -> Vec<Solution> {
        for j in 0..strapdown_streams::COUNT {
            self.strapdown.merger_mut().end(j);
        }
        for j in [filter_streams::GPS, filter_streams::BARO, filter_streams::MAG] {
            self.filter.merger_mut().end(j);
        }
        self.supervision.merger_mut().end(supervisor_streams::GPS);
        self.run();
        self.release_through(i64::MAX);
        self.take_solutions()
    }

    /// Counters so far (stage counters copied in).
    pub fn stats(&self) -> PipelineStats {
        let mut s = self.stats.clone();
        s.strapdown = self.strapdown_stage.strapdown.stats();
        s.ekf = self.ekf.stats.clone();
        s.mode_changes = self.modes.clone();
        s
    }

    /// The strapdown's latest state (diagnostics).
    pub fn last_state(&self) -> Option<&InsState> {
        self.last_state.as_ref()
    }

    /// Record the filter's epochs for a smoother (call before the first input; offline only,
    /// see [`crate::smoother`]).
    pub fn record_for_smoothing(&mut self) {
        self.ekf.record_for_smoothing();
    }

    /// The filter's record for the smoother, after [`Pipeline::finish`].
    pub fn take_smoother_log(&mut self) -> Option<crate::smoother::SmootherLog> {
        self.ekf.take_smoother_log()
    }

    /// The stages, for tests and diagnostics.
    pub fn ekf(&self) -> &Ekf {
        &self.ekf
    }
    pub fn strapdown(&self) -> &Strapdown {
        &self.strapdown_stage.strapdown
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use strapnav_earth::geodesy::ned_difference;

    #[test]
    fn a_lead_carries_the_state_ahead_along_its_motion() {
        let pos = Geodetic { lat_rad: 0.8, lon_rad: 0.3, h_m: 100.0 };
        let vel = Vector3::new(10.0, -5.0, 0.5);
        // 0.2 s ahead at 1 m/s² north and 0.1 rad/s about the vertical
        let lead = OutputLead { s: 0.2, d_vel_ned: Vector3::new(0.2, 0.0, 0.0), d_att: Vector3::new(0.0, 0.0, 0.02) };
        let (p, v, q) = carried((pos, vel, UnitQuaternion::identity()), &lead);
        let moved = ned_difference(&pos, &p);
        // s·v + s²·a/2: 2.02 m north, 1 m west, 0.1 m down
        assert!((moved - Vector3::new(2.02, -1.0, 0.1)).norm() < 1e-6, "{moved:?}");
        assert_eq!(v, Vector3::new(10.2, -5.0, 0.5));
        assert!((q.euler_angles().2 - 0.02).abs() < 1e-12);
        // no lead, no move
        let none = carried((pos, vel, UnitQuaternion::identity()), &OutputLead::default());
        assert_eq!(none, (pos, vel, UnitQuaternion::identity()));
    }
}
