//! Quantities derived from the configuration, each defined once: every stage (strapdown,
//! filter, supervisor) asks here, so they cannot disagree at a boundary (a fix exactly one
//! timeout old, a delay rounded two ways).

use super::{FilterKind, NavConfig};
use crate::damping::Kinematics;
use crate::types::GpsFix;
use strapnav_earth::magnetic::MagneticField;

/// A configured duration (s) in ns of event time, rounded to the nearest.
pub fn duration_ns(seconds: f64) -> i64 {
    (seconds * 1e9).round() as i64
}

impl NavConfig {
    /// The correction delay D (ns): a filter output made at t is applied at the first IMU epoch
    /// at or after t + D.
    pub fn correction_delay_ns(&self) -> i64 {
        duration_ns(self.ekf.correction_delay_s)
    }

    /// Each sensor's time-stamp latency (ns), in stream order: IMU, GPS, baro, magnetometer.
    pub fn latencies_ns(&self) -> [i64; 4] {
        [self.imu.latency_s, self.gps.latency_s, self.baro.latency_s, self.mag.latency_s].map(duration_ns)
    }

    /// The GPS timeout (ns).
    pub fn gps_timeout_ns(&self) -> i64 {
        duration_ns(self.gps.timeout_s)
    }

    /// Whether the magnetometer's flux is fused as a 3-D vector (closed-loop filter with
    /// `mag.fuse_vector`; else as a heading).
    pub fn fuses_mag_vector(&self) -> bool {
        self.mag.fuse_vector && self.filter == FilterKind::Eskf
    }

    /// Whether the filter estimates the GPS velocity's lag (a state, see `gps.velocity_latency_sigma_s`).
    pub fn estimates_velocity_lag(&self) -> bool {
        self.filter == FilterKind::Eskf && self.gps.use_velocity && self.gps.velocity_latency_sigma_s > 0.0
    }

    /// Whether a fix is good enough to use: valid, and no worse than `gps.max_hacc_m` (a fix
    /// that reports no accuracy is taken at its word).
    pub fn gps_usable(&self, fix: &GpsFix) -> bool {
        fix.valid && fix.hacc_m.is_none_or(|h| h <= self.gps.max_hacc_m)
    }

    /// Whether GPS is present at `t_ns` given the last usable fix at `last_fix_ns`: a fix counts
    /// for less than the timeout after it; at exactly the timeout the outage has begun (the
    /// supervisor's deadline).
    pub fn gps_present(&self, last_fix_ns: Option<i64>, t_ns: i64) -> bool {
        last_fix_ns.is_some_and(|f| t_ns.saturating_sub(f) < self.gps_timeout_ns())
    }

    /// The magnetic declination (rad, east positive): configured, else the model's at the
    /// alignment's position and date, else 0.
    pub fn declination_rad(&self, field: Option<&MagneticField>) -> f64 {
        match (self.mag.declination_deg, field) {
            (Some(d), _) => d.to_radians(),
            (None, Some(f)) => f.declination_rad,
            (None, None) => 0.0,
        }
    }

    /// The multiplier of the paper's loop gains (sec. 6): 1 with GPS; in an outage the gain of
    /// the kinematic regime, from the stationary flag and the yaw rate (rad/s).
    pub fn loop_gain(&self, gps_present: bool, stationary: bool, yaw_rate_rad_s: f64) -> f64 {
        if gps_present {
            return 1.0;
        }
        let p = &self.paper;
        Kinematics::classify(stationary, yaw_rate_rad_s, p.manoeuvre_rate_deg_s.to_radians()).outage_gain(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fix_counts_for_less_than_the_timeout_after_it() {
        let c = NavConfig::default();
        let to = c.gps_timeout_ns();
        assert!(!c.gps_present(None, 0));
        assert!(c.gps_present(Some(0), 0));
        assert!(c.gps_present(Some(0), to - 1));
        assert!(!c.gps_present(Some(0), to), "at exactly the timeout the outage has begun");
        assert!(c.gps_present(Some(10), 5), "a fix later than the query still counts");
        assert!(!c.gps_present(Some(i64::MIN), i64::MAX), "no overflow");
    }

    #[test]
    fn a_usable_fix_is_valid_and_accurate_enough() {
        let c = NavConfig::default();
        let fix = |valid, hacc| GpsFix { valid, hacc_m: hacc, ..GpsFix::no_fix(0) };
        assert!(c.gps_usable(&fix(true, None)));
        assert!(c.gps_usable(&fix(true, Some(c.gps.max_hacc_m))));
        assert!(!c.gps_usable(&fix(true, Some(c.gps.max_hacc_m + 0.1))));
        assert!(!c.gps_usable(&fix(false, Some(1.0))));
    }

    #[test]
    fn durations_round_to_the_nearest_ns() {
        assert_eq!(duration_ns(0.05), 50_000_000);
        assert_eq!(duration_ns(1e-9 * 0.6), 1);
        let c = NavConfig::default();
        assert_eq!(c.correction_delay_ns(), 50_000_000);
    }

    #[test]
    fn the_loop_gain_is_one_with_gps_and_the_regimes_in_an_outage() {
        let c = NavConfig::default();
        let p = &c.paper;
        let fast = (p.manoeuvre_rate_deg_s * 2.0).to_radians();
        assert_eq!(c.loop_gain(true, true, fast), 1.0);
        assert_eq!(c.loop_gain(false, true, 0.0), p.outage_gain_stationary);
        assert_eq!(c.loop_gain(false, false, 0.0), p.outage_gain_straight);
        assert_eq!(c.loop_gain(false, false, -fast), p.outage_gain_manoeuvre);
    }
}
