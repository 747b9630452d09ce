//! Stationary alignment (paper sec. 1), coarse part: averaged specific force levels the
//! platform, the magnetometer (with declination) gives the azimuth, the averaged gyro minus the
//! Earth rate gives the drift, |f̄| − g gives the accelerometer bias along gravity (the only
//! component a stationary platform can observe), GPS gives the position and the barometer the
//! height reference. The fine part (the rest of the alignment time) is the filter's work with
//! zero-velocity and zero-rate updates, which also tracks the gyro drift's random walk that a
//! plain average over six minutes would smear.

use crate::attitude::from_euler;
use crate::mag_aiding::MagCalibration;
use nalgebra::{UnitQuaternion, Vector3};
use strapnav_earth::{Geodetic, earth_rate_ned, normal_gravity};

/// Sums over the coarse window.
#[derive(Debug, Clone, Default)]
pub struct CoarseSums {
    pub n_imu: u64,
    pub accel: Vector3<f64>,
    pub gyro: Vector3<f64>,
    pub n_mag: u64,
    pub mag: Vector3<f64>,
    pub n_gps: u64,
    pub gps_ecef: Vector3<f64>,
    pub n_baro: u64,
    pub baro_height: f64,
}

/// The coarse alignment's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoarseAlignment {
    pub pos: Geodetic,
    pub q_bn: UnitQuaternion<f64>,
    /// Estimated gyro drift (rad/s) and accelerometer bias along gravity (m/s², body).
    pub gyro_bias: Vector3<f64>,
    pub accel_bias: Vector3<f64>,
    /// Mean barometric height over the window (m above mean sea level), when there was a barometer.
    pub baro_height: Option<f64>,
    /// True when the azimuth came from the magnetometer.
    pub heading_from_mag: bool,
}

impl CoarseSums {
    /// Level, find north, calibrate. `None` without a GPS position or IMU samples.
    pub fn solve(
        &self,
        declination: f64,
        mag_cal: &MagCalibration,
        heading_without_mag: f64,
    ) -> Option<CoarseAlignment> {
        if self.n_imu == 0 || self.n_gps == 0 {
            return None;
        }
        let f = self.accel / self.n_imu as f64;
        let w = self.gyro / self.n_imu as f64;
        let pos = Geodetic::from_ecef(&(self.gps_ecef / self.n_gps as f64));
        // stationary: f^b = −C_n^b g^n = g·[sin θ, −sin φ cos θ, −cos φ cos θ]
        let roll = (-f.y).atan2(-f.z);
        let pitch = f.x.atan2((f.y * f.y + f.z * f.z).sqrt());
        let (heading, from_mag) = if self.n_mag > 0 {
            let m = mag_cal.apply(&(self.mag / self.n_mag as f64));
            (crate::mag_aiding::heading(&m, roll, pitch) + declination, true)
        } else {
            (heading_without_mag, false)
        };
        let q_bn = from_euler(roll, pitch, heading);
        let g = normal_gravity(pos.lat_rad, pos.h_m);
        let fnorm = f.norm();
        let accel_bias = if fnorm > 0.0 { f * ((fnorm - g) / fnorm) } else { Vector3::zeros() };
        let gyro_bias = w - q_bn.inverse() * earth_rate_ned(pos.lat_rad);
        Some(CoarseAlignment {
            pos,
            q_bn,
            gyro_bias,
            accel_bias,
            baro_height: (self.n_baro > 0).then(|| self.baro_height / self.n_baro as f64),
            heading_from_mag: from_mag,
        })
    }
}
