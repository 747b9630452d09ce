//! GPS position and velocity, with the antenna lever arm and the correlated position error
//! state: z_p = δp − [(C l)×] ψ + δgm + w, z_v = δv − [(C (ω × l))×] ψ + w.

use super::rows;
use crate::ekf::state::{ATT, GM, POS, VEL};
use crate::ekf::update::ScalarObs;
use nalgebra::{Matrix3, Vector3};

/// Position observations. `residual_ned`: measured antenna position minus the nominal antenna
/// position (INS + lever arm + estimated GPS error), NED (m).
pub fn position(
    residual_ned: &Vector3<f64>,
    lever_ned: &Vector3<f64>,
    sigma_white_ned: &Vector3<f64>,
) -> Vec<ScalarObs> {
    rows(
        &[(POS.start, Matrix3::identity()), (ATT.start, -lever_ned.cross_matrix()), (GM.start, Matrix3::identity())],
        (*residual_ned).into(),
        sigma_white_ned.map(|s| s * s).into(),
    )
}

/// Velocity observations. `residual`: measured minus nominal antenna velocity (m/s).
pub fn velocity(residual: &Vector3<f64>, lever_vel_ned: &Vector3<f64>, sigma: f64) -> Vec<ScalarObs> {
    rows(
        &[(VEL.start, Matrix3::identity()), (ATT.start, -lever_vel_ned.cross_matrix())],
        (*residual).into(),
        [sigma * sigma; 3],
    )
}
