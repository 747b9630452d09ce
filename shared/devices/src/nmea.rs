//! NMEA 0183 from a GNSS receiver: the sentences GGA (position, fix quality), RMC and VTG
//! (speed and course over ground), GST (position error σ) and GSA (2-D/3-D mode) of one epoch
//! joined into one [`GnssFix`].
//!
//! Lines are framed here (`$…*hh\r\n`, at most [`MAX_LINE`] characters), their checksums
//! checked here, and their fields read by the `nmea` crate. A receiver sends its epoch as a
//! burst of sentences in a fixed order; the first burst teaches which sentence closes it, and
//! from then on each epoch is given the moment that sentence arrives (no waiting for the next
//! epoch's first line). NMEA has no vertical velocity: `vel_ned_m_s[2]` is NaN.

use crate::defects::{Defect, Defects};
use crate::gnss::GnssFix;
use crate::line::LineFramer;
pub use crate::line::{checksum, sentence};
use chrono::Timelike;
use nmea::ParseResult;
use nmea::sentences::FixType;
use nmea::sentences::gsa::GsaMode2;
use nmea::sentences::rmc::RmcStatusOfFix;

const KNOT_M_S: f64 = 1852.0 / 3600.0;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Gga,
    Rmc,
    Vtg,
    Gst,
    Gsa,
}

#[derive(Debug, Default, Clone, Copy)]
struct Epoch {
    /// UTC time of day (s) of the epoch's timed sentences
    utc_s: Option<f64>,
    pos: Option<(f64, f64, f64)>,
    fix_ok: bool,
    num_sv: u8,
    /// RMC's status (None: no RMC yet)
    rmc_ok: Option<bool>,
    /// GSA's 3-D (None: no GSA yet)
    gsa_3d: Option<bool>,
    vel_ne: Option<[f64; 2]>,
    sigma: Option<(f64, f64)>,
    last: Option<Kind>,
    given: bool,
}

impl Epoch {
    fn fix(&self) -> Option<GnssFix> {
        let (lat, lon, h) = self.pos?;
        let valid = self.fix_ok && self.rmc_ok != Some(false) && self.gsa_3d != Some(false);
        let [vn, ve] = self.vel_ne.unwrap_or([f64::NAN; 2]);
        let (hacc, vacc) = self.sigma.unwrap_or((f64::NAN, f64::NAN));
        Some(GnssFix {
            time_of_week_s: None,
            utc_day_s: self.utc_s,
            valid,
            fix_type: if !self.fix_ok {
                0
            } else if self.gsa_3d == Some(false) {
                2
            } else {
                3
            },
            num_sv: self.num_sv,
            lat_deg: lat,
            lon_deg: lon,
            h_m: h,
            vel_ned_m_s: [vn, ve, f64::NAN],
            hacc_m: hacc,
            vacc_m: vacc,
            sacc_m_s: f64::NAN,
        })
    }
}

/// Splits a byte stream into checked sentences and joins each epoch's into a fix.
#[derive(Debug, Default)]
pub struct Decoder {
    lines: LineFramer,
    epoch: Epoch,
    /// the sentence that closes the receiver's burst, once one burst was seen
    closes: Option<Kind>,
    ready: Vec<GnssFix>,
    /// fixes whose height is above mean sea level only (GGA without the geoid separation)
    pub msl_heights: u64,
}

fn seconds_of_day(t: chrono::NaiveTime) -> f64 {
    f64::from(t.num_seconds_from_midnight()) + f64::from(t.nanosecond()) * 1e-9
}

impl Decoder {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn defects(&self) -> &Defects {
        self.lines.defects()
    }

    /// Feed bytes read from the device; completed epochs queue for [`Decoder::next_fix`].
    pub fn push(&mut self, bytes: &[u8]) {
        for body in self.lines.push(bytes) {
            let text = format!("${body}*{:02X}", checksum(body.as_bytes()));
            match nmea::parse_str(&text) {
                Ok(p) => self.take(p),
                Err(nmea::Error::Unsupported(_) | nmea::Error::Unknown(_) | nmea::Error::DisabledSentence) => {
                    self.lines.defects_mut().count(Defect::Unknown, 1)
                }
                Err(_) => self.lines.defects_mut().count(Defect::Malformed, 1),
            }
        }
    }

    /// The stream broke: a partial line is counted as truncated.
    pub fn reset(&mut self) {
        self.lines.reset();
    }

    /// The next completed epoch.
    pub fn next_fix(&mut self) -> Option<GnssFix> {
        (!self.ready.is_empty()).then(|| self.ready.remove(0))
    }

    /// A timed sentence of another time than the epoch's starts the next epoch.
    fn time(&mut self, utc_s: Option<f64>) {
        let Some(t) = utc_s else { return };
        match self.epoch.utc_s {
            Some(t0) if (t - t0).abs() < 1e-3 => {}
            Some(_) => {
                if self.closes.is_none() {
                    self.closes = self.epoch.last;
                }
                self.give();
                self.epoch = Epoch { utc_s: Some(t), ..Epoch::default() };
            }
            None => self.epoch.utc_s = Some(t),
        }
    }

    fn give(&mut self) {
        if !self.epoch.given
            && let Some(f) = self.epoch.fix()
        {
            self.ready.push(f);
            self.epoch.given = true;
        }
    }

