//! What a decoder met that was not a reading, counted by kind.

use std::fmt;

/// A kind of defect in a byte stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Defect {
    /// Bytes outside any frame (line noise, a start mid-frame), skipped to the next sync.
    Garbage,
    /// A frame whose checksum does not match its bytes.
    BadChecksum,
    /// A frame cut short: the next frame's start came before its end.
    Truncated,
    /// A well-formed frame of a message this decoder does not use.
    Unknown,
    /// A well-formed frame whose fields cannot be read (wrong length, a field out of range).
    Malformed,
}

impl Defect {
    pub const ALL: [Defect; 5] =
        [Defect::Garbage, Defect::BadChecksum, Defect::Truncated, Defect::Unknown, Defect::Malformed];

    pub fn name(self) -> &'static str {
        match self {
            Defect::Garbage => "garbage bytes",
            Defect::BadChecksum => "bad checksums",
            Defect::Truncated => "truncated frames",
            Defect::Unknown => "unknown messages",
            Defect::Malformed => "malformed frames",
        }
    }
}

/// Counts of each [`Defect`] (garbage in bytes, the others in frames) and of the frames read.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Defects {
    pub frames: u64,
    pub garbage_bytes: u64,
    pub bad_checksums: u64,
    pub truncated: u64,
    pub unknown: u64,
    pub malformed: u64,
}

impl Defects {
    pub fn count(&mut self, d: Defect, n: u64) {
        match d {
            Defect::Garbage => self.garbage_bytes += n,
            Defect::BadChecksum => self.bad_checksums += n,
            Defect::Truncated => self.truncated += n,
            Defect::Unknown => self.unknown += n,
            Defect::Malformed => self.malformed += n,
        }
    }

    pub fn get(&self, d: Defect) -> u64 {
        match d {
            Defect::Garbage => self.garbage_bytes,
            Defect::BadChecksum => self.bad_checksums,
            Defect::Truncated => self.truncated,
            Defect::Unknown => self.unknown,
            Defect::Malformed => self.malformed,
        }
    }

    /// Any defect at all.
    pub fn any(&self) -> bool {
        Defect::ALL.iter().any(|d| self.get(*d) > 0)
    }
}

impl fmt::Display for Defects {
    /// `1200 frames; 37 garbage bytes, 2 bad checksums` (only the kinds met).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} frames", self.frames)?;
        let mut sep = "; ";
        for d in Defect::ALL {
            let n = self.get(d);
            if n > 0 {
                write!(f, "{sep}{n} {}", d.name())?;
                sep = ", ";
            }
        }
        Ok(())
    }
}
