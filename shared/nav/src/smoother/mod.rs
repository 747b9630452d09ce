//! Post-processing: a forward–backward (Rauch–Tung–Striebel) smoother over a recorded run, as
//! GNSS/INS post-processors do. The forward filter records its epochs ([`SmootherLog`]) while
//! it runs; [`SmoothedTrack::new`] runs the backward pass over them, and
//! [`SmoothedTrack::apply`] turns each forward solution row into the smoothed one: every
//! epoch then knows the measurements after it too, so an outage is bridged from both ends.
//!
//! Memory: about 12 KB per prediction epoch (`ekf.predict_interval_s`, 0.1 s by default),
//! some 430 MB per hour of data (the solve's summary line says what it took).

mod log;
mod rts;

pub use log::{Nav9, SmootherLog};
pub use rts::SmootherStats;

use crate::attitude::rotation;
use crate::config::{FilterKind, NavConfig};
use crate::messages::OutputLead;
use crate::pipeline::Solution;
use crate::strapdown::offset_geodetic_small;
use nalgebra::Vector3;
use rts::SmoothedEpoch;

/// The backward pass's result, ready to be applied to the forward rows.
#[derive(Debug, Clone)]
pub struct SmoothedTrack {
    epochs: Vec<SmoothedEpoch>,
    offsets: Vec<(i64, Nav9)>,
    leads: Vec<(i64, OutputLead)>,
    pub stats: SmootherStats,
}

/// What the forward record takes per prediction epoch (bytes, measured: 106 MB for the 8 900
/// epochs of the paper drive).
pub const BYTES_PER_EPOCH: f64 = 11_900.0;

/// About how much memory smoothing `duration_s` of data with `cfg` will hold (bytes): an
/// epoch per `ekf.predict_interval_s`, at most one per IMU sample.
pub fn expected_bytes(cfg: &NavConfig, duration_s: f64) -> f64 {
    let epoch_s = cfg.ekf.predict_interval_s.max(1.0 / cfg.imu.rate_hz.max(1.0));
    duration_s.max(0.0) / epoch_s * BYTES_PER_EPOCH
}

/// Why a run with `cfg` cannot be smoothed, if it cannot: the `paper` filter's magnetometer
/// PI aiding (when there are magnetometer data, `with_mag`) and gyro output damping steer the
/// strapdown outside the filter's model, which a backward pass cannot follow (see [`rts`]).
pub fn unsmoothable(cfg: &NavConfig, with_mag: bool) -> Option<String> {
    if cfg.filter != FilterKind::Paper {
        return None;
    }
    let p = &cfg.paper;
    let pi = with_mag && cfg.mag.enabled && p.kp.iter().chain(&p.ki).any(|g| *g != 0.0);
    let why = match (pi, p.gyro_damping) {
        (false, false) => return None,
        (true, false) => "its magnetometer PI aiding (paper.kp, paper.ki)",
        (false, true) => "its gyro output damping (paper.gyro_damping)",
        (true, true) => "its magnetometer PI aiding (paper.kp, paper.ki) and gyro output damping",
    };
    Some(format!(
        "the paper filter cannot be smoothed: {why} steers the strapdown outside the filter's model, which a \
         backward pass cannot follow; smooth with the default filter (eskf)"
    ))
}

fn v3(a: &Nav9, from: usize) -> Vector3<f64> {
    Vector3::new(a[from], a[from + 1], a[from + 2])
}

impl SmoothedTrack {
    /// Run the backward pass over `log`.
    pub fn new(mut log: SmootherLog) -> Self {
        let bytes = log.bytes() as u64;
        let (epochs, stats) = rts::backward(&mut log);
        Self { epochs, offsets: log.offsets, leads: log.leads, stats: SmootherStats { bytes, ..stats } }
    }

