//! Writing a recording: one MCAP channel per topic (JSON messages, each type's JSON Schema),
//! the solution also as Foxglove's LocationFix and PoseInFrame, the run's description as MCAP
//! metadata. Chunks are LZ4-compressed and indexed, so tools seek in them.

use crate::foxglove::{self, Poses};
use crate::{RecordError, json};
use mcap::records::{MessageHeader, Metadata};
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use strapnav_msgs::{self as m, Message};
use strapnav_node::log::{Frame, LogReader, topic_id};

/// The MCAP profile field: none of the well-known ones (ros1/ros2) fits JSON messages.
pub const PROFILE: &str = "";
/// Metadata record naming the run.
pub const RUN_METADATA: &str = "strapnav.run";

/// Counts of what a recording holds.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Written {
    /// messages per channel topic
    pub messages: BTreeMap<String, u64>,
    /// messages left out: markers (not data), and log frames of no known topic
    pub markers: u64,
    pub unknown: u64,
}

/// An MCAP file being written.
pub struct Recording {
    path: PathBuf,
    w: mcap::Writer<BufWriter<File>>,
    channels: HashMap<&'static str, (u16, u32)>,
    poses: Poses,
    pub written: Written,
}

fn mcap_err(path: &Path) -> impl Fn(mcap::McapError) -> RecordError + '_ {
    move |e| RecordError::Mcap { path: path.into(), message: e.to_string() }
}

fn json_err(path: &Path) -> impl Fn(serde_json::Error) -> RecordError + '_ {
    move |e| RecordError::Json { path: path.into(), message: e.to_string() }
}

impl Recording {
    /// A new recording at `path`, with `metadata` (the run's name, date, …) as its
    /// `strapnav.run` metadata record.
    pub fn create(path: &Path, metadata: BTreeMap<String, String>) -> Result<Self, RecordError> {
        let f = File::create(path).map_err(|source| RecordError::Io { path: path.into(), error: source })?;
        let mut w = mcap::WriteOptions::new()
            .profile(PROFILE)
            .library(concat!("strapnav ", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Lz4))
            .create(BufWriter::with_capacity(1 << 20, f))
            .map_err(mcap_err(path))?;
        w.write_metadata(&Metadata { name: RUN_METADATA.into(), metadata }).map_err(mcap_err(path))?;
        Ok(Self {
            path: path.into(),
            w,
            channels: HashMap::new(),
            poses: Poses::default(),
            written: Written::default(),
        })
    }

    /// The channel of `topic`, added with its schema the first time.
    fn channel(
        &mut self,
        topic: &'static str,
        schema: &str,
        data: impl FnOnce() -> Result<Vec<u8>, RecordError>,
    ) -> Result<u16, RecordError> {
        if let Some((id, _)) = self.channels.get(topic) {
            return Ok(*id);
        }
        let schema_id = self.w.add_schema(schema, "jsonschema", &data()?).map_err(mcap_err(&self.path))?;
        let id = self.w.add_channel(schema_id, topic, "json", &BTreeMap::new()).map_err(mcap_err(&self.path))?;
        self.channels.insert(topic, (id, 0));
        Ok(id)
    }

    fn put(&mut self, topic: &'static str, t_ns: i64, data: &[u8]) -> Result<(), RecordError> {
        let Some((id, seq)) = self.channels.get_mut(topic) else { return Ok(()) };
        *seq = seq.wrapping_add(1);
        let t = t_ns.max(0) as u64;
        let header = MessageHeader { channel_id: *id, sequence: *seq, log_time: t, publish_time: t };
        self.w.write_to_known_channel(&header, data).map_err(mcap_err(&self.path))?;
        *self.written.messages.entry(topic.to_string()).or_default() += 1;
        Ok(())
    }

    /// Record one message on its topic's channel (markers are not data: left out).
    pub fn write<M: Message>(&mut self, msg: &M) -> Result<(), RecordError> {
        if msg.is_marker() || msg.is_end() {
            self.written.markers += 1;
            return Ok(());
        }
        let path = self.path.clone();
        let name = M::wire_type_name();
        self.channel(M::TOPIC, name, || json::schema::<M>(name).map_err(json_err(&path)))?;
        let bytes = json::to_json(msg).map_err(json_err(&self.path))?;
        self.put(M::TOPIC, msg.t_ns(), &bytes)
    }

