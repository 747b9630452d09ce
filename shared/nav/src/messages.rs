//! What the stages tell each other (the distributed service carries these same contents in
//! fixed-size shared-memory messages).

use nalgebra::{UnitQuaternion, Vector3};
use strapnav_earth::Geodetic;

/// Where the strapdown is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InsPhase {
    /// Waiting for a stationary vehicle (and a GPS position) to start aligning.
    Waiting,
    /// Averaging for the coarse alignment.
    Coarse,
    /// Aligned coarsely, mechanizing; the filter refines (zero-velocity updates).
    Fine,
    /// Navigating.
    Navigating,
}

/// The strapdown's state at one IMU epoch, after the corrections due at that epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InsState {
    pub t_ns: i64,
    pub seq: u64,
    pub phase: InsPhase,
    /// Increments each time the alignment (re)starts: the filter re-initialises on a change.
    pub align_epoch: u32,
    pub pos: Geodetic,
    pub vel_ned: Vector3<f64>,
    pub q_bn: UnitQuaternion<f64>,
    /// Corrected mean specific force (m/s², body) and angular rate ω_ib^b (rad/s) of the last interval.
    pub f_b: Vector3<f64>,
    pub w_b: Vector3<f64>,
    /// Length of the last interval (s).
    pub dt_s: f64,
    /// Sensor error estimates in use: gyro bias (rad/s), accelerometer bias (m/s²), gyro scale factor.
    pub gyro_bias: Vector3<f64>,
    pub accel_bias: Vector3<f64>,
    pub gyro_scale: Vector3<f64>,
    /// The vehicle is judged stationary (IMU quiet and speed small).
    pub stationary: bool,
    /// Mean barometric height of the coarse alignment (m AMSL), for the filter's baro reference.
    pub baro_reference_m: Option<f64>,
    /// Sequence number of the last filter output applied (0: none).
    pub applied_through: u64,
    /// The first state of a strapdown restarted from its checkpoint: the time since the
    /// previous state was the strapdown's absence, not the IMU's silence.
    pub resumed: bool,
    /// IMU faults the strapdown sees at this epoch ([`Faults::IMU`] or none): a channel at a
    /// rail or stuck, samples missing.
    pub faults: Faults,
    /// Of the last interval, the time (s) mechanized on held values instead of measurements (a
    /// gap bridged, a railed channel held): the filter's covariance grows by it.
    pub held_s: f64,
    /// Stationary time the alignment averaged (s); 0 for an in-motion start.
    pub align_s: f64,
    /// Where the initial heading came from.
    pub heading_source: HeadingSource,
}

/// Where an alignment's heading came from: it sets the filter's initial heading σ and whether
/// the GPS course may reset it at once.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HeadingSource {
    /// Nothing: `align.heading_without_mag_deg`, a guess.
    #[default]
    Unknown,
    Magnetometer,
    /// The GPS course of a car driving straight.
    Course,
}

impl InsState {
    /// A state at rest at the origin, waiting to align (tests and placeholders).
    pub fn waiting(t_ns: i64) -> Self {
        Self {
            t_ns,
            seq: 0,
            phase: InsPhase::Waiting,
            align_epoch: 0,
            pos: Geodetic::default(),
            vel_ned: Vector3::zeros(),
            q_bn: UnitQuaternion::identity(),
            f_b: Vector3::zeros(),
            w_b: Vector3::zeros(),
            dt_s: 0.0,
            gyro_bias: Vector3::zeros(),
            accel_bias: Vector3::zeros(),
            gyro_scale: Vector3::zeros(),
            stationary: false,
            baro_reference_m: None,
            applied_through: 0,
            resumed: false,
            faults: Faults::NONE,
            held_s: 0.0,
            align_s: 0.0,
            heading_source: HeadingSource::Unknown,
        }
    }
}

