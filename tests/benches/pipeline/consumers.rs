//! Outside consumers of a live run's solution, as a vehicle's other processes would be: each
//! is this bench binary started again with `--consumer`, a bare iceoryx2 subscriber of
//! `strapnav/nav/solution` (the settings of docs/clients.md, nothing of strapnav's bus) that
//! sleeps in a WaitSet on the topic's listener and drains the queue on each wake-up. The one
//! measured writes when each solution arrived (`t_ns,mono_ns`, the traces' format).

use core::time::Duration;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::EventOpenError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
use iceoryx2::waitset::WaitSetRunResult;
use std::io::Write;
use std::time::Instant;
use strapnav_msgs::{Message, NavSolution};

type Err = Box<dyn std::error::Error>;

/// What a consumer is told (on its command line).
pub struct ConsumerArgs {
    pub prefix: String,
    pub root: String,
    /// where the measured consumer writes its arrivals; "-": nowhere
    pub out: String,
    /// ends at the stream's END or after this long (s of wall time)
    pub limit_s: f64,
}

impl ConsumerArgs {
    pub fn to_args(&self) -> Vec<String> {
        vec!["--consumer".into(), self.prefix.clone(), self.root.clone(), self.out.clone(), self.limit_s.to_string()]
    }

    pub fn parse(a: &[String]) -> Result<Self, String> {
        if a.len() != 4 {
            return Err(format!("--consumer needs 4 values, got {a:?}"));
        }
        Ok(Self {
            prefix: a[0].clone(),
            root: a[1].clone(),
            out: a[2].clone(),
            limit_s: a[3].parse().map_err(|e| format!("{}: {e}", a[3]))?,
        })
    }
}

pub fn consumer(a: &ConsumerArgs) -> Result<(), Err> {
    let mut cfg = Config::default();
    cfg.global.prefix = FileName::new(a.prefix.as_bytes()).map_err(|e| format!("prefix: {e:?}"))?;
    let root = if a.root.ends_with('/') { a.root.clone() } else { format!("{}/", a.root) };
    cfg.global.set_root_path(&Path::new(root.as_bytes()).map_err(|e| format!("root: {e:?}"))?);
    let node = NodeBuilder::new().config(&cfg).create::<ipc::Service>()?;
    let name: ServiceName = NavSolution::TOPIC.try_into()?;
    let started = Instant::now();
    let limit = Duration::from_secs_f64(a.limit_s);
    // the run creates the topic: an outside process joining a starting run waits for it
    let ws = WaitSetBuilder::new().create::<ipc::Service>()?;
    let pause = ws.attach_interval(Duration::from_millis(20))?;
    let ps = loop {
        match node.service_builder(&name).publish_subscribe::<NavSolution>().open() {
            Ok(p) => break p,
            Err(PublishSubscribeOpenError::DoesNotExist) if started.elapsed() < limit => {
                ws.wait_and_process_once(|_| CallbackProgression::Continue)?;
            }
            Err(e) => return Err(format!("{}: {e:?}", NavSolution::TOPIC).into()),
        }
    };
    let ev = loop {
        match node.service_builder(&name).event().open() {
            Ok(e) => break e,
            Err(EventOpenError::DoesNotExist) if started.elapsed() < limit => {
                ws.wait_and_process_once(|_| CallbackProgression::Continue)?;
            }
            Err(e) => return Err(format!("{} events: {e:?}", NavSolution::TOPIC).into()),
        }
    };
    drop(pause);
    let sub = ps.subscriber_builder().create()?;
    let listener = ev.listener_builder().create()?;
    let _guard = ws.attach_deadline(&listener, Duration::from_millis(100))?;
    let mut arrivals: Vec<(i64, i64)> = Vec::with_capacity(1 << 16);
    let mut ended = false;
    while !ended && started.elapsed() < limit {
        let r = ws.wait_and_process_once(|_| CallbackProgression::Continue)?;
        if matches!(r, WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) {
            break;
        }
        listener.try_wait(|_| {})?;
        while let Some(s) = sub.receive()? {
            if s.is_end() {
                ended = true;
            } else if !s.is_marker() {
                arrivals.push((s.t_ns(), super::bare::mono_ns()));
            }
        }
    }
    if a.out != "-" {
        let mut w = std::io::BufWriter::new(std::fs::File::create(&a.out)?);
        writeln!(w, "t_ns,mono_ns")?;
        for (t, m) in &arrivals {
            writeln!(w, "{t},{m}")?;
        }
        w.flush()?;
    }
    Ok(())
}
