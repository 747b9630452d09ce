//! Sensor sections: the IMU's rates, calibration and stochastic model, GPS, barometer and
//! magnetometer.

use serde::{Deserialize, Serialize};

/// `[imu]`: rates, deterministic calibration and the stochastic model (paper Tables 1, 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImuConfig {
    /// Which sensor the stochastic model's defaults are of ([`IMU_MODELS`]): `paper` (the
    /// paper's Tables 1 and 2: low-cost analog parts whose biases wander fast) or
    /// `consumer-mems` (a BMI088 / ICM-42688 class part's datasheet noise, biases that wander
    /// little). Setting it sets [`IMU_MODEL_KEYS`]; keys set after it (or beside it in a file)
    /// win, and a `--set imu.model` replaces what a file gave them. The white noise is also taken from the data where it shows more
    /// (`ekf.adapt_imu_noise`); `strapnav allan` measures a parked recording's.
    pub model: String,
    /// Nominal rate (Hz): the first interval's length and the stale/gap thresholds.
    pub rate_hz: f64,
    /// How much later than the measurement its time stamp is (s): the logging or transport
    /// delay of a recording (a recorded car's IMU log: 0.25 s). Subtracted from the stamps of
    /// recorded data (dataset sources, `solve`) before anything else sees them.
    pub latency_s: f64,
    /// An interval longer than this (s) is a gap: the missing samples are bridged as a car
    /// moves (constant speed, its turn for up to 2 s, then straight, up to 30 s), counted,
    /// flagged.
    pub max_gap_s: f64,
    /// Deterministic calibration applied first (paper sec. 1): bias, scale factor.
    pub gyro_bias_rad_s: [f64; 3],
    pub gyro_scale_factor: [f64; 3],
    pub accel_bias_m_s2: [f64; 3],
    pub accel_scale_factor: [f64; 3],
    /// Angle random walk (deg/√s) and rate random walk (deg/s/√s), per axis.
    pub gyro_white_deg_sqrt_s: [f64; 3],
    pub gyro_bias_walk_deg_s_sqrt_s: [f64; 3],
    /// Velocity random walk (m/s/√s) and bias random walk (m/s²/√s), per axis.
    pub accel_white_m_s_sqrt_s: [f64; 3],
    pub accel_bias_walk_m_s2_sqrt_s: [f64; 3],
    /// Initial 1-σ of the gyro bias after the coarse alignment's estimate (rad/s).
    pub gyro_bias_sigma_rad_s: f64,
    /// Initial 1-σ of the accelerometer biases (m/s²), per axis: of the size of Table 1's.
    /// A parked vehicle cannot tell a horizontal bias from a tilt; these priors decide how the
    /// filter splits the two.
    pub accel_bias_sigma_m_s2: [f64; 3],
    /// Initial 1-σ of the gyro scale-factor errors (fraction).
    pub gyro_scale_sigma: [f64; 3],
    /// Full scale of the gyros (deg/s) and accelerometers (m/s²): a channel at it is at its
    /// rail, held and flagged at once. 0: unknown (then only a stuck channel is caught).
    pub gyro_range_deg_s: f64,
    pub accel_range_m_s2: f64,
    /// A channel repeating the same value for this many samples while the others move is
    /// stuck (a rail, a dead axis): held at its last good value and flagged. MEMS noise never
    /// repeats a channel this long.
    pub stuck_samples: u32,
    /// How far a held rate (deg/s) and specific force (m/s²) may be from the truth over a
    /// second (a gap bridged, a railed channel held): the filter's covariance grows by it.
    pub hold_rate_sigma_deg_s: f64,
    pub hold_accel_sigma_m_s2: f64,
}