/// The part of the error state that the strapdown applies (true = nominal + δ; attitude:
/// C_true = (I + [ψ×]) C_nominal).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct InsCorrection {
    /// Position (NED, m).
    pub d_pos_ned: Vector3<f64>,
    /// Velocity (NED, m/s).
    pub d_vel_ned: Vector3<f64>,
    /// Attitude (NED rotation vector, rad).
    pub d_att: Vector3<f64>,
    /// Gyro bias (rad/s), accelerometer bias (m/s²), gyro scale factor (fraction).
    pub d_gyro_bias: Vector3<f64>,
    pub d_accel_bias: Vector3<f64>,
    pub d_gyro_scale: Vector3<f64>,
}

impl InsCorrection {
    pub fn is_zero(&self) -> bool {
        *self == Self::default()
    }
}

/// The filter's output at one epoch: a correction (the control signal u) to apply after the
/// delay D, the estimate for the output (paper profile), and the 1-σ of the navigation errors.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EkfOutput {
    pub t_ns: i64,
    pub seq: u64,
    /// To be applied to the INS at the first epoch ≥ t + D.
    pub correction: InsCorrection,
    /// Remaining estimated INS error, subtracted from the published solution only (paper's
    /// eqs. 19–21 with partial feedback; zero for the closed-loop filter).
    pub output_offset: InsCorrection,
    /// 1-σ of position (NED m), velocity (NED m/s), attitude (rad).
    pub std_pos_ned: Vector3<f64>,
    pub std_vel_ned: Vector3<f64>,
    pub std_att: Vector3<f64>,
    /// 1-σ of the gyro (rad/s) and accelerometer (m/s²) bias estimates.
    pub std_gyro_bias: Vector3<f64>,
    pub std_accel_bias: Vector3<f64>,
    /// The GPS fix of this epoch was rejected by its innovation gate.
    pub gps_rejected: bool,
    /// A GPS fix was fused at this epoch.
    pub gps_fused: bool,
    /// The filter's position uncertainty exceeds its divergence limit.
    pub diverged: bool,
    /// The aiding sensors the filter distrusts at this epoch (GPS, baro, mag), and the IMU
    /// fault of the state it last saw.
    pub faults: Faults,
    /// How far the published solution is carried ahead of the state at the IMU's stamp.
    pub lead: OutputLead,
}

/// The published solution carried ahead of the state at the IMU's stamp by `s` seconds: the
/// filter found the IMU's clock that far behind the GPS's (a logger's delay). A latency is
/// never negative, so of two clocks the earlier is the truer: the solution is then put on the
/// GPS's. When the GPS is the later one its offset is its own latency, and the IMU's clock
/// stays (`s` = 0). The velocity and attitude moves are the filter's mean acceleration and rate
/// over its last interval times `s` (not one sample's, which vibration shakes); the vertical
/// velocity is not moved (a car's vertical acceleration is below that noise).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OutputLead {
    /// The lead (s, ≥ 0).
    pub s: f64,
    /// Velocity change over the lead (NED, m/s).
    pub d_vel_ned: Vector3<f64>,
    /// Attitude change over the lead (NED rotation vector, rad).
    pub d_att: Vector3<f64>,
}

impl OutputLead {
    /// 1-σ of one led axis: the error at the IMU's stamp (variance `var`) and the offset's
    /// (`toff_var`, s²; `cov` between the two), which the lead multiplies by the axis's `rate`
    /// (velocity for a position, acceleration for a velocity). With x the true minus the
    /// estimated error state the led error is −δ + rate·δτ, of variance
    /// var + rate²·toff_var − 2·rate·cov.
    pub fn sigma(var: f64, rate: f64, toff_var: f64, cov: f64) -> f64 {
        (var + rate * rate * toff_var - 2.0 * rate * cov).max(0.0).sqrt()
    }
}

/// Navigation mode (the solution's `mode` column).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Mode {
    Startup,
    Align,
    Nav,
    Outage,
    Fault,
}

