//! One module per aiding source (as PX4's `aid_sources/`): each turns a measurement and the
//! nominal state into scalar observations H, residual, R.

pub mod baro;
pub mod gps;
pub mod mag;
pub mod vehicle;

use super::update::ScalarObs;
use nalgebra::{Matrix3, RowVector3};

/// Push `row · δblock` into an observation row.
pub(crate) fn row3(h: &mut Vec<(usize, f64)>, start: usize, row: &RowVector3<f64>) {
    for k in 0..3 {
        if row[k] != 0.0 {
            h.push((start + k, row[k]));
        }
    }
}

/// Three observations, one per row of `blocks` (list of (start, 3×3 matrix)).
pub(crate) fn rows(blocks: &[(usize, Matrix3<f64>)], residual: [f64; 3], r: [f64; 3]) -> Vec<ScalarObs> {
    (0..3)
        .map(|i| {
            let mut h = Vec::with_capacity(9);
            for (start, m) in blocks {
                row3(&mut h, *start, &m.row(i).into_owned());
            }
            ScalarObs { h, residual: residual[i], r: r[i] }
        })
        .collect()
}
