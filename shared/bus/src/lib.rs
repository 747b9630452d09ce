//! The bus: the only code of strapnav that touches iceoryx2 (0.10.0).
//!
//! * [`BusConfig`]: a run's service prefix and root path, so parallel runs (tests, several
//!   vehicles on one host) never see each other, and whether delivery is lossless (`--fast`
//!   replay: back-pressure) or drops the oldest sample (live: a slow consumer never stalls
//!   navigation).
//! * [`Bus::publisher`] / [`Bus::subscriber`]: a typed publish/subscribe service paired with an
//!   event service of the same name; every send is followed by a notification.
//! * [`Pub::handshake`]: 0.10 drops samples sent before a subscriber's first receive, so a
//!   publisher probes with HELLO markers until every expected subscriber is connected.
//! * [`event_loop`]: a WaitSet that sleeps on the listeners (each attached with a deadline, so
//!   a lost wake-up costs at most one deadline), drains them on every wake-up, and returns on
//!   SIGINT/SIGTERM. Nothing spins.
//! * [`Bus::sweep_dead_nodes`]: iceoryx2's dead-node detection, cleaning up what a crashed
//!   process left behind.

use core::time::Duration;
use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::PortFactory as _;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use iceoryx2::waitset::WaitSetRunResult;
use std::cell::{Cell, RefCell};
use std::collections::HashMap;
use std::path::{Path as StdPath, PathBuf};
use std::rc::Rc;
use std::time::Instant;
use strapnav_msgs::{Ack, Message, flags, topics};

mod files;
mod node;
mod observe;
mod ports;
mod waiting;

pub use files::{Cleanup, RootOwner, global_mgmt_file, remove_run_files, restrict_global_mgmt, run_files};
pub use node::{Bus, NodeInfo, WINDOW};
pub use observe::{Observed, TopicInfo};
pub use ports::{Pub, Sub};
pub use waiting::{
    Exit, Flow, event_loop, mono_ns, peak_rss_mib, termination_requested, termination_signal, timer_loop,
    watch_termination,
};

/// Why a bus operation failed (iceoryx2's errors, named by what was being done).
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    #[error("invalid bus configuration: {0}")]
    Config(String),
    #[error("cannot create the node {node:?}: {message}")]
    Node { node: String, message: String },
    #[error("topic {topic}: cannot {what}: {message}")]
    Topic { topic: &'static str, what: &'static str, message: String },
    #[error("event loop: {0}")]
    Loop(String),
    /// A topic's places are all taken (iceoryx2 sizes a service when it is created).
    #[error(
        "topic {topic}: all its {max} {what} places are taken (the profile key run.max_subscribers \
         sets how many a run's topics admit)"
    )]
    Full { topic: &'static str, what: &'static str, max: usize },
}

pub(crate) fn topic_err(topic: &'static str, what: &'static str) -> impl Fn(String) -> BusError {
    move |message| BusError::Topic { topic, what, message }
}

/// A run's isolation and delivery settings; every process of the run uses the same (the run
/// file's `[bus]`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BusConfig {
    /// iceoryx2 service prefix (a file-name-safe word, e.g. `sn_4711_`).
    pub prefix: String,
    /// Root folder of the run's iceoryx2 files (e.g. `/tmp/strapnav/4711/`).
    pub root: PathBuf,
    /// Lossless delivery with back-pressure (replay `--fast`); otherwise the oldest sample of a
    /// full queue is dropped.
    pub lossless: bool,
    /// Subscribers each data topic admits, the run's own included (profile key
    /// `run.max_subscribers`; older run files without it: the default).
    #[serde(default = "default_max_subscribers")]
    pub max_subscribers: usize,
}

/// Subscribers per data topic unless the profile says otherwise (`run.max_subscribers`): room
/// for a vehicle's consumers beside the run's own 1–4.
pub const DEFAULT_MAX_SUBSCRIBERS: usize = 32;
/// The range `run.max_subscribers` may take: each subscriber place costs every publisher of
/// the topic [`BUFFER`] messages of shared memory.
pub const MAX_SUBSCRIBERS_RANGE: core::ops::RangeInclusive<usize> = 8..=512;

fn default_max_subscribers() -> usize {
    DEFAULT_MAX_SUBSCRIBERS
}

impl BusConfig {
    /// A run's bus with the default capacity.
    pub fn new(prefix: impl Into<String>, root: impl Into<PathBuf>, lossless: bool) -> Self {
        Self { prefix: prefix.into(), root: root.into(), lossless, max_subscribers: DEFAULT_MAX_SUBSCRIBERS }
    }

    fn iceoryx(&self) -> Result<Config, BusError> {
        let mut cfg = Config::default();
        cfg.global.prefix = FileName::new(self.prefix.as_bytes())
            .map_err(|e| BusError::Config(format!("prefix {:?}: {e:?}", self.prefix)))?;
        let mut root = self.root.display().to_string();
        if !root.ends_with('/') {
            root.push('/');
        }
        cfg.global
            .set_root_path(&Path::new(root.as_bytes()).map_err(|e| BusError::Config(format!("root {root:?}: {e:?}")))?);
        Ok(cfg)
    }
}

/// A subscriber's wake-up handle, as [`event_loop`] takes it.
pub type ListenerRef = Listener<ipc::Service>;

/// Queue sizes: every subscriber keeps up to this many samples per topic.
pub const BUFFER: usize = 1024;
pub(crate) const MAX_PUBLISHERS: usize = 2;
/// Nodes a data topic admits beyond its subscribers (its publishers, watchers that come and go).
pub(crate) const MAX_NODES: usize = 16;
/// Event id of "data sent".
pub(crate) const EV_DATA: EventId = EventId::new(1);
/// Event id the service emits when a notifier's process died.
pub(crate) const EV_NOTIFIER_DEAD: EventId = EventId::new(2);
