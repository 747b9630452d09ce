//! Magnetic heading with residual hard-iron states. The predicted heading is computed the way
//! the measured one is (tilt compensation with the nominal attitude), from the World Magnetic
//! Model's field; its Jacobian with respect to the heading error and the hard iron is taken
//! numerically.

use crate::ekf::state::{ATT, MAG, SOFT};
use crate::ekf::update::ScalarObs;
use crate::mag_aiding::heading;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use strapnav_earth::geodesy::wrap_pi;

/// Which magnetometer calibration states the filter carries.
#[derive(Debug, Clone, Copy)]
pub struct Estimated {
    pub hard_iron: bool,
    pub soft_iron: bool,
}

/// The horizontal soft-iron distortion I + [[d, e], [e, −d]] (see [`SOFT`]) of a body flux.
fn soft_iron(s: &[f64; 2]) -> Matrix3<f64> {
    let [d, e] = *s;
    Matrix3::new(1.0 + d, e, 0.0, e, 1.0 - d, 0.0, 0.0, 0.0, 1.0)
}

fn distort(m: &Vector3<f64>, s: &[f64; 2]) -> Vector3<f64> {
    soft_iron(s) * m
}

/// The flux with the estimated horizontal soft iron `s` taken out (the inverse of [`distort`]).
pub fn undistort(m: &Vector3<f64>, s: &[f64; 2]) -> Vector3<f64> {
    soft_iron(s).try_inverse().map_or(*m, |inv| inv * m)
}

/// A reading within a factor of two of the Earth's field strength: anything further is not the
/// Earth's field at all (a magnet, a wrong unit), whatever the fine disturbance test says.
fn near_earth_field(m_cal: &Vector3<f64>, b_ned: &Vector3<f64>) -> bool {
    let (b, m) = (b_ned.norm(), m_cal.norm());
    (0.5 * b..=2.0 * b).contains(&m)
}

/// `m_cal`: calibrated measured flux with the nominal hard and soft iron estimates taken out
/// (body, µT); `b_ned`: Earth field (µT); `declination` (rad). None when the horizontal field is
/// too weak.
pub fn heading_obs(
    q_bn: &UnitQuaternion<f64>,
    m_cal: &Vector3<f64>,
    b_ned: &Vector3<f64>,
    declination: f64,
    sigma_rad: f64,
    estimated: Estimated,
) -> Option<ScalarObs> {
    let (roll, pitch, yaw) = q_bn.euler_angles();
    // no heading near the magnetic poles, nor from a reading far from the Earth's field
    if b_ned.xy().norm() < 1.0 || !near_earth_field(m_cal, b_ned) {
        return None;
    }
    let measured = wrap_pi(heading(m_cal, roll, pitch) + declination - yaw);
    // what the magnetometer would read if the true state were nominal + δ
    let predict = |psi: &Vector3<f64>, db: &Vector3<f64>, ds: &[f64; 2]| -> f64 {
        let q_true = UnitQuaternion::from_scaled_axis(*psi) * q_bn;
        let m = distort(&(q_true.inverse() * b_ned), ds) + db;
        wrap_pi(heading(&m, roll, pitch) + declination - yaw)
    };
    let zero = Vector3::zeros();
    let base = predict(&zero, &zero, &[0.0; 2]);
    let eps = 1e-6;
    // only the heading (ψ_D) is informed: the tilt-compensation coupling (tan(dip) × tilt) is
    // real, but a magnetometer's slowly varying errors must not lever the tilt that gravity
    // fixes far better
    let mut h = Vec::with_capacity(6);
    let mut d = zero;
    d[2] = eps;
    h.push((ATT.at(2), wrap_pi(predict(&d, &zero, &[0.0; 2]) - base) / eps));
    if estimated.hard_iron {
        for k in 0..3 {
            let mut d = zero;
            d[k] = eps * 1e3;
            h.push((MAG.at(k), wrap_pi(predict(&zero, &d, &[0.0; 2]) - base) / (eps * 1e3)));
        }
    }
    if estimated.soft_iron {
        for k in 0..SOFT.len {
            let mut ds = [0.0; 2];
            ds[k] = eps;
            h.push((SOFT.at(k), wrap_pi(predict(&zero, &zero, &ds) - base) / eps));
        }
    }
    Some(ScalarObs { h, residual: wrap_pi(measured - base), r: sigma_rad * sigma_rad })
}

