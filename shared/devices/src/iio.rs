//! Linux Industrial I/O buffered capture (kernel documentation, `Documentation/iio/iio_devbuf`
//! and `sysfs-bus-iio`): each enabled channel of `scan_elements/` has an `_index` (its order
//! in a record) and a `_type` such as `le:s16/16>>0` (endianness, sign, significant bits /
//! storage bits, shift); a record of the character device `/dev/iio:deviceN` holds the
//! enabled channels in index order, each aligned to its own storage size, the whole record
//! padded to the largest. A value is `(raw + offset) · scale` in the channel type's unit
//! (`anglvel`: rad/s, `accel`: m/s², `timestamp`: ns).

/// A channel's storage: `[be|le]:[s|u]bits/storagebits[Xrepeat][>>shift]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ScanType {
    pub big_endian: bool,
    pub signed: bool,
    pub bits: u8,
    pub storage_bits: u8,
    pub shift: u8,
    pub repeat: u8,
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum IioError {
    #[error("scan type {0:?}: expected [be|le]:[s|u]BITS/STORAGE[>>SHIFT], e.g. le:s16/16>>0")]
    ScanType(String),
    #[error("channel {name}: {what}")]
    Channel { name: String, what: String },
    #[error("two channels at index {0}")]
    DuplicateIndex(u32),
    #[error("record of {got} bytes, {want} expected")]
    RecordLength { got: usize, want: usize },
}

impl ScanType {
    pub fn parse(s: &str) -> Result<Self, IioError> {
        let bad = || IioError::ScanType(s.to_string());
        let s = s.trim();
        let (endian, rest) = s.split_once(':').ok_or_else(bad)?;
        let big_endian = match endian {
            "be" => true,
            "le" => false,
            _ => return Err(bad()),
        };
        let signed = match rest.as_bytes().first() {
            Some(b's') => true,
            Some(b'u') => false,
            _ => return Err(bad()),
        };
        let (sizes, shift) = match rest[1..].split_once(">>") {
            Some((a, b)) => (a, b.parse::<u8>().map_err(|_| bad())?),
            None => (&rest[1..], 0),
        };
        let (bits, storage) = sizes.split_once('/').ok_or_else(bad)?;
        let (storage, repeat) = match storage.split_once('X') {
            Some((a, r)) => (a, r.parse::<u8>().map_err(|_| bad())?),
            None => (storage, 1),
        };
        let bits: u8 = bits.parse().map_err(|_| bad())?;
        let storage_bits: u8 = storage.parse().map_err(|_| bad())?;
        let ok = matches!(storage_bits, 8 | 16 | 32 | 64)
            && (1..=storage_bits).contains(&bits)
            && u32::from(shift) + u32::from(bits) <= u32::from(storage_bits)
            && repeat >= 1;
        if !ok {
            return Err(bad());
        }
        Ok(Self { big_endian, signed, bits, storage_bits, shift, repeat })
    }

    pub fn storage_bytes(&self) -> usize {
        usize::from(self.storage_bits / 8)
    }

    /// The `_type` text.
    pub fn text(&self) -> String {
        let repeat = if self.repeat > 1 { format!("X{}", self.repeat) } else { String::new() };
        format!(
            "{}:{}{}/{}{repeat}>>{}",
            if self.big_endian { "be" } else { "le" },
            if self.signed { "s" } else { "u" },
            self.bits,
            self.storage_bits,
            self.shift
        )
    }

    /// The raw value stored in `bytes` (`storage_bytes` long): shifted, masked, sign-extended.
    pub fn raw(&self, bytes: &[u8]) -> i64 {
        let mut v: u64 = 0;
        for k in 0..self.storage_bytes() {
            let b = if self.big_endian { bytes[k] } else { bytes[self.storage_bytes() - 1 - k] };
            v = (v << 8) | u64::from(b);
        }
        v >>= self.shift;
        let mask = if self.bits == 64 { u64::MAX } else { (1u64 << self.bits) - 1 };
        v &= mask;
        if self.signed && self.bits < 64 && v >> (self.bits - 1) & 1 == 1 { (v | !mask) as i64 } else { v as i64 }
    }

    /// `raw` stored as this type (the emulator's side).
    pub fn store(&self, raw: i64, out: &mut [u8]) {
        let mask = if self.bits == 64 { u64::MAX } else { (1u64 << self.bits) - 1 };
        let v = ((raw as u64) & mask) << self.shift;
        let n = self.storage_bytes();
        for k in 0..n {
            let b = (v >> (8 * k)) as u8;
            if self.big_endian {
                out[n - 1 - k] = b;
            } else {
                out[k] = b;
            }
        }
    }
}

/// An enabled channel of a scan.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    /// the sysfs name without `in_` and the suffix: `anglvel_x`, `accel_z`, `timestamp`
    pub name: String,
    pub index: u32,
    pub scan: ScanType,
    pub scale: f64,
    pub offset: f64,
}

/// Where each channel sits in a record.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// in index order
    pub channels: Vec<Channel>,
    pub offsets: Vec<usize>,
    pub record_bytes: usize,
}

