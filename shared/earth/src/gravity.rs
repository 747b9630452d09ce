//! WGS-84 normal gravity (gravitation plus centrifugal acceleration of the rotating Earth).

use crate::wgs84::{A, B, E2, F, GM, OMEGA_IE};

/// Normal gravity at the equator γ_e (m/s²).
pub const GAMMA_E: f64 = 9.780_325_335_9;
/// Normal gravity at the poles γ_p (m/s²).
pub const GAMMA_P: f64 = 9.832_184_937_8;
/// Somigliana's constant k = (b γ_p − a γ_e) / (a γ_e).
const K_SOMIGLIANA: f64 = (B * GAMMA_P - A * GAMMA_E) / (A * GAMMA_E);
/// m = ω² a² b / GM.
const M_RATIO: f64 = OMEGA_IE * OMEGA_IE * A * A * B / GM;

/// Magnitude of normal gravity (m/s², pointing down along the ellipsoid normal) at geodetic
/// latitude `lat_rad` and ellipsoidal height `h_m`: Somigliana's closed formula on the
/// ellipsoid with the second-order height correction (NIMA TR8350.2 eq. 4-3).
pub fn normal_gravity(lat_rad: f64, h_m: f64) -> f64 {
    let s2 = lat_rad.sin().powi(2);
    let g0 = GAMMA_E * (1.0 + K_SOMIGLIANA * s2) / (1.0 - E2 * s2).sqrt();
    g0 * (1.0 - 2.0 / A * (1.0 + F + M_RATIO - 2.0 * F * s2) * h_m + 3.0 / (A * A) * h_m * h_m)
}

/// ∂γ/∂h (1/s²): the vertical gravity gradient of [`normal_gravity`], the term that makes the
/// free vertical channel unstable.
pub fn normal_gravity_dh(lat_rad: f64, h_m: f64) -> f64 {
    let s2 = lat_rad.sin().powi(2);
    let g0 = GAMMA_E * (1.0 + K_SOMIGLIANA * s2) / (1.0 - E2 * s2).sqrt();
    g0 * (-2.0 / A * (1.0 + F + M_RATIO - 2.0 * F * s2) + 6.0 / (A * A) * h_m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn somigliana_gives_equator_and_pole_values() {
        assert!((normal_gravity(0.0, 0.0) - GAMMA_E).abs() < 1e-9);
        assert!((normal_gravity(std::f64::consts::FRAC_PI_2, 0.0) - GAMMA_P).abs() < 1e-9);
    }

    #[test]
    fn gravity_agrees_with_the_international_gravity_formula() {
        // IGF 1980 series γ = 9.780327 (1 + 0.0053024 sin²φ − 0.0000058 sin²2φ), good to ~3 µm/s²
        for lat_deg in [0.0f64, 20.0, 45.0, 60.0, 85.0] {
            let lat = lat_deg.to_radians();
            let igf = 9.780_327 * (1.0 + 0.005_302_4 * lat.sin().powi(2) - 0.000_005_8 * (2.0 * lat).sin().powi(2));
            let g = normal_gravity(lat, 0.0);
            assert!((g - igf).abs() < 5e-6, "{lat_deg}: {g} vs {igf}");
        }
    }

    #[test]
    fn free_air_gradient_is_about_3_086_per_million() {
        let dg = normal_gravity(0.8, 0.0) - normal_gravity(0.8, 1000.0);
        assert!((dg - 3.086e-3).abs() < 1e-5, "{dg}");
        let num = (normal_gravity(0.8, 100.5) - normal_gravity(0.8, 99.5)) / 1.0;
        assert!((num - normal_gravity_dh(0.8, 100.0)).abs() < 1e-12);
    }
}
