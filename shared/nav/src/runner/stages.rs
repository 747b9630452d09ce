//! The three consuming stages as [`Stage`]s: their inputs (one enum each, the variant's
//! position being the stream's priority at equal time) and their outputs.

use super::Stage;
use crate::ekf::Ekf;
use crate::messages::{EkfOutput, InsState, ModeChange};
use crate::pipeline::{Solution, is_published, solution_for};
use crate::strapdown::Strapdown;
use crate::supervisor::Supervisor;
use crate::types::{BaroSample, GpsFix, ImuSample, InputError, MagSample};

/// A sensor input: the strapdown's streams (and the pipeline's inputs), IMU first at equal time.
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

    /// Order of streams at equal time, and the stream's index in a runner.
    pub fn priority(&self) -> u8 {
        match self {
            Input::Imu(_) => 0,
            Input::Gps(_) => 1,
            Input::Baro(_) => 2,
            Input::Mag(_) => 3,
        }
    }

    /// The stream's index (= priority).
    pub fn stream(&self) -> usize {
        usize::from(self.priority())
    }

    /// The input stamped `latency_ns` earlier: its measurement's time, from a stamp that came
    /// that much after it (a recording's logging delay).
    pub fn earlier_by(mut self, latency_ns: i64) -> Self {
        match &mut self {
            Input::Imu(s) => s.t_ns -= latency_ns,
            Input::Gps(s) => s.t_ns -= latency_ns,
            Input::Baro(s) => s.t_ns -= latency_ns,
            Input::Mag(s) => s.t_ns -= latency_ns,
        }
        self
    }
}

/// Stream indices of the strapdown's runner.
pub mod strapdown_streams {
    pub const IMU: usize = 0;
    pub const GPS: usize = 1;
    pub const BARO: usize = 2;
    pub const MAG: usize = 3;
    pub const COUNT: usize = 4;
}

/// One IMU epoch of the strapdown: the state every epoch gives, and the solution when the
/// epoch is published (decimation) and there is a position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Epoch {
    pub state: InsState,
    pub solution: Option<Solution>,
    /// On the first solution: how many IMU epochs came before it without a position (nothing
    /// to publish without one), when any did.
    pub first_after: Option<u64>,
    /// Bridged to an aiding measurement while the IMU was silent (no IMU sample of its own).
    pub bridged: bool,
}

/// The strapdown with its publishing rule (which epochs give a solution row).
pub struct StrapdownStage {
    pub strapdown: Strapdown,
    decimation: u32,
    /// accepted IMU samples (1-based epoch numbers)
    epochs: u64,
    /// epochs before the first solution, and solutions published
    unpublished: u64,
    published: u64,
    /// bridge a silent IMU to the aiding measurements (see [`Self::taking_inputs_as_they_arrive`])
    bridge_silence: bool,
}

impl StrapdownStage {
    pub fn new(strapdown: Strapdown, decimation: u32) -> Self {
        Self { strapdown, decimation, epochs: 0, unpublished: 0, published: 0, bridge_silence: true }
    }

    /// Live, inputs are taken as they arrive: a measurement may come before IMU samples older
    /// than it that are still on their way, so a silent IMU is told from a late one only when
    /// it returns (the gap is bridged then). In event-time order (replay, `--fast`) every IMU
    /// sample before a measurement has come, and a silent IMU is bridged to each measurement.
    pub fn taking_inputs_as_they_arrive(mut self) -> Self {
        self.bridge_silence = false;
        self
    }

    /// Accepted IMU samples so far.
    pub fn epochs(&self) -> u64 {
        self.epochs
    }
}

impl StrapdownStage {
    /// An aiding measurement at `t_ns` while the IMU is silent: the state bridged to it (see
    /// [`Strapdown::bridge_to`]), so the filter can fuse the measurement, and its row.
    fn bridge(&mut self, taken: bool, t_ns: i64, out: &mut Vec<Epoch>) {
        if !taken || !self.bridge_silence {
            return;
        }
        if let Some(state) = self.strapdown.bridge_to(t_ns) {
            let solution = solution_for(&self.strapdown, &state);
            self.published += u64::from(solution.is_some());
            out.push(Epoch { state, solution, first_after: None, bridged: true });
        }
    }
}

