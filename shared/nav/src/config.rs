//! Navigation configuration: every parameter with its unit and a default (the paper's value
//! where it gives one, the sensors' specifications otherwise). Read from TOML, overridden with
//! `--set key.path=value`, unknown keys refused.

// validation writes `!(x > 0.0)` on purpose: a NaN must fail it
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use serde::{Deserialize, Serialize};

/// Why a configuration cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    #[error("{origin}: {message}")]
    Parse { origin: String, message: String },
    #[error("--set {assignment:?}: expected KEY=VALUE")]
    NotAnAssignment { assignment: String },
    #[error("--set {key}: no such configuration key")]
    UnknownKey { key: String },
    #[error("--set {key}={value}: {message}")]
    BadValue { key: String, value: String, message: String },
    #[error("configuration: {0}")]
    Invalid(String),
}

/// Which filter runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FilterKind {
    /// The paper: damping loops, control signals, PI magnetometer aiding.
    Paper,
    /// A closed-loop error-state EKF with full reset and land-vehicle aiding.
    Eskf,
}

impl std::str::FromStr for FilterKind {
    type Err = ConfigError;
    fn from_str(s: &str) -> Result<Self, ConfigError> {
        match s {
            "paper" => Ok(FilterKind::Paper),
            "eskf" => Ok(FilterKind::Eskf),
            _ => Err(ConfigError::BadValue {
                key: "filter".into(),
                value: s.into(),
                message: "expected paper or eskf".into(),
            }),
        }
    }
}

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NavConfig {
    pub filter: FilterKind,
    pub imu: ImuConfig,
    pub align: AlignConfig,
    pub gps: GpsConfig,
    pub baro: BaroConfig,
    pub mag: MagConfig,
    pub nhc: NhcConfig,
    pub zupt: ZuptConfig,
    pub ekf: EkfConfig,
    pub paper: PaperConfig,
    pub supervisor: SupervisorConfig,
    pub output: OutputConfig,
}

/// `[imu]`: rates, deterministic calibration and the stochastic model (paper Tables 1, 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImuConfig {
    /// Nominal rate (Hz): the first interval's length and the stale/gap thresholds.
    pub rate_hz: f64,
    /// An interval longer than this (s) is a gap: integrated with the nominal length, counted.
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
}

/// `[align]`: stationary alignment (paper sec. 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AlignConfig {
    /// Duration of the stationary alignment (s); the paper's is 6 min.
    pub duration_s: f64,
    /// Motion before this much alignment (s) restarts it; after, it ends the alignment early
    /// and navigation begins (a driver rarely waits the full six minutes).
    pub min_duration_s: f64,
    /// Averaging time of the coarse levelling and azimuth at its start (s).
    pub coarse_s: f64,
    /// Stationary detector: window (s), std of |f| (m/s²) and of each gyro (deg/s) inside it.
    pub window_s: f64,
    pub accel_std_max_m_s2: f64,
    pub gyro_std_max_deg_s: f64,
    /// Largest shift of the window's mean specific force from the stop's (m/s²): catches a
    /// smooth pull-away before it shows as vibration.
    pub accel_shift_max_m_s2: f64,
    /// Time the readings must hold still before a stop is declared (s).
    pub settle_s: f64,
    /// Largest speed of a stationary vehicle (m/s), from GPS when present, else the INS.
    pub speed_max_m_s: f64,
    /// Without GPS the INS speed is only known to its filter 1-σ: the speed test then also
    /// passes within this many σ (a stop reached during an outage shows the INS's own
    /// velocity error as speed; the IMU tests still have to see the vehicle still).
    pub speed_sigmas: f64,
    /// Heading used when there is no magnetometer (deg, true).
    pub heading_without_mag_deg: f64,
    /// Initial attitude 1-σ after coarse alignment: tilt, heading (deg).
    pub tilt_sigma_deg: f64,
    pub heading_sigma_deg: f64,
}

/// `[gps]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GpsConfig {
    /// No valid fix for this long (s) is an outage (paper: 1 Hz receiver; 1.5 periods).
    pub timeout_s: f64,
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
    /// Use GPS velocity.
    pub use_velocity: bool,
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
    /// Height noise 1-σ per sample (m): BMP180 0.03 hPa ≈ 0.25 m.
    pub noise_m: f64,
    /// Random walk of the baro bias (m/√s): weather and drift.
    pub bias_walk_m_sqrt_s: f64,
    pub gate_sigma: f64,
}

