//! GPS receiver: position with a time-correlated (first-order Gauss-Markov) error plus white
//! noise, velocity with white noise, an antenna lever arm, and outage windows.

use super::{Stream, gauss, stream_rng};
use crate::scenario::{Gps, OutageRows};
use crate::truth::TruthState;
use nalgebra::Vector3;
use rand_chacha::ChaCha8Rng;
use strapnav_earth::offset_geodetic;
use strapnav_earth::transport_rate_ned;
use strapnav_io::{GpsFixData, GpsRow};

pub struct GpsModel {
    cfg: Gps,
    rng: ChaCha8Rng,
    /// current correlated position error, NED (m)
    gm: Option<Vector3<f64>>,
    last_t: f64,
}

impl GpsModel {
    pub fn new(cfg: &Gps, seed: u64) -> Self {
        Self { cfg: cfg.clone(), rng: stream_rng(seed, Stream::Gps), gm: None, last_t: 0.0 }
    }

    fn noise3(&mut self, sigma: [f64; 3]) -> Vector3<f64> {
        Vector3::new(gauss(&mut self.rng) * sigma[0], gauss(&mut self.rng) * sigma[1], gauss(&mut self.rng) * sigma[2])
    }

    /// True while `t` is inside an outage window.
    pub fn in_outage(&self, t: f64) -> bool {
        self.cfg.outages.iter().any(|w| t >= w[0] && t < w[1])
    }

    /// The receiver's report at the truth epoch, or `None` for a gap in the file. The error
    /// processes run on through outages (the sky does not stop for them).
    pub fn measure(&mut self, s: &TruthState) -> Option<GpsRow> {
        let c = self.cfg.clone();
        let (err_pos, err_vel) = if c.perfect {
            (Vector3::zeros(), Vector3::zeros())
        } else {
            let sigma = Vector3::from(c.position_sigma_m);
            let gm = match self.gm {
                None => self.noise3(c.position_sigma_m),
                Some(prev) => {
                    let phi = (-(s.t - self.last_t) / c.position_tau_s).exp();
                    let q = (1.0 - phi * phi).sqrt();
                    let w = self.noise3([1.0; 3]);
                    prev * phi + sigma.component_mul(&w) * q
                }
            };
            self.gm = Some(gm);
            let white = self.noise3(c.position_white_m);
            (gm + white, self.noise3(c.velocity_sigma_m_s))
        };
        self.last_t = s.t;
        if self.in_outage(s.t) {
            return match c.outage_rows {
                OutageRows::Gap => None,
                OutageRows::NoFix => Some(GpsRow { t: s.t, fix: None }),
            };
        }
        let c_bn = s.c_bn();
        let lever = Vector3::from(c.lever_arm_m);
        let antenna = offset_geodetic(&s.pos, &(c_bn * lever));
        let measured = offset_geodetic(&antenna, &err_pos);
        // antenna velocity: v + C_b^n (ω_eb^b × l), ω_eb^b ≈ ω_nb^b + C_n^b ω_en^n
        let w_en = transport_rate_ned(s.pos.lat_rad, s.pos.h_m, &s.kin.v_ned);
        let w_eb = s.kin.omega_nb_b() + c_bn.transpose() * w_en;
        let v = s.kin.v_ned + c_bn * w_eb.cross(&lever) + err_vel;
        let h_sigma = ((c.position_sigma_m[0].powi(2)
            + c.position_white_m[0].powi(2)
            + c.position_sigma_m[1].powi(2)
            + c.position_white_m[1].powi(2))
            / 2.0)
            .sqrt();
        let v_sigma = (c.position_sigma_m[2].powi(2) + c.position_white_m[2].powi(2)).sqrt();
        let s_sigma = ((c.velocity_sigma_m_s[0].powi(2) + c.velocity_sigma_m_s[1].powi(2)) / 2.0).sqrt();
        let floor = |x: f64| if c.perfect { 0.01 } else { x.max(0.01) };
        Some(GpsRow {
            t: s.t,
            fix: Some(GpsFixData {
                lat_deg: measured.lat_rad.to_degrees(),
                lon_deg: measured.lon_rad.to_degrees(),
                h_m: measured.h_m,
                vel_ned_m_s: Some(v.into()),
                hacc_m: Some(floor(h_sigma)),
                vacc_m: Some(floor(v_sigma)),
                sacc_m_s: Some(floor(s_sigma)),
            }),
        })
    }
}
