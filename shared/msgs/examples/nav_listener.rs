//! An outside consumer of the navigation solution: what another vehicle process does to read
//! strapnav's output. It needs only iceoryx2 and the message layout (this crate, or the C
//! layout documented on [`NavSolution`]), not the rest of strapnav.
//!
//! ```text
//! cargo run --release -p strapnav-msgs --example nav_listener -- --prefix PREFIX [--root DIR] [--count N]
//! ```
//!
//! `PREFIX` and `DIR` are the run's iceoryx2 service prefix and root folder (`[bus]` in
//! `OUT/run.toml`; fixed by `[run] prefix = "…"` in a launch profile, the root then defaulting
//! to `strapnav/PREFIX/` in the temporary directory). It waits for the service to appear,
//! prints one CSV line per solution (`t_s,lat_deg,lon_deg,h_m,vn,ve,vd,roll_deg,pitch_deg,
//! yaw_deg,phase`), and stops at the end of the stream, after `N` solutions, or on SIGINT or
//! SIGTERM.
//!
//! The pattern: a publish-subscribe service named by the topic (`nav/solution`) carries the
//! samples; an event service of the same name wakes the subscriber. A wake-up can be lost in
//! iceoryx2 0.10, so the wait has a deadline and every wake-up (or missed deadline) drains the
//! queue. In a live run a slow consumer only loses its own oldest samples; in a `--fast`
//! (lossless) run it would hold the pipeline back, so it must keep up.

use core::time::Duration;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::EventOpenError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
use iceoryx2::waitset::WaitSetRunResult;
use std::io::Write;
use strapnav_msgs::{Message, NavSolution, flags, topics};

struct Args {
    prefix: String,
    root: Option<String>,
    count: Option<u64>,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args { prefix: String::new(), root: None, count: None };
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        let mut value = || it.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--prefix" => args.prefix = value()?,
            "--root" => args.root = Some(value()?),
            "--count" => args.count = Some(value()?.parse().map_err(|e| format!("--count: {e}"))?),
            other => return Err(format!("unknown argument {other:?} (--prefix P [--root DIR] [--count N])")),
        }
    }
    if args.prefix.is_empty() {
        return Err("--prefix is required (the run's iceoryx2 service prefix)".into());
    }
    Ok(args)
}

fn config(args: &Args) -> Result<Config, Box<dyn std::error::Error>> {
    let mut cfg = Config::default();
    cfg.global.prefix = FileName::new(args.prefix.as_bytes()).map_err(|e| format!("prefix: {e:?}"))?;
    let mut root = args
        .root
        .clone()
        .unwrap_or_else(|| std::env::temp_dir().join("strapnav").join(&args.prefix).display().to_string());
    if !root.ends_with('/') {
        root.push('/');
    }
    cfg.global.set_root_path(&Path::new(root.as_bytes()).map_err(|e| format!("root: {e:?}"))?);
    Ok(cfg)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = parse_args()?;
    let cfg = config(&args)?;
    // a named node: strapnav's supervisor names the processes it sees come and go
    let node_name: NodeName = "nav_listener".try_into()?;
    let node = NodeBuilder::new().name(&node_name).config(&cfg).create::<ipc::Service>()?;
    let name: ServiceName = topics::SOLUTION.try_into()?;

    // wait (sleeping in a WaitSet, so SIGTERM still ends it) until strapnav has created the topic
    let waitset = WaitSetBuilder::new().create::<ipc::Service>()?;
    let (samples, events) = {
        let retry = waitset.attach_interval(Duration::from_millis(100))?;
        loop {
            let pubsub = node.service_builder(&name).publish_subscribe::<NavSolution>().open();
            let event = node.service_builder(&name).event().open();
            match (pubsub, event) {
                (Ok(p), Ok(e)) => break (p, e),
                (Err(PublishSubscribeOpenError::DoesNotExist), _) | (_, Err(EventOpenError::DoesNotExist)) => {}
                (Err(e), _) => return Err(format!("{}: {e:?}", topics::SOLUTION).into()),
                (_, Err(e)) => return Err(format!("{} events: {e:?}", topics::SOLUTION).into()),
            }
            let r = waitset.wait_and_process_once(|_| CallbackProgression::Continue)?;
            if matches!(r, WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) {
                return Ok(());
            }
            let _ = &retry;
        }
    };
    let subscriber = samples.subscriber_builder().buffer_size(256).create()?;
    let listener = events.listener_builder().create()?;
    let _wake = waitset.attach_deadline(&listener, Duration::from_millis(200))?;

    let mut out = std::io::stdout().lock();
    let mut received = 0u64;
    loop {
        listener.try_wait(|_| {})?;
        while let Some(s) = subscriber.receive()? {
            let s: &NavSolution = &s;
            if s.flags() & flags::END != 0 {
                return Ok(());
            }
            if s.flags() & (flags::HELLO | flags::HEARTBEAT) != 0 {
                continue;
            }
            writeln!(
                out,
                "{:.3},{:.9},{:.9},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{}",
                s.t_ns as f64 / 1e9,
                s.lat_rad.to_degrees(),
                s.lon_rad.to_degrees(),
                s.h_m,
                s.vel_ned_m_s[0],
                s.vel_ned_m_s[1],
                s.vel_ned_m_s[2],
                s.roll_rad.to_degrees(),
                s.pitch_rad.to_degrees(),
                s.yaw_rad.to_degrees(),
                s.phase
            )?;
            received += 1;
            if args.count.is_some_and(|n| received >= n) {
                out.flush()?;
                return Ok(());
            }
        }
        out.flush()?;
        match waitset.wait_and_process_once(|_| CallbackProgression::Continue)? {
            WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt => return Ok(()),
            _ => {}
        }
    }
}
