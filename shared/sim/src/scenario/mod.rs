//! The scenario file: trajectory, place, date and every sensor parameter. Every key has the
//! paper's value (or, where the paper gives none, a documented realistic one) as its default,
//! so a scenario file only needs what differs. Unknown keys are errors.

mod paper;
mod validate;

use serde::{Deserialize, Serialize};
use std::path::Path;
use strapnav_earth::magnetic::CivilDate;

/// Why a scenario cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("{path}: cannot read: {source}")]
    Read { path: String, source: std::io::Error },
    #[error("{path}: {message}")]
    Parse { path: String, message: String },
    #[error("{origin}: {message}")]
    Invalid { origin: String, message: String },
    #[error("unknown scenario {0:?}: give `paper` or the path of a scenario TOML file")]
    Unknown(String),
}

/// A whole scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    pub scenario: General,
    pub start: Start,
    pub vehicle: Vehicle,
    #[serde(rename = "checkpoint")]
    pub checkpoints: Vec<Checkpoint>,
    pub imu: Imu,
    pub gps: Gps,
    pub baro: Baro,
    pub mag: Mag,
}

/// `[scenario]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct General {
    pub name: String,
    pub description: String,
    /// The day simulated (magnetic model); written to `dataset.toml`.
    pub date: CivilDate,
    /// IMU output rate (Hz). GPS, baro and magnetometer rates must divide it.
    pub imu_rate_hz: u32,
    /// Internal integration steps per IMU interval (even): the truth and the ideal IMU are
    /// computed at `imu_rate_hz × substeps`.
    pub substeps: u32,
    /// Switch every sensor error off (bias, noise, vibration, GPS/baro/mag errors): the
    /// error-free dataset that proves the inverse mechanization.
    pub perfect: bool,
}

/// `[start]`: where the vehicle is parked for the alignment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Start {
    pub lat_deg: f64,
    pub lon_deg: f64,
    /// Ellipsoidal height (m).
    pub h_m: f64,
    /// Initial heading, true (deg).
    pub yaw_deg: f64,
    /// Road grade where the car is parked (%; positive uphill along the heading).
    pub grade_pct: f64,
    /// Road bank where the car is parked (deg; positive right side down).
    pub bank_deg: f64,
    /// Geoid undulation N (m): mean sea level is N above the ellipsoid (the barometer measures
    /// height above mean sea level).
    pub geoid_undulation_m: f64,
}

/// `[vehicle]`: the drive. The vehicle stands still for `alignment_s`, then follows the
/// segments; after the last one it stands still until `end_s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Vehicle {
    /// Stationary time at the start (s).
    pub alignment_s: f64,
    /// Duration of the run (s); at least the alignment plus all segments.
    pub end_s: f64,
    /// Body roll per lateral acceleration (deg per m/s²; the body leans out of a turn).
    pub roll_per_lateral_accel_deg: f64,
    /// Body pitch per longitudinal acceleration (deg per m/s²; nose up when accelerating).
    pub pitch_per_accel_deg: f64,
    /// Side slip per lateral acceleration (deg per m/s²): the tyres' slip angle at the rear
    /// axle, where the IMU is. In a turn the body yaws into it by this angle and its velocity
    /// leaves the body's x axis outwards (a passenger car: about 0.3; 0 keeps the velocity on
    /// the axis, which no real car does).
    pub slip_per_lateral_accel_deg: f64,
    /// Largest yaw rate a segment may ask for (deg/s); keeps turns inside the gyro range.
    pub max_yaw_rate_deg_s: f64,
    /// Largest grade (%).
    pub max_grade_pct: f64,
    #[serde(rename = "segment")]
    pub segments: Vec<Segment>,
}

/// `[[vehicle.segment]]`: over `duration_s` the speed, heading, grade and bank move from their
/// values at the segment's start to the given end values along a smooth (C²) profile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Segment {
    pub duration_s: f64,
    /// Horizontal speed at the segment's end (m/s).
    pub speed_mps: f64,
    /// Heading change over the segment (deg; positive: right turn).
    #[serde(default)]
    pub turn_deg: f64,
    /// Road grade at the segment's end (%); default: unchanged.
    #[serde(default)]
    pub grade_pct: Option<f64>,
    /// Road bank at the segment's end (deg); default: unchanged.
    #[serde(default)]
    pub bank_deg: Option<f64>,
}

