//! What the filter's 1-σ becomes while its outputs are late (a stalled or dead filter, live).
//!
//! The strapdown publishes each solution with the σ of the last filter output it applied. That
//! output normally is at most one prediction interval plus the correction delay D old; beyond
//! that the solution is uncorrected inertial navigation, and its σ must keep growing as free
//! inertial errors do, not stay at the last corrected value. Over a lateness τ (s), from the
//! last output's σ_p, σ_v, σ_ψ (position m, velocity m/s, attitude rad) and σ of its bias
//! estimates b_g, b_a (rad/s, m/s²), with the IMU's random walks ARW, VRW:
//!
//! - attitude: σ_ψ(τ)² = σ_ψ² + (b_g τ)² + ARW² τ
//! - velocity: σ_v(τ)² = σ_v² + ((g σ_tilt(τ) + b_a) τ)² + VRW² τ (a tilt leaks gravity; the
//!   tilt is the larger of the north and east components of σ_ψ)
//! - position: σ_p(τ)² = σ_p² + (σ_v τ)² + (½ (g σ_tilt(τ) + b_a) τ²)²
//!
//! per axis, with the worst horizontal axis's bias and noise figures: a bound a user can trust,
//! not a filter.

use crate::config::NavConfig;
use nalgebra::Vector3;

/// Standard gravity (m/s²) for the tilt-to-velocity leak.
const G_M_S2: f64 = 9.806_65;

/// 1-σ of position (NED m), velocity (NED m/s) and attitude (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sigmas {
    pub pos_ned: Vector3<f64>,
    pub vel_ned: Vector3<f64>,
    pub att: Vector3<f64>,
    /// the bias estimates' (body axes; rad/s, m/s²)
    pub gyro_bias: Vector3<f64>,
    pub accel_bias: Vector3<f64>,
}

impl Sigmas {
    /// A filter output's.
    pub fn of(o: &crate::messages::EkfOutput) -> Self {
        Self {
            pos_ned: o.std_pos_ned,
            vel_ned: o.std_vel_ned,
            att: o.std_att,
            gyro_bias: o.std_gyro_bias,
            accel_bias: o.std_accel_bias,
        }
    }
}

/// How old the last output may be before its σ grows (ns of event time): the filter emits at
/// least once a prediction interval (plus up to one IMU period, whose samples need not fall on
/// the interval), and its output is applied the correction delay D later; twice the interval
/// covers both.
pub fn allowed_age_ns(cfg: &NavConfig) -> i64 {
    crate::config::duration_ns(2.0 * cfg.ekf.predict_interval_s) + cfg.correction_delay_ns()
}

/// `last` grown over `late_s` seconds of uncorrected navigation (unchanged for `late_s` ≤ 0).
pub fn grown(last: &Sigmas, late_s: f64, cfg: &NavConfig) -> Sigmas {
    if late_s.is_nan() || late_s <= 0.0 {
        return *last;
    }
    let tau = late_s;
    let imu = &cfg.imu;
    let max = |v: [f64; 3]| v.iter().copied().fold(0.0f64, f64::max);
    let b_g = last.gyro_bias.max();
    let arw = max(imu.gyro_white_deg_sqrt_s).to_radians();
    let b_a = last.accel_bias.x.max(last.accel_bias.y);
    let vrw = max(imu.accel_white_m_s_sqrt_s);
    let att = last.att.map(|s| (s * s + (b_g * tau).powi(2) + arw * arw * tau).sqrt());
    // the tilt (north and east components; the heading's error leaks only the small
    // horizontal acceleration of a road vehicle) times gravity, and the accelerometer bias
    let leak = G_M_S2 * att.x.max(att.y) + b_a;
    let vel = last.vel_ned.map(|s| (s * s + (leak * tau).powi(2) + vrw * vrw * tau).sqrt());
    let pos = last
        .pos_ned
        .zip_map(&last.vel_ned, |p, v| (p * p + (v * tau).powi(2) + (0.5 * leak * tau * tau).powi(2)).sqrt());
    Sigmas { pos_ned: pos, vel_ned: vel, att, ..*last }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn last() -> Sigmas {
        Sigmas {
            pos_ned: Vector3::new(1.5, 1.5, 2.0),
            vel_ned: Vector3::new(0.05, 0.05, 0.1),
            att: Vector3::new(0.002, 0.002, 0.01),
            gyro_bias: Vector3::repeat(2e-4),
            accel_bias: Vector3::repeat(0.01),
        }
    }

    #[test]
    fn on_time_outputs_keep_their_sigma_and_late_ones_grow_without_bound() {
        let cfg = NavConfig::default();
        assert_eq!(grown(&last(), 0.0, &cfg), last());
        assert_eq!(grown(&last(), -1.0, &cfg), last());
        assert_eq!(grown(&last(), f64::NAN, &cfg), last());
        let mut prev = last();
        for k in 1..=60 {
            let s = grown(&last(), f64::from(k), &cfg);
            assert_eq!((s.gyro_bias, s.accel_bias), (last().gyro_bias, last().accel_bias));
            for (a, b) in [(s.pos_ned, prev.pos_ned), (s.vel_ned, prev.vel_ned), (s.att, prev.att)] {
                assert!(a.iter().zip(b.iter()).all(|(a, b)| a > b), "σ must grow at {k} s: {a:?} after {b:?}");
            }
            prev = s;
        }
        // after a minute of free inertial navigation a calibrated low-cost IMU is tens of metres
        // off at least, and the tilt σ has grown by the gyro bias σ times the time
        assert!(prev.pos_ned.x > 10.0, "{prev:?}");
        assert!(prev.att.x > 2e-4 * 60.0, "{prev:?}");
    }

    #[test]
    fn the_growth_starts_from_the_last_sigma_continuously() {
        let cfg = NavConfig::default();
        let s = grown(&last(), 1e-6, &cfg);
        assert!((s.pos_ned - last().pos_ned).norm() < 1e-6);
        assert!((s.vel_ned - last().vel_ned).norm() < 1e-3);
    }

    #[test]
    fn the_position_bound_holds_a_velocity_error_carried_for_the_lateness() {
        // with a perfect IMU the position σ grows exactly as σ_v τ
        let mut cfg = NavConfig::default();
        cfg.imu.gyro_white_deg_sqrt_s = [0.0; 3];
        cfg.imu.accel_white_m_s_sqrt_s = [0.0; 3];
        let l = Sigmas { att: Vector3::zeros(), gyro_bias: Vector3::zeros(), accel_bias: Vector3::zeros(), ..last() };
        let s = grown(&l, 10.0, &cfg);
        let want = (1.5f64.powi(2) + 0.5f64.powi(2)).sqrt();
        assert!((s.pos_ned.x - want).abs() < 1e-12, "{} vs {want}", s.pos_ned.x);
        assert_eq!(s.vel_ned, l.vel_ned);
    }
}
