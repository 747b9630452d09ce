//! `strapnav echo TOPIC --run OUT/run.toml [--csv] [--count N]`: print a live topic, one
//! message per line (`name: value unit, …`), or CSV under a header, until the topic's END,
//! `N` messages, SIGINT/SIGTERM, or the reader of a pipe going away.

use super::fields::{Field, Fields};
use super::{Topic, launcher_alive, live_run, node_name, with_message_type};
use anyhow::{Context, Result, bail};
use core::time::Duration;
use std::io::{ErrorKind, Write};
use std::path::Path;
use strapnav_bus::{Bus, Exit, Flow, Observed, event_loop, termination_signal, timer_loop};
use strapnav_msgs::Message;

/// How the topic looks for: while it does not exist yet, and how often the run's launcher is
/// looked at (a run that ends without an END on this topic still ends the echo).
const RETRY: Duration = Duration::from_millis(100);
const DEADLINE: Duration = Duration::from_millis(200);

pub struct EchoOptions<'a> {
    pub topic: &'a str,
    pub run: &'a Path,
    pub csv: bool,
    pub count: Option<u64>,
}

/// How an echo ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ended {
    /// END of the topic, the count reached, or the reader of stdout gone.
    Done,
    /// SIGINT or SIGTERM (the signal).
    Interrupted(i32),
}

pub fn echo(o: &EchoOptions<'_>) -> Result<Ended> {
    let topic = Topic::parse(o.topic)?;
    let spec = live_run(o.run)?;
    let bus = Bus::open(&spec.bus_config(), &node_name("echo"))?;
    with_message_type!(topic, follow(&bus, &spec, o))
}

/// Wait for the topic to exist, then print it.
fn follow<M: Fields>(bus: &Bus, spec: &strapnav_node::RunSpec, o: &EchoOptions<'_>) -> Result<Ended> {
    let Some(observed) = wait_for::<M>(bus, spec, o.run)? else {
        return Ok(Ended::Interrupted(termination_signal().unwrap_or(libc::SIGTERM)));
    };
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    if o.csv {
        let header: Vec<String> = M::default().fields().iter().map(Field::column).collect();
        if write_line(&mut out, &header.join(","))?.is_none() {
            return Ok(Ended::Done);
        }
    }
    let mut printed = 0u64;
    let mut ended = false;
    let mut closed = false;
    let mut failure = None;
    let mut last_look = std::time::Instant::now();
    let exit = event_loop(&[observed.sub.listener()], DEADLINE, None, || {
        observed.sub.drain(|msg| {
            if ended || closed || o.count.is_some_and(|c| printed >= c) {
                return;
            }
            if msg.is_end() {
                ended = true;
                return;
            }
            // heartbeats and probes carry no data
            if msg.is_marker() {
                return;
            }
            let fields = msg.fields();
            let line = if o.csv {
                fields.iter().map(Field::cell).collect::<Vec<_>>().join(",")
            } else {
                fields.iter().map(Field::text).collect::<Vec<_>>().join(", ")
            };
            match write_line(&mut out, &line) {
                Ok(Some(())) => printed += 1,
                Ok(None) => closed = true,
                Err(e) => failure = Some(e),
            }
        })?;
        if !closed && failure.is_none() {
            match out.flush() {
                Ok(()) => {}
                Err(e) if e.kind() == ErrorKind::BrokenPipe => closed = true,
                Err(e) => failure = Some(anyhow::Error::new(e).context("writing to stdout")),
            }
        }
        if ended || closed || failure.is_some() || o.count.is_some_and(|c| printed >= c) {
            return Ok(Flow::Stop);
        }
        if last_look.elapsed() >= DEADLINE {
            last_look = std::time::Instant::now();
            if !launcher_alive(spec) {
                failure = Some(anyhow::anyhow!("the run ended (its launcher is gone) before {} said END", M::TOPIC));
                return Ok(Flow::Stop);
            }
        }
        Ok(Flow::Continue)
    })?;
    if let Some(e) = failure {
        return Err(e);
    }
    if exit == Exit::Terminated {
        return Ok(Ended::Interrupted(termination_signal().unwrap_or(libc::SIGTERM)));
    }
    if ended && !o.csv {
        let _ = out.flush();
        eprintln!("strapnav echo: end of {} ({printed} messages)", M::TOPIC);
    }
    Ok(Ended::Done)
}

/// One line to stdout; `None` when the reader has gone (a closed pipe: `| head`).
fn write_line(out: &mut impl Write, line: &str) -> Result<Option<()>> {
    match writeln!(out, "{line}") {
        Ok(()) => Ok(Some(())),
        Err(e) if e.kind() == ErrorKind::BrokenPipe => Ok(None),
        Err(e) => Err(anyhow::Error::new(e).context("writing to stdout")),
    }
}

/// The topic once it exists; `None` when SIGINT/SIGTERM came first. Says once that it
/// waits, and fails when the run ends meanwhile.
fn wait_for<M: Message>(bus: &Bus, spec: &strapnav_node::RunSpec, run: &Path) -> Result<Option<Observed<M>>> {
    let mut found = bus.observe::<M>().with_context(|| format!("{}: opening {}", run.display(), M::TOPIC))?;
    if found.is_some() {
        return Ok(found);
    }
    eprintln!("strapnav echo: waiting for {} to appear in the run of {} …", M::TOPIC, run.display());
    let mut gone = false;
    let exit = timer_loop(|| {
        found = bus.observe::<M>()?;
        if found.is_some() {
            return Ok(None);
        }
        if !launcher_alive(spec) {
            gone = true;
            return Ok(None);
        }
        Ok(Some(RETRY))
    })?;
    if gone {
        bail!("{}: the run ended before {} appeared", run.display(), M::TOPIC);
    }
    if exit == Exit::Terminated {
        return Ok(None);
    }
    Ok(found)
}
