//! The recorder's message log: every topic in one append-only file of framed, checksummed
//! records, readable up to the last complete frame after a crash of anything (the recorder
//! included), and its export to `solution.csv`.
//!
//! Frame: magic `SNF1` (4 bytes) | topic id u16 LE | reserved u16 | payload length u32 LE |
//! CRC-32 of the payload u32 LE | payload (bincode, standard configuration, of the message).

use crate::convert;
use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use strapnav_io::{CsvWriter, SolutionRow};
use strapnav_msgs::{Message, ModeChange, NavSolution, topics};
use strapnav_nav::messages::Mode;

const MAGIC: [u8; 4] = *b"SNF1";
const HEADER: usize = 16;

#[derive(Debug, thiserror::Error)]
pub enum LogError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: cannot encode a message: {message}")]
    Encode { path: PathBuf, message: String },
    #[error(transparent)]
    Csv(#[from] strapnav_io::CsvError),
}

/// Id of a topic in the log (its index in [`topics::ALL`]).
pub fn topic_id(topic: &str) -> u16 {
    topics::ALL.iter().position(|t| *t == topic).unwrap_or(u16::MAX as usize) as u16
}

/// Appends frames.
pub struct LogWriter {
    path: PathBuf,
    out: BufWriter<File>,
    frames: u64,
}

/// What [`LogWriter::append`] found in the log it goes on with.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Appended {
    /// complete frames kept
    pub frames: u64,
    /// bytes after the last complete frame (a frame cut off by a crash), removed
    pub dropped_bytes: u64,
}

impl LogWriter {
    pub fn create(path: &Path) -> Result<Self, LogError> {
        let f = File::create(path).map_err(|source| LogError::Io { path: path.into(), source })?;
        Ok(Self { path: path.into(), out: BufWriter::with_capacity(1 << 20, f), frames: 0 })
    }

    /// Go on with the log at `path` (a restarted recorder), or start one: whatever follows its
    /// last complete frame (a frame the crash cut off, or a corrupt one and what came after)
    /// is removed first, so the frames appended are read back after the old ones.
    pub fn append(path: &Path) -> Result<(Self, Appended), LogError> {
        let io = |source| LogError::Io { path: path.into(), source };
        let len = match std::fs::metadata(path) {
            Ok(m) => m.len(),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Ok((Self::create(path)?, Appended::default()));
            }
            Err(e) => return Err(io(e)),
        };
        let mut reader = LogReader::open(path)?;
        let frames = reader.by_ref().count() as u64;
        let keep = reader.valid_bytes;
        let f = std::fs::OpenOptions::new().write(true).open(path).map_err(io)?;
        f.set_len(keep).map_err(io)?;
        drop(f);
        let f = std::fs::OpenOptions::new().append(true).open(path).map_err(io)?;
        let w = Self { path: path.into(), out: BufWriter::with_capacity(1 << 20, f), frames };
        Ok((w, Appended { frames, dropped_bytes: len - keep }))
    }

    pub fn write<M: Message>(&mut self, m: &M) -> Result<(), LogError> {
        let payload = bincode::serde::encode_to_vec(m, bincode::config::standard())
            .map_err(|e| LogError::Encode { path: self.path.clone(), message: e.to_string() })?;
        let mut head = [0u8; HEADER];
        head[..4].copy_from_slice(&MAGIC);
        head[4..6].copy_from_slice(&topic_id(M::TOPIC).to_le_bytes());
        head[8..12].copy_from_slice(&(payload.len() as u32).to_le_bytes());
        head[12..16].copy_from_slice(&crc32fast::hash(&payload).to_le_bytes());
        let io = |source| LogError::Io { path: self.path.clone(), source };
        self.out.write_all(&head).map_err(io)?;
        self.out.write_all(&payload).map_err(|source| LogError::Io { path: self.path.clone(), source })?;
        self.frames += 1;
        Ok(())
    }

    /// Push buffered frames to the file (the recorder does so on every wake-up).
    pub fn flush(&mut self) -> Result<(), LogError> {
        self.out.flush().map_err(|source| LogError::Io { path: self.path.clone(), source })
    }

    pub fn frames(&self) -> u64 {
        self.frames
    }
}

/// One frame read back.
pub struct Frame {
    pub topic: u16,
    pub payload: Vec<u8>,
}

impl Frame {
    /// Decode as `M` (None if the topic or the bytes do not fit).
    pub fn decode<M: Message>(&self) -> Option<M> {
        if self.topic != topic_id(M::TOPIC) {
            return None;
        }
        bincode::serde::decode_from_slice(&self.payload, bincode::config::standard()).ok().map(|(m, _)| m)
    }
}

