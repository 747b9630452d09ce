//! The in-process pipeline: strapdown, filter and supervisor on exactly the distributed
//! service's schedule. Inputs must come in event-time order, ties broken IMU, GPS, baro, mag
//! ([`Input::priority`]); each stage sees its inputs in that order, filter outputs reach the
//! strapdown at their time plus D, and a solution row takes the mode the supervisor holds at
//! the row's time once every input up to that time has been seen.

use crate::config::{ConfigError, NavConfig};
use crate::ekf::{Ekf, EkfStats};
use crate::messages::{InsPhase, InsState, Mode, ModeChange};
use crate::stale::{self, Sigmas};
use crate::strapdown::{Strapdown, StrapdownStats};
use crate::supervisor::Supervisor;
use crate::types::{BaroSample, GpsFix, ImuSample, InputError, MagSample};
use nalgebra::{UnitQuaternion, Vector3};
use std::collections::VecDeque;
use strapnav_earth::Geodetic;
use strapnav_earth::magnetic::CivilDate;

/// One input of the pipeline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Input {
    Imu(ImuSample),
    Gps(GpsFix),
    Baro(BaroSample),
    Mag(MagSample),
}

impl Input {
    pub fn t_ns(&self) -> i64 {
        match self {
            Input::Imu(s) => s.t_ns,
            Input::Gps(s) => s.t_ns,
            Input::Baro(s) => s.t_ns,
            Input::Mag(s) => s.t_ns,
        }
    }

    /// Order of streams at equal time.
    pub fn priority(&self) -> u8 {
        match self {
            Input::Imu(_) => 0,
            Input::Gps(_) => 1,
            Input::Baro(_) => 2,
            Input::Mag(_) => 3,
        }
    }

    fn sensor(&self) -> usize {
        self.priority() as usize
    }
}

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
        Some(o) => strapdown.corrected(s, &o.output_offset),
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
    })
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
    pub strapdown: StrapdownStats,
    pub ekf: EkfStats,
    pub mode_changes: Vec<ModeChange>,
}

pub struct Pipeline {
    strapdown: Strapdown,
    ekf: Ekf,
    supervisor: Supervisor,
    decimation: u32,
    epoch: u64,
    last_t: [Option<i64>; 4],
    /// rows waiting for the supervisor to pass their time
    pending: VecDeque<Solution>,
    ready: Vec<Solution>,
    modes: Vec<ModeChange>,
    last_state: Option<InsState>,
    stats: PipelineStats,
}

impl Pipeline {
    /// `date`: the day of the data (magnetic model).
    pub fn new(cfg: &NavConfig, date: CivilDate) -> Result<Self, ConfigError> {
        cfg.validate()?;
        Ok(Self {
            strapdown: Strapdown::new(cfg, date),
            ekf: Ekf::new(cfg, date),
            supervisor: Supervisor::new(cfg),
            decimation: cfg.output.decimation,
            epoch: 0,
            last_t: [None; 4],
            pending: VecDeque::new(),
            ready: Vec::new(),
            modes: Vec::new(),
            last_state: None,
            stats: PipelineStats::default(),
        })
    }

    fn refuse(&mut self, sensor: usize, e: InputError) {
        self.stats.refused[sensor] += 1;
        if self.stats.refusals.len() < 100 {
            self.stats.refusals.push(e);
        }
    }

    /// Take one input. Inputs out of time order on their own stream, or invalid, are refused
    /// (counted, reported) and change nothing.
    pub fn push(&mut self, input: &Input) {
        let t = input.t_ns();
        let k = input.sensor();
        if let Some(prev) = self.last_t[k]
            && t <= prev
        {
            let sensor = ["imu", "gps", "baro", "mag"][k];
            self.refuse(k, InputError::TimeNotIncreasing { sensor, t_ns: t, previous_ns: prev });
            return;
        }
        // every input before t is in: rows before t get their mode
        self.release_before(t);
        let result = match input {
            Input::Imu(s) => self.on_imu(s),
            Input::Gps(f) => {
                self.supervisor.on_gps(f);
                self.strapdown.on_gps(f).and_then(|_| self.ekf.on_gps(f))
            }
            Input::Baro(b) => self.strapdown.on_baro(b).and_then(|_| self.ekf.on_baro(b)),
            Input::Mag(m) => self.strapdown.on_mag(m).and_then(|_| self.ekf.on_mag(m)),
        };
        match result {
            Ok(()) => self.last_t[k] = Some(t),
            Err(e) => self.refuse(k, e),
        }
        self.route();
    }

    fn on_imu(&mut self, s: &ImuSample) -> Result<(), InputError> {
        let state = self.strapdown.on_imu(s)?;
        self.epoch += 1;
        if is_published(self.epoch, self.decimation)
            && let Some(row) = solution_for(&self.strapdown, &state)
        {
            self.pending.push_back(row);
        }
        self.ekf.on_ins(&state);
        self.supervisor.on_ins(&state);
        self.last_state = Some(state);
        Ok(())
    }

    /// Filter outputs to the strapdown (applied after D) and the supervisor; mode changes logged.
    fn route(&mut self) {
        for o in self.ekf.take_outputs() {
            self.strapdown.on_ekf(&o);
            self.supervisor.on_ekf(&o);
        }
        self.modes.extend(self.supervisor.take_changes());
    }

    /// Mode at time `t` (the last change at or before it).
    fn mode_at(&self, t_ns: i64) -> Mode {
        let i = self.modes.partition_point(|c| c.t_ns <= t_ns);
        match i {
            0 => Mode::Startup,
            i => self.modes[i - 1].mode,
        }
    }

    fn release_before(&mut self, t_ns: i64) {
        while self.pending.front().is_some_and(|r| r.t_ns < t_ns) {
            if let Some(mut r) = self.pending.pop_front() {
                r.mode = self.mode_at(r.t_ns);
                self.ready.push(r);
            }
        }
    }

    /// Solutions whose mode is settled, in time order.
    pub fn take_solutions(&mut self) -> Vec<Solution> {
        self.stats.solutions += self.ready.len() as u64;
        std::mem::take(&mut self.ready)
    }

    /// End of input: settle the remaining rows and return the counters.
    pub fn finish(&mut self) -> Vec<Solution> {
        self.release_before(i64::MAX);
        self.take_solutions()
    }

    /// Counters so far (stage counters copied in).
    pub fn stats(&self) -> PipelineStats {
        let mut s = self.stats.clone();
        s.strapdown = self.strapdown.stats.clone();
        s.ekf = self.ekf.stats.clone();
        s.mode_changes = self.modes.clone();
        s
    }

    /// The strapdown's latest state (diagnostics).
    pub fn last_state(&self) -> Option<&InsState> {
        self.last_state.as_ref()
    }

    /// The stages, for tests and diagnostics.
    pub fn ekf(&self) -> &Ekf {
        &self.ekf
    }
    pub fn strapdown(&self) -> &Strapdown {
        &self.strapdown
    }
}
