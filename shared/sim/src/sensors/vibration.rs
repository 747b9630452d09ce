//! Vibration a car adds to its IMU: the engine's firing tone (at standstill too) and road
//! vibration that grows with speed. Both are sums of sinusoids, i.e. the derivatives of
//! bounded micro-motions (tens of micrometres, hundredths of a degree), so they add no net
//! displacement or attitude: they only make the IMU output noisy and aliased, as a real one is.

use super::{Stream, stream_rng};
use crate::scenario::Vibration;
use nalgebra::Vector3;
use rand::RngExt;
use std::f64::consts::TAU;

#[derive(Debug, Clone, Copy)]
struct Tone {
    freq_hz: f64,
    phase: f64,
    /// amplitude at unit RMS of the mix
    weight: f64,
}

/// Instantaneous vibration of angular rate (rad/s) and specific force (m/s²) in body axes.
pub struct VibrationModel {
    cfg: Vibration,
    /// running phase of the engine's firing frequency (rad)
    engine_phase: f64,
    /// per-axis phase offsets of the engine tone: [gyro, accel][axis]
    engine_offsets: [[f64; 3]; 2],
    /// road tones: [gyro, accel][axis] → tones
    road: [[Vec<Tone>; 3]; 2],
}

impl VibrationModel {
    pub fn new(cfg: &Vibration, seed: u64) -> Self {
        let mut rng = stream_rng(seed, Stream::Vibration);
        let mut offsets = [[0.0; 3]; 2];
        for row in &mut offsets {
            for x in row.iter_mut() {
                *x = rng.random::<f64>() * TAU;
            }
        }
        let n = cfg.road_tones.max(1) as usize;
        let (f_lo, f_hi) = (cfg.road_band_hz[0].ln(), cfg.road_band_hz[1].ln());
        let mut tones = || -> Vec<Tone> {
            (0..n)
                .map(|_| Tone {
                    freq_hz: (f_lo + (f_hi - f_lo) * rng.random::<f64>()).exp(),
                    phase: rng.random::<f64>() * TAU,
                    // n equal tones of amplitude a have RMS a·√(n/2)
                    weight: (2.0 / n as f64).sqrt(),
                })
                .collect()
        };
        let road = [[tones(), tones(), tones()], [tones(), tones(), tones()]];
        Self { cfg: cfg.clone(), engine_phase: 0.0, engine_offsets: offsets, road }
    }

    /// Advance by `h` seconds and return the vibration at the new instant `t`, for a vehicle
    /// moving at `speed` (m/s).
    pub fn sample(&mut self, t: f64, h: f64, speed: f64) -> (Vector3<f64>, Vector3<f64>) {
        let c = &self.cfg;
        let rpm = (c.idle_rpm + c.rpm_per_mps * speed).min(c.max_rpm);
        let f_engine = rpm / 60.0 * c.cylinders as f64 / 2.0;
        self.engine_phase = (self.engine_phase + TAU * f_engine * h) % TAU;
        let engine_gain = rpm / c.idle_rpm;
        let road_gain = speed / c.road_ref_speed_mps;
        let mut out = [Vector3::zeros(), Vector3::zeros()];
        for (kind, v) in out.iter_mut().enumerate() {
            let (engine_amp, road_rms) = if kind == 0 {
                (c.engine_gyro_deg_s.map(f64::to_radians), c.road_gyro_rms_deg_s.map(f64::to_radians))
            } else {
                (c.engine_accel_m_s2, c.road_accel_rms_m_s2)
            };
            for axis in 0..3 {
                let mut x =
                    engine_amp[axis] * engine_gain * (self.engine_phase + self.engine_offsets[kind][axis]).sin();
                if road_gain > 0.0 {
                    let mix: f64 = self.road[kind][axis]
                        .iter()
                        .map(|tone| tone.weight * (TAU * tone.freq_hz * t + tone.phase).sin())
                        .sum();
                    x += road_rms[axis] * road_gain * mix;
                }
                v[axis] = x;
            }
        }
        (out[0], out[1])
    }
}