impl Layout {
    pub fn new(mut channels: Vec<Channel>) -> Result<Self, IioError> {
        channels.sort_by_key(|c| c.index);
        if let Some(w) = channels.windows(2).find(|w| w[0].index == w[1].index) {
            return Err(IioError::DuplicateIndex(w[0].index));
        }
        if let Some(c) = channels.iter().find(|c| c.scan.repeat != 1) {
            return Err(IioError::Channel { name: c.name.clone(), what: "repeated elements are not read".into() });
        }
        let (mut offsets, mut at, mut align) = (Vec::new(), 0usize, 1usize);
        for c in &channels {
            let n = c.scan.storage_bytes();
            at = at.div_ceil(n) * n;
            offsets.push(at);
            at += n;
            align = align.max(n);
        }
        let record_bytes = at.div_ceil(align) * align;
        Ok(Self { channels, offsets, record_bytes })
    }

    /// The position of the channel called `name`.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.channels.iter().position(|c| c.name == name)
    }

    /// Each channel's value, `(raw + offset) · scale` (the timestamp: raw ns).
    pub fn decode(&self, record: &[u8]) -> Result<Vec<f64>, IioError> {
        if record.len() != self.record_bytes {
            return Err(IioError::RecordLength { got: record.len(), want: self.record_bytes });
        }
        Ok(self
            .channels
            .iter()
            .zip(&self.offsets)
            .map(|(c, &o)| {
                let raw = c.scan.raw(&record[o..o + c.scan.storage_bytes()]);
                if c.name == "timestamp" { raw as f64 } else { (raw as f64 + c.offset) * c.scale }
            })
            .collect())
    }

    /// The raw timestamp (ns) of a record, exactly (a 64-bit count does not fit an f64).
    pub fn timestamp_ns(&self, record: &[u8]) -> Option<i64> {
        let k = self.find("timestamp")?;
        let c = &self.channels[k];
        record.get(self.offsets[k]..self.offsets[k] + c.scan.storage_bytes()).map(|b| c.scan.raw(b))
    }

    /// A record of these raw values (the emulator's side), in channel order.
    pub fn encode(&self, raws: &[i64]) -> Vec<u8> {
        let mut out = vec![0u8; self.record_bytes];
        for ((c, &o), &r) in self.channels.iter().zip(&self.offsets).zip(raws) {
            c.scan.store(r, &mut out[o..o + c.scan.storage_bytes()]);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ch(name: &str, index: u32, ty: &str, scale: f64) -> Channel {
        Channel {
            name: name.into(),
            index,
            scan: ScanType::parse(ty).unwrap_or_else(|e| panic!("{e}")),
            scale,
            offset: 0.0,
        }
    }

    #[test]
    fn scan_types_as_the_kernel_writes_them() {
        let t = ScanType::parse("le:s16/16>>0").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((t.big_endian, t.signed, t.bits, t.storage_bits, t.shift), (false, true, 16, 16, 0));
        let t = ScanType::parse("be:s12/16>>4\n").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((t.big_endian, t.bits, t.shift), (true, 12, 4));
        // 12 bits, left-justified, big-endian: 0xFFF0 is −1
        assert_eq!(t.raw(&[0xFF, 0xF0]), -1);
        assert_eq!(t.raw(&[0x7F, 0xF0]), 2047);
        assert_eq!(ScanType::parse("le:s64/64>>0").map(|t| t.raw(&i64::MIN.to_le_bytes())), Ok(i64::MIN));
        for bad in ["", "le", "xe:s16/16", "le:q16/16", "le:s17/16", "le:s16/24", "le:s16/16>>4", "le:s0/8"] {
            assert!(ScanType::parse(bad).is_err(), "{bad}");
        }
    }

    /// A BMI160-like scan: six 16-bit channels and the 64-bit timestamp, which is aligned to 8:
    /// 12 bytes of axes, 4 of padding, 8 of timestamp.
    #[test]
    fn a_record_is_laid_out_and_decoded_as_the_kernel_does() {
        let gyro_scale = 0.001_065_264; // rad/s per LSB (±2000 °/s)
        let accel_scale = 0.000_598_55; // m/s² per LSB (±2 g)
        let l = Layout::new(vec![
            ch("timestamp", 6, "le:s64/64>>0", 1.0),
            ch("anglvel_x", 0, "le:s16/16>>0", gyro_scale),
            ch("anglvel_y", 1, "le:s16/16>>0", gyro_scale),
            ch("anglvel_z", 2, "le:s16/16>>0", gyro_scale),
            ch("accel_x", 3, "le:s16/16>>0", accel_scale),
            ch("accel_y", 4, "le:s16/16>>0", accel_scale),
            ch("accel_z", 5, "le:s16/16>>0", accel_scale),
        ])
        .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(l.offsets, [0, 2, 4, 6, 8, 10, 16]);
        assert_eq!(l.record_bytes, 24);
        let rec = l.encode(&[100, -200, 300, -16384, 0, 16384, 1_700_000_000_123_456_789]);
        let v = l.decode(&rec).unwrap_or_default();
        assert!((v[0] - 100.0 * gyro_scale).abs() < 1e-12 && (v[3] + 16384.0 * accel_scale).abs() < 1e-12);
        assert_eq!(l.timestamp_ns(&rec), Some(1_700_000_000_123_456_789));
        assert!(l.decode(&rec[..20]).is_err());
        assert!(Layout::new(vec![ch("a", 0, "le:s16/16", 1.0), ch("b", 0, "le:s16/16", 1.0)]).is_err());
    }
}