    fn take(&mut self, p: ParseResult) {
        let kind = match p {
            ParseResult::GGA(g) => {
                self.time(g.fix_time.map(seconds_of_day));
                let fix_ok = g.fix_type.is_some_and(|f| f.is_valid() && f != FixType::Estimated);
                self.epoch.fix_ok = fix_ok;
                self.epoch.num_sv = g.fix_satellites.map_or(0, |n| n.min(255) as u8);
                if let (Some(lat), Some(lon), Some(alt)) = (g.latitude, g.longitude, g.altitude) {
                    let sep = g.geoid_separation.unwrap_or_else(|| {
                        self.msl_heights += 1;
                        0.0
                    });
                    self.epoch.pos = Some((lat, lon, f64::from(alt) + f64::from(sep)));
                }
                Kind::Gga
            }
            ParseResult::RMC(r) => {
                self.time(r.fix_time.map(seconds_of_day));
                self.epoch.rmc_ok = Some(r.status_of_fix != RmcStatusOfFix::Invalid);
                if let Some(v) = ground_velocity(r.speed_over_ground, r.true_course) {
                    self.epoch.vel_ne = Some(v);
                }
                Kind::Rmc
            }
            ParseResult::VTG(v) => {
                if let Some(v) = ground_velocity(v.speed_over_ground, v.true_course) {
                    self.epoch.vel_ne = Some(v);
                }
                Kind::Vtg
            }
            ParseResult::GST(g) => {
                self.time(g.time.map(seconds_of_day));
                if let (Some(la), Some(lo), Some(al)) = (g.lat_sd, g.long_sd, g.alt_sd) {
                    let h = ((f64::from(la).powi(2) + f64::from(lo).powi(2)) / 2.0).sqrt();
                    self.epoch.sigma = Some((h, f64::from(al)));
                }
                Kind::Gst
            }
            ParseResult::GSA(g) => {
                self.epoch.gsa_3d = Some(g.mode2 == GsaMode2::Fix3D);
                Kind::Gsa
            }
            _ => {
                self.lines.defects_mut().count(Defect::Unknown, 1);
                return;
            }
        };
        self.epoch.last = Some(kind);
        if self.closes == Some(kind) {
            self.give();
        }
    }
}

/// North and east velocity (m/s) from speed (knots) and true course (deg); a standing
/// receiver may leave the course empty.
fn ground_velocity(speed_kn: Option<f32>, course_deg: Option<f32>) -> Option<[f64; 2]> {
    let v = f64::from(speed_kn?) * KNOT_M_S;
    match course_deg {
        Some(c) => {
            let c = f64::from(c).to_radians();
            Some([v * c.cos(), v * c.sin()])
        }
        None if v == 0.0 => Some([0.0, 0.0]),
        None => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One epoch's burst, in a u-blox receiver's order (RMC, VTG, GGA, GSA, GST).
    fn burst(time: &str) -> String {
        [
            format!("GPRMC,{time},A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W"),
            "GPVTG,084.4,T,,M,022.4,N,041.5,K".to_string(),
            format!("GPGGA,{time},4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"),
            "GPGSA,A,3,04,05,,09,12,,,24,,,,,2.5,1.3,2.1".to_string(),
            format!("GPGST,{time},1.2,0.8,0.5,30.0,1.5,1.1,2.4"),
        ]
        .iter()
        .map(|b| sentence(b))
        .collect()
    }

    #[test]
    fn the_standards_example_sentence() {
        // the standard's RMC example, whole
        let mut d = Decoder::new();
        d.push(b"$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A\r\n");
        assert_eq!((d.defects().frames, d.defects().any()), (1, false), "{}", d.defects());
    }

    #[test]
    fn an_epoch_becomes_one_fix() {
        let mut d = Decoder::new();
        d.push(burst("123519.00").as_bytes());
        // the first burst: given when the next epoch starts, then the learnt closer is GST
        assert_eq!(d.next_fix(), None);
        d.push(burst("123520.00").as_bytes());
        let f = d.next_fix().unwrap_or_default();
        assert!(f.valid, "{f:?} {}", d.defects());
        assert!((f.lat_deg - (48.0 + 7.038 / 60.0)).abs() < 1e-9);
        assert!((f.lon_deg - (11.0 + 31.0 / 60.0)).abs() < 1e-9);
        assert!((f.h_m - (545.4 + 46.9)).abs() < 1e-3);
        let v = 22.4 * KNOT_M_S;
        let c = 84.4f64.to_radians();
        assert!((f.vel_ned_m_s[0] - v * c.cos()).abs() < 1e-4 && (f.vel_ned_m_s[1] - v * c.sin()).abs() < 1e-4);
        assert!(f.vel_ned_m_s[2].is_nan());
        assert!((f.hacc_m - ((1.5f64.powi(2) + 1.1f64.powi(2)) / 2.0).sqrt()).abs() < 1e-6);
        assert!((f.vacc_m - 2.4).abs() < 1e-6);
        assert_eq!(f.utc_day_s, Some(12.0 * 3600.0 + 35.0 * 60.0 + 19.0));
        // the second epoch is given at its GST, without waiting for the third
        let g = d.next_fix().unwrap_or_default();
        assert_eq!(g.utc_day_s, Some(12.0 * 3600.0 + 35.0 * 60.0 + 20.0));
        assert_eq!(d.next_fix(), None);
        assert!(!d.defects().any(), "{}", d.defects());
        assert_eq!(d.defects().frames, 10);
    }
}
