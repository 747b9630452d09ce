//! Dataset rows as the devices put them on the wire.

use strapnav_devices::{nmea, tcm2, ubx};
use strapnav_io::{GpsRow, MagRow};

const WEEK_MS: f64 = 7.0 * 86_400_000.0;

/// UTC hour, minute, second, nanosecond of the day a dataset time falls on (the dataset's
/// clock taken for UTC seconds: an emulated receiver's time, not a real one).
fn clock(t: f64) -> (u8, u8, u8, i32) {
    let day = t.rem_euclid(86_400.0);
    let whole = day.floor();
    let s = whole as u32;
    ((s / 3600) as u8, (s / 60 % 60) as u8, (s % 60) as u8, ((day - whole) * 1e9) as i32)
}

/// UBX-NAV-PVT of a row. A receiver always reports a velocity: where the dataset has none,
/// it is zero with a 50 m/s accuracy (do not use).
pub fn nav_pvt(r: &GpsRow) -> Vec<Vec<u8>> {
    let (hour, min, sec, nano_ns) = clock(r.t);
    let mm = |x: f64| (x * 1000.0).round() as i32;
    let acc = |x: Option<f64>| x.map_or(0, |v| (v * 1000.0).round().max(0.0) as u32);
    let mut p = ubx::NavPvt {
        itow_ms: (r.t * 1000.0).rem_euclid(WEEK_MS) as u32,
        year: 2025,
        month: 1,
        day: 1,
        hour,
        min,
        sec,
        valid: 0b111,
        t_acc_ns: 20,
        nano_ns,
        ..ubx::NavPvt::default()
    };
    if let Some(f) = &r.fix {
        let vel = f.vel_ned_m_s.unwrap_or([0.0; 3]);
        p.fix_type = 3;
        p.flags = 1;
        p.num_sv = 12;
        p.lat = (f.lat_deg * 1e7).round() as i32;
        p.lon = (f.lon_deg * 1e7).round() as i32;
        p.height_mm = mm(f.h_m);
        p.h_msl_mm = mm(f.h_m);
        p.h_acc_mm = acc(f.hacc_m);
        p.v_acc_mm = acc(f.vacc_m);
        p.vel_ned_mm_s = vel.map(mm);
        p.g_speed_mm_s = mm(vel[0].hypot(vel[1]));
        p.head_mot = (vel[1].atan2(vel[0]).to_degrees().rem_euclid(360.0) * 1e5) as i32;
        p.s_acc_mm_s = if f.vel_ned_m_s.is_some() { acc(f.sacc_m_s) } else { 50_000 };
        p.p_dop = 150;
    }
    vec![p.frame()]
}

/// `ddmm.mmmmmm` (or `dddmm.mmmmmm`) and the hemisphere.
fn angle(deg: f64, width: usize, pos: char, neg: char) -> (String, char) {
    let micro_min = (deg.abs() * 60.0 * 1e6).round() as u64;
    let (d, m) = (micro_min / 60_000_000, micro_min % 60_000_000);
    (format!("{d:0width$}{:02}.{:06}", m / 1_000_000, m % 1_000_000), if deg < 0.0 { neg } else { pos })
}

/// An NMEA epoch of a row, in a u-blox receiver's order: RMC, GGA, GSA, GST.
pub fn nmea_epoch(r: &GpsRow) -> Vec<Vec<u8>> {
    let (h, m, s, ns) = clock(r.t);
    let time = format!("{h:02}{m:02}{s:02}.{:02}", ns / 10_000_000);
    let Some(f) = &r.fix else {
        return [
            format!("GPRMC,{time},V,,,,,,,010125,,,N"),
            format!("GPGGA,{time},,,,,0,00,99.9,,M,,M,,"),
            "GPGSA,A,1,,,,,,,,,,,,,99.9,99.9,99.9".to_string(),
        ]
        .iter()
        .map(|b| nmea::sentence(b).into_bytes())
        .collect();
    };
    let (lat, ns_) = angle(f.lat_deg, 2, 'N', 'S');
    let (lon, ew) = angle(f.lon_deg, 3, 'E', 'W');
    let mut out = Vec::new();
    let rmc = match f.vel_ned_m_s {
        Some(v) => {
            let knots = v[0].hypot(v[1]) / (1852.0 / 3600.0);
            let course = v[1].atan2(v[0]).to_degrees().rem_euclid(360.0);
            format!("GPRMC,{time},A,{lat},{ns_},{lon},{ew},{knots:.3},{course:.2},010125,,,A")
        }
        None => format!("GPRMC,{time},A,{lat},{ns_},{lon},{ew},,,010125,,,A"),
    };
    out.push(rmc);
    out.push(format!("GPGGA,{time},{lat},{ns_},{lon},{ew},1,12,0.9,{:.3},M,0.0,M,,", f.h_m));
    out.push("GPGSA,A,3,01,02,03,04,05,06,07,08,09,10,11,12,1.5,0.9,1.2".to_string());
    if let (Some(hacc), Some(vacc)) = (f.hacc_m, f.vacc_m) {
        out.push(format!("GPGST,{time},{:.3},{hacc:.3},{hacc:.3},0.0,{hacc:.3},{hacc:.3},{vacc:.3}", hacc * 1.2));
    }
    out.iter().map(|b| nmea::sentence(b).into_bytes()).collect()
}

