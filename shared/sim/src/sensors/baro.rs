//! BMP180 barometer: static pressure of the standard atmosphere at the vehicle's height above
//! mean sea level, with an absolute offset, a slow drift, white noise and quantisation.

use super::{Stream, gauss, quantize, stream_rng};
use crate::scenario::Baro;
use crate::truth::TruthState;
use rand_chacha::ChaCha8Rng;
use strapnav_earth::atmosphere::{pressure_at_altitude, temperature_at_altitude_c};
use strapnav_io::BaroRow;

pub struct BaroModel {
    cfg: Baro,
    geoid_undulation_m: f64,
    rng: ChaCha8Rng,
}

impl BaroModel {
    pub fn new(cfg: &Baro, geoid_undulation_m: f64, seed: u64) -> Self {
        Self { cfg: cfg.clone(), geoid_undulation_m, rng: stream_rng(seed, Stream::Baro) }
    }

    pub fn measure(&mut self, s: &TruthState) -> BaroRow {
        let c = &self.cfg;
        let h_msl = s.pos.h_m - self.geoid_undulation_m;
        let p = pressure_at_altitude(h_msl);
        let temp = temperature_at_altitude_c(h_msl);
        if c.perfect {
            return BaroRow { t: s.t, pressure_pa: p, temperature_c: Some(temp) };
        }
        let p = p + c.offset_pa + c.drift_pa_per_s * s.t + c.noise_pa * gauss(&mut self.rng);
        BaroRow {
            t: s.t,
            pressure_pa: quantize(p, c.quantum_pa),
            temperature_c: Some(quantize(temp + c.temperature_offset_c, c.temperature_quantum_c)),
        }
    }
}
