//! The part of OMG CDR (XCDR1, as ROS 2 serialises its messages) that the sensor messages
//! need: a 4-byte encapsulation header (`00 01` little-endian, `00 00` big-endian), then each
//! primitive aligned to its own size from the start of the body, strings as a u32 length
//! (NUL included) and their bytes. Every read is bounds-checked: a short or malformed message
//! is an error, never a panic.

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CdrError {
    #[error("message ends at byte {at}, {need} more bytes needed")]
    Short { at: usize, need: usize },
    #[error("encapsulation {0:#06x} is not plain CDR (little- or big-endian)")]
    Encapsulation(u16),
    #[error("a string of {0} bytes")]
    String(u32),
}

pub struct Cdr<'a> {
    body: &'a [u8],
    at: usize,
    little: bool,
}

impl<'a> Cdr<'a> {
    pub fn new(bytes: &'a [u8]) -> Result<Self, CdrError> {
        if bytes.len() < 4 {
            return Err(CdrError::Short { at: 0, need: 4 - bytes.len() });
        }
        let kind = u16::from_be_bytes([bytes[0], bytes[1]]);
        let little = match kind {
            0x0001 => true,
            0x0000 => false,
            k => return Err(CdrError::Encapsulation(k)),
        };
        Ok(Self { body: &bytes[4..], at: 0, little })
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], CdrError> {
        let aligned = self.at.div_ceil(N) * N;
        let end = aligned + N;
        let Some(b) = self.body.get(aligned..end) else {
            return Err(CdrError::Short { at: self.at, need: end.saturating_sub(self.body.len()) });
        };
        self.at = end;
        let mut out = [0u8; N];
        out.copy_from_slice(b);
        if !self.little {
            out.reverse();
        }
        Ok(out)
    }

    pub fn u8(&mut self) -> Result<u8, CdrError> {
        Ok(self.take::<1>()?[0])
    }
    pub fn i8(&mut self) -> Result<i8, CdrError> {
        Ok(self.take::<1>()?[0] as i8)
    }
    pub fn u16(&mut self) -> Result<u16, CdrError> {
        Ok(u16::from_le_bytes(self.take::<2>()?))
    }
    pub fn i32(&mut self) -> Result<i32, CdrError> {
        Ok(i32::from_le_bytes(self.take::<4>()?))
    }
    pub fn u32(&mut self) -> Result<u32, CdrError> {
        Ok(u32::from_le_bytes(self.take::<4>()?))
    }
    pub fn f64(&mut self) -> Result<f64, CdrError> {
        Ok(f64::from_le_bytes(self.take::<8>()?))
    }
    pub fn f64s<const N: usize>(&mut self) -> Result<[f64; N], CdrError> {
        let mut out = [0.0; N];
        for x in &mut out {
            *x = self.f64()?;
        }
        Ok(out)
    }

    pub fn string(&mut self) -> Result<String, CdrError> {
        let n = self.u32()?;
        if n > 1 << 16 {
            return Err(CdrError::String(n));
        }
        let end = self.at + n as usize;
        let Some(b) = self.body.get(self.at..end) else {
            return Err(CdrError::Short { at: self.at, need: end.saturating_sub(self.body.len()) });
        };
        self.at = end;
        Ok(String::from_utf8_lossy(b.strip_suffix(&[0]).unwrap_or(b)).into_owned())
    }
}

/// `std_msgs/Header`: the stamp (ns since 1970, or since whatever clock the publisher used) and
/// the frame id.
pub fn header(c: &mut Cdr) -> Result<(i64, String), CdrError> {
    let sec = c.i32()?;
    let nanosec = c.u32()?;
    let frame = c.string()?;
    Ok((i64::from(sec) * 1_000_000_000 + i64::from(nanosec), frame))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primitives_align_from_the_body_and_short_input_is_an_error() {
        // header: LE; a u8, then an f64 aligned to 8 (7 bytes of padding)
        let mut b = vec![0, 1, 0, 0, 7, 0, 0, 0, 0, 0, 0, 0];
        b.extend(1.5f64.to_le_bytes());
        let mut c = Cdr::new(&b).unwrap();
        assert_eq!((c.u8().unwrap(), c.f64().unwrap()), (7, 1.5));
        assert!(matches!(c.u32(), Err(CdrError::Short { .. })));
        assert!(matches!(Cdr::new(&[0, 1]), Err(CdrError::Short { .. })));
        assert!(matches!(Cdr::new(&[0, 9, 0, 0]), Err(CdrError::Encapsulation(9))));
        // big-endian
        let mut b = vec![0, 0, 0, 0];
        b.extend(258u32.to_be_bytes());
        assert_eq!(Cdr::new(&b).unwrap().u32().unwrap(), 258);
    }

    #[test]
    fn a_header_reads_its_stamp_and_frame() {
        let mut b = vec![0, 1, 0, 0];
        b.extend(5i32.to_le_bytes());
        b.extend(250u32.to_le_bytes());
        b.extend(5u32.to_le_bytes());
        b.extend(b"imu0\0");
        let mut c = Cdr::new(&b).unwrap();
        assert_eq!(header(&mut c).unwrap(), (5_000_000_250, "imu0".to_string()));
    }
}
