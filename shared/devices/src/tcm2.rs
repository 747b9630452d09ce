//! PNI TCM2 tilt-compensated compass, standard output word (TCM2 user manual, "TCM2 Standard
//! Output"): `$C<heading>P<pitch>R<roll>X<Bx>Y<By>Z<Bz>T<temp>E<err>*hh`. Each field is
//! present only when enabled on the device; the error field only when an error stands. The
//! checksum is NMEA's.

use crate::defects::{Defect, Defects};
use crate::line::LineFramer;
pub use crate::line::sentence;

/// Error-code bits (three hex digits after `E`).
pub mod error {
    /// the magnetic field around the sensor is distorted (a magnetic anomaly nearby)
    pub const DISTORTION: u16 = 0x001;
    /// pitch or roll beyond the inclinometer's range: heading, pitch and roll are not valid
    pub const INCLINOMETER_RANGE: u16 = 0x002;
    /// a field beyond the magnetometer's range on some axis
    pub const MAGNETOMETER_RANGE: u16 = 0x004;
    /// the errors that make the flux itself untrustworthy
    pub const FLUX_BAD: u16 = DISTORTION | MAGNETOMETER_RANGE;
}

/// One output word.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reading {
    /// the compass's own heading, pitch, roll (deg), when enabled
    pub heading_deg: Option<f64>,
    pub pitch_deg: Option<f64>,
    pub roll_deg: Option<f64>,
    /// the flux along the sensor's x, y, z axes in the device's configured units (µT by
    /// default), when enabled
    pub flux: Option<[f64; 3]>,
    pub temperature: Option<f64>,
    /// the error code (0: none); see [`error`]
    pub error: u16,
}

impl Reading {
    /// The flux is usable: all three axes present and no distortion or range error.
    pub fn flux_ok(&self) -> bool {
        self.flux.is_some() && self.error & error::FLUX_BAD == 0
    }

    /// The output word's body (between `$` and `*`), as the device formats it.
    pub fn body(&self) -> String {
        let mut s = String::new();
        let mut put = |tag: char, v: Option<f64>, decimals: usize| {
            if let Some(v) = v {
                s.push_str(&format!("{tag}{v:.decimals$}"));
            }
        };
        put('C', self.heading_deg, 1);
        put('P', self.pitch_deg, 1);
        put('R', self.roll_deg, 1);
        if let Some([x, y, z]) = self.flux {
            put('X', Some(x), 2);
            put('Y', Some(y), 2);
            put('Z', Some(z), 2);
        }
        put('T', self.temperature, 1);
        if self.error != 0 {
            s.push_str(&format!("E{:03X}", self.error));
        }
        s
    }
}

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum ParseError {
    #[error("not a TCM2 output word (it starts {0:?}, not with C, P, R, X or T)")]
    NotOutputWord(String),
    #[error("field {0}: {1:?} is not a number")]
    Number(char, String),
    #[error("field {0} twice")]
    Repeated(char),
    #[error("flux axes incomplete (X, Y and Z go together)")]
    PartialFlux,
    #[error("error code {0:?} is not three hex digits")]
    ErrorCode(String),
}

