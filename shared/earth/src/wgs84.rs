//! WGS-84 ellipsoid constants, radii of curvature and the rotation rates of the NED frame.

use nalgebra::Vector3;

/// Semi-major axis a (m).
pub const A: f64 = 6_378_137.0;
/// Flattening f.
pub const F: f64 = 1.0 / 298.257_223_563;
/// Semi-minor axis b = a(1 − f) (m).
pub const B: f64 = A * (1.0 - F);
/// First eccentricity squared e² = f(2 − f).
pub const E2: f64 = F * (2.0 - F);
/// Earth rotation rate ω_ie (rad/s).
pub const OMEGA_IE: f64 = 7.292_115e-5;
/// Geocentric gravitational constant GM (m³/s²).
pub const GM: f64 = 3.986_004_418e14;

/// Radii of curvature at geodetic latitude `lat_rad`: (R_M meridian, R_N prime vertical), m.
pub fn radii(lat_rad: f64) -> (f64, f64) {
    let s = lat_rad.sin();
    let w2 = 1.0 - E2 * s * s;
    let w = w2.sqrt();
    let r_n = A / w;
    let r_m = A * (1.0 - E2) / (w2 * w);
    (r_m, r_n)
}

/// Earth rotation ω_ie expressed in NED at latitude `lat_rad` (rad/s).
pub fn earth_rate_ned(lat_rad: f64) -> Vector3<f64> {
    Vector3::new(OMEGA_IE * lat_rad.cos(), 0.0, -OMEGA_IE * lat_rad.sin())
}

/// Transport rate ω_en: rotation of NED relative to the Earth caused by moving over it (rad/s),
/// from latitude (rad), ellipsoidal height (m) and NED velocity (m/s).
pub fn transport_rate_ned(lat_rad: f64, h_m: f64, v_ned: &Vector3<f64>) -> Vector3<f64> {
    let (r_m, r_n) = radii(lat_rad);
    Vector3::new(v_ned.y / (r_n + h_m), -v_ned.x / (r_m + h_m), -v_ned.y * lat_rad.tan() / (r_n + h_m))
}

/// Time derivative of geodetic position [φ̇, λ̇, ḣ] (rad/s, rad/s, m/s) for NED velocity (m/s).
pub fn position_rate(lat_rad: f64, h_m: f64, v_ned: &Vector3<f64>) -> Vector3<f64> {
    let (r_m, r_n) = radii(lat_rad);
    Vector3::new(v_ned.x / (r_m + h_m), v_ned.y / ((r_n + h_m) * lat_rad.cos()), -v_ned.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radii_at_equator_and_pole_match_wgs84() {
        let (rm0, rn0) = radii(0.0);
        assert!((rn0 - A).abs() < 1e-6);
        assert!((rm0 - A * (1.0 - E2)).abs() < 1e-6);
        let (rm90, rn90) = radii(std::f64::consts::FRAC_PI_2);
        // at the pole both radii equal a²/b
        assert!((rm90 - A * A / B).abs() < 1e-3);
        assert!((rn90 - A * A / B).abs() < 1e-3);
    }

    #[test]
    fn earth_rate_is_vertical_at_pole_and_horizontal_at_equator() {
        let e = earth_rate_ned(0.0);
        assert!((e.x - OMEGA_IE).abs() < 1e-18 && e.z.abs() < 1e-18);
        let p = earth_rate_ned(std::f64::consts::FRAC_PI_2);
        assert!(p.x.abs() < 1e-18 && (p.z + OMEGA_IE).abs() < 1e-18);
    }

    #[test]
    fn moving_north_one_metre_changes_latitude_by_one_over_meridian_radius() {
        let lat = 0.78;
        let (rm, _) = radii(lat);
        let r = position_rate(lat, 0.0, &Vector3::new(1.0, 0.0, 0.0));
        assert!((r.x - 1.0 / rm).abs() < 1e-20);
    }
}
