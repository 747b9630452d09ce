//! Sensor inputs in SI units, as the core takes them. Every constructor-free struct is checked
//! by [`validate`](ImuSample::validate) before the core touches it: a bad sample is refused
//! with a typed reason and never reaches the state.

use nalgebra::Vector3;
use strapnav_earth::Geodetic;

/// Why an input sample was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InputError {
    #[error("{sensor} sample at t = {t_ns} ns: {what} is not finite")]
    NonFinite { sensor: &'static str, t_ns: i64, what: &'static str },
    #[error("{sensor} sample at t = {t_ns} ns does not come after the previous one (t = {previous_ns} ns)")]
    TimeNotIncreasing { sensor: &'static str, t_ns: i64, previous_ns: i64 },
    #[error(
        "{sensor} sample at t = {t_ns} ns comes after an input of another sensor at t = {latest_ns} ns: \
         inputs must come in event-time order"
    )]
    OutOfOrder { sensor: &'static str, t_ns: i64, latest_ns: i64 },
    #[error("{sensor} sample at t = {t_ns} ns: {what} = {value} is out of range")]
    OutOfRange { sensor: &'static str, t_ns: i64, what: &'static str, value: f64 },
}

fn finite3(v: &Vector3<f64>) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// One IMU interval ending at `t_ns`: mean angular rate and mean specific force, body FRD.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    pub t_ns: i64,
    /// Mean angular rate ω_ib^b over the interval (rad/s), as measured.
    pub gyro_rad_s: Vector3<f64>,
    /// Mean specific force over the interval (m/s²), as measured.
    pub accel_m_s2: Vector3<f64>,
}

impl ImuSample {
    pub fn validate(&self) -> Result<(), InputError> {
        let t_ns = self.t_ns;
        if !finite3(&self.gyro_rad_s) {
            return Err(InputError::NonFinite { sensor: "imu", t_ns, what: "angular rate" });
        }
        if !finite3(&self.accel_m_s2) {
            return Err(InputError::NonFinite { sensor: "imu", t_ns, what: "specific force" });
        }
        let w = self.gyro_rad_s.amax();
        if w > 100.0 {
            return Err(InputError::OutOfRange { sensor: "imu", t_ns, what: "angular rate", value: w });
        }
        let a = self.accel_m_s2.amax();
        if a > 2000.0 {
            return Err(InputError::OutOfRange { sensor: "imu", t_ns, what: "specific force", value: a });
        }
        Ok(())
    }
}

/// A GPS receiver epoch. `valid = false` is a "no fix" report (the other fields are ignored).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsFix {
    pub t_ns: i64,
    pub valid: bool,
    /// Antenna position.
    pub pos: Geodetic,
    /// NED velocity (m/s), when the receiver gives one.
    pub vel_ned_m_s: Option<Vector3<f64>>,
    /// 1-σ accuracies: horizontal per axis (m), vertical (m), speed per axis (m/s).
    pub hacc_m: Option<f64>,
    pub vacc_m: Option<f64>,
    pub sacc_m_s: Option<f64>,
}

impl GpsFix {
    /// A "no fix" report at `t_ns`.
    pub fn no_fix(t_ns: i64) -> Self {
        Self {
            t_ns,
            valid: false,
            pos: Geodetic::default(),
            vel_ned_m_s: None,
            hacc_m: None,
            vacc_m: None,
            sacc_m_s: None,
        }
    }

    pub fn validate(&self) -> Result<(), InputError> {
        if !self.valid {
            return Ok(());
        }
        let t_ns = self.t_ns;
        let p = &self.pos;
        if !(p.lat_rad.is_finite() && p.lon_rad.is_finite() && p.h_m.is_finite()) {
            return Err(InputError::NonFinite { sensor: "gps", t_ns, what: "position" });
        }
        if p.lat_rad.abs() > std::f64::consts::FRAC_PI_2 {
            return Err(InputError::OutOfRange { sensor: "gps", t_ns, what: "latitude (rad)", value: p.lat_rad });
        }
        if let Some(v) = &self.vel_ned_m_s
            && !finite3(v)
        {
            return Err(InputError::NonFinite { sensor: "gps", t_ns, what: "velocity" });
        }
        for (what, x) in [("hacc", self.hacc_m), ("vacc", self.vacc_m), ("sacc", self.sacc_m_s)] {
            if let Some(x) = x
                && !(x.is_finite() && x >= 0.0)
            {
                return Err(InputError::OutOfRange { sensor: "gps", t_ns, what, value: x });
            }
        }
        Ok(())
    }
}

/// A barometer reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaroSample {
    pub t_ns: i64,
    /// Static pressure (Pa).
    pub pressure_pa: f64,
    /// Sensor temperature (°C), when given.
    pub temperature_c: Option<f64>,
}

impl BaroSample {
    pub fn validate(&self) -> Result<(), InputError> {
        let t_ns = self.t_ns;
        if !self.pressure_pa.is_finite() {
            return Err(InputError::NonFinite { sensor: "baro", t_ns, what: "pressure" });
        }
        if !(1_000.0..=120_000.0).contains(&self.pressure_pa) {
            return Err(InputError::OutOfRange {
                sensor: "baro",
                t_ns,
                what: "pressure (Pa)",
                value: self.pressure_pa,
            });
        }
        Ok(())
    }
}

/// A magnetometer reading, uncalibrated, body FRD (µT).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagSample {
    pub t_ns: i64,
    pub flux_ut: Vector3<f64>,
    /// The sensor itself marks the reading unreliable (a TCM2's distortion or range error):
    /// it is not fused, and the magnetometer is flagged.
    pub device_fault: bool,
}

impl MagSample {
    pub fn validate(&self) -> Result<(), InputError> {
        if !finite3(&self.flux_ut) {
            return Err(InputError::NonFinite { sensor: "mag", t_ns: self.t_ns, what: "flux" });
        }
        let m = self.flux_ut.amax();
        if m > 1000.0 {
            return Err(InputError::OutOfRange { sensor: "mag", t_ns: self.t_ns, what: "flux (µT)", value: m });
        }
        Ok(())
    }
}
