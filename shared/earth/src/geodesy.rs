//! Geodetic ↔ Earth-fixed conversions and local NED offsets between two positions.

use crate::wgs84::{E2, radii};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// A WGS-84 geodetic position: latitude and longitude in radians, ellipsoidal height in metres.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Geodetic {
    /// Geodetic latitude φ (rad), positive north.
    pub lat_rad: f64,
    /// Longitude λ (rad), positive east.
    pub lon_rad: f64,
    /// Height above the WGS-84 ellipsoid (m).
    pub h_m: f64,
}

impl Geodetic {
    /// From degrees and metres (the unit used at the edges).
    pub fn from_degrees(lat_deg: f64, lon_deg: f64, h_m: f64) -> Self {
        Self { lat_rad: lat_deg.to_radians(), lon_rad: lon_deg.to_radians(), h_m }
    }

    /// Earth-centred Earth-fixed coordinates (m).
    pub fn to_ecef(&self) -> Vector3<f64> {
        let (_, r_n) = radii(self.lat_rad);
        let (sl, cl) = self.lat_rad.sin_cos();
        let (so, co) = self.lon_rad.sin_cos();
        Vector3::new((r_n + self.h_m) * cl * co, (r_n + self.h_m) * cl * so, (r_n * (1.0 - E2) + self.h_m) * sl)
    }

    /// From ECEF coordinates (m); iterative, converged to well below a micrometre.
    pub fn from_ecef(p: &Vector3<f64>) -> Self {
        let lon = p.y.atan2(p.x);
        let rho = (p.x * p.x + p.y * p.y).sqrt();
        let mut lat = p.z.atan2(rho * (1.0 - E2));
        let mut h = 0.0;
        for _ in 0..8 {
            let (_, r_n) = radii(lat);
            let (sl, cl) = lat.sin_cos();
            h = if cl.abs() > 1e-3 { rho / cl - r_n } else { p.z / sl - r_n * (1.0 - E2) };
            lat = p.z.atan2(rho * (1.0 - E2 * r_n / (r_n + h)));
        }
        Self { lat_rad: lat, lon_rad: lon, h_m: h }
    }

    /// Rotation from ECEF to the local NED frame at this position.
    pub fn c_en(&self) -> Matrix3<f64> {
        let (sl, cl) = self.lat_rad.sin_cos();
        let (so, co) = self.lon_rad.sin_cos();
        Matrix3::new(
            -sl * co,
            -sl * so,
            cl, //
            -so,
            co,
            0.0, //
            -cl * co,
            -cl * so,
            -sl,
        )
    }
}

/// Offset of `point` from `reference` in the NED frame at `reference` (m), exact (via ECEF).
pub fn ned_offset(reference: &Geodetic, point: &Geodetic) -> Vector3<f64> {
    reference.c_en() * (point.to_ecef() - reference.to_ecef())
}

/// The position `ned_m` metres (NED at `reference`) away from `reference`, exact (via ECEF).
pub fn offset_geodetic(reference: &Geodetic, ned_m: &Vector3<f64>) -> Geodetic {
    let p = reference.to_ecef() + reference.c_en().transpose() * ned_m;
    Geodetic::from_ecef(&p)
}

/// Small-offset NED difference `point − reference` (m) from the radii of curvature at the
/// reference: the first-order form used for error metrics (exactly zero for equal positions).
pub fn ned_difference(reference: &Geodetic, point: &Geodetic) -> Vector3<f64> {
    let (r_m, r_n) = radii(reference.lat_rad);
    Vector3::new(
        (point.lat_rad - reference.lat_rad) * (r_m + reference.h_m),
        wrap_pi(point.lon_rad - reference.lon_rad) * (r_n + reference.h_m) * reference.lat_rad.cos(),
        -(point.h_m - reference.h_m),
    )
}

/// Wrap an angle to (−π, π] (rad).
pub fn wrap_pi(a: f64) -> f64 {
    let mut x = a % std::f64::consts::TAU;
    if x > std::f64::consts::PI {
        x -= std::f64::consts::TAU;
    } else if x <= -std::f64::consts::PI {
        x += std::f64::consts::TAU;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn ecef_round_trip_is_submillimetre(lat in -89.0f64..89.0, lon in -180.0f64..180.0, h in -500.0f64..20_000.0) {
            let g = Geodetic::from_degrees(lat, lon, h);
            let back = Geodetic::from_ecef(&g.to_ecef());
            prop_assert!((back.lat_rad - g.lat_rad).abs() < 1e-11);
            prop_assert!(wrap_pi(back.lon_rad - g.lon_rad).abs() < 1e-11);
            prop_assert!((back.h_m - g.h_m).abs() < 1e-6);
        }

        #[test]
        fn offset_then_difference_recovers_the_offset(n in -2000.0f64..2000.0, e in -2000.0f64..2000.0, d in -100.0f64..100.0) {
            let r = Geodetic::from_degrees(44.8, 20.45, 120.0);
            let p = offset_geodetic(&r, &Vector3::new(n, e, d));
            let back = ned_offset(&r, &p);
            prop_assert!((back - Vector3::new(n, e, d)).norm() < 1e-6);
        }
    }

    #[test]
    fn small_difference_agrees_with_exact_offset_for_navigation_sized_errors() {
        // second-order terms are d²/R: 0.02 mm for a 10 m error
        let r = Geodetic::from_degrees(44.8, 20.45, 120.0);
        let off = Vector3::new(10.0, -8.0, 3.0);
        let p = offset_geodetic(&r, &off);
        let approx = ned_difference(&r, &p);
        assert!((approx - off).norm() < 1e-4, "{approx} vs {off}");
    }

    #[test]
    fn wrap_pi_maps_into_half_open_interval() {
        assert!((wrap_pi(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_pi(-0.1) + 0.1).abs() < 1e-15);
        assert!((wrap_pi(std::f64::consts::TAU + 0.2) - 0.2).abs() < 1e-12);
    }
}
