//! Reading a recording back: its messages by topic, typed, and `solution.csv` from it.

use crate::{RecordError, json};
use std::path::{Path, PathBuf};
use strapnav_msgs::{Message, ModeChange, NavSolution};
use strapnav_node::log::{ExportSummary, write_solution_csv};

/// A recording in memory (MCAP is read from a byte slice; a run's recording is tens of MB).
pub struct Recorded {
    path: PathBuf,
    bytes: Vec<u8>,
}

/// Messages of a topic that could not be read back as their type.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Undecodable {
    pub count: u64,
    /// the first one's error
    pub first: Option<String>,
}

impl Recorded {
    pub fn open(path: &Path) -> Result<Self, RecordError> {
        let bytes = std::fs::read(path).map_err(|source| RecordError::Io { path: path.into(), error: source })?;
        Ok(Self { path: path.into(), bytes })
    }

    fn err(&self, e: mcap::McapError) -> RecordError {
        RecordError::Mcap { path: self.path.clone(), message: e.to_string() }
    }

    /// The `strapnav.run` metadata record (empty if absent).
    pub fn run_metadata(&self) -> Result<std::collections::BTreeMap<String, String>, RecordError> {
        let summary = mcap::Summary::read(&self.bytes).map_err(|e| self.err(e))?;
        if let Some(s) = summary {
            for idx in &s.metadata_indexes {
                if idx.name == crate::write::RUN_METADATA {
                    let md = mcap::read::metadata(&self.bytes, idx).map_err(|e| self.err(e))?;
                    return Ok(md.metadata);
                }
            }
        }
        Ok(Default::default())
    }

    /// The attachment called `name` (the run's `run.toml`), if there is one.
    pub fn attachment(&self, name: &str) -> Result<Option<Vec<u8>>, RecordError> {
        let Some(s) = mcap::Summary::read(&self.bytes).map_err(|e| self.err(e))? else { return Ok(None) };
        for idx in &s.attachment_indexes {
            if idx.name == name {
                let a = mcap::read::attachment(&self.bytes, idx).map_err(|e| self.err(e))?;
                return Ok(Some(a.data.into_owned()));
            }
        }
        Ok(None)
    }

    /// Every channel: topic, schema name, message count (from the summary's statistics).
    pub fn channels(&self) -> Result<Vec<(String, String, u64)>, RecordError> {
        let summary = mcap::Summary::read(&self.bytes).map_err(|e| self.err(e))?;
        let Some(s) = summary else { return Ok(Vec::new()) };
        let counts = s.stats.as_ref().map(|st| st.channel_message_counts.clone()).unwrap_or_default();
        let mut out: Vec<(String, String, u64)> = s
            .channels
            .values()
            .map(|c| {
                let schema = c.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default();
                (c.topic.clone(), schema, counts.get(&c.id).copied().unwrap_or(0))
            })
            .collect();
        out.sort();
        Ok(out)
    }

    /// The messages of `M`'s topic, in the order recorded, and what could not be decoded.
    pub fn messages<M: Message>(&self) -> Result<(Vec<M>, Undecodable), RecordError> {
        let mut out = Vec::new();
        let mut bad = Undecodable::default();
        self.each::<M>(|r| match r {
            Ok(m) => out.push(m),
            Err(e) => {
                bad.count += 1;
                bad.first.get_or_insert(e);
            }
        })?;
        Ok((out, bad))
    }

    /// Call `f` on each message of `M`'s topic, in the order recorded (Err: one that does not
    /// decode as `M`).
    pub fn each<M: Message>(&self, mut f: impl FnMut(Result<M, String>)) -> Result<(), RecordError> {
        let stream = mcap::MessageStream::new(&self.bytes).map_err(|e| self.err(e))?;
        for msg in stream {
            let msg = msg.map_err(|e| self.err(e))?;
            if msg.channel.topic != M::TOPIC {
                continue;
            }
            f(json::from_json::<M>(&msg.data).map_err(|e| format!("{} at {} ns: {e}", M::TOPIC, msg.log_time)));
        }
        Ok(())
    }
}

/// `solution.csv` from a recording, as from the recorder's log.
pub fn export_solution(mcap: &Path, csv: &Path) -> Result<ExportSummary, RecordError> {
    let rec = Recorded::open(mcap)?;
    let (modes, bad_modes) = rec.messages::<ModeChange>()?;
    let (solutions, bad) = rec.messages::<NavSolution>()?;
    if let Some(e) = bad.first.or(bad_modes.first) {
        return Err(RecordError::Decode { path: mcap.into(), count: bad.count + bad_modes.count, first: e });
    }
    let frames = (modes.len() + solutions.len()) as u64;
    let mut summary =
        write_solution_csv(modes, solutions.into_iter(), csv).map_err(|e| RecordError::Log(e.to_string()))?;
    summary.frames = frames;
    Ok(summary)
}