impl Stage for StrapdownStage {
    type In = Input;
    type Out = Epoch;

    fn on(&mut self, _t_ns: i64, input: Input, out: &mut Vec<Epoch>) -> Result<(), InputError> {
        match input {
            Input::Imu(s) => {
                let state = self.strapdown.on_imu(&s)?;
                self.epochs += 1;
                let row = solution_for(&self.strapdown, &state);
                let first_after = match (&row, self.published) {
                    (None, 0) => {
                        self.unpublished += 1;
                        None
                    }
                    (Some(_), 0) if self.unpublished > 0 => Some(std::mem::take(&mut self.unpublished)),
                    _ => None,
                };
                let solution = row.filter(|_| is_published(self.epochs, self.decimation));
                self.published += u64::from(solution.is_some());
                out.push(Epoch { state, solution, first_after, bridged: false });
                Ok(())
            }
            // a measurement the strapdown takes (a usable fix, an enabled sensor)
            Input::Gps(f) => self.strapdown.on_gps(&f).map(|taken| self.bridge(taken, f.t_ns, out)),
            Input::Baro(b) => self.strapdown.on_baro(&b).map(|taken| self.bridge(taken, b.t_ns, out)),
            Input::Mag(m) => self.strapdown.on_mag(&m).map(|taken| self.bridge(taken, m.t_ns, out)),
        }
    }
}

/// The filter's inputs: the strapdown's states first at equal time (a measurement meets the
/// state of its time), then the aiding sensors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FilterInput {
    Ins(InsState),
    Gps(GpsFix),
    Baro(BaroSample),
    Mag(MagSample),
}

/// Stream indices of the filter's runner.
pub mod filter_streams {
    pub const INS: usize = 0;
    pub const GPS: usize = 1;
    pub const BARO: usize = 2;
    pub const MAG: usize = 3;
    pub const COUNT: usize = 4;
}

impl Stage for Ekf {
    type In = FilterInput;
    type Out = EkfOutput;

    fn on(&mut self, _t_ns: i64, input: FilterInput, out: &mut Vec<EkfOutput>) -> Result<(), InputError> {
        let r = match input {
            FilterInput::Ins(s) => {
                self.on_ins(&s);
                Ok(())
            }
            FilterInput::Gps(f) => self.on_gps(&f),
            FilterInput::Baro(b) => self.on_baro(&b),
            FilterInput::Mag(m) => self.on_mag(&m),
        };
        out.extend(self.take_outputs());
        r
    }
}

/// The supervisor's inputs: states, GPS, then the filter's outputs (they answer the GPS).
#[derive(Debug, Clone, Copy, PartialEq)]
#[allow(
    clippy::large_enum_variant,
    reason = "queued by value in the event-time merge for a few epochs; boxing would allocate per filter output"
)]
pub enum SupervisorInput {
    Ins(InsState),
    Gps(GpsFix),
    Ekf(EkfOutput),
}

/// Stream indices of the supervisor's runner.
pub mod supervisor_streams {
    pub const INS: usize = 0;
    pub const GPS: usize = 1;
    pub const EKF: usize = 2;
    pub const COUNT: usize = 3;
}

impl Stage for Supervisor {
    type In = SupervisorInput;
    type Out = ModeChange;

    fn on(&mut self, _t_ns: i64, input: SupervisorInput, out: &mut Vec<ModeChange>) -> Result<(), InputError> {
        match input {
            SupervisorInput::Ins(s) => self.on_ins(&s),
            SupervisorInput::Gps(f) => self.on_gps(&f),
            SupervisorInput::Ekf(o) => self.on_ekf(&o),
        }
        out.extend(self.take_changes());
        Ok(())
    }
}