/// `[[checkpoint]]`: a surveyed point, the vehicle's position at time `t`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Checkpoint {
    pub name: String,
    pub t: f64,
}

/// `[imu]`: paper Tables 1 and 2 (body FRD axes x, y, z).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Imu {
    /// Switch this sensor's errors (and vibration) off.
    pub perfect: bool,
    /// Gyro constant drift (rad/s), Table 2.
    pub gyro_bias_rad_s: [f64; 3],
    /// Gyro scale-factor error (fraction), Table 2.
    pub gyro_scale_factor: [f64; 3],
    /// Gyro white noise, angle random walk (deg/√s), Table 2.
    pub gyro_white_deg_sqrt_s: [f64; 3],
    /// Gyro rate random walk (deg/s/√s), Table 2; z is not given there: we use the mean of x
    /// and y.
    pub gyro_random_walk_deg_s_sqrt_s: [f64; 3],
    /// Gyro misalignment / non-orthogonality: off-diagonal coupling (rad), row = output axis.
    pub gyro_misalignment_rad: [[f64; 3]; 3],
    /// Gyro measurement range ± (deg/s).
    pub gyro_range_deg_s: f64,
    /// Accelerometer bias (m/s²), Table 1.
    pub accel_bias_m_s2: [f64; 3],
    /// Accelerometer scale-factor error (fraction), Table 1.
    pub accel_scale_factor: [f64; 3],
    /// Accelerometer white noise, velocity random walk (m/s/√s), Table 1.
    pub accel_white_m_s_sqrt_s: [f64; 3],
    /// Accelerometer bias random walk (m/s²/√s), Table 1.
    pub accel_random_walk_m_s2_sqrt_s: [f64; 3],
    /// Accelerometer misalignment (rad).
    pub accel_misalignment_rad: [[f64; 3]; 3],
    /// Accelerometer range ± (m/s²).
    pub accel_range_m_s2: f64,
    pub vibration: Vibration,
    /// How the IMU sits in the vehicle: roll, pitch, yaw (deg, ZYX) of its FRD axes from the
    /// vehicle's (forward, right, down). A roof or dashboard mount is rarely square: degrees.
    /// The truth's attitude is the IMU's.
    pub mounting_deg: [f64; 3],
}

/// `[imu.vibration]`: what a car adds to its IMU. Engine: firing-frequency tones while the
/// engine runs (the whole run); road: a broadband mix of tones that grows with speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Vibration {
    pub enabled: bool,
    /// Idle speed of the engine (rpm).
    pub idle_rpm: f64,
    /// Engine speed gained per m/s of road speed (rpm per m/s), up to `max_rpm`.
    pub rpm_per_mps: f64,
    pub max_rpm: f64,
    /// Cylinders of a four-stroke engine: firing frequency = rpm/60 × cylinders/2.
    pub cylinders: u32,
    /// Engine tone amplitude of the specific force at idle (m/s²), per axis; grows ∝ rpm/idle.
    pub engine_accel_m_s2: [f64; 3],
    /// Engine tone amplitude of the angular rate at idle (deg/s).
    pub engine_gyro_deg_s: [f64; 3],
    /// Road vibration RMS of the specific force at `road_ref_speed_mps` (m/s²); ∝ speed.
    pub road_accel_rms_m_s2: [f64; 3],
    /// Road vibration RMS of the angular rate at the reference speed (deg/s).
    pub road_gyro_rms_deg_s: [f64; 3],
    pub road_ref_speed_mps: f64,
    /// Band of the road tones (Hz); below ~3 Hz the body moves as a whole (truth, not vibration).
    pub road_band_hz: [f64; 2],
    /// Tones per axis in the road mix.
    pub road_tones: u32,
}

/// `[gps]`: a 1 Hz single-frequency receiver (u-blox class, "5 m declared").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Gps {
    pub perfect: bool,
    pub rate_hz: u32,
    /// Correlated position error: first-order Gauss-Markov 1-σ (m), north/east/down.
    pub position_sigma_m: [f64; 3],
    /// Correlation time of the position error (s).
    pub position_tau_s: f64,
    /// White position noise 1-σ (m), NED.
    pub position_white_m: [f64; 3],
    /// White velocity noise 1-σ (m/s), NED.
    pub velocity_sigma_m_s: [f64; 3],
    /// Antenna position in the body frame FRD relative to the IMU (m).
    pub lever_arm_m: [f64; 3],
    /// GPS removed over these windows [from, to) (s): no fixes inside.
    pub outages: Vec<[f64; 2]>,
    /// How an outage appears in gps.csv: `gap` (no rows) or `no-fix` (rows with fix = 0).
    pub outage_rows: OutageRows,
}