/// `[mag]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MagConfig {
    pub enabled: bool,
    /// Heading 1-σ of one fused sample (deg). The TCM2-50 gives 1.0° level, 1.5° tilted, but
    /// its error after calibration (soft iron, the car's own field) is a slowly varying 1–2°,
    /// not white noise: fused at 1 Hz as if white, it needs σ ≈ 1.5° × √(10 s correlation)
    /// ≈ 4–5° to carry no more information than it has.
    pub heading_sigma_deg: f64,
    /// Declination (deg, east positive); `None`: World Magnetic Model at the dataset's place and date.
    pub declination_deg: Option<f64>,
    /// Hard/soft-iron calibration (Gebre-Egziabher ellipsoid fit): m_cal = soft · (m − hard).
    pub hard_iron_ut: [f64; 3],
    pub soft_iron: [[f64; 3]; 3],
    /// Estimate the residual hard iron online (three filter states).
    pub estimate_hard_iron: bool,
    pub hard_iron_sigma_ut: f64,
    pub gate_sigma: f64,
    /// Fuse at most this often (Hz).
    pub max_rate_hz: f64,
}

/// `[nhc]`: non-holonomic constraint of a car (no sideslip, no vertical body velocity).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NhcConfig {
    /// Off for vehicles that slide or fly.
    pub enabled: bool,
    /// 1-σ of the lateral and vertical body velocity (m/s): suspension, slip, road.
    pub sigma_lateral_m_s: f64,
    pub sigma_vertical_m_s: f64,
    /// Body pitch on the suspension per m/s² of longitudinal acceleration (deg per m/s²;
    /// about 2°/g for a car): the vertical constraint's σ widens by speed × that angle.
    pub pitch_per_accel_deg_s2: f64,
    /// Point of the constraint (rear axle centre) in body FRD relative to the IMU (m).
    pub lever_arm_m: [f64; 3],
    /// Below this speed the constraint is left to the zero-velocity update (m/s).
    pub min_speed_m_s: f64,
}

/// `[zupt]`: zero-velocity and zero-rate updates when stopped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ZuptConfig {
    pub enabled: bool,
    pub velocity_sigma_m_s: f64,
    /// Zero-rate update 1-σ of the mean rate over one filter step (deg/s).
    pub rate_sigma_deg_s: f64,
}

/// `[ekf]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EkfConfig {
    /// Covariance prediction step (s): the IMU's quantities are averaged over it.
    pub predict_interval_s: f64,
    /// Event-time delay D after which the strapdown applies a correction (s).
    pub correction_delay_s: f64,
    /// Gyro scale-factor states (three).
    pub estimate_gyro_scale: bool,
    /// Initial position 1-σ (m) and velocity 1-σ (m/s) at the start of alignment.
    pub initial_position_sigma_m: f64,
    pub initial_velocity_sigma_m_s: f64,
    /// Extra white process noise on velocity (m/s/√s): vibration, unmodelled errors.
    pub velocity_noise_m_s_sqrt_s: f64,
    /// Extra white process noise on attitude (deg/√s).
    pub attitude_noise_deg_sqrt_s: f64,
    /// Position 1-σ (m) above which the filter is declared diverged.
    pub diverged_position_sigma_m: f64,
}

/// `[paper]`: the paper's loops and gains (sec. 3–6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PaperConfig {
    /// Vertical channel damping with baro height: dh/dt += C1·δh, dvD/dt −= C2·δh.
    pub c1: f64,
    pub c2: f64,
    /// Horizontal damping with GPS velocity, north and east channels.
    pub k1n: f64,
    pub k2n: f64,
    pub k1e: f64,
    pub k2e: f64,
    /// EKF control-signal gains (fractions of the estimates fed back per filter step).
    pub k_nkf: f64,
    pub k_ekf: f64,
    pub k_dkf: f64,
    /// Roll and pitch control gains (not printed in the paper; our choice).
    pub k_att: f64,
    /// Magnetometer/accelerometer PI attitude aiding (sec. 4.1), per body axis.
    pub kp: [f64; 3],
    pub ki: [f64; 3],
    /// Gyro output damping (eq. 7), off unless measured to help; Kg1 is not printed.
    pub gyro_damping: bool,
    pub kg: [f64; 3],
    /// Gains during GPS outages (sec. 6): multipliers applied to the loop and control gains,
    /// for a stationary vehicle, driving straight, and manoeuvring (|ω| above the threshold).
    pub outage_gain_stationary: f64,
    pub outage_gain_straight: f64,
    pub outage_gain_manoeuvre: f64,
    pub manoeuvre_rate_deg_s: f64,
}

