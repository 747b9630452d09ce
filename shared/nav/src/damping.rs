//! The paper's damping loops (sec. 3) and gyro output damping (eq. 7), used by the `paper`
//! filter: terms added to the navigation equations from the barometer's height and the GPS
//! velocity.

use crate::config::PaperConfig;
use crate::mechanization::Forcing;
use nalgebra::Vector3;

/// Kinematic regime sensed by the inertial instruments (sec. 6: gains adapt to it in outages).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kinematics {
    Stationary,
    Straight,
    Manoeuvring,
}

impl Kinematics {
    /// From the stationary flag and the yaw rate (rad/s).
    pub fn classify(stationary: bool, yaw_rate: f64, manoeuvre_rate: f64) -> Self {
        if stationary {
            Kinematics::Stationary
        } else if yaw_rate.abs() > manoeuvre_rate {
            Kinematics::Manoeuvring
        } else {
            Kinematics::Straight
        }
    }

    /// The paper's outage gain multiplier for this regime (1 while GPS is present).
    pub fn outage_gain(self, cfg: &PaperConfig) -> f64 {
        match self {
            Kinematics::Stationary => cfg.outage_gain_stationary,
            Kinematics::Straight => cfg.outage_gain_straight,
            Kinematics::Manoeuvring => cfg.outage_gain_manoeuvre,
        }
    }
}

/// Vertical channel (sec. 3.1): with δh = h_baro − h_INS, dh/dt = −vD + C1·δh and
/// dvD/dt = (eq. 1) − C2·δh.
pub fn vertical(cfg: &PaperConfig, gain: f64, dh_baro_minus_ins: f64) -> Forcing {
    Forcing {
        accel_ned: Vector3::new(0.0, 0.0, -gain * cfg.c2 * dh_baro_minus_ins),
        climb_m_s: gain * cfg.c1 * dh_baro_minus_ins,
        tilt_rate_ned: Vector3::zeros(),
    }
}

/// Horizontal channels (sec. 3.2): the velocity-error derivative gets −K1·(v_INS − v_GPS) and
/// the tilt (Φ_E for north, Φ_N for east) K2·(v_INS − v_GPS)/R, the latter entering like the
/// transport rate the INS computes from its velocity (so K2 stiffens the Schuler loop and K1
/// damps it).
pub fn horizontal(cfg: &PaperConfig, dv_ins_minus_gps: &Vector3<f64>, radius_m: f64) -> Forcing {
    let (dn, de) = (dv_ins_minus_gps.x, dv_ins_minus_gps.y);
    // extra navigation-frame rotation, as an extra transport rate [vE/R, −vN/R, ·]
    let extra_rotation = Vector3::new(cfg.k2e * de / radius_m, -cfg.k2n * dn / radius_m, 0.0);
    Forcing {
        accel_ned: Vector3::new(-cfg.k1n * dn, -cfg.k1e * de, 0.0),
        climb_m_s: 0.0,
        tilt_rate_ned: -extra_rotation,
    }
}

/// Sum of two forcings.
pub fn add(a: &Forcing, b: &Forcing) -> Forcing {
    Forcing {
        accel_ned: a.accel_ned + b.accel_ned,
        climb_m_s: a.climb_m_s + b.climb_m_s,
        tilt_rate_ned: a.tilt_rate_ned + b.tilt_rate_ned,
    }
}

/// Gyro output damping (eq. 7; its formula did not survive the paper's extraction). Our
/// reading: a first-order smoothing per axis, ω'_k = (1 − Kg)·ω_k + Kg·ω'_{k−1}, Kg being the
/// share of the previous output kept; Kg1 is not printed and defaults to 0.
#[derive(Debug, Clone)]
pub struct GyroDamping {
    kg: Vector3<f64>,
    prev: Option<Vector3<f64>>,
}

impl GyroDamping {
    pub fn new(kg: [f64; 3]) -> Self {
        Self { kg: kg.into(), prev: None }
    }

    pub fn apply(&mut self, w: &Vector3<f64>) -> Vector3<f64> {
        let out = match self.prev {
            None => *w,
            Some(p) => {
                w.component_mul(&Vector3::repeat(1.0).zip_map(&self.kg, |o, k| o - k)) + p.component_mul(&self.kg)
            }
        };
        self.prev = Some(out);
        out
    }
}
