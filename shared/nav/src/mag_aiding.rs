//! Magnetometer: hard/soft-iron calibration (Gebre-Egziabher's ellipsoid fit gives the
//! parameters; they come from configuration), tilt-compensated heading, and the paper's PI
//! attitude aiding (sec. 4.1, Mahony/Madgwick style) for the `paper` filter.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// m_cal = soft · (m − hard), body FRD, µT.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagCalibration {
    pub hard_ut: Vector3<f64>,
    pub soft: Matrix3<f64>,
}

impl Default for MagCalibration {
    fn default() -> Self {
        Self { hard_ut: Vector3::zeros(), soft: Matrix3::identity() }
    }
}

impl MagCalibration {
    pub fn from_config(hard: [f64; 3], soft: [[f64; 3]; 3]) -> Self {
        Self { hard_ut: Vector3::from(hard), soft: Matrix3::from_fn(|i, j| soft[i][j]) }
    }

    pub fn apply(&self, m: &Vector3<f64>) -> Vector3<f64> {
        self.soft * (m - self.hard_ut)
    }
}

/// Magnetic heading (rad) of a calibrated body-frame flux `m`, tilt-compensated with `roll`
/// and `pitch` (rad): add the declination for the true heading.
pub fn heading(m: &Vector3<f64>, roll: f64, pitch: f64) -> f64 {
    // level the vector: m_h = R_y(pitch) R_x(roll) m
    let (sr, cr) = roll.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let my = m.y * cr - m.z * sr;
    let mz1 = m.y * sr + m.z * cr;
    let mx = m.x * cp + mz1 * sp;
    (-my).atan2(mx)
}

/// The paper's PI aiding: e = a × v + m × w between measured and estimated directions of
/// gravity and of the magnetic flux, integral e_int += e·dt, corrected rate ω' = ω + Kp∘e + Ki∘e_int.
#[derive(Debug, Clone)]
pub struct PiAiding {
    kp: Vector3<f64>,
    ki: Vector3<f64>,
    accel_gate: f64,
    /// Reference flux direction in NED (unit), including the declination.
    flux_ref_ned: Option<Vector3<f64>>,
    e_int: Vector3<f64>,
    /// Latest calibrated flux (body, unit), consumed by the next step.
    mag: Option<Vector3<f64>>,
}

impl PiAiding {
    pub fn new(kp: [f64; 3], ki: [f64; 3], accel_gate: f64) -> Self {
        Self { kp: kp.into(), ki: ki.into(), accel_gate, flux_ref_ned: None, e_int: Vector3::zeros(), mag: None }
    }

    /// Set the Earth field direction (NED): from the World Magnetic Model.
    pub fn set_reference(&mut self, b_ned: &Vector3<f64>) {
        self.flux_ref_ned = (b_ned.norm() > 0.0).then(|| b_ned.normalize());
    }

    pub fn on_mag(&mut self, m_cal: &Vector3<f64>) {
        if m_cal.norm() > 0.0 {
            self.mag = Some(m_cal.normalize());
        }
    }

    /// The rate correction (rad/s, body) for one interval with mean specific force `f` (m/s²).
    pub fn correction(&mut self, q_bn: &UnitQuaternion<f64>, f: &Vector3<f64>, g: f64, dt: f64) -> Vector3<f64> {
        let q_nb = q_bn.inverse();
        let mut e = Vector3::zeros();
        if (f.norm() - g).abs() < self.accel_gate && f.norm() > 0.0 {
            // measured "up" (specific force at rest) against the estimate's up
            let v = q_nb * Vector3::new(0.0, 0.0, -1.0);
            e += f.normalize().cross(&v);
        }
        if let (Some(m), Some(b)) = (self.mag.take(), self.flux_ref_ned) {
            let w = q_nb * b;
            e += m.cross(&w);
        }
        self.e_int += e * dt;
        self.kp.component_mul(&e) + self.ki.component_mul(&self.e_int)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::attitude::{euler, from_euler, rotation};

    #[test]
    fn heading_of_a_level_sensor_facing_east_is_ninety_degrees() {
        // field pointing north and down; the body faces east, so the field is on its left (−y)
        let m = Vector3::new(0.0, -22.0, 42.0);
        assert!((heading(&m, 0.0, 0.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn tilt_compensation_recovers_the_heading() {
        let b: Vector3<f64> = Vector3::new(22.0, 2.0, 42.0);
        let decl = b.y.atan2(b.x);
        let q = from_euler(0.1, -0.05, 1.0);
        let m = q.inverse() * b;
        let (r, p, _) = euler(&q);
        assert!((heading(&m, r, p) + decl - 1.0).abs() < 1e-12);
    }

    #[test]
    fn magnetometer_pulls_yaw_to_north() {
        // a stationary, level body whose estimate is 10° off in yaw converges to the truth
        let b = Vector3::new(22.0, 0.0, 42.0);
        let truth = from_euler(0.0, 0.0, 0.3);
        let mut est = from_euler(0.0, 0.0, 0.3 + 10f64.to_radians());
        let mut pi = PiAiding::new([0.5, 0.5, 0.5], [0.0; 3], 0.5);
        pi.set_reference(&b);
        let f = truth.inverse() * Vector3::new(0.0, 0.0, -9.81);
        // the error term is ∝ the horizontal share of the field squared (0.22 here): τ ≈ 9 s
        for _ in 0..6000 {
            pi.on_mag(&(truth.inverse() * b));
            let w = pi.correction(&est, &f, 9.81, 0.01);
            est = est * rotation(&(w * 0.01));
        }
        let (_, _, yaw) = euler(&est);
        // from 10° off to within 0.5° (the gravity and flux terms settle together)
        assert!((yaw - 0.3).abs() < 0.5f64.to_radians(), "{}", yaw.to_degrees());
    }
}
