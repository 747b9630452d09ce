//! TCM2-50 magnetometer: the World Magnetic Model's field rotated into the body, through soft
//! and hard iron, with white noise and quantisation.

use super::{Stream, gauss, quantize, stream_rng};
use crate::scenario::Mag;
use crate::truth::TruthState;
use nalgebra::{Matrix3, Vector3};
use rand_chacha::ChaCha8Rng;
use strapnav_earth::magnetic::{CivilDate, MagneticError, magnetic_field};
use strapnav_io::MagRow;

pub struct MagModel {
    cfg: Mag,
    date: CivilDate,
    soft: Matrix3<f64>,
    rng: ChaCha8Rng,
    /// field cache: re-evaluated when the vehicle has moved ~1 km (the field changes by a few nT)
    cached: Option<(strapnav_earth::Geodetic, Vector3<f64>)>,
}

impl MagModel {
    pub fn new(cfg: &Mag, date: CivilDate, seed: u64) -> Self {
        let soft = Matrix3::from_fn(|i, j| cfg.soft_iron[i][j]);
        Self { cfg: cfg.clone(), date, soft, rng: stream_rng(seed, Stream::Mag), cached: None }
    }

    fn field(&mut self, s: &TruthState) -> Result<Vector3<f64>, MagneticError> {
        if let Some((p, b)) = &self.cached
            && strapnav_earth::ned_offset(p, &s.pos).norm() < 1000.0
        {
            return Ok(*b);
        }
        let b = magnetic_field(&s.pos, self.date)?.b_ned_ut;
        self.cached = Some((s.pos, b));
        Ok(b)
    }

    pub fn measure(&mut self, s: &TruthState) -> Result<MagRow, MagneticError> {
        let b_body = s.c_bn().transpose() * self.field(s)?;
        if self.cfg.perfect {
            return Ok(MagRow { t: s.t, flux_ut: b_body.into() });
        }
        let noise = Vector3::new(gauss(&mut self.rng), gauss(&mut self.rng), gauss(&mut self.rng)) * self.cfg.noise_ut;
        let m = self.soft * b_body + Vector3::from(self.cfg.hard_iron_ut) + noise;
        Ok(MagRow { t: s.t, flux_ut: m.map(|x| quantize(x, self.cfg.quantum_ut)).into() })
    }
}
