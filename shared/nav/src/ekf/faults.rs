//! The faults the measurements reveal, and what the filter does about them: a frozen GPS
//! velocity or barometer, a GPS to re-anchor on, a barometer to re-bias, an INS height to
//! re-open, a disturbed magnetic field (see `measurements` for where each is judged).

use super::{Ekf, state};
use crate::messages::InsState;
use crate::types::GpsFix;
use nalgebra::Vector3;
use state::{BARO, GM, POS};
use strapnav_earth::geodesy::ned_difference;
use strapnav_earth::magnetic::MagneticField;

/// How many identical readings in a row make a sensor frozen: a run its own repeats would give
/// by chance less than once in 10⁹ (each pair equal with the observed share, Laplace's rule),
/// never fewer than `min_run`. A coarse sensor at rest repeats itself often; a run far longer
/// than its habit is a frozen sensor.
pub(super) fn frozen_run_length(pairs: u64, equal: u64, min_run: u32) -> u32 {
    let p = (equal as f64 + 1.0) / (pairs as f64 + 2.0);
    let by_chance = 1.0 + (1e-9f64).ln() / p.ln();
    (by_chance.ceil().min(1000.0) as u32).max(min_run)
}

/// A velocity repeated below this speed (m/s) may be a receiver's honest zero.
const FROZEN_MIN_SPEED_M_S: f64 = 0.5;
/// … and the position must have moved this far (m) between the two fixes.
const FROZEN_MIN_MOVE_M: f64 = 0.2;

impl Ekf {
    /// The fix's velocity repeats the previous fix's bit for bit while its position moved: the
    /// receiver's velocity is frozen (counted; not fused).
    pub(super) fn velocity_frozen(&mut self, fix: &GpsFix) -> bool {
        let Some(v) = fix.vel_ned_m_s else { return false };
        let previous = self.faults.last_gps_velocity.replace((v, fix.pos));
        let frozen = previous.is_some_and(|(pv, pp)| {
            pv == v && v.norm() > FROZEN_MIN_SPEED_M_S && ned_difference(&pp, &fix.pos).xy().norm() > FROZEN_MIN_MOVE_M
        });
        self.stats.gps_velocity_frozen += u64::from(frozen);
        frozen
    }

    /// GPS rejected again and again: believe it, re-anchor the position on it.
    pub(super) fn reanchor(&mut self, residual: &Vector3<f64>, sigma: &Vector3<f64>) {
        self.stats.gps_resets += 1;
        self.consecutive_gps_rejections = 0;
        self.first_gps_rejection_ns = None;
        for k in 0..3 {
            let i = POS.at(k);
            self.x[i] += residual[k] - self.x[GM.at(k)];
            for j in 0..state::N {
                self.p[(i, j)] = 0.0;
                self.p[(j, i)] = 0.0;
            }
            self.p[(i, i)] = sigma[k] * sigma[k];
        }
    }

    /// The INS height is wrong by about `residual` (m, up): its variance grows by it, so the
    /// next heights are fused.
    pub(super) fn open_height(&mut self, residual: f64) {
        self.stats.height_reopened += 1;
        let i = POS.at(2);
        self.p[(i, i)] += residual * residual;
        self.faults.first_baro_rejection_ns = None;
    }

    /// Take the barometer's current disagreement as its new bias, with the GPS height's σ.
    pub(super) fn rebias_baro(&mut self, residual: f64) {
        self.stats.baro_rebiased += 1;
        if let Some(b) = &mut self.baro_bias {
            *b += residual - self.x[BARO.start];
        }
        self.x[BARO.start] = 0.0;
        let i = BARO.start;
        for j in 0..state::N {
            self.p[(i, j)] = 0.0;
            self.p[(j, i)] = 0.0;
        }
        let vacc = self.cfg.gps.default_vacc_m;
        self.p[(i, i)] = vacc * vacc;
        self.faults.first_baro_rejection_ns = None;
    }

    /// The calibrated field's strength or dip is off the World Magnetic Model's by more than
    /// `mag.norm_tolerance` / `mag.dip_tolerance_deg`: something near the sensor disturbs it.
    pub(super) fn field_disturbed(&self, s: &InsState, m_cal: &Vector3<f64>, field: &MagneticField) -> bool {
        let mc = &self.cfg.mag;
        crate::mag_aiding::field_disturbed(
            &s.q_bn,
            m_cal,
            &field.b_ned_ut,
            mc.norm_tolerance,
            mc.dip_tolerance_deg.to_radians(),
        )
    }
}
