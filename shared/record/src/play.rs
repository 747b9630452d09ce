//! A recording's sensor streams as a dataset directory, so the drivers replay them through a
//! new run (`strapnav play`). Times are the recorded event times (each driver's latency already
//! taken off); values go through the dataset's CSV, which keeps every f64 exactly.
//!
//! What a dataset cannot carry is counted, not silently dropped: a magnetometer reading the
//! compass itself flagged (`DEVICE_FAULT`) is left out.

use crate::{RecordError, Recorded};
use std::path::Path;
use strapnav_io::{BaroRow, Dataset, DatasetMeta, GpsFixData, GpsRow, ImuRow, MagRow};
use strapnav_msgs::{self as m, flags};

/// What [`to_dataset`] wrote.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Extracted {
    pub imu: u64,
    pub gps: u64,
    pub baro: u64,
    pub mag: u64,
    /// magnetometer readings the device flagged, left out
    pub mag_flagged: u64,
    /// messages that did not decode as their type
    pub undecodable: u64,
}

fn t_s(t_ns: i64) -> f64 {
    t_ns as f64 / 1e9
}

fn opt(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

fn io_err(e: impl std::fmt::Display) -> RecordError {
    RecordError::Export(e.to_string())
}

/// Write the recording's sensor streams into the new dataset directory `dir`.
pub fn to_dataset(rec: &Recorded, dir: &Path, name: &str) -> Result<Extracted, RecordError> {
    let meta_rec = rec.run_metadata()?;
    let mut meta = DatasetMeta::new(name);
    meta.description = Some("sensor streams of a strapnav recording (strapnav play)".into());
    meta.date = meta_rec.get("date").and_then(|d| d.parse().ok());
    let ds = Dataset::create(dir, meta).map_err(io_err)?;
    let mut x = Extracted::default();

    let (imu, bad) = rec.messages::<m::ImuSample>()?;
    x.undecodable += bad.count;
    if imu.is_empty() {
        return Err(RecordError::Export(format!("the recording has no {} messages to play", m::topics::IMU)));
    }
    let mut w = ds.writer::<ImuRow>().map_err(io_err)?;
    for s in &imu {
        w.write(&ImuRow { t: t_s(s.t_ns), gyro_rad_s: s.gyro_rad_s, accel_m_s2: s.accel_m_s2 }).map_err(io_err)?;
        x.imu += 1;
    }
    w.finish().map_err(io_err)?;

    let (gps, bad) = rec.messages::<m::GpsFix>()?;
    x.undecodable += bad.count;
    let mut w = ds.writer::<GpsRow>().map_err(io_err)?;
    for f in &gps {
        let fix = (f.fix == 1).then(|| GpsFixData {
            lat_deg: f.lat_rad.to_degrees(),
            lon_deg: f.lon_rad.to_degrees(),
            h_m: f.h_m,
            vel_ned_m_s: f.vel_ned_m_s.iter().all(|v| v.is_finite()).then_some(f.vel_ned_m_s),
            hacc_m: opt(f.hacc_m),
            vacc_m: opt(f.vacc_m),
            sacc_m_s: opt(f.sacc_m_s),
        });
        w.write(&GpsRow { t: t_s(f.t_ns), fix }).map_err(io_err)?;
        x.gps += 1;
    }
    w.finish().map_err(io_err)?;

    let (baro, bad) = rec.messages::<m::BaroSample>()?;
    x.undecodable += bad.count;
    if !baro.is_empty() {
        let mut w = ds.writer::<BaroRow>().map_err(io_err)?;
        for b in &baro {
            w.write(&BaroRow { t: t_s(b.t_ns), pressure_pa: b.pressure_pa, temperature_c: opt(b.temperature_c) })
                .map_err(io_err)?;
            x.baro += 1;
        }
        w.finish().map_err(io_err)?;
    }

    let (mag, bad) = rec.messages::<m::MagSample>()?;
    x.undecodable += bad.count;
    if !mag.is_empty() {
        let mut w = ds.writer::<MagRow>().map_err(io_err)?;
        for s in &mag {
            if s.flags & flags::DEVICE_FAULT != 0 {
                x.mag_flagged += 1;
                continue;
            }
            w.write(&MagRow { t: t_s(s.t_ns), flux_ut: s.flux_ut }).map_err(io_err)?;
            x.mag += 1;
        }
        w.finish().map_err(io_err)?;
    }
    Ok(x)
}
