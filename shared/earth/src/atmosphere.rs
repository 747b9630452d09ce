//! International Standard Atmosphere (troposphere): the barometric altimeter's model.

/// Sea-level standard pressure p₀ (Pa).
pub const P0_PA: f64 = 101_325.0;
/// Sea-level standard temperature T₀ (K).
pub const T0_K: f64 = 288.15;
/// Temperature lapse rate L (K/m).
pub const LAPSE_K_PER_M: f64 = 0.0065;
/// Exponent g₀M/(RL) of the barometric formula.
const EXPONENT: f64 = 9.806_65 * 0.028_964_4 / (8.314_462_618 * LAPSE_K_PER_M);

/// Standard-atmosphere static pressure (Pa) at pressure altitude `h_m` (m above mean sea level).
pub fn pressure_at_altitude(h_m: f64) -> f64 {
    P0_PA * (1.0 - LAPSE_K_PER_M * h_m / T0_K).powf(EXPONENT)
}

/// Pressure altitude (m above mean sea level) of static pressure `p_pa` (Pa): the inverse of
/// [`pressure_at_altitude`].
pub fn altitude_from_pressure(p_pa: f64) -> f64 {
    T0_K / LAPSE_K_PER_M * (1.0 - (p_pa / P0_PA).powf(1.0 / EXPONENT))
}

/// Standard-atmosphere temperature (°C) at altitude `h_m` (m above mean sea level).
pub fn temperature_at_altitude_c(h_m: f64) -> f64 {
    T0_K - LAPSE_K_PER_M * h_m - 273.15
}

/// d(altitude)/d(pressure) at pressure `p_pa` (m/Pa, negative): about −0.083 m/Pa near sea level.
pub fn altitude_per_pascal(p_pa: f64) -> f64 {
    let e = 1.0 / EXPONENT;
    -T0_K / LAPSE_K_PER_M * e * (p_pa / P0_PA).powf(e - 1.0) / P0_PA
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_atmosphere_matches_table_values() {
        // ICAO standard atmosphere: 1000 m → 89 874.6 Pa, 2000 m → 79 495.2 Pa
        assert!((pressure_at_altitude(1000.0) - 89_874.6).abs() < 1.0);
        assert!((pressure_at_altitude(2000.0) - 79_495.2).abs() < 1.5);
        assert!((pressure_at_altitude(0.0) - P0_PA).abs() < 1e-9);
    }

    #[test]
    fn altitude_inverts_pressure() {
        for h in [-200.0, 0.0, 120.0, 1500.0, 5000.0] {
            assert!((altitude_from_pressure(pressure_at_altitude(h)) - h).abs() < 1e-6);
        }
    }

    #[test]
    fn one_hectopascal_is_about_eight_metres_near_sea_level() {
        let dh = altitude_per_pascal(100_000.0) * 100.0;
        assert!((dh + 8.4).abs() < 0.3, "{dh}");
        let num = altitude_from_pressure(100_000.5) - altitude_from_pressure(99_999.5);
        assert!((num - altitude_per_pascal(100_000.0)).abs() < 1e-6);
    }
}