/// `[supervisor]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SupervisorConfig {
    /// Consecutive rejected GPS fixes that declare an outage.
    pub rejections_for_outage: u32,
    /// No IMU sample for this long (s of event time) is a FAULT.
    pub imu_stale_s: f64,
}

/// `[output]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputConfig {
    /// Publish every n-th IMU epoch.
    pub decimation: u32,
}

impl Default for NavConfig {
    fn default() -> Self {
        Self {
            filter: FilterKind::Eskf,
            imu: ImuConfig::default(),
            align: AlignConfig::default(),
            gps: GpsConfig::default(),
            baro: BaroConfig::default(),
            mag: MagConfig::default(),
            nhc: NhcConfig::default(),
            zupt: ZuptConfig::default(),
            ekf: EkfConfig::default(),
            paper: PaperConfig::default(),
            supervisor: SupervisorConfig::default(),
            output: OutputConfig::default(),
        }
    }
}

impl Default for ImuConfig {
    fn default() -> Self {
        Self {
            rate_hz: 100.0,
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
        }
    }
}

impl Default for AlignConfig {
    fn default() -> Self {
        Self {
            duration_s: 360.0,
            min_duration_s: 60.0,
            coarse_s: 10.0,
            window_s: 0.5,
            accel_std_max_m_s2: 0.25,
            gyro_std_max_deg_s: 1.0,
            accel_shift_max_m_s2: 0.05,
            settle_s: 1.0,
            speed_max_m_s: 0.5,
            speed_sigmas: 3.0,
            heading_without_mag_deg: 0.0,
            tilt_sigma_deg: 1.0,
            heading_sigma_deg: 5.0,
        }
    }
}

impl Default for GpsConfig {
    fn default() -> Self {
        Self {
            timeout_s: 1.5,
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
            use_velocity: true,
            height_while_navigating: false,
        }
    }
}

impl Default for BaroConfig {
    fn default() -> Self {
        Self { enabled: true, noise_m: 0.3, bias_walk_m_sqrt_s: 0.02, gate_sigma: 5.0 }
    }
}

impl Default for MagConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            heading_sigma_deg: 4.0,
            declination_deg: None,
            hard_iron_ut: [0.0; 3],
            soft_iron: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            estimate_hard_iron: true,
            hard_iron_sigma_ut: 2.0,
            gate_sigma: 4.0,
            max_rate_hz: 1.0,
        }
    }
}

impl Default for NhcConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            sigma_lateral_m_s: 0.1,
            sigma_vertical_m_s: 0.1,
            pitch_per_accel_deg_s2: 0.2,
            lever_arm_m: [0.0; 3],
            min_speed_m_s: 1.0,
        }
    }
}

impl Default for ZuptConfig {
    fn default() -> Self {
        Self { enabled: true, velocity_sigma_m_s: 0.02, rate_sigma_deg_s: 0.2 }
    }
}

impl Default for EkfConfig {
    fn default() -> Self {
        Self {
            predict_interval_s: 0.1,
            correction_delay_s: 0.05,
            estimate_gyro_scale: true,
            initial_position_sigma_m: 5.0,
            initial_velocity_sigma_m_s: 0.5,
            velocity_noise_m_s_sqrt_s: 0.01,
            attitude_noise_deg_sqrt_s: 0.0,
            diverged_position_sigma_m: 500.0,
        }
    }
}