/// `[gps]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GpsConfig {
    /// No valid fix for this long (s) is an outage (paper: 1 Hz receiver; 1.5 periods).
    pub timeout_s: f64,
    /// How much later than the measurement its time stamp is (s): the logging or transport
    /// delay of a recording (a recorded car's IMU log: 0.25 s). Subtracted from the stamps of
    /// recorded data (dataset sources, `solve`) before anything else sees them.
    pub latency_s: f64,
    /// A fix reporting worse horizontal accuracy (m) is not used and counts as missing.
    pub max_hacc_m: f64,
    /// Antenna position in body FRD relative to the IMU (m).
    pub lever_arm_m: [f64; 3],
    /// Accuracies used when a fix does not report them (1-σ m, m, m/s).
    pub default_hacc_m: f64,
    pub default_vacc_m: f64,
    pub default_sacc_m_s: f64,
    /// Share of the position error variance that is time-correlated (Gauss-Markov state).
    pub correlated_fraction: f64,
    /// Correlation time of the horizontal position error (s).
    pub correlation_time_s: f64,
    /// Correlation time of the vertical position error (s).
    pub vertical_correlation_time_s: f64,
    /// Innovation gate (σ) and consecutive rejections before the filter re-anchors to GPS.
    pub gate_sigma: f64,
    pub reset_after_rejections: u32,
    /// While the rejected fixes' own velocity agrees with the INS (its innovations pass the
    /// gate), the INS is sound and the positions are what is wrong (a jump, multipath): the
    /// filter re-anchors onto them only once they have been rejected this long (s).
    pub reanchor_after_s: f64,
    /// Estimate how much later than the IMU's clock the GPS stamps its fixes (a filter state
    /// with this 1-σ, s; 0: the stamps are trusted). What `latency_s` does not take out.
    pub time_offset_sigma_s: f64,
    /// Use GPS velocity.
    pub use_velocity: bool,
    /// How much older the fix's velocity is than its time stamp (s): many receivers' velocity
    /// (Doppler, filtered) lags their position (a recorded u-blox: 0.13 s). The filter compares
    /// it with the INS velocity of that earlier time.
    pub velocity_latency_s: f64,
    /// Estimate how much more the fix's velocity lags (a filter state with this 1-σ, s; 0: the
    /// lag is `velocity_latency_s`). What `velocity_latency_s` does not take out.
    pub velocity_latency_sigma_s: f64,
    /// Fuse GPS height while navigating. Receivers' height errors wander for minutes; fused
    /// while parked (the alignment) they anchor the barometer's height reference, fused while
    /// driving their running mean would become relative height error (default off: the
    /// barometer carries the relative height).
    pub height_while_navigating: bool,
}

/// `[baro]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BaroConfig {
    pub enabled: bool,
    /// How much later than the measurement its time stamp is (s): the logging or transport
    /// delay of a recording (a recorded car's IMU log: 0.25 s). Subtracted from the stamps of
    /// recorded data (dataset sources, `solve`) before anything else sees them.
    pub latency_s: f64,
    /// Height noise 1-σ per sample (m): BMP180 0.03 hPa ≈ 0.25 m.
    pub noise_m: f64,
    /// Random walk of the baro bias (m/√s): weather and drift.
    pub bias_walk_m_sqrt_s: f64,
    pub gate_sigma: f64,
    /// This many identical readings in a row: the sensor is frozen (its noise alone never
    /// repeats so long); not fused, flagged, GPS height used instead.
    pub frozen_samples: u32,
    /// Heights rejected for this long (s) while GPS height is there: the barometer stepped (a
    /// pressure offset); its bias is estimated afresh from the INS height.
    pub rebias_after_s: f64,
}

