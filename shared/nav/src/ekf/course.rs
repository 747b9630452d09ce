//! Heading from the GPS course: a car driving straight at speed moves along its body x axis,
//! so its course is its heading. The course sets a heading nothing else gave (no
//! magnetometer at the stop), and resets one that is found wrong — a magnetometer that lied
//! at the alignment, a guess 180° off — when the INS heading and velocity both disagree with
//! GPS for several fixes. An error that large is beyond the filter's linearisation: the
//! heading, the velocity and the position are set from GPS and their covariance opened.

use super::{Ekf, state};
use crate::messages::InsState;
use crate::types::GpsFix;
use nalgebra::Vector3;
use state::{ATT, GM, POS, TOFF, VEL, VLAT};
use strapnav_earth::geodesy::wrap_pi;

/// Consecutive disagreeing fixes before a known heading is reset.
const COURSE_RESET_FIXES: u32 = 3;

impl Ekf {
    /// Check the fix's course against the INS heading; reset the heading when it is unknown or
    /// found wrong. `residual`: the fix's position minus the INS's (NED, m). True when reset.
    pub(super) fn heading_from_course(
        &mut self,
        s: &InsState,
        fix: &GpsFix,
        residual: &Vector3<f64>,
        hacc_m: f64,
        sacc_m_s: f64,
    ) -> bool {
        let a = &self.cfg.align;
        let Some(v) = fix.vel_ned_m_s else { return false };
        let speed = v.xy().norm();
        if speed < a.course_speed_min_m_s || self.last_mean_w_b.z.abs() > a.course_rate_max_deg_s.to_radians() {
            return false;
        }
        let course = v.y.atan2(v.x);
        let (_, _, yaw) = s.q_bn.euler_angles();
        // the course is the vehicle's heading; the IMU's is turned from it by the mounting
        let heading_off = wrap_pi(course + self.mounting_estimate().z - yaw);
        let limit = a.course_reset_deg.to_radians();
        let velocity_off = (s.vel_ned.xy() - v.xy()).norm() > (0.3 * speed).max(3.0)
            || wrap_pi(s.vel_ned.y.atan2(s.vel_ned.x) - course).abs() > limit;
        if self.heading_observed {
            if heading_off.abs() > limit && velocity_off {
                self.course_disagreements += 1;
            } else {
                self.course_disagreements = 0;
            }
            if self.course_disagreements < COURSE_RESET_FIXES {
                return false;
            }
        }
        self.reset_heading(heading_off, &(v - s.vel_ned), residual, hacc_m, sacc_m_s.max(0.05 * speed));
        true
    }

    /// Set the heading error to `d_yaw` (rad), the velocity and position errors to the GPS's,
    /// each with its σ and no correlation left. `d_pos` is against the GPS less its correlated
    /// error as the filter had it; that error goes back to its prior, as do the GPS time offset
    /// and velocity lag, since the disagreement they had been explaining was the INS's (a wrong
    /// heading drives the INS away; taken partly for the GPS's slow error and a GPS stamped
    /// 0.8 s late, it stayed as a position error of metres for a minute after the reset).
    fn reset_heading(
        &mut self,
        d_yaw: f64,
        d_vel: &Vector3<f64>,
        d_pos: &Vector3<f64>,
        pos_sigma_m: f64,
        vel_sigma_m_s: f64,
    ) {
        self.smoother_reset();
        self.stats.heading_resets += 1;
        self.heading_observed = true;
        self.course_disagreements = 0;
        let head_sigma = self.cfg.align.course_heading_sigma_deg.to_radians();
        let gm_sigma = self.gm_sigma;
        let gm: [f64; 2] = std::array::from_fn(|k| std::mem::take(&mut self.gm[k]) + self.x[GM.at(k)]);
        let (toff_sigma, vlat_sigma) = self.timing_sigmas();
        self.time_offset_s = 0.0;
        self.velocity_lag_s = 0.0;
        let mut set = |i: usize, value: f64, sigma: f64| {
            self.x[i] = value;
            for j in 0..state::N {
                self.p[(i, j)] = 0.0;
                self.p[(j, i)] = 0.0;
            }
            self.p[(i, i)] = sigma * sigma;
        };
        set(ATT.at(2), d_yaw, head_sigma);
        // an INS running the wrong way looks like a GPS stamped a second late: the time offset
        // and the velocity lag it drove go back to their priors too
        set(TOFF.start, 0.0, toff_sigma);
        set(VLAT.start, 0.0, vlat_sigma);
        for k in 0..2 {
            set(GM.at(k), 0.0, gm_sigma[k]);
            set(VEL.at(k), d_vel[k], vel_sigma_m_s);
            set(POS.at(k), d_pos[k] + gm[k], pos_sigma_m);
        }
    }
}
