//! The recorder process: every topic of the run, as it arrives, into one framed, checksummed
//! log (`shared/node`'s `log` module), flushed on every wake-up so a crash of any process — this
//! one included — loses at most the last moment. `strapnav run` exports it to `solution.csv`.

use core::time::Duration;
use strapnav_bus::{Bus, BusError, Flow, Sub, event_loop};
use strapnav_msgs::{self as m, Message, flags};
use strapnav_node::Sensor;
use strapnav_node::inbox::sensor_subscriber;
use strapnav_node::log::LogWriter;

/// Record one subscriber's messages; true once its END arrived.
fn record<M: Message>(sub: &Option<Sub<M>>, log: &mut LogWriter, ended: &mut bool) -> Result<(), BusError> {
    if let Some(s) = sub {
        let mut err = None;
        s.drain(|msg| {
            if msg.flags() & flags::HEARTBEAT != 0 {
                return;
            }
            if msg.is_end() {
                *ended = true;
            }
            if let Err(e) = log.write(&msg) {
                err.get_or_insert(e);
            }
        })?;
        if let Some(e) = err {
            return Err(BusError::Loop(e.to_string()));
        }
    } else {
        *ended = true;
    }
    Ok(())
}

fn lost_on<M: Message>(sub: &Option<Sub<M>>) -> Option<(&'static str, u64)> {
    sub.as_ref().map(|s| (M::TOPIC, s.lost()))
}

pub fn run(args: &strapnav_service::Args) -> anyhow::Result<()> {
    let spec = args.spec()?;
    let bus = Bus::open(&spec.bus_config(), &args.name)?;
    let imu: Option<Sub<m::ImuSample>> = sensor_subscriber(&bus, &spec, Sensor::Imu)?;
    let gps: Option<Sub<m::GpsFix>> = sensor_subscriber(&bus, &spec, Sensor::Gps)?;
    let baro: Option<Sub<m::BaroSample>> = sensor_subscriber(&bus, &spec, Sensor::Baro)?;
    let mag: Option<Sub<m::MagSample>> = sensor_subscriber(&bus, &spec, Sensor::Mag)?;
    let ins: Option<Sub<m::InsState>> = Some(bus.subscriber()?);
    let ekf: Option<Sub<m::EkfOutput>> = Some(bus.subscriber()?);
    let sol: Option<Sub<m::NavSolution>> = Some(bus.subscriber()?);
    let mode: Option<Sub<m::ModeChange>> = Some(bus.subscriber()?);
    let health: Option<Sub<m::Health>> = Some(bus.subscriber()?);
    // a restarted recorder goes on with the log (a new run starts without one)
    let (mut log, kept) = LogWriter::append(&spec.out.log)?;
    if kept.frames > 0 || kept.dropped_bytes > 0 {
        tracing::warn!(
            "{}: restarted: appending to {} after its {} frames ({} bytes of a frame cut off removed)",
            args.name,
            spec.out.log.display(),
            kept.frames,
            kept.dropped_bytes
        );
    }

    let mut listeners = Vec::new();
    listeners.extend(imu.as_ref().map(|s| s.listener()));
    listeners.extend(gps.as_ref().map(|s| s.listener()));
    listeners.extend(baro.as_ref().map(|s| s.listener()));
    listeners.extend(mag.as_ref().map(|s| s.listener()));
    listeners.extend(ins.as_ref().map(|s| s.listener()));
    listeners.extend(sol.as_ref().map(|s| s.listener()));
    listeners.extend(ekf.as_ref().map(|s| s.listener()));
    listeners.extend(mode.as_ref().map(|s| s.listener()));
    listeners.extend(health.as_ref().map(|s| s.listener()));
    let mut ended = [false; 9];
    event_loop(&listeners, Duration::from_millis(100), None, || {
        record(&imu, &mut log, &mut ended[0])?;
        record(&gps, &mut log, &mut ended[1])?;
        record(&baro, &mut log, &mut ended[2])?;
        record(&mag, &mut log, &mut ended[3])?;
        record(&ins, &mut log, &mut ended[4])?;
        record(&ekf, &mut log, &mut ended[5])?;
        record(&sol, &mut log, &mut ended[6])?;
        record(&mode, &mut log, &mut ended[7])?;
        record(&health, &mut log, &mut ended[8])?;
        log.flush().map_err(|e| BusError::Loop(e.to_string()))?;
        // everything but the health topic (which only the supervisor ends) has ended
        Ok(if ended[..8].iter().all(|e| *e) { Flow::Stop } else { Flow::Continue })
    })?;
    log.flush()?;
    tracing::info!("{}: {} frames recorded", args.name, log.frames());
    let lost = [
        lost_on(&imu),
        lost_on(&gps),
        lost_on(&baro),
        lost_on(&mag),
        lost_on(&ins),
        lost_on(&ekf),
        lost_on(&sol),
        lost_on(&mode),
        lost_on(&health),
    ];
    for (topic, n) in lost.iter().flatten().filter(|(_, n)| *n > 0) {
        tracing::warn!("{}: {n} messages on {topic} never reached the recorder (its queue overflowed)", args.name);
    }
    Ok(())
}

fn main() -> std::process::ExitCode {
    strapnav_service::main("recorder", run)
}
