//! Barometric height: h_baro = h + b_baro + w, so z = −δD + δb_baro.

use crate::ekf::state::{BARO, POS};
use crate::ekf::update::ScalarObs;

/// `residual`: baro height minus (INS height + estimated baro bias) (m).
pub fn height(residual: f64, sigma_m: f64) -> ScalarObs {
    ScalarObs { h: vec![(POS.at(2), -1.0), (BARO.start, 1.0)], residual, r: sigma_m * sigma_m }
}
