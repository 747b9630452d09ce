//! `strapnav topics --run OUT/run.toml`: every topic of a live run with its message type, its
//! publishers and subscribers, and its rate measured over a window of wall time (as
//! `ros2 topic list -v` and `ros2 topic hz` together).

use super::{Topic, live_run, node_name, with_message_type};
use anyhow::Result;
use core::time::Duration;
use std::cell::Cell;
use std::path::Path;
use std::time::Instant;
use strapnav_bus::{Bus, BusError, Exit, Flow, ListenerRef, Observed, TopicInfo, event_loop};
use strapnav_msgs::{Ack, Message};

/// A topic being measured, whatever its message type.
trait Probe {
    fn info(&self) -> TopicInfo;
    fn listener(&self) -> &ListenerRef;
    /// Read what arrived, counting data messages and markers (heartbeats, END).
    fn drain(&self) -> Result<(), BusError>;
    fn counts(&self) -> (u64, u64);
}

struct Counting<M: Message> {
    observed: Observed<M>,
    data: Cell<u64>,
    markers: Cell<u64>,
}

impl<M: Message> Probe for Counting<M> {
    fn info(&self) -> TopicInfo {
        self.observed.info()
    }
    fn listener(&self) -> &ListenerRef {
        self.observed.sub.listener()
    }
    fn drain(&self) -> Result<(), BusError> {
        self.observed.sub.drain(|m: M| {
            let c = if m.is_marker() || m.is_end() { &self.markers } else { &self.data };
            c.set(c.get() + 1);
        })?;
        Ok(())
    }
    fn counts(&self) -> (u64, u64) {
        (self.data.get(), self.markers.get())
    }
}

fn probe<M: Message>(bus: &Bus) -> Result<Option<Box<dyn Probe>>, BusError> {
    Ok(bus
        .observe::<M>()?
        .map(|observed| Box::new(Counting { observed, data: Cell::new(0), markers: Cell::new(0) }) as Box<dyn Probe>))
}

/// One row of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub topic: &'static str,
    /// `None`: the topic does not exist (yet) in the run.
    pub info: Option<TopicInfo>,
    /// Data messages and markers per second of wall time.
    pub rate_hz: f64,
    pub markers_hz: f64,
}

/// Measure every topic of the run for `window`; `Ok(None)` when SIGINT/SIGTERM came first.
pub fn measure(run: &Path, window: Duration) -> Result<Option<Vec<Row>>> {
    let spec = live_run(run)?;
    let bus = Bus::open(&spec.bus_config(), &node_name("topics"))?;
    let mut probes: Vec<(&'static str, Option<Box<dyn Probe>>)> = Vec::new();
    for t in Topic::ALL {
        probes.push((t.name(), with_message_type!(t, probe(&bus))?));
    }
    probes.push((strapnav_msgs::topics::ACK, probe::<Ack>(&bus)?));
    let started = Instant::now();
    let listeners: Vec<&ListenerRef> = probes.iter().filter_map(|(_, p)| p.as_ref().map(|p| p.listener())).collect();
    // the tick paces the loop too when no topic exists yet (no listener to wait on)
    let exit = event_loop(&listeners, Duration::from_millis(100), Some(Duration::from_millis(100)), || {
        for p in probes.iter().filter_map(|(_, p)| p.as_ref()) {
            p.drain()?;
        }
        Ok(if started.elapsed() >= window { Flow::Stop } else { Flow::Continue })
    })?;
    if exit == Exit::Terminated {
        return Ok(None);
    }
    let secs = started.elapsed().as_secs_f64().max(1e-3);
    Ok(Some(
        probes
            .into_iter()
            .map(|(topic, p)| match p {
                Some(p) => {
                    let (d, k) = p.counts();
                    Row { topic, info: Some(p.info()), rate_hz: d as f64 / secs, markers_hz: k as f64 / secs }
                }
                None => Row { topic, info: None, rate_hz: 0.0, markers_hz: 0.0 },
            })
            .collect(),
    ))
}

/// The table a person reads.
pub fn table(rows: &[Row], window: Duration) -> String {
    let mut s = format!(
        "{:<24} {:<28} {:>4} {:>8} {:>7}  {}\n",
        "topic", "type", "pubs", "subs/max", "history", "rate (msg/s)"
    );
    for r in rows {
        match &r.info {
            Some(i) => {
                let markers =
                    if r.markers_hz >= 0.05 { format!(" (+{:.1} heartbeats/s)", r.markers_hz) } else { String::new() };
                s.push_str(&format!(
                    "{:<24} {:<28} {:>4} {:>8} {:>7}  {:.1}{markers}\n",
                    r.topic,
                    i.type_name,
                    i.publishers,
                    format!("{}/{}", i.subscribers, i.max_subscribers),
                    i.history,
                    r.rate_hz
                ));
            }
            None => s.push_str(&format!("{:<24} {:<28}\n", r.topic, "(not created yet)")),
        }
    }
    s.push_str(&format!(
        "rates measured over {:.1} s of wall time; subscribers exclude this command's own; max: the places the topic admits\n",
        window.as_secs_f64()
    ));
    s
}
