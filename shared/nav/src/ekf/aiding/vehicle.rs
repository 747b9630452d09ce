//! Land-vehicle aiding: the non-holonomic constraint (no sideslip, no vertical body velocity),
//! zero-velocity and zero-rate updates at stops.

use super::row3;
use crate::ekf::state::{ATT, BG, MOUNT, SQUAT, VEL};
use crate::ekf::update::ScalarObs;
use nalgebra::{Matrix3, Vector3};

/// The suspension's pitch: the body pitches nose up by k·a when the vehicle speeds up at a
/// (m/s², along its x axis), so its velocity V points below the x axis by that angle: its
/// vertical component in the vehicle's axes (z down) is V·k·a.
#[derive(Debug, Clone, Copy)]
pub struct Squat {
    /// k (rad per m/s²), as configured plus as estimated
    pub rad_per_m_s2: f64,
    /// a: the longitudinal acceleration in the vehicle's axes (m/s²)
    pub accel_m_s2: f64,
    /// k's error is a state ([`SQUAT`])
    pub estimated: bool,
}

/// Non-holonomic constraint at a point `lever_b` (body) from the IMU: the velocity there in the
/// vehicle's axes (`mount`: the estimated IMU-to-vehicle rotation M̂) has no lateral (y)
/// component, and a vertical (z) one of V·k·a only (see [`Squat`]). v_v = M̂ (Cᵀv + ω × l),
/// δv_v = M̂ Cᵀ δv + M̂ Cᵀ [v×] ψ − M̂ [v_b×] δμ; the vertical's expectation moves by V·a·δk.
#[allow(clippy::too_many_arguments)]
pub fn nhc(
    c_bn: &Matrix3<f64>,
    mount: &Matrix3<f64>,
    v_ned: &Vector3<f64>,
    w_b: &Vector3<f64>,
    lever_b: &Vector3<f64>,
    squat: Squat,
    sigma_lat: f64,
    sigma_vert: f64,
) -> Vec<ScalarObs> {
    let c_nb = c_bn.transpose();
    // velocity of the constraint's point in the IMU's axes, then in the vehicle's
    let v_b = c_nb * v_ned + w_b.cross(lever_b);
    let v_v = mount * v_b;
    let h_vel = mount * c_nb;
    let h_att = mount * c_nb * v_ned.cross_matrix();
    // M = M̂ (I + [δμ×]): ∂(M v_b)/∂δμ = −M̂ [v_b×]
    let h_mount = -(mount * v_b.cross_matrix());
    [(1usize, sigma_lat), (2usize, sigma_vert)]
        .iter()
        .map(|&(axis, sigma)| {
            let mut h = Vec::with_capacity(8);
            row3(&mut h, VEL.start, &h_vel.row(axis).into_owned());
            row3(&mut h, ATT.start, &h_att.row(axis).into_owned());
            for (k, col) in [1usize, 2].into_iter().enumerate() {
                h.push((MOUNT.at(k), h_mount[(axis, col)]));
            }
            let mut expected = 0.0;
            if axis == 2 {
                // z = v_v,z − V·k·a: ∂z/∂δk = −V·a
                expected = v_v.x * squat.rad_per_m_s2 * squat.accel_m_s2;
                if squat.estimated {
                    h.push((SQUAT.start, -v_v.x * squat.accel_m_s2));
                }
            }
            ScalarObs { h, residual: expected - v_v[axis], r: sigma * sigma }
        })
        .collect()
}

/// Zero velocity: z = 0 − v = δv.
pub fn zupt(v_ned: &Vector3<f64>, sigma: f64) -> Vec<ScalarObs> {
    (0..3).map(|k| ScalarObs { h: vec![(VEL.at(k), 1.0)], residual: -v_ned[k], r: sigma * sigma }).collect()
}

/// Zero rate: a stopped vehicle turns with the Earth only, so the mean corrected rate minus the
/// Earth rate in body is −δb_g/(1 + s). (Its scale-factor term, ω̂∘δs, is left out: the
/// measured ω̂ there is mostly noise, and noise in H correlated with the residual would drive
/// the scale factors away, while at the Earth rate they are unobservable anyway.)
pub fn zaru(
    w_mean_b: &Vector3<f64>,
    earth_rate_b: &Vector3<f64>,
    gyro_scale: &Vector3<f64>,
    sigma: f64,
) -> Vec<ScalarObs> {
    (0..3)
        .map(|k| {
            let d = 1.0 / (1.0 + gyro_scale[k]);
            ScalarObs { h: vec![(BG.at(k), -d)], residual: earth_rate_b[k] - w_mean_b[k], r: sigma * sigma }
        })
        .collect()
}
