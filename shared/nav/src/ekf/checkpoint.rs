//! What a restarted filter needs to go on where the last one was: its own states (the INS's
//! are on the bus: the strapdown never stopped), the covariance, and its counters. Taken after
//! an output, when the error estimate has been handed to the strapdown, so it resumes with
//! a zero estimate. Pure: the service decides where it is kept.

use super::Ekf;
use super::state::{Cov, N};
use crate::messages::InsState;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// The filter's state at `t_ns`, as a restart resumes from it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Event time of the last prediction (ns).
    pub t_ns: i64,
    /// The strapdown alignment it belongs to: another one is a new filter.
    pub align_epoch: u32,
    /// The last output's number.
    pub seq: u64,
    /// The covariance, row-major N × N.
    pub p: Vec<f64>,
    /// The filter-owned estimates: GPS position error (NED m) and its σ, residual hard iron
    /// (body µT), soft iron, baro bias (m).
    pub gm_ned_m: [f64; 3],
    pub gm_sigma_ned_m: [f64; 3],
    pub mag_bias_ut: [f64; 3],
    pub mag_soft: [f64; 2],
    /// The IMU mounting estimate: roll, pitch, yaw (rad).
    #[serde(default)]
    pub mount_rpy_rad: [f64; 3],
    /// The GPS time offset estimate (s).
    #[serde(default)]
    pub time_offset_s: f64,
    /// The GPS velocity's lag estimate beyond the configured (s).
    #[serde(default)]
    pub velocity_lag_s: f64,
    /// The suspension's pitch compliance, configured + estimated (rad per m/s²); `None`: as
    /// configured. (A checkpoint of a filter with fewer states is refused by its covariance's
    /// size and the filter starts afresh.)
    #[serde(default)]
    pub pitch_per_accel_rad_s2: Option<f64>,
    pub baro_bias_m: Option<f64>,
    pub last_gps_ns: Option<i64>,
    pub last_mag_ns: Option<i64>,
    /// The magnetometer's noise measured so far: the running mean of its readings' squared
    /// second differences (µT² per axis; `None`: none yet).
    #[serde(default)]
    pub mag_noise_mean_d2_ut2: Option<[f64; 3]>,
    /// Something gave the heading already (else the next straight drive's course sets it).
    #[serde(default)]
    pub heading_observed: bool,
    /// What the barometer's repeats have taught the frozen-sensor test: reading pairs seen,
    /// and how many were identical.
    #[serde(default)]
    pub baro_pairs: u64,
    #[serde(default)]
    pub baro_equal_pairs: u64,
}

/// Why a checkpoint cannot be resumed from.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ResumeError {
    #[error("the covariance has {0} entries, not {N}×{N}")]
    Size(usize),
    #[error("the covariance is not one (not finite, not symmetric positive semi-definite)")]
    NotACovariance,
}

impl Ekf {
    /// The checkpoint to resume from, once the filter runs (right after an output).
    pub fn checkpoint(&self) -> Option<Checkpoint> {
        self.active.then(|| Checkpoint {
            t_ns: self.t_p,
            align_epoch: self.align_epoch,
            seq: self.seq,
            p: self.p.transpose().iter().copied().collect(),
            gm_ned_m: self.gm.into(),
            gm_sigma_ned_m: self.gm_sigma.into(),
            mag_bias_ut: self.mag_bias.into(),
            mag_soft: self.mag_soft,
            mount_rpy_rad: {
                let (r, p, y) = self.mount.euler_angles();
                [r, p, y]
            },
            time_offset_s: self.time_offset_s,
            velocity_lag_s: self.velocity_lag_s,
            pitch_per_accel_rad_s2: Some(self.squat_rad_per_m_s2),
            baro_bias_m: self.baro_bias,
            last_gps_ns: self.last_gps_ns,
            last_mag_ns: self.last_mag_ns,
            mag_noise_mean_d2_ut2: self.mag_noise.mean_square_difference(),
            heading_observed: self.heading_observed,
            baro_pairs: self.faults.baro_pairs,
            baro_equal_pairs: self.faults.baro_equal_pairs,
        })
    }

    /// Go on from `c` (a restarted filter): the next INS state of the same alignment continues
    /// it, its covariance predicted across the time the filter was away; one of another
    /// alignment starts afresh as before.
    pub fn resume(&mut self, c: &Checkpoint) -> Result<(), ResumeError> {
        if c.p.len() != N * N {
            return Err(ResumeError::Size(c.p.len()));
        }
        let p = Cov::from_row_slice(&c.p);
        if super::update::check_covariance(&p).is_err() {
            return Err(ResumeError::NotACovariance);
        }
        self.active = true;
        self.align_epoch = c.align_epoch;
        self.x = super::StateVec::zeros();
        self.p = p;
        self.t_p = c.t_ns;
        self.next_predict_ns = c.t_ns;
        self.acc = Default::default();
        self.pending.clear();
        self.seq = c.seq;
        self.gm = Vector3::from(c.gm_ned_m);
        self.gm_sigma = Vector3::from(c.gm_sigma_ned_m);
        self.mag_bias = Vector3::from(c.mag_bias_ut);
        self.mag_soft = c.mag_soft;
        let [r, p, y] = c.mount_rpy_rad;
        self.mount = nalgebra::Rotation3::from_euler_angles(r, p, y);
        self.time_offset_s = c.time_offset_s;
        self.velocity_lag_s = c.velocity_lag_s;
        self.squat_rad_per_m_s2 =
            c.pitch_per_accel_rad_s2.unwrap_or_else(|| self.cfg.nhc.pitch_per_accel_deg_s2.to_radians());
        self.baro_bias = c.baro_bias_m;
        self.last_gps_ns = c.last_gps_ns;
        self.last_mag_ns = c.last_mag_ns;
        self.mag_noise.restore(c.mag_noise_mean_d2_ut2);
        self.heading_observed = c.heading_observed;
        self.faults.baro_pairs = c.baro_pairs;
        self.faults.baro_equal_pairs = c.baro_equal_pairs;
        self.resuming = true;
        self.smoother_reset();
        self.stats.resumes += 1;
        Ok(())
    }

