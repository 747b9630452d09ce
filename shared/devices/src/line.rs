//! ASCII sentences `$body*hh` (NMEA 0183 and the TCM2's output word share the framing and the
//! checksum: the XOR of the bytes between `$` and `*`, as two hex digits).

use crate::defects::{Defect, Defects};

/// The longest line taken for a sentence (NMEA's 82 characters, with room for the longer
/// proprietary and multi-constellation lines receivers send).
pub const MAX_LINE: usize = 120;

/// The XOR checksum of the characters between `$` and `*`.
pub fn checksum(body: &[u8]) -> u8 {
    body.iter().fold(0, |a, b| a ^ b)
}

/// `$body*hh\r\n`.
pub fn sentence(body: &str) -> String {
    format!("${body}*{:02X}\r\n", checksum(body.as_bytes()))
}

/// Splits a byte stream into checksum-valid sentence bodies, counting what is not one.
#[derive(Debug, Default)]
pub struct LineFramer {
    line: Vec<u8>,
    in_line: bool,
    defects: Defects,
}

impl LineFramer {
    pub fn defects(&self) -> &Defects {
        &self.defects
    }

    pub fn defects_mut(&mut self) -> &mut Defects {
        &mut self.defects
    }

    /// The bodies (between `$` and `*`) of the valid sentences these bytes complete.
    pub fn push(&mut self, bytes: &[u8]) -> Vec<String> {
        let mut out = Vec::new();
        for &b in bytes {
            match b {
                b'$' | b'!' => {
                    if self.in_line {
                        self.defects.count(Defect::Truncated, 1);
                    }
                    self.line.clear();
                    self.in_line = true;
                }
                b'\r' | b'\n' if self.in_line => {
                    self.in_line = false;
                    let line = std::mem::take(&mut self.line);
                    if let Some(body) = self.check(&line) {
                        out.push(body);
                    }
                }
                _ if self.in_line => {
                    if self.line.len() >= MAX_LINE || !(0x20..0x7F).contains(&b) {
                        self.defects.count(Defect::Garbage, self.line.len() as u64 + 2);
                        self.line.clear();
                        self.in_line = false;
                    } else {
                        self.line.push(b);
                    }
                }
                b'\r' | b'\n' => {}
                _ => self.defects.count(Defect::Garbage, 1),
            }
        }
        out
    }

    /// The stream broke: a partial line is counted as truncated.
    pub fn reset(&mut self) {
        if self.in_line {
            self.defects.count(Defect::Truncated, 1);
        }
        self.line.clear();
        self.in_line = false;
    }

    /// `line` is what followed `$`: `body*hh`.
    fn check(&mut self, line: &[u8]) -> Option<String> {
        let star = line.iter().rposition(|&c| c == b'*').filter(|&s| line.len() == s + 3);
        let Some(star) = star else {
            self.defects.count(Defect::Truncated, 1);
            return None;
        };
        let given = std::str::from_utf8(&line[star + 1..]).ok().and_then(|h| u8::from_str_radix(h, 16).ok());
        if given != Some(checksum(&line[..star])) {
            self.defects.count(Defect::BadChecksum, 1);
            return None;
        }
        self.defects.frames += 1;
        // printable ASCII only (checked as it came in)
        String::from_utf8(line[..star].to_vec()).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_checksums_and_defects() {
        assert_eq!(checksum(b"GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"), 0x47);
        assert_eq!(sentence("GPGLL,4916.45,N,12311.12,W,225444,A,"), "$GPGLL,4916.45,N,12311.12,W,225444,A,*1D\r\n");
        let mut f = LineFramer::default();
        let got = f.push(b"xx$GPGLL,4916.45,N,12311.12,W,225444,A,*1D\r\n$GPGLL,4916.45*00\r\n$GPGL$GPGLL,4916.45,N,12311.12,W,225444,A,*1D\n$A*4");
        assert_eq!(got.len(), 2);
        f.reset();
        let d = f.defects();
        assert_eq!((d.frames, d.garbage_bytes, d.bad_checksums, d.truncated), (2, 2, 1, 2), "{d}");
    }
}