/// Reads frames until the end or the first incomplete or corrupt one.
pub struct LogReader {
    input: BufReader<File>,
    /// Corrupt frames met (bad magic or checksum): reading stops at the first.
    pub corrupt: u64,
    /// Bytes after the last complete frame (a crash mid-write).
    pub truncated: bool,
    /// Bytes of the complete frames read so far (where the next frame starts).
    pub valid_bytes: u64,
}

impl LogReader {
    pub fn open(path: &Path) -> Result<Self, LogError> {
        let f = File::open(path).map_err(|source| LogError::Io { path: path.into(), source })?;
        Ok(Self { input: BufReader::with_capacity(1 << 20, f), corrupt: 0, truncated: false, valid_bytes: 0 })
    }
}

impl Iterator for LogReader {
    type Item = Frame;
    fn next(&mut self) -> Option<Frame> {
        // a clean end has no bytes left; a partial frame is a write cut short by a crash
        match self.input.fill_buf() {
            Ok([]) => return None,
            Ok(_) => {}
            Err(_) => return None,
        }
        let mut head = [0u8; HEADER];
        if self.input.read_exact(&mut head).is_err() {
            self.truncated = true;
            return None;
        }
        if head[..4] != MAGIC {
            self.corrupt += 1;
            return None;
        }
        let topic = u16::from_le_bytes([head[4], head[5]]);
        let len = u32::from_le_bytes([head[8], head[9], head[10], head[11]]) as usize;
        let crc = u32::from_le_bytes([head[12], head[13], head[14], head[15]]);
        if len > 1 << 20 {
            self.corrupt += 1;
            return None;
        }
        let mut payload = vec![0u8; len];
        if self.input.read_exact(&mut payload).is_err() {
            self.truncated = true;
            return None;
        }
        if crc32fast::hash(&payload) != crc {
            self.corrupt += 1;
            return None;
        }
        self.valid_bytes += (HEADER + len) as u64;
        Some(Frame { topic, payload })
    }
}

/// What an export wrote.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ExportSummary {
    pub frames: u64,
    pub rows: u64,
    pub mode_changes: u64,
    pub corrupt: u64,
    pub truncated: bool,
    /// Solutions not after the one before them in the log, not written (e.g. a restarted
    /// strapdown's repeats).
    pub out_of_order: u64,
    /// Event time of the last row (s); none when there is no row.
    pub last_t_s: Option<f64>,
    /// Rows per mode, as `solution.csv` spells them: ALIGN, NAV, OUTAGE, FAULT.
    pub mode_rows: [u64; 4],
}

/// `solution.csv` from a log: every recorded solution with the mode the supervisor held at its
/// time (its last transition at or before it).
pub fn export_solution(log: &Path, csv: &Path) -> Result<ExportSummary, LogError> {
    // two passes, so memory does not grow with the run: the mode changes first (few), then
    // the solutions streamed out in the order they were recorded (the strapdown's, in time)
    let modes = LogReader::open(log)?.filter_map(|f| f.decode::<ModeChange>()).collect();
    let mut reader = LogReader::open(log)?;
    let mut frames = 0u64;
    let solutions = reader.by_ref().inspect(|_| frames += 1).filter_map(|f| f.decode::<NavSolution>());
    let mut summary = write_solution_csv(modes, solutions, csv)?;
    summary.frames = frames;
    summary.corrupt = reader.corrupt;
    summary.truncated = reader.truncated;
    Ok(summary)
}

/// `solution.csv` from recorded mode changes and solutions (in the order recorded; markers
/// are passed over): each row with the mode the supervisor held at its time. The summary's
/// `frames`, `corrupt` and `truncated` are the caller's to fill.
pub fn write_solution_csv(
    modes: Vec<ModeChange>,
    solutions: impl Iterator<Item = NavSolution>,
    csv: &Path,
) -> Result<ExportSummary, LogError> {
    let mut out = SolutionCsv::create(modes, csv)?;
    for s in solutions {
        out.push(&s)?;
    }
    out.finish()
}

/// `solution.csv` being written, a solution at a time, with the modes known beforehand.
pub struct SolutionCsv {
    modes: Vec<strapnav_nav::messages::ModeChange>,
    w: CsvWriter<SolutionRow>,
    rows: u64,
    out_of_order: u64,
    mode_rows: [u64; 4],
    last_t: Option<i64>,
}

impl SolutionCsv {
    pub fn create(modes: Vec<ModeChange>, csv: &Path) -> Result<Self, LogError> {
        let mut modes: Vec<_> =
            modes.iter().filter(|m| !m.is_marker() && !m.is_end()).map(convert::mode_from_msg).collect();
        modes.sort_by_key(|m| m.t_ns);
        Ok(Self { modes, w: CsvWriter::create(csv)?, rows: 0, out_of_order: 0, mode_rows: [0; 4], last_t: None })
    }