    /// The first INS state after a resume: the magnetic field at its position, and output
    /// numbers past every one the strapdown has applied (the last filter's outputs after the
    /// checkpoint included: a new output must never look applied already).
    pub(super) fn finish_resume(&mut self, s: &InsState) {
        if !std::mem::take(&mut self.resuming) {
            return;
        }
        if self.field.is_none() {
            self.field = strapnav_earth::magnetic::magnetic_field(&s.pos, self.date).ok();
        }
        self.seq = self.seq.max(s.applied_through);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::NavConfig;
    use crate::messages::InsPhase;
    use crate::types::GpsFix;
    use strapnav_earth::Geodetic;
    use strapnav_earth::magnetic::CivilDate;

    const MS: i64 = 1_000_000;

    fn state(t_ns: i64, applied_through: u64) -> InsState {
        InsState {
            phase: InsPhase::Navigating,
            align_epoch: 1,
            dt_s: 0.01,
            pos: Geodetic::from_degrees(44.8, 20.45, 150.0),
            f_b: Vector3::new(0.0, 0.0, -9.81),
            applied_through,
            ..InsState::waiting(t_ns)
        }
    }

    fn driven(ekf: &mut Ekf, from_ms: i64, to_ms: i64) {
        for k in (from_ms / 10)..(to_ms / 10) {
            let t = k * 10 * MS;
            ekf.on_ins(&state(t, ekf.seq));
            if k % 100 == 0 {
                let fix = GpsFix { valid: true, hacc_m: Some(2.0), pos: state(t, 0).pos, ..GpsFix::no_fix(t) };
                let _ = ekf.on_gps(&fix);
            }
            ekf.take_outputs().for_each(drop);
        }
    }

    #[test]
    fn a_resumed_filter_goes_on_with_the_covariance_and_estimates_it_left() {
        let cfg = NavConfig::default();
        let date = CivilDate { year: 2026, month: 12, day: 17 };
        let mut a = Ekf::new(&cfg, date);
        assert!(a.checkpoint().is_none(), "nothing to resume before the filter runs");
        driven(&mut a, 0, 20_000);
        // what the fault tests learnt, and that the heading is known, go on too
        a.heading_observed = true;
        (a.faults.baro_pairs, a.faults.baro_equal_pairs) = (900, 40);
        let c = a.checkpoint().expect("running"); // ok: test
        let mut b = Ekf::new(&cfg, date);
        b.resume(&c).expect("a checkpoint of a running filter resumes"); // ok: test
        assert!(b.is_active());
        assert_eq!(b.covariance(), a.covariance());
        assert_eq!(b.checkpoint(), Some(c.clone()));
        assert!(b.heading_observed && (b.faults.baro_pairs, b.faults.baro_equal_pairs) == (900, 40));
        // the strapdown applied outputs of the old filter past the checkpoint: the new one's
        // numbers go past them
        b.on_ins(&state(20_500 * MS, c.seq + 7));
        let out: Vec<_> = b.take_outputs().collect();
        assert!(out.iter().all(|o| o.seq > c.seq + 7), "{:?}", out.iter().map(|o| o.seq).collect::<Vec<_>>());
        // its covariance was predicted across the half second it was away
        assert!(b.covariance()[(0, 0)] > a.covariance()[(0, 0)]);
        assert_eq!(b.stats.resumes, 1);
        assert_eq!(b.stats.initialisations, 0, "it did not start afresh");
    }

    #[test]
    fn a_checkpoint_that_is_not_one_is_refused() {
        let cfg = NavConfig::default();
        let date = CivilDate { year: 2026, month: 12, day: 17 };
        let mut a = Ekf::new(&cfg, date);
        driven(&mut a, 0, 2_000);
        let c = a.checkpoint().expect("running"); // ok: test
        let mut b = Ekf::new(&cfg, date);
        assert_eq!(b.resume(&Checkpoint { p: vec![0.0; 3], ..c.clone() }), Err(ResumeError::Size(3)));
        let mut bad = c.clone();
        bad.p[0] = f64::NAN;
        assert_eq!(b.resume(&bad), Err(ResumeError::NotACovariance));
        assert!(!b.is_active(), "a refused checkpoint changes nothing");
    }
}