/// The calibrated flux `m_cal` (body, µT, nominal hard and soft iron out) as three
/// observations (each axis weighted by its noise's 1-σ `sigma_ut`) against the field `b_ned`
/// turned into the body by the nominal attitude: m = S(Cᵀ(I − [ψ×])B) + δb, so
/// ∂m/∂ψ = S Cᵀ[B×], ∂m/∂δb = I, ∂m/∂soft numerically. None when the reading is far from the
/// Earth's field.
pub fn vector_obs(
    q_bn: &UnitQuaternion<f64>,
    m_cal: &Vector3<f64>,
    b_ned: &Vector3<f64>,
    sigma_ut: &Vector3<f64>,
    estimated: Estimated,
) -> Option<Vec<ScalarObs>> {
    if !near_earth_field(m_cal, b_ned) {
        return None;
    }
    let c_nb = q_bn.inverse().to_rotation_matrix().into_inner();
    let predicted = c_nb * b_ned;
    let d_att = c_nb * b_ned.cross_matrix();
    let eps = 1e-6;
    let d_soft: Vec<Vector3<f64>> = (0..SOFT.len)
        .map(|k| {
            let mut ds = [0.0; 2];
            ds[k] = eps;
            (distort(&predicted, &ds) - predicted) / eps
        })
        .collect();
    Some(
        (0..3)
            .map(|i| {
                let mut h: Vec<(usize, f64)> = (0..3).map(|j| (ATT.at(j), d_att[(i, j)])).collect();
                if estimated.hard_iron {
                    h.push((MAG.at(i), 1.0));
                }
                if estimated.soft_iron {
                    h.extend(d_soft.iter().enumerate().map(|(k, d)| (SOFT.at(k), d[i])));
                }
                ScalarObs { h, residual: m_cal[i] - predicted[i], r: sigma_ut[i] * sigma_ut[i] }
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_vector_observation_is_the_flux_an_attitude_error_would_give() {
        let q = UnitQuaternion::from_euler_angles(0.05, -0.08, 2.3);
        let b_ned = Vector3::new(19.0, 1.5, 44.0);
        let psi = Vector3::new(2e-3, -1e-3, 3e-3);
        // the true attitude (I + [ψ×]) C, its reading, fused against the nominal one
        let q_true = UnitQuaternion::from_scaled_axis(psi) * q;
        let m = q_true.inverse() * b_ned;
        let obs =
            vector_obs(&q, &m, &b_ned, &Vector3::repeat(0.35), Estimated { hard_iron: true, soft_iron: true }).unwrap();
        for o in &obs {
            let predicted: f64 =
                o.h.iter().filter(|(i, _)| ATT.range().contains(i)).map(|(i, a)| a * psi[i - ATT.start]).sum();
            // to first order: what is left is of order |ψ|²|B|
            let second_order = psi.norm_squared() * b_ned.norm();
            assert!(o.residual.abs() > 10.0 * second_order, "a test that can tell: {}", o.residual);
            assert!((o.residual - predicted).abs() < second_order, "{} vs {predicted}", o.residual);
        }
        // a reading far from the Earth's field says nothing
        assert!(
            vector_obs(&q, &(m * 3.0), &b_ned, &Vector3::repeat(0.35), Estimated { hard_iron: true, soft_iron: true })
                .is_none()
        );
    }

    #[test]
    fn undistort_inverts_distort() {
        let m = Vector3::new(18.0, -5.0, 42.0);
        let s = [0.03, -0.02];
        assert!((undistort(&distort(&m, &s), &s) - m).norm() < 1e-12);
    }

    #[test]
    fn horizontal_soft_iron_turns_the_heading_error_with_twice_the_heading() {
        // a level car, field 20 µT north and 45 µT down; heading error over a full circle
        let b_ned = Vector3::new(20.0, 0.0, 45.0);
        let s = [0.02, 0.0];
        let err = |yaw: f64| {
            let q = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
            wrap_pi(heading(&distort(&(q.inverse() * b_ned), &s), 0.0, 0.0) - yaw)
        };
        let n = 360;
        let (mut c1, mut s1, mut c2, mut s2, mut mean) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for k in 0..n {
            let yaw = std::f64::consts::TAU * k as f64 / n as f64;
            let e = err(yaw);
            mean += e / n as f64;
            c1 += e * yaw.cos() * 2.0 / n as f64;
            s1 += e * yaw.sin() * 2.0 / n as f64;
            c2 += e * (2.0 * yaw).cos() * 2.0 / n as f64;
            s2 += e * (2.0 * yaw).sin() * 2.0 / n as f64;
        }
        // all of it at 2ψ, of amplitude d (rad): none at ψ (that is hard iron's), no mean
        assert!(mean.abs() < 1e-6 && c1.hypot(s1) < 1e-6, "mean {mean}, 1ψ {}", c1.hypot(s1));
        assert!((c2.hypot(s2) - 0.02).abs() < 1e-3, "2ψ amplitude {}", c2.hypot(s2));
    }
}