/// Read one output word's body.
pub fn parse(body: &str) -> Result<Reading, ParseError> {
    const TAGS: &str = "CPRXYZTE";
    if !body.starts_with(['C', 'P', 'R', 'X', 'T']) {
        return Err(ParseError::NotOutputWord(body.chars().take(8).collect()));
    }
    let mut r = Reading::default();
    let mut xyz = [None; 3];
    let mut seen = String::new();
    let mut rest = body;
    while let Some(tag) = rest.chars().next() {
        let w = tag.len_utf8();
        let value_end = rest[w..].find(|c: char| TAGS.contains(c)).map_or(rest.len(), |k| k + w);
        let value = &rest[w..value_end];
        rest = &rest[value_end..];
        if seen.contains(tag) {
            return Err(ParseError::Repeated(tag));
        }
        seen.push(tag);
        if tag == 'E' {
            if value.len() != 3 {
                return Err(ParseError::ErrorCode(value.to_string()));
            }
            r.error = u16::from_str_radix(value, 16).map_err(|_| ParseError::ErrorCode(value.to_string()))?;
            continue;
        }
        let v: f64 = value
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| ParseError::Number(tag, value.to_string()))?;
        match tag {
            'C' => r.heading_deg = Some(v),
            'P' => r.pitch_deg = Some(v),
            'R' => r.roll_deg = Some(v),
            'X' => xyz[0] = Some(v),
            'Y' => xyz[1] = Some(v),
            'Z' => xyz[2] = Some(v),
            _ => r.temperature = Some(v),
        }
    }
    r.flux = match xyz {
        [Some(x), Some(y), Some(z)] => Some([x, y, z]),
        [None, None, None] => None,
        _ => return Err(ParseError::PartialFlux),
    };
    Ok(r)
}

/// Splits the device's byte stream into output words.
#[derive(Debug, Default)]
pub struct Decoder {
    lines: LineFramer,
    ready: Vec<Reading>,
}

impl Decoder {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn defects(&self) -> &Defects {
        self.lines.defects()
    }

    pub fn push(&mut self, bytes: &[u8]) {
        for body in self.lines.push(bytes) {
            match parse(&body) {
                Ok(r) => self.ready.push(r),
                // the device's NMEA mode ($HCHDM) or a command's echo
                Err(ParseError::NotOutputWord(_)) => self.lines.defects_mut().count(Defect::Unknown, 1),
                Err(_) => self.lines.defects_mut().count(Defect::Malformed, 1),
            }
        }
    }

    pub fn reset(&mut self) {
        self.lines.reset();
    }

    pub fn next_reading(&mut self) -> Option<Reading> {
        (!self.ready.is_empty()).then(|| self.ready.remove(0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The user manual's example output word.
    #[test]
    fn the_manuals_example() {
        let r = parse("C328.3P28.4R-12.4X55.11Y12.33Z-18.43T22.3E001").unwrap_or_default();
        assert_eq!(r.heading_deg, Some(328.3));
        assert_eq!((r.pitch_deg, r.roll_deg), (Some(28.4), Some(-12.4)));
        assert_eq!(r.flux, Some([55.11, 12.33, -18.43]));
        assert_eq!(r.temperature, Some(22.3));
        assert_eq!(r.error, error::DISTORTION);
        assert!(!r.flux_ok());
        assert_eq!(r.body(), "C328.3P28.4R-12.4X55.11Y12.33Z-18.43T22.3E001");
        // fields as configured: compass and thermometer only
        let r = parse("C328.3T22.3").unwrap_or_default();
        assert_eq!((r.heading_deg, r.flux, r.temperature, r.error), (Some(328.3), None, Some(22.3), 0));
    }

    #[test]
    fn bad_words_are_counted_not_taken() {
        let mut d = Decoder::new();
        let good = sentence("X12.50Y-3.25Z40.00");
        let mut bytes = good.clone().into_bytes();
        bytes.extend_from_slice(sentence("HCHDM,182.3,M").as_bytes()); // NMEA mode
        bytes.extend_from_slice(sentence("X1.0Y2.0").as_bytes()); // a flux axis missing
        bytes.extend_from_slice(sentence("X1.0Yabc Z2.0").as_bytes());
        bytes.extend_from_slice(b"$X1.0Y2.0Z3.0*00\r\n");
        bytes.extend_from_slice(good.as_bytes());
        d.push(&bytes);
        let mut n = 0;
        while let Some(r) = d.next_reading() {
            assert_eq!(r.flux, Some([12.5, -3.25, 40.0]));
            assert!(r.flux_ok());
            n += 1;
        }
        let f = d.defects();
        assert_eq!((n, f.unknown, f.malformed, f.bad_checksums), (2, 1, 2, 1), "{f}");
    }
}
