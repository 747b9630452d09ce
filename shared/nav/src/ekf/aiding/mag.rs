//! Magnetic heading with residual hard-iron states. The predicted heading is computed the way
//! the measured one is (tilt compensation with the nominal attitude), from the World Magnetic
//! Model's field; its Jacobian with respect to the heading error and the hard iron is taken
//! numerically.

use crate::ekf::state::{ATT, MAG};
use crate::ekf::update::ScalarObs;
use crate::mag_aiding::heading;
use nalgebra::{UnitQuaternion, Vector3};
use strapnav_earth::geodesy::wrap_pi;

/// `m_cal`: calibrated measured flux minus the nominal hard-iron estimate (body, µT);
/// `b_ned`: Earth field (µT); `declination` (rad). None when the horizontal field is too weak.
pub fn heading_obs(
    q_bn: &UnitQuaternion<f64>,
    m_cal: &Vector3<f64>,
    b_ned: &Vector3<f64>,
    declination: f64,
    sigma_rad: f64,
    with_hard_iron: bool,
) -> Option<ScalarObs> {
    let (roll, pitch, yaw) = q_bn.euler_angles();
    // no heading near the magnetic poles, nor from a reading far from the Earth's field
    let (b, m) = (b_ned.norm(), m_cal.norm());
    if b_ned.xy().norm() < 1.0 || m < 0.5 * b || m > 2.0 * b {
        return None;
    }
    let measured = wrap_pi(heading(m_cal, roll, pitch) + declination - yaw);
    // what the magnetometer would read if the true state were nominal + δ
    let predict = |psi: &Vector3<f64>, db: &Vector3<f64>| -> f64 {
        let q_true = UnitQuaternion::from_scaled_axis(*psi) * q_bn;
        let m = q_true.inverse() * b_ned + db;
        wrap_pi(heading(&m, roll, pitch) + declination - yaw)
    };
    let zero = Vector3::zeros();
    let base = predict(&zero, &zero);
    let eps = 1e-6;
    // only the heading (ψ_D) is informed: the tilt-compensation coupling (tan(dip) × tilt) is
    // real, but a magnetometer's slowly varying errors must not lever the tilt that gravity
    // fixes far better
    let mut h = Vec::with_capacity(4);
    let mut d = zero;
    d[2] = eps;
    h.push((ATT.at(2), wrap_pi(predict(&d, &zero) - base) / eps));
    if with_hard_iron {
        for k in 0..3 {
            let mut d = zero;
            d[k] = eps * 1e3;
            h.push((MAG.at(k), wrap_pi(predict(&zero, &d) - base) / (eps * 1e3)));
        }
    }
    Some(ScalarObs { h, residual: wrap_pi(measured - base), r: sigma_rad * sigma_rad })
}
