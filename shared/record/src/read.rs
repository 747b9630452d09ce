//! Reading a recording back, streamed: the file goes through MCAP's sans-io linear reader a
//! buffer at a time (chunks decompressed one by one), so memory does not grow with the run.
//! Its messages by topic, typed; its metadata, attachments and channels; `solution.csv`.

use crate::{RecordError, json};
use std::collections::{BTreeMap, HashMap};
use std::io::Read;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use strapnav_msgs::{Message, ModeChange, NavSolution};
use strapnav_node::log::{ExportSummary, SolutionCsv};

/// A recording on disk.
pub struct Recorded {
    path: PathBuf,
}

/// What the linear reader hands over.
pub enum Item<'a> {
    Message { topic: &'a str, log_time: u64, data: &'a [u8] },
    Metadata { name: &'a str, metadata: &'a BTreeMap<String, String> },
    Attachment { name: &'a str, data: &'a [u8] },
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
        std::fs::metadata(path).map_err(|error| RecordError::Io { path: path.into(), error })?;
        Ok(Self { path: path.into() })
    }

    fn err(&self, e: mcap::McapError) -> RecordError {
        RecordError::Mcap { path: self.path.clone(), message: e.to_string() }
    }

    /// Every record of interest in file order, until `f` breaks.
    pub fn visit(&self, mut f: impl FnMut(Item<'_>) -> ControlFlow<()>) -> Result<(), RecordError> {
        use mcap::records::Record;
        use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader};
        let mut file =
            std::fs::File::open(&self.path).map_err(|error| RecordError::Io { path: self.path.clone(), error })?;
        let mut reader = LinearReader::new();
        let mut topics: HashMap<u16, String> = HashMap::new();
        while let Some(event) = reader.next_event() {
            match event.map_err(|e| self.err(e))? {
                LinearReadEvent::ReadRequest(need) => {
                    let n = file
                        .read(reader.insert(need))
                        .map_err(|error| RecordError::Io { path: self.path.clone(), error })?;
                    reader.notify_read(n);
                }
                LinearReadEvent::Record { opcode, data } => {
                    let flow = match mcap::parse_record(opcode, data).map_err(|e| self.err(e))? {
                        Record::Channel(c) => {
                            topics.insert(c.id, c.topic);
                            ControlFlow::Continue(())
                        }
                        Record::Message { header, data } => match topics.get(&header.channel_id) {
                            Some(topic) => f(Item::Message { topic, log_time: header.log_time, data: &data }),
                            None => ControlFlow::Continue(()),
                        },
                        Record::Metadata(m) => f(Item::Metadata { name: &m.name, metadata: &m.metadata }),
                        Record::Attachment { header, data, .. } => {
                            f(Item::Attachment { name: &header.name, data: &data })
                        }
                        _ => ControlFlow::Continue(()),
                    };
                    if flow.is_break() {
                        break;
                    }
                }
            }
        }
        Ok(())
    }

    /// The `strapnav.run` metadata record (empty if absent).
    pub fn run_metadata(&self) -> Result<BTreeMap<String, String>, RecordError> {
        let mut out = BTreeMap::new();
        self.visit(|i| match i {
            Item::Metadata { name, metadata } if name == crate::write::RUN_METADATA => {
                out = metadata.clone();
                ControlFlow::Break(())
            }
            // the writer puts metadata before every message
            Item::Message { .. } => ControlFlow::Break(()),
            _ => ControlFlow::Continue(()),
        })?;
        Ok(out)
    }

    /// The attachment called `name` (the run's `run.toml`), if there is one.
    pub fn attachment(&self, name: &str) -> Result<Option<Vec<u8>>, RecordError> {
        let mut out = None;
        self.visit(|i| match i {
            Item::Attachment { name: n, data } if n == name => {
                out = Some(data.to_vec());
                ControlFlow::Break(())
            }
            // the writer attaches before every message
            Item::Message { .. } => ControlFlow::Break(()),
            _ => ControlFlow::Continue(()),
        })?;
        Ok(out)
    }

    /// Every channel that has messages, with their count, by topic.
    pub fn channels(&self) -> Result<BTreeMap<String, u64>, RecordError> {
        let mut out: BTreeMap<String, u64> = BTreeMap::new();
        self.visit(|i| {
            if let Item::Message { topic, .. } = i {
                *out.entry(topic.to_string()).or_default() += 1;
            }
            ControlFlow::Continue(())
        })?;
        Ok(out)
    }

    /// Call `f` on each message of `M`'s topic in the order recorded (Err: one that does not
    /// decode as `M`).
    pub fn each<M: Message>(&self, mut f: impl FnMut(Result<M, String>)) -> Result<(), RecordError> {
        self.visit(|i| {
            if let Item::Message { topic, log_time, data } = i
                && topic == M::TOPIC
            {
                f(json::from_json::<M>(data).map_err(|e| format!("{} at {log_time} ns: {e}", M::TOPIC)));
            }
            ControlFlow::Continue(())
        })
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
}

/// `solution.csv` from a recording, as from the recorder's log: the mode changes first (few),
/// then the solutions streamed out.
pub fn export_solution(mcap: &Path, csv: &Path) -> Result<ExportSummary, RecordError> {
    let rec = Recorded::open(mcap)?;
    let (modes, bad_modes) = rec.messages::<ModeChange>()?;
    let log = |e: strapnav_node::log::LogError| RecordError::Log(e.to_string());
    let mut out = SolutionCsv::create(modes, csv).map_err(log)?;
    let (mut bad, mut failed) = (Undecodable::default(), None);
    let mut frames = 0u64;
    rec.each::<NavSolution>(|r| {
        frames += 1;
        match r {
            Ok(s) => {
                if let Err(e) = out.push(&s) {
                    failed.get_or_insert(e);
                }
            }
            Err(e) => {
                bad.count += 1;
                bad.first.get_or_insert(e);
            }
        }
    })?;
    if let Some(e) = failed {
        return Err(log(e));
    }
    if let Some(e) = bad.first.or(bad_modes.first) {
        return Err(RecordError::Decode { path: mcap.into(), count: bad.count + bad_modes.count, first: e });
    }
    let mut summary = out.finish().map_err(log)?;
    summary.frames = frames;
    Ok(summary)
}