/// A TCM2 output word with the flux (µT, 0.01 resolution) and a temperature, and the
/// distortion flag when `distorted`.
pub fn tcm2(r: &MagRow, distorted: bool) -> Vec<u8> {
    let error = if distorted { tcm2::error::DISTORTION } else { 0 };
    let word = tcm2::Reading { flux: Some(r.flux_ut), temperature: Some(20.0), error, ..Default::default() };
    tcm2::sentence(&word.body()).into_bytes()
}

/// ACK-ACK for each configuration message the driver sent.
pub fn acks(received: &[u8]) -> Vec<u8> {
    let mut f = ubx::Framer::new();
    f.push(received);
    let mut out = Vec::new();
    while let Some(fr) = f.next_frame() {
        if fr.class == ubx::CLASS_CFG {
            out.extend(ubx::frame(ubx::ACK_ACK.0, ubx::ACK_ACK.1, &[fr.class, fr.id]));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use strapnav_io::GpsFixData;

    fn row() -> GpsRow {
        GpsRow {
            t: 45_296.25,
            fix: Some(GpsFixData {
                lat_deg: -33.870_123_4,
                lon_deg: 151.210_987_6,
                h_m: 42.345,
                vel_ned_m_s: Some([3.0, -4.0, 0.5]),
                hacc_m: Some(2.0),
                vacc_m: Some(3.5),
                sacc_m_s: Some(0.07),
            }),
        }
    }

    /// What the emulator writes, the drivers' decoders read back (within the formats' precision).
    #[test]
    fn rows_round_trip_through_the_wire_formats() {
        let r = row();
        let f = r.fix.unwrap_or_else(|| unreachable!());
        let mut u = ubx::Framer::new();
        u.push(&nav_pvt(&r).concat());
        let Some(ubx::Message::NavPvt(p)) = u.next_message() else { panic!("no NAV-PVT: {}", u.defects()) };
        let x = p.to_fix();
        assert!(x.valid && (x.lat_deg - f.lat_deg).abs() < 1e-7 && (x.lon_deg - f.lon_deg).abs() < 1e-7);
        assert!((x.h_m - f.h_m).abs() < 1e-3 && x.vel_ned_m_s == [3.0, -4.0, 0.5]);
        assert_eq!((x.hacc_m, x.vacc_m, x.sacc_m_s), (2.0, 3.5, 0.07));
        assert_eq!(x.utc_day_s, Some(45_296.25));

        let mut n = nmea::Decoder::new();
        let mut later = r;
        later.t += 1.0;
        n.push(&nmea_epoch(&r).concat());
        n.push(&nmea_epoch(&later).concat());
        let y = n.next_fix().unwrap_or_else(|| panic!("no NMEA fix: {}", n.defects()));
        assert!(!n.defects().any(), "{}", n.defects());
        assert!(y.valid && (y.lat_deg - f.lat_deg).abs() < 1e-7 && (y.lon_deg - f.lon_deg).abs() < 1e-7);
        assert!((y.h_m - f.h_m).abs() < 1e-3);
        assert!(
            (y.vel_ned_m_s[0] - 3.0).abs() < 2e-3 && (y.vel_ned_m_s[1] + 4.0).abs() < 2e-3 && y.vel_ned_m_s[2].is_nan()
        );
        assert!((y.hacc_m - 2.0).abs() < 1e-6 && (y.vacc_m - 3.5).abs() < 1e-6);
        assert_eq!(y.utc_day_s, Some(45_296.25));

        let mut t = tcm2::Decoder::new();
        t.push(&tcm2(&MagRow { t: 1.0, flux_ut: [12.345, -6.789, 40.0] }, false));
        t.push(&tcm2(&MagRow { t: 1.1, flux_ut: [12.345, -6.789, 40.0] }, true));
        let z = t.next_reading().unwrap_or_default();
        assert_eq!(z.flux, Some([12.35, -6.79, 40.0]));
        assert!(z.flux_ok() && !t.next_reading().unwrap_or_default().flux_ok());
    }
}
