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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanization::{Increment, Mechanization, NavState};
    use strapnav_earth::{Geodetic, earth_rate_ned, normal_gravity, radii};

    #[test]
    fn the_horizontal_loops_push_against_the_velocity_error_and_turn_the_frame_like_a_transport_rate() {
        let cfg = PaperConfig::default();
        let r = 6.4e6;
        let f = horizontal(&cfg, &Vector3::new(1.0, -2.0, 0.5), r);
        assert_eq!(f.accel_ned, Vector3::new(-cfg.k1n, 2.0 * cfg.k1e, 0.0), "K1 against δv; vertical left alone");
        assert_eq!(f.climb_m_s, 0.0);
        // the transport rate of an extra velocity K2·δv is [vE/R, −vN/R, ·]; the loop takes it off
        let extra = Vector3::new(cfg.k2e * -2.0 / r, -cfg.k2n * 1.0 / r, 0.0);
        assert_eq!(f.tilt_rate_ned, -extra);
        // no error, no forcing
        assert_eq!(horizontal(&cfg, &Vector3::zeros(), r), Forcing::default());
    }

    #[test]
    fn the_horizontal_loop_damps_a_velocity_error_of_a_parked_ins_as_k1_says() {
        // parked, error-free sensors, a 1 m/s north velocity error; the reference (GPS) says 0
        let cfg = PaperConfig::default();
        let pos = Geodetic::from_degrees(44.8, 20.45, 150.0);
        let q = nalgebra::UnitQuaternion::identity();
        let dt = 0.01;
        let w_b = earth_rate_ned(pos.lat_rad);
        let f_b = Vector3::new(0.0, 0.0, -normal_gravity(pos.lat_rad, pos.h_m));
        let inc = Increment { dtheta: w_b * dt, dv: f_b * dt, dt };
        let mut free = Mechanization::new(NavState { pos, vel_ned: Vector3::new(1.0, 0.0, 0.0), q_bn: q });
        let mut damped = free.clone();
        let (r_m, r_n) = radii(pos.lat_rad);
        let radius = (r_m * r_n).sqrt() + pos.h_m;
        let seconds = 10.0;
        for _ in 0..(seconds / dt) as usize {
            free.step(&inc, &Forcing::default());
            let dv = damped.state.vel_ned;
            damped.step(&inc, &horizontal(&cfg, &dv, radius));
        }
        let expected = (-cfg.k1n * seconds).exp();
        let got = damped.state.vel_ned.x;
        assert!((got - expected).abs() < 0.02, "north velocity error {got} m/s after {seconds} s, K1 says {expected}");
        assert!(free.state.vel_ned.x > 0.95, "undamped it stays (Schuler: 84 min): {}", free.state.vel_ned.x);
    }
}