/// `[mag]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MagConfig {
    pub enabled: bool,
    /// How much later than the measurement its time stamp is (s): the logging or transport
    /// delay of a recording (a recorded car's IMU log: 0.25 s). Subtracted from the stamps of
    /// recorded data (dataset sources, `solve`) before anything else sees them.
    pub latency_s: f64,
    /// Heading 1-σ (deg) when the magnetometer is fused as a heading (the `paper` filter, or
    /// `fuse_vector = false`): the compass's own accuracy. The TCM2-50 gives 1.0° level.
    /// Without the soft-iron states the residual is a slowly varying 1–2° that turns with the
    /// heading, and fused at 1 Hz as if white it needs σ ≈ 4–5° to carry no more information
    /// than it has.
    pub heading_sigma_deg: f64,
    /// Fuse the calibrated flux as a 3-D vector (each body axis against the World Magnetic
    /// Model's field turned into the body) rather than as a heading: the vector also carries
    /// roll and pitch. The slow errors (residual hard and soft iron) are filter states, so each
    /// reading is weighted by its noise alone (`noise_ut`, `adapt_noise`). Closed-loop filter
    /// only: the `paper` filter fuses the heading, as the paper does.
    pub fuse_vector: bool,
    /// 1-σ of one reading's noise on each axis (µT), the least a fused vector is weighted
    /// with: the TCM2-50 reads the field to ±0.2 µT.
    pub noise_ut: f64,
    /// Weight the vector by the noise the readings themselves show (their second differences,
    /// over about 30 s) where it is larger than `noise_ut`: an engine's currents, a vibrating
    /// mount.
    pub adapt_noise: bool,
    /// Declination (deg, east positive); `None`: World Magnetic Model at the dataset's place and date.
    pub declination_deg: Option<f64>,
    /// Hard/soft-iron calibration (Gebre-Egziabher ellipsoid fit): m_cal = soft · (m − hard).
    pub hard_iron_ut: [f64; 3],
    pub soft_iron: [[f64; 3]; 3],
    /// Estimate the residual hard iron online (three filter states).
    pub estimate_hard_iron: bool,
    pub hard_iron_sigma_ut: f64,
    /// Estimate the residual soft iron of the body's horizontal plane online (two filter
    /// states: the distortion that turns the heading error with twice the heading).
    pub estimate_soft_iron: bool,
    /// Its 1-σ (fraction of the field).
    pub soft_iron_sigma: f64,
    pub gate_sigma: f64,
    /// Fuse at most this often (Hz): readings in between are skipped (the noise estimate
    /// still sees them). A magnetometer's errors that are no filter state change slowly (a
    /// load's current, the field's local anomaly), and each fused reading is taken as
    /// independent: fused at 10 Hz, a ±1.5 µT error wandering over 1.5 min turned the heading
    /// 24–29° during the alignment (yaw 59° RMS; at 1 Hz 0.75° RMS).
    pub max_rate_hz: f64,
    /// The calibrated field's strength may differ from the World Magnetic Model's by this
    /// fraction, and its dip by this angle (deg), before the field is taken as disturbed
    /// (steel, a passing truck, a current): not fused, flagged.
    pub norm_tolerance: f64,
    pub dip_tolerance_deg: f64,
}

