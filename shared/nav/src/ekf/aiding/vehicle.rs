//! Land-vehicle aiding: the non-holonomic constraint (no sideslip, no vertical body velocity),
//! zero-velocity and zero-rate updates at stops.

use super::row3;
use crate::ekf::state::{ATT, BG, VEL};
use crate::ekf::update::ScalarObs;
use nalgebra::{Matrix3, Vector3};

/// Non-holonomic constraint at a point `lever_b` (body) from the IMU: the body-frame velocity
/// there has no lateral (y) or vertical (z) component. v_b = Cᵀv + ω × l,
/// δv_b = Cᵀ δv + Cᵀ [v×] ψ.
pub fn nhc(
    c_bn: &Matrix3<f64>,
    v_ned: &Vector3<f64>,
    w_b: &Vector3<f64>,
    lever_b: &Vector3<f64>,
    sigma_lat: f64,
    sigma_vert: f64,
) -> Vec<ScalarObs> {
    let c_nb = c_bn.transpose();
    let v_b = c_nb * v_ned + w_b.cross(lever_b);
    let h_att = c_nb * v_ned.cross_matrix();
    [(1usize, sigma_lat), (2usize, sigma_vert)]
        .iter()
        .map(|&(axis, sigma)| {
            let mut h = Vec::with_capacity(6);
            row3(&mut h, VEL.start, &c_nb.row(axis).into_owned());
            row3(&mut h, ATT.start, &h_att.row(axis).into_owned());
            ScalarObs { h, residual: -v_b[axis], r: sigma * sigma }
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