impl Default for PaperConfig {
    fn default() -> Self {
        Self {
            c1: 0.51,
            c2: 0.8,
            k1n: 0.22,
            k2n: 0.22,
            k1e: 1.25e-5,
            k2e: 1.25e-5,
            k_nkf: 0.15,
            k_ekf: 0.125,
            k_dkf: 0.005,
            k_att: 0.1,
            kp: [5.0, 5.0, 15.0],
            ki: [1.0, 1.0, 2.0],
            gyro_damping: false,
            kg: [0.0, 0.0124, 0.124],
            outage_gain_stationary: 2.0,
            outage_gain_straight: 1.0,
            outage_gain_manoeuvre: 0.5,
            manoeuvre_rate_deg_s: 3.0,
        }
    }
}

impl Default for SupervisorConfig {
    fn default() -> Self {
        Self { rejections_for_outage: 3, imu_stale_s: 0.5 }
    }
}

impl Default for OutputConfig {
    fn default() -> Self {
        Self { decimation: 1 }
    }
}

impl GpsConfig {
    /// Correlation time of the GPS position error per NED axis (s).
    pub fn correlation_times(&self) -> [f64; 3] {
        [self.correlation_time_s, self.correlation_time_s, self.vertical_correlation_time_s]
    }
}

impl NavConfig {
    /// Parse TOML (`origin` names it in messages) and validate.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let c: NavConfig =
            toml::from_str(text).map_err(|e| ConfigError::Parse { origin: origin.into(), message: e.to_string() })?;
        c.validate()?;
        Ok(c)
    }

    /// The configuration as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Apply `key.path=value` overrides: the key must exist, the value is a TOML literal (a bare
    /// word is taken as a string), and the result must validate.
    pub fn with_overrides<S: AsRef<str>>(&self, sets: &[S]) -> Result<Self, ConfigError> {
        let mut root = toml::Value::try_from(self).map_err(|e| ConfigError::Invalid(e.to_string()))?;
        for a in sets {
            let a = a.as_ref();
            let (key, value) =
                a.split_once('=').ok_or_else(|| ConfigError::NotAnAssignment { assignment: a.to_string() })?;
            let (key, value) = (key.trim(), value.trim());
            let mut node = &mut root;
            let parts: Vec<&str> = key.split('.').collect();
            for (i, part) in parts.iter().enumerate() {
                let table = node.as_table_mut().ok_or_else(|| ConfigError::UnknownKey { key: key.to_string() })?;
                let is_optional_leaf = i + 1 == parts.len() && OPTIONAL_KEYS.contains(&key);
                if !table.contains_key(*part) && !is_optional_leaf {
                    return Err(ConfigError::UnknownKey { key: key.to_string() });
                }
                node = table.entry(part.to_string()).or_insert(toml::Value::Boolean(false));
            }
            *node = parse_literal(value).map_err(|message| ConfigError::BadValue {
                key: key.into(),
                value: value.into(),
                message,
            })?;
        }
        let text = toml::to_string(&root).map_err(|e| ConfigError::Invalid(e.to_string()))?;
        let c: NavConfig =
            toml::from_str(&text).map_err(|e| ConfigError::Invalid(format!("after --set: {}", e.message())))?;
        c.validate()?;
        Ok(c)
    }

    /// Check values the core relies on.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |m: String| Err(ConfigError::Invalid(m));
        if !(self.imu.rate_hz > 0.0 && self.imu.rate_hz <= 10_000.0) {
            return bad(format!("imu.rate_hz = {} must be in (0, 10000]", self.imu.rate_hz));
        }
        if !(self.align.duration_s >= 0.0 && self.align.coarse_s > 0.0 && self.align.window_s > 0.0) {
            return bad("align.duration_s must be ≥ 0, align.coarse_s and align.window_s > 0".into());
        }
        if !(self.align.speed_sigmas >= 0.0 && self.nhc.pitch_per_accel_deg_s2 >= 0.0) {
            return bad("align.speed_sigmas and nhc.pitch_per_accel_deg_s2 must be ≥ 0".into());
        }
        if self.align.coarse_s > self.align.duration_s && self.align.duration_s > 0.0 {
            return bad(format!(
                "align.coarse_s = {} exceeds align.duration_s = {}",
                self.align.coarse_s, self.align.duration_s
            ));
        }
        if !(self.ekf.predict_interval_s > 0.0 && self.ekf.predict_interval_s <= 1.0) {
            return bad("ekf.predict_interval_s must be in (0, 1]".into());
        }
        let d = self.ekf.correction_delay_s;
        if !(d > 0.0 && d <= 1.0) {
            return bad(format!(
                "ekf.correction_delay_s = {d} must be in (0, 1] (the strapdown needs at least one IMU period)"
            ));
        }
        if d * self.imu.rate_hz < 1.0 {
            return bad(format!("ekf.correction_delay_s = {d} is shorter than one IMU period"));
        }
        if !(self.gps.timeout_s > 0.0
            && self.gps.correlation_time_s > 0.0
            && self.gps.vertical_correlation_time_s > 0.0)
        {
            return bad("gps.timeout_s and the gps correlation times must be > 0".into());
        }
        if !(0.0..=0.99).contains(&self.gps.correlated_fraction) {
            return bad("gps.correlated_fraction must be in [0, 0.99]".into());
        }
        if self.output.decimation == 0 {
            return bad("output.decimation must be ≥ 1".into());
        }
        let positive = [
            ("gps.gate_sigma", self.gps.gate_sigma),
            ("baro.noise_m", self.baro.noise_m),
            ("baro.gate_sigma", self.baro.gate_sigma),
            ("mag.heading_sigma_deg", self.mag.heading_sigma_deg),
            ("mag.gate_sigma", self.mag.gate_sigma),
            ("mag.max_rate_hz", self.mag.max_rate_hz),
            ("nhc.sigma_lateral_m_s", self.nhc.sigma_lateral_m_s),
            ("nhc.sigma_vertical_m_s", self.nhc.sigma_vertical_m_s),
            ("zupt.velocity_sigma_m_s", self.zupt.velocity_sigma_m_s),
            ("zupt.rate_sigma_deg_s", self.zupt.rate_sigma_deg_s),
            ("gps.default_hacc_m", self.gps.default_hacc_m),
            ("gps.default_vacc_m", self.gps.default_vacc_m),
            ("gps.default_sacc_m_s", self.gps.default_sacc_m_s),
            ("supervisor.imu_stale_s", self.supervisor.imu_stale_s),
        ];
        for (name, v) in positive {
            if !(v > 0.0) {
                return bad(format!("{name} = {v} must be > 0"));
            }
        }
        Ok(())
    }
}

