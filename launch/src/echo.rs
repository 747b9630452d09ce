//! `strapnav echo TOPIC --run OUT/run.toml`: print a live topic, one message per line.

use anyhow::{Result, bail};
use core::time::Duration;
use std::path::Path;
use strapnav_bus::{Bus, Flow, Sub, event_loop};
use strapnav_msgs::{self as m, Message};

fn print_all<M: Message>(bus: &Bus, count: Option<u64>) -> Result<()> {
    let sub: Sub<M> = bus.subscriber()?;
    let mut n = 0u64;
    event_loop(&[sub.listener()], Duration::from_millis(200), None, || {
        let mut stop = false;
        sub.drain(|msg| {
            if count.is_some_and(|c| n >= c) {
                stop = true;
                return;
            }
            println!("{msg:?}");
            n += 1;
            stop |= msg.is_end();
        })?;
        Ok(if stop || count.is_some_and(|c| n >= c) { Flow::Stop } else { Flow::Continue })
    })?;
    Ok(())
}

pub fn echo(topic: &str, run: &Path, count: Option<u64>) -> Result<()> {
    let spec = strapnav_node::RunSpec::load(run)?;
    let bus = Bus::open(&spec.bus_config(), &format!("echo_{}", std::process::id()))?;
    match topic.trim_start_matches("strapnav/") {
        "imu" | "imu/sample" => print_all::<m::ImuSample>(&bus, count),
        "gps" | "gps/fix" => print_all::<m::GpsFix>(&bus, count),
        "baro" | "baro/sample" => print_all::<m::BaroSample>(&bus, count),
        "mag" | "mag/sample" => print_all::<m::MagSample>(&bus, count),
        "ins" | "ins/state" => print_all::<m::InsState>(&bus, count),
        "ekf" | "ekf/output" => print_all::<m::EkfOutput>(&bus, count),
        "solution" | "nav/solution" => print_all::<m::NavSolution>(&bus, count),
        "mode" | "nav/mode" => print_all::<m::ModeChange>(&bus, count),
        "health" | "sys/health" => print_all::<m::Health>(&bus, count),
        other => bail!("unknown topic {other:?}: imu, gps, baro, mag, ins, ekf, solution, mode or health"),
    }
}
