//! The IMU's errors (paper Tables 1 and 2): constant bias, scale factor, misalignment, white
//! noise, bias random walk, range saturation, plus vehicle vibration.

use super::vibration::VibrationModel;
use super::{Stream, gauss, stream_rng};
use crate::scenario::Imu;
use crate::truth::IdealImu;
use nalgebra::{Matrix3, Vector3};
use rand_chacha::ChaCha8Rng;
use strapnav_io::ImuRow;

/// Error model of one triad (gyros or accelerometers), in the triad's own units.
struct Triad {
    /// (I + diag(scale factor) + misalignment)
    t: Matrix3<f64>,
    bias: Vector3<f64>,
    /// white-noise 1-σ of one interval's mean
    white: Vector3<f64>,
    /// random-walk increment 1-σ per interval
    walk: Vector3<f64>,
    range: f64,
}

impl Triad {
    fn new(
        sf: [f64; 3],
        mis: [[f64; 3]; 3],
        bias: [f64; 3],
        white_density: [f64; 3],
        walk_density: [f64; 3],
        range: f64,
        dt: f64,
    ) -> Self {
        let mut t = Matrix3::identity() + Matrix3::from_diagonal(&Vector3::from(sf));
        for (i, row) in mis.iter().enumerate() {
            for (j, m) in row.iter().enumerate() {
                if i != j {
                    t[(i, j)] += m;
                }
            }
        }
        Self {
            t,
            bias: Vector3::from(bias),
            white: Vector3::from(white_density) / dt.sqrt(),
            walk: Vector3::from(walk_density) * dt.sqrt(),
            range,
        }
    }

    /// Sensor output for the interval: the true mean `mean`, the instantaneous true values
    /// `nodes` (for saturation), then bias, noise and the bias's random walk.
    fn measure(&mut self, mean: &Vector3<f64>, nodes: &[Vector3<f64>], rng: &mut ChaCha8Rng) -> Vector3<f64> {
        let clean = self.t * mean + self.bias;
        // saturation acts on the instantaneous signal: correct the mean by the clipped excess
        let mut clip = Vector3::zeros();
        for x in nodes {
            let s = self.t * x + self.bias;
            clip += s.map(|v| v.clamp(-self.range, self.range)) - s;
        }
        clip /= nodes.len().max(1) as f64;
        let noise = Vector3::new(gauss(rng), gauss(rng), gauss(rng)).component_mul(&self.white);
        // the digital output cannot leave the range either
        let out = (clean + clip + noise).map(|v| v.clamp(-self.range, self.range));
        let step = Vector3::new(gauss(rng), gauss(rng), gauss(rng)).component_mul(&self.walk);
        self.bias += step;
        out
    }
}

/// Turns the ideal IMU into the paper's IMU.
pub struct ImuModel {
    perfect: bool,
    h: f64,
    gyro: Triad,
    accel: Triad,
    vibration: Option<VibrationModel>,
    rng: ChaCha8Rng,
}

impl ImuModel {
    pub fn new(cfg: &Imu, imu_rate_hz: u32, substeps: u32, seed: u64) -> Self {
        let dt = 1.0 / imu_rate_hz as f64;
        let d2r = |v: [f64; 3]| v.map(f64::to_radians);
        Self {
            perfect: cfg.perfect,
            h: dt / substeps as f64,
            gyro: Triad::new(
                cfg.gyro_scale_factor,
                cfg.gyro_misalignment_rad,
                cfg.gyro_bias_rad_s,
                d2r(cfg.gyro_white_deg_sqrt_s),
                d2r(cfg.gyro_random_walk_deg_s_sqrt_s),
                cfg.gyro_range_deg_s.to_radians(),
                dt,
            ),
            accel: Triad::new(
                cfg.accel_scale_factor,
                cfg.accel_misalignment_rad,
                cfg.accel_bias_m_s2,
                cfg.accel_white_m_s_sqrt_s,
                cfg.accel_random_walk_m_s2_sqrt_s,
                cfg.accel_range_m_s2,
                dt,
            ),
            vibration: (cfg.vibration.enabled && !cfg.perfect).then(|| VibrationModel::new(&cfg.vibration, seed)),
            rng: stream_rng(seed, Stream::Imu),
        }
    }

    /// The IMU row for one interval.
    pub fn measure(&mut self, ideal: &IdealImu) -> ImuRow {
        if self.perfect {
            return ImuRow { t: ideal.t, gyro_rad_s: ideal.gyro.into(), accel_m_s2: ideal.accel.into() };
        }
        // instantaneous true values at the interval's nodes 1..=n (vibration included)
        let n = ideal.gyro_nodes.len().saturating_sub(1);
        let t0 = ideal.t - n as f64 * self.h;
        let mut gyro_nodes = ideal.gyro_nodes[1..].to_vec();
        let mut accel_nodes = ideal.accel_nodes[1..].to_vec();
        let (mut gyro_mean, mut accel_mean) = (ideal.gyro, ideal.accel);
        if let Some(vib) = &mut self.vibration {
            let (mut vg, mut va) = (Vector3::zeros(), Vector3::zeros());
            for j in 0..n {
                let (g, a) = vib.sample(t0 + (j + 1) as f64 * self.h, self.h, ideal.speed);
                gyro_nodes[j] += g;
                accel_nodes[j] += a;
                vg += g;
                va += a;
            }
            gyro_mean += vg / n.max(1) as f64;
            accel_mean += va / n.max(1) as f64;
        }
        let gyro = self.gyro.measure(&gyro_mean, &gyro_nodes, &mut self.rng);
        let accel = self.accel.measure(&accel_mean, &accel_nodes, &mut self.rng);
        ImuRow { t: ideal.t, gyro_rad_s: gyro.into(), accel_m_s2: accel.into() }
    }
}