/// Keys whose absence in the serialised form means `None` (so `--set` may create them).
const OPTIONAL_KEYS: &[&str] = &["mag.declination_deg"];

fn parse_literal(value: &str) -> Result<toml::Value, String> {
    let doc = format!("v = {value}");
    match doc.parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").ok_or_else(|| "no value".to_string()),
        // a bare word such as `paper` is a string
        Err(_) if !value.is_empty() && value.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') => {
            Ok(toml::Value::String(value.to_string()))
        }
        Err(e) => Err(e.message().to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_round_trip() {
        let c = NavConfig::default();
        c.validate().unwrap();
        assert_eq!(NavConfig::from_toml(&c.to_toml(), "rt").unwrap(), c);
    }

    #[test]
    fn overrides_set_existing_keys_and_refuse_unknown_ones() {
        let c = NavConfig::default();
        let d = c
            .with_overrides(&[
                "filter=paper",
                "paper.c1=0.6",
                "gps.lever_arm_m=[0.1, 0, -1]",
                "mag.declination_deg=4.5",
            ])
            .unwrap();
        assert_eq!(d.filter, FilterKind::Paper);
        assert_eq!(d.paper.c1, 0.6);
        assert_eq!(d.gps.lever_arm_m, [0.1, 0.0, -1.0]);
        assert_eq!(d.mag.declination_deg, Some(4.5));
        assert!(matches!(c.with_overrides(&["paper.c3=1"]), Err(ConfigError::UnknownKey { .. })));
        assert!(matches!(c.with_overrides(&["paper.c1"]), Err(ConfigError::NotAnAssignment { .. })));
        let e = c.with_overrides(&["paper.c1=fast"]).unwrap_err().to_string();
        assert!(e.contains("after --set"), "{e}");
        let e = c.with_overrides(&["ekf.correction_delay_s=0"]).unwrap_err().to_string();
        assert!(e.contains("correction_delay_s"), "{e}");
    }
}