    /// Record a solution, and it again as Foxglove's location and pose.
    pub fn write_solution(&mut self, s: &m::NavSolution) -> Result<(), RecordError> {
        self.write(s)?;
        if s.is_marker() || s.is_end() {
            return Ok(());
        }
        let path = self.path.clone();
        let as_bytes = |v: serde_json::Value| serde_json::to_vec(&v).map_err(json_err(&path));
        if let Some(fix) = foxglove::location_fix(s) {
            self.channel(foxglove::LOCATION_TOPIC, foxglove::LOCATION_SCHEMA_NAME, || {
                as_bytes(foxglove::location_schema())
            })?;
            self.put(foxglove::LOCATION_TOPIC, s.t_ns, &as_bytes(fix)?)?;
        }
        if let Some(pose) = self.poses.pose(s) {
            self.channel(foxglove::POSE_TOPIC, foxglove::POSE_SCHEMA_NAME, || as_bytes(foxglove::pose_schema()))?;
            self.put(foxglove::POSE_TOPIC, s.t_ns, &as_bytes(pose)?)?;
        }
        Ok(())
    }

    /// Record a frame of the recorder's log.
    pub fn write_frame(&mut self, f: &Frame) -> Result<(), RecordError> {
        macro_rules! by_topic {
            ($($t:ty),*) => {
                $(if f.topic == topic_id(<$t>::TOPIC) {
                    return match f.decode::<$t>() {
                        Some(msg) => self.write(&msg),
                        None => { self.written.unknown += 1; Ok(()) }
                    };
                })*
            };
        }
        if f.topic == topic_id(m::NavSolution::TOPIC) {
            return match f.decode::<m::NavSolution>() {
                Some(s) => self.write_solution(&s),
                None => {
                    self.written.unknown += 1;
                    Ok(())
                }
            };
        }
        by_topic!(
            m::ImuSample,
            m::GpsFix,
            m::BaroSample,
            m::MagSample,
            m::InsState,
            m::EkfOutput,
            m::ModeChange,
            m::Health
        );
        self.written.unknown += 1;
        Ok(())
    }

    /// Attach a file (the run's configuration: `run.toml`), as MCAP keeps files beside the
    /// messages.
    pub fn attach(&mut self, name: &str, media_type: &str, data: &[u8]) -> Result<(), RecordError> {
        let a = mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: name.into(),
            media_type: media_type.into(),
            data: std::borrow::Cow::Borrowed(data),
        };
        self.w.attach(&a).map_err(mcap_err(&self.path))
    }

    /// Write the summary (indexes, statistics) and close the file.
    pub fn finish(mut self) -> Result<Written, RecordError> {
        self.w.finish().map_err(mcap_err(&self.path))?;
        Ok(self.written)
    }
}

/// What [`from_log`] read and wrote.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Converted {
    pub written: Written,
    pub frames: u64,
    /// the log's damage: corrupt frames met (reading stops at the first), a frame cut off
    pub corrupt: u64,
    pub truncated: bool,
}

/// The recorder's log (`messages.log`) as a recording, with `attachments` (name, media type,
/// bytes).
pub fn from_log(
    log: &Path,
    mcap: &Path,
    metadata: BTreeMap<String, String>,
    attachments: &[(&str, &str, Vec<u8>)],
) -> Result<Converted, RecordError> {
    let mut rec = Recording::create(mcap, metadata)?;
    for (name, media, data) in attachments {
        rec.attach(name, media, data)?;
    }
    let mut reader = LogReader::open(log).map_err(|e| RecordError::Log(e.to_string()))?;
    let mut frames = 0;
    for f in reader.by_ref() {
        frames += 1;
        rec.write_frame(&f)?;
    }
    Ok(Converted { written: rec.finish()?, frames, corrupt: reader.corrupt, truncated: reader.truncated })
}