/// Why the mode changed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Reason {
    AlignmentStarted,
    AlignmentRestarted,
    Aligned,
    AlignedWithoutGps,
    GpsTimeout,
    GpsInvalid,
    GpsPoorAccuracy,
    GpsRejected,
    GpsRecovered,
    ImuStale,
    ImuRecovered,
    FilterDiverged,
    /// The filter process stopped making progress (its outputs and heartbeats stopped while
    /// the strapdown's states kept coming): the solution is uncorrected.
    FilterStalled,
    /// The filter's progress is back within the correction delay of the strapdown's states;
    /// OUTAGE (its prediction) until it fuses a fix.
    FilterResumed,
    /// The strapdown's states stopped (the strapdown process, or the IMU before it).
    StrapdownStalled,
    /// The strapdown's states flow again.
    StrapdownResumed,
    /// The filter, back from a stall, fused its first GPS fix: NAV again.
    FilterCorrected,
}

impl Reason {
    pub fn describe(self) -> &'static str {
        match self {
            Reason::AlignmentStarted => "stationary: alignment started",
            Reason::AlignmentRestarted => "vehicle moved during alignment: restarted",
            Reason::Aligned => "alignment complete",
            Reason::AlignedWithoutGps => "alignment complete, no GPS",
            Reason::GpsTimeout => "no valid GPS fix within the timeout",
            Reason::GpsInvalid => "GPS reports no fix",
            Reason::GpsPoorAccuracy => "GPS accuracy too poor",
            Reason::GpsRejected => "GPS innovations rejected repeatedly",
            Reason::GpsRecovered => "first good GPS fix",
            Reason::ImuStale => "IMU silent",
            Reason::ImuRecovered => "IMU back",
            Reason::FilterDiverged => "filter diverged",
            Reason::FilterStalled => "filter stalled: the solution is uncorrected",
            Reason::FilterResumed => "filter running again: predicting until it fuses a fix",
            Reason::StrapdownStalled => "strapdown stalled: no navigation states",
            Reason::StrapdownResumed => "strapdown states flow again",
            Reason::FilterCorrected => "filter corrections flow again",
        }
    }
}

/// A mode transition at event time `t_ns`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModeChange {
    pub t_ns: i64,
    pub mode: Mode,
    pub reason: Reason,
}

/// The inputs the navigation currently distrusts (the solution's `faults` column, the wire's
/// `faults` bits): each detected fault names the sensor it isolates. Bit k is the k-th name of
/// the column's vocabulary (`strapnav_io::faults::NAMES`: imu, gps, baro, mag).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct Faults(u32);

impl Faults {
    pub const NONE: Faults = Faults(0);
    /// An IMU channel at a rail or stuck, or IMU samples missing (bridged).
    pub const IMU: Faults = Faults(1);
    /// GPS positions rejected against the INS, or its velocity frozen.
    pub const GPS: Faults = Faults(2);
    /// Barometer frozen, or its heights rejected (a step).
    pub const BARO: Faults = Faults(4);
    /// Magnetic field disturbed (strength or dip off the World Magnetic Model), or rejected.
    pub const MAG: Faults = Faults(8);
    const ALL_BITS: u32 = 0xF;

    /// The wire's bits (unknown bits dropped).
    pub fn from_bits(bits: u32) -> Self {
        Faults(bits & Self::ALL_BITS)
    }
    pub fn bits(self) -> u32 {
        self.0
    }
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
    /// Every fault of `other` is here (and `other` has one).
    pub fn contains(self, other: Faults) -> bool {
        self.0 & other.0 == other.0 && !other.is_empty()
    }
    /// `other` added when `on`.
    pub fn with(self, other: Faults, on: bool) -> Self {
        if on { Faults(self.0 | other.0) } else { self }
    }
    /// `other` taken out.
    pub fn without(self, other: Faults) -> Self {
        Faults(self.0 & !other.0)
    }
}

impl std::ops::BitOr for Faults {
    type Output = Faults;
    fn bitor(self, rhs: Faults) -> Faults {
        Faults(self.0 | rhs.0)
    }
}

impl std::ops::BitOrAssign for Faults {
    fn bitor_assign(&mut self, rhs: Faults) {
        self.0 |= rhs.0;
    }
}