    /// The smoothed row for the forward row `s`: unchanged where the filter did not run.
    pub fn apply(&self, s: &Solution) -> Solution {
        if s.std_pos_ned.is_none() {
            return *s;
        }
        let k = self.epochs.partition_point(|e| e.t_ns <= s.t_ns);
        let Some(epoch) = k.checked_sub(1).and_then(|k| self.epochs.get(k)) else { return *s };
        // the forward row is the nominal plus the offset it carried; the nominal of rows before
        // a correction applied within the epoch lacks it
        let mut c = epoch.correction;
        for (t, a) in &epoch.applied {
            if *t > s.t_ns {
                for (ci, ai) in c.iter_mut().zip(a) {
                    *ci += ai;
                }
            }
        }
        let k = self.offsets.partition_point(|(t, _)| *t <= s.t_ns);
        if let Some((_, o)) = k.checked_sub(1).and_then(|k| self.offsets.get(k)) {
            for (ci, oi) in c.iter_mut().zip(o) {
                *ci -= oi;
            }
        }
        // a row led onto the GPS's clock (see `OutputLead`) is led by the smoothed offset
        // instead (the lead is −offset, at least zero), and is as uncertain as that offset times
        // the speed, as the forward filter's
        let k = self.leads.partition_point(|(t, _)| *t <= s.t_ns);
        let lead = k.checked_sub(1).and_then(|k| self.leads.get(k)).map(|(_, l)| *l).unwrap_or_default();
        if lead.s > 0.0 {
            // the lead's moves are rates times its length: rescaled to the smoothed length
            let more = (lead.s - epoch.d_toff).max(0.0) - lead.s;
            let (rate_v, rate_att) = (lead.d_vel_ned / lead.s, lead.d_att / lead.s);
            for k in 0..3 {
                c[k] += s.vel_ned[k] * more;
                c[3 + k] += rate_v[k] * more;
                c[6 + k] += rate_att[k] * more;
            }
        }
        let std_pos = Vector3::from_fn(|k, _| {
            let (sigma, v) = (epoch.sigma[k], s.vel_ned[k]);
            if lead.s > 0.0 {
                OutputLead::sigma(sigma * sigma, v, epoch.toff_var, epoch.pos_toff_cov[k])
            } else {
                sigma
            }
        });
        Solution {
            pos: offset_geodetic_small(&s.pos, &v3(&c, 0)),
            vel_ned: s.vel_ned + v3(&c, 3),
            q_bn: rotation(&v3(&c, 6)) * s.q_bn,
            std_pos_ned: Some(std_pos),
            std_vel_ned: Some(v3(&epoch.sigma, 3)),
            std_att_ned: Some(v3(&epoch.sigma, 6)),
            ..*s
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::{Faults, Mode};
    use nalgebra::UnitQuaternion;
    use strapnav_earth::Geodetic;
    use strapnav_earth::geodesy::ned_difference;

    #[test]
    fn a_led_row_is_led_by_the_smoothed_offset_and_takes_in_its_sigma() {
        // the forward row was led 0.2 s (offset −0.2 s); the smoother finds the offset 0.05 s
        // later (−0.15 s): the row goes back 0.05 s along its velocity and acceleration
        let epoch = SmoothedEpoch {
            t_ns: 0,
            correction: [0.0; 9],
            sigma: [1.0; 9],
            applied: Vec::new(),
            d_toff: 0.05,
            toff_var: 0.01f64.powi(2),
            pos_toff_cov: [0.0; 3],
        };
        let lead = OutputLead { s: 0.2, d_vel_ned: Vector3::new(0.2, 0.0, 0.0), d_att: Vector3::new(0.0, 0.0, 0.02) };
        let track = SmoothedTrack {
            epochs: vec![epoch],
            offsets: Vec::new(),
            leads: vec![(0, lead)],
            stats: SmootherStats::default(),
        };
        let pos = Geodetic { lat_rad: 0.8, lon_rad: 0.3, h_m: 100.0 };
        let row = Solution {
            t_ns: 1_000_000,
            pos,
            vel_ned: Vector3::new(10.0, 0.0, 0.0),
            q_bn: UnitQuaternion::identity(),
            mode: Mode::Nav,
            std_pos_ned: Some(Vector3::repeat(1.0)),
            std_vel_ned: Some(Vector3::repeat(1.0)),
            std_att_ned: Some(Vector3::repeat(1.0)),
            faults: Faults::NONE,
        };
        let s = track.apply(&row);
        let moved = ned_difference(&pos, &s.pos);
        assert!((moved.x + 0.5).abs() < 1e-6 && moved.y.abs() < 1e-6, "{moved:?}");
        assert!((s.vel_ned.x - (10.0 - 0.05)).abs() < 1e-12, "{:?}", s.vel_ned);
        let (_, _, yaw) = s.q_bn.euler_angles();
        assert!((yaw + 0.005).abs() < 1e-9, "{yaw}");
        let sigma = s.std_pos_ned.unwrap_or_default();
        assert!((sigma.x - 1.01f64.sqrt()).abs() < 1e-12 && (sigma.y - 1.0).abs() < 1e-12, "{sigma:?}");
        // a row not led keeps its place and the epoch's σ
        let track = SmoothedTrack { leads: Vec::new(), ..track };
        let s = track.apply(&row);
        assert_eq!(s.pos, pos);
        assert_eq!(s.std_pos_ned, Some(Vector3::repeat(1.0)));
    }

    #[test]
    fn the_expected_memory_counts_an_epoch_per_prediction_and_never_more_than_per_sample() {
        let mut cfg = NavConfig::default();
        let paper = expected_bytes(&cfg, 890.0);
        assert!((paper - 106e6).abs() < 2e6, "{paper}");
        cfg.ekf.predict_interval_s = 0.001;
        assert!((expected_bytes(&cfg, 890.0) / paper - 10.0).abs() < 1e-9, "at most one per 100 Hz sample");
    }
}