/// Representation of an outage in `gps.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OutageRows {
    Gap,
    NoFix,
}

/// `[baro]`: BMP180 through the standard atmosphere.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Baro {
    pub perfect: bool,
    pub rate_hz: u32,
    /// Absolute pressure offset (Pa); the BMP180 allows up to ±200.
    pub offset_pa: f64,
    /// Slow pressure change from weather and sensor drift (Pa/s).
    pub drift_pa_per_s: f64,
    /// White pressure noise 1-σ (Pa).
    pub noise_pa: f64,
    /// Output resolution (Pa).
    pub quantum_pa: f64,
    /// Air temperature minus the standard atmosphere's at that height (°C).
    pub temperature_offset_c: f64,
    /// Temperature resolution (°C).
    pub temperature_quantum_c: f64,
}

/// `[mag]`: TCM2-50 three-axis magnetometer, body FRD.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Mag {
    pub perfect: bool,
    pub rate_hz: u32,
    /// White noise 1-σ per axis (µT).
    pub noise_ut: f64,
    /// Hard-iron offset (µT), body FRD.
    pub hard_iron_ut: [f64; 3],
    /// Soft-iron matrix (dimensionless; identity = none), applied before the hard iron.
    pub soft_iron: [[f64; 3]; 3],
    /// Output resolution (µT).
    pub quantum_ut: f64,
}

impl Scenario {
    /// The paper's scenario (all defaults).
    pub fn paper() -> Self {
        Self::default()
    }

    /// `paper`, or a path to a scenario TOML file.
    pub fn load(name_or_path: &str) -> Result<Self, ScenarioError> {
        if name_or_path == "paper" {
            return Ok(Self::paper());
        }
        let path = Path::new(name_or_path);
        if !path.is_file() {
            return Err(ScenarioError::Unknown(name_or_path.to_string()));
        }
        let text = std::fs::read_to_string(path)
            .map_err(|source| ScenarioError::Read { path: name_or_path.to_string(), source })?;
        Self::from_toml(&text, name_or_path)
    }

    /// Parse a scenario and validate it; `origin` names the source in messages.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        let s: Scenario = toml::from_str(text)
            .map_err(|e| ScenarioError::Parse { path: origin.to_string(), message: e.to_string() })?;
        s.validate(origin)?;
        Ok(s)
    }

    /// The scenario as TOML (what `sim` writes beside the dataset, for reproduction).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Time of the last IMU sample (s).
    pub fn duration_s(&self) -> f64 {
        self.vehicle.end_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_scenario_is_valid_and_survives_a_toml_round_trip() {
        let s = Scenario::paper();
        s.validate("paper").unwrap();
        let back = Scenario::from_toml(&s.to_toml(), "round trip").unwrap();
        assert_eq!(back, s);
    }

    #[test]
    fn every_shipped_scenario_file_loads_and_validates() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/scenarios");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                Scenario::load(path.to_str().unwrap()).unwrap_or_else(|e| panic!("{e}"));
                n += 1;
            }
        }
        assert!(n >= 4, "{n} scenario files in {dir:?}");
    }

    #[test]
    fn a_file_needs_only_what_differs() {
        let s = Scenario::from_toml("[gps]\nrate_hz = 5\n[start]\nlat_deg = 10.0\n", "x.toml").unwrap();
        assert_eq!(s.gps.rate_hz, 5);
        assert_eq!(s.start.lat_deg, 10.0);
        assert_eq!(s.imu, Imu::default());
    }

    #[test]
    fn unknown_keys_and_impossible_values_are_named() {
        let e = Scenario::from_toml("[gps]\nrate = 5\n", "x.toml").unwrap_err().to_string();
        assert!(e.contains("x.toml") && e.contains("rate"), "{e}");
        let e = Scenario::from_toml("[gps]\nrate_hz = 3\n", "x.toml").unwrap_err().to_string();
        assert!(e.contains("must divide"), "{e}");
        let text = "[vehicle]\nsegment = [{ duration_s = 2.0, speed_mps = 10.0, turn_deg = 90.0 }]\n";
        let e = Scenario::from_toml(text, "x.toml").unwrap_err().to_string();
        assert!(e.contains("segment 1"), "{e}");
    }
}