/// An IMU model: its name and its `[imu]` defaults.
type Model = (&'static str, fn() -> ImuConfig);

/// The IMU models `imu.model` names, each with its `[imu]` defaults.
const MODELS: [Model; 2] = [("paper", ImuConfig::default), ("consumer-mems", consumer_mems)];

/// The IMU models `imu.model` names.
pub const IMU_MODELS: [&str; MODELS.len()] = {
    let mut names = [""; MODELS.len()];
    let mut k = 0;
    while k < MODELS.len() {
        names[k] = MODELS[k].0;
        k += 1;
    }
    names
};

/// Datasheet white noise of today's consumer parts (BMI088 gyro 0.014 °/s/√Hz, accelerometer
/// 175 µg/√Hz; ICM-42688 0.0028 °/s/√Hz, 70 µg/√Hz: the larger taken), bias instability of a
/// few °/h and some 40 µg (random walks of 1e-4), turn-on biases of ±0.5 °/s and ±50 mg, scale
/// factors within 2 %.
fn consumer_mems() -> ImuConfig {
    ImuConfig {
        model: "consumer-mems".to_string(),
        gyro_white_deg_sqrt_s: [0.014; 3],
        gyro_bias_walk_deg_s_sqrt_s: [1e-4; 3],
        accel_white_m_s_sqrt_s: [1.7e-3; 3],
        accel_bias_walk_m_s2_sqrt_s: [1e-4; 3],
        gyro_bias_sigma_rad_s: 0.01,
        accel_bias_sigma_m_s2: [0.05, 0.05, 0.1],
        gyro_scale_sigma: [0.02; 3],
        ..ImuConfig::default()
    }
}

/// The keys of `[imu]` an IMU model sets.
pub const IMU_MODEL_KEYS: [&str; 7] = [
    "gyro_white_deg_sqrt_s",
    "gyro_bias_walk_deg_s_sqrt_s",
    "accel_white_m_s_sqrt_s",
    "accel_bias_walk_m_s2_sqrt_s",
    "gyro_bias_sigma_rad_s",
    "accel_bias_sigma_m_s2",
    "gyro_scale_sigma",
];

impl ImuConfig {
    /// The `[imu]` defaults of a model ([`IMU_MODELS`]); `None` for an unknown name.
    pub fn of_model(model: &str) -> Option<Self> {
        MODELS.iter().find(|(name, _)| *name == model).map(|(_, defaults)| defaults())
    }
}

impl Default for ImuConfig {
    fn default() -> Self {
        Self {
            model: "paper".to_string(),
            rate_hz: 100.0,
            latency_s: 0.0,
            max_gap_s: 0.1,
            gyro_bias_rad_s: [0.0; 3],
            gyro_scale_factor: [0.0; 3],
            accel_bias_m_s2: [0.0; 3],
            accel_scale_factor: [0.0; 3],
            gyro_white_deg_sqrt_s: [9.79e-4, 1.3e-2, 7.9e-4],
            gyro_bias_walk_deg_s_sqrt_s: [8.4e-3, 8.71e-3, 8.555e-3],
            accel_white_m_s_sqrt_s: [6.14e-4, 7.34e-4, 2.18e-3],
            accel_bias_walk_m_s2_sqrt_s: [6.48e-4, 5.73e-4, 1.94e-3],
            gyro_bias_sigma_rad_s: 0.01,
            accel_bias_sigma_m_s2: [0.01, 0.01, 0.1],
            gyro_scale_sigma: [0.08, 0.02, 0.03],
            gyro_range_deg_s: 0.0,
            accel_range_m_s2: 0.0,
            stuck_samples: 20,
            hold_rate_sigma_deg_s: 5.0,
            hold_accel_sigma_m_s2: 1.0,
        }
    }
}

impl Default for GpsConfig {
    fn default() -> Self {
        Self {
            timeout_s: 1.5,
            latency_s: 0.0,
            max_hacc_m: 15.0,
            lever_arm_m: [0.0; 3],
            default_hacc_m: 3.0,
            default_vacc_m: 5.0,
            default_sacc_m_s: 0.2,
            correlated_fraction: 0.9,
            correlation_time_s: 60.0,
            vertical_correlation_time_s: 60.0,
            gate_sigma: 5.0,
            reset_after_rejections: 5,
            reanchor_after_s: 30.0,
            time_offset_sigma_s: 0.2,
            use_velocity: true,
            velocity_latency_s: 0.0,
            velocity_latency_sigma_s: 0.1,
            height_while_navigating: false,
        }
    }
}

impl Default for BaroConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            latency_s: 0.0,
            noise_m: 0.3,
            bias_walk_m_sqrt_s: 0.02,
            gate_sigma: 5.0,
            frozen_samples: 8,
            rebias_after_s: 10.0,
        }
    }
}

impl Default for MagConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            latency_s: 0.0,
            heading_sigma_deg: 1.0,
            fuse_vector: true,
            noise_ut: 0.2,
            adapt_noise: true,
            declination_deg: None,
            hard_iron_ut: [0.0; 3],
            soft_iron: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            estimate_hard_iron: true,
            hard_iron_sigma_ut: 2.0,
            estimate_soft_iron: true,
            soft_iron_sigma: 0.03,
            gate_sigma: 4.0,
            max_rate_hz: 1.0,
            norm_tolerance: 0.15,
            dip_tolerance_deg: 8.0,
        }
    }
}

impl GpsConfig {
    /// Correlation time of the GPS position error per NED axis (s).
    pub fn correlation_times(&self) -> [f64; 3] {
        [self.correlation_time_s, self.correlation_time_s, self.vertical_correlation_time_s]
    }
}