    /// One recorded solution (markers and END are passed over).
    pub fn push(&mut self, s: &NavSolution) -> Result<(), LogError> {
        if s.is_marker() || s.is_end() {
            return Ok(());
        }
        // a row not after the last one (a restarted strapdown saying again what it said) is
        // counted, not written: the file stays in time order
        if self.last_t.is_some_and(|t| s.t_ns <= t) {
            self.out_of_order += 1;
            return Ok(());
        }
        self.last_t = Some(s.t_ns);
        let i = self.modes.partition_point(|m| m.t_ns <= s.t_ns);
        let mode = if i == 0 { Mode::Startup } else { self.modes[i - 1].mode };
        let row = strapnav_replay::solution_row(&convert::solution_from_msg(s, mode));
        if let Some(k) = strapnav_io::Mode::ALL.iter().position(|m| *m == row.mode) {
            self.mode_rows[k] += 1;
        }
        self.w.write(&row)?;
        self.rows += 1;
        Ok(())
    }

    pub fn finish(self) -> Result<ExportSummary, LogError> {
        self.w.finish()?;
        Ok(ExportSummary {
            frames: 0,
            rows: self.rows,
            mode_changes: self.modes.len() as u64,
            corrupt: 0,
            truncated: false,
            out_of_order: self.out_of_order,
            last_t_s: self.last_t.map(|t| t as f64 / 1e9),
            mode_rows: self.mode_rows,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use strapnav_msgs::ImuSample;

    #[test]
    fn a_restarted_recorder_appends_after_the_last_complete_frame() {
        let path = std::env::temp_dir().join(format!("strapnav-log-append-{}.bin", std::process::id()));
        let _ = std::fs::remove_file(&path);
        let imu = |k: i64| ImuSample { t_ns: k, ..Default::default() };
        // no log yet: a new one
        let (mut w, kept) = LogWriter::append(&path).unwrap();
        assert_eq!(kept, Appended::default());
        for k in 0..5 {
            w.write(&imu(k)).unwrap();
        }
        w.flush().unwrap();
        drop(w);
        // killed mid-write: half a frame at the end
        let whole = std::fs::read(&path).unwrap();
        let frame = whole.len() / 5;
        std::fs::write(&path, [&whole[..], &whole[..frame / 2]].concat()).unwrap();
        let (mut w, kept) = LogWriter::append(&path).unwrap();
        assert_eq!(kept, Appended { frames: 5, dropped_bytes: (frame / 2) as u64 });
        for k in 5..8 {
            w.write(&imu(k)).unwrap();
        }
        w.flush().unwrap();
        let mut r = LogReader::open(&path).unwrap();
        let t: Vec<i64> = r.by_ref().filter_map(|f| f.decode::<ImuSample>()).map(|m| m.t_ns).collect();
        assert_eq!(t, (0..8).collect::<Vec<_>>());
        assert_eq!((r.corrupt, r.truncated), (0, false));
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn frames_round_trip_and_a_crash_mid_write_loses_only_the_last_frame() {
        let path = std::env::temp_dir().join(format!("strapnav-log-{}.bin", std::process::id()));
        let mut w = LogWriter::create(&path).unwrap();
        for k in 0..10 {
            w.write(&ImuSample { t_ns: k, gyro_rad_s: [k as f64, 0.5, -0.25], ..Default::default() }).unwrap();
        }
        w.flush().unwrap();
        drop(w);
        let frames: Vec<ImuSample> = LogReader::open(&path).unwrap().filter_map(|f| f.decode()).collect();
        assert_eq!(frames.len(), 10);
        assert_eq!(frames[7].gyro_rad_s, [7.0, 0.5, -0.25]);
        // cut the file in the middle of the last frame
        let len = std::fs::metadata(&path).unwrap().len();
        let f = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
        f.set_len(len - 5).unwrap();
        let mut r = LogReader::open(&path).unwrap();
        assert_eq!(r.by_ref().count(), 9);
        assert!(r.truncated);
        // flip a payload byte: the checksum stops the read there
        let mut bytes = std::fs::read(&path).unwrap();
        bytes[HEADER + 2] ^= 0xff;
        std::fs::write(&path, &bytes).unwrap();
        let mut r = LogReader::open(&path).unwrap();
        assert_eq!(r.by_ref().count(), 0);
        assert_eq!(r.corrupt, 1);
        std::fs::remove_file(&path).unwrap();
    }
}
