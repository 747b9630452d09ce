//! A GNSS receiver's epoch, as UBX NAV-PVT or an NMEA epoch gives it.

/// One receiver epoch. Angles in degrees as receivers give them; conversions to the bus's
/// radians happen in the driver.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GnssFix {
    /// GPS time of week (s), when the receiver gives it (UBX); NMEA gives UTC time of day.
    pub time_of_week_s: Option<f64>,
    /// UTC seconds of the day (s), when the receiver gives a time.
    pub utc_day_s: Option<f64>,
    /// A usable position: a 3-D fix (or better) the receiver marks valid.
    pub valid: bool,
    /// 0 no fix, 1 dead reckoning, 2 2-D, 3 3-D, 4 GNSS + dead reckoning, 5 time only (UBX
    /// `fixType`; NMEA mapped onto it).
    pub fix_type: u8,
    pub num_sv: u8,
    /// WGS-84 latitude, longitude (deg), ellipsoidal height (m).
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub h_m: f64,
    /// NED velocity (m/s); NaN where the receiver gives none (NMEA: no vertical velocity).
    pub vel_ned_m_s: [f64; 3],
    /// Accuracy estimates (1-σ as u-blox reports them): horizontal (m), vertical (m), speed
    /// (m/s); NaN: absent.
    pub hacc_m: f64,
    pub vacc_m: f64,
    pub sacc_m_s: f64,
}
