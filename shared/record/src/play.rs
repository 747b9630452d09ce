//! A recording's sensor streams as a dataset directory, so the drivers replay them through a
//! new run (`strapnav play`). Times are the recorded event times (each driver's latency already
//! taken off); values go through the dataset's CSV, which keeps every f64 exactly.
//!
//! What a dataset cannot carry is counted, not silently dropped: a magnetometer reading the
//! compass itself flagged (`DEVICE_FAULT`) is left out.

use crate::read::Item;
use crate::{RecordError, Recorded, json};
use std::ops::ControlFlow;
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

/// Write `row` to the file `slot` opens on its first row (a dataset without a barometer or a
/// magnetometer has no file for it); the first error is kept in `failed`.
fn write_lazily<R: strapnav_io::Record>(
    ds: &Dataset,
    slot: &mut Option<strapnav_io::CsvWriter<R>>,
    row: &R,
    failed: &mut Option<RecordError>,
) {
    if slot.is_none() {
        match ds.writer::<R>() {
            Ok(w) => *slot = Some(w),
            Err(e) => {
                failed.get_or_insert(io_err(e));
                return;
            }
        }
    }
    if let Some(w) = slot.as_mut() {
        note(failed, w.write(row));
    }
}

/// Keep the first write error (the pass stops at it).
fn note(failed: &mut Option<RecordError>, r: Result<(), strapnav_io::CsvError>) {
    if let Err(e) = r {
        failed.get_or_insert(io_err(e));
    }
}

fn io_err(e: impl std::fmt::Display) -> RecordError {
    RecordError::Export(e.to_string())
}

/// Write the recording's sensor streams into the new dataset directory `dir`, in one pass.
pub fn to_dataset(rec: &Recorded, dir: &Path, name: &str) -> Result<Extracted, RecordError> {
    let meta_rec = rec.run_metadata()?;
    let mut meta = DatasetMeta::new(name);
    meta.description = Some("sensor streams of a strapnav recording (strapnav play)".into());
    meta.date = meta_rec.get("date").and_then(|d| d.parse().ok());
    let ds = Dataset::create(dir, meta).map_err(io_err)?;
    let mut x = Extracted::default();
    let mut imu = ds.writer::<ImuRow>().map_err(io_err)?;
    let mut gps = ds.writer::<GpsRow>().map_err(io_err)?;
    // a dataset without a barometer or magnetometer has no file for it
    let (mut baro, mut mag) = (None, None);
    let mut failed: Option<RecordError> = None;
    rec.visit(|item| {
        let Item::Message { topic, data, .. } = item else { return ControlFlow::Continue(()) };
        match topic {
            m::topics::IMU => match json::from_json::<m::ImuSample>(data) {
                Ok(s) => {
                    note(
                        &mut failed,
                        imu.write(&ImuRow { t: t_s(s.t_ns), gyro_rad_s: s.gyro_rad_s, accel_m_s2: s.accel_m_s2 }),
                    );
                    x.imu += 1;
                }
                Err(_) => x.undecodable += 1,
            },
            m::topics::GPS => match json::from_json::<m::GpsFix>(data) {
                Ok(f) => {
                    let fix = (f.fix == 1).then(|| GpsFixData {
                        lat_deg: f.lat_rad.to_degrees(),
                        lon_deg: f.lon_rad.to_degrees(),
                        h_m: f.h_m,
                        vel_ned_m_s: f.vel_ned_m_s.iter().all(|v| v.is_finite()).then_some(f.vel_ned_m_s),
                        hacc_m: opt(f.hacc_m),
                        vacc_m: opt(f.vacc_m),
                        sacc_m_s: opt(f.sacc_m_s),
                    });
                    note(&mut failed, gps.write(&GpsRow { t: t_s(f.t_ns), fix }));
                    x.gps += 1;
                }
                Err(_) => x.undecodable += 1,
            },
            m::topics::BARO => match json::from_json::<m::BaroSample>(data) {
                Ok(b) => {
                    let row =
                        BaroRow { t: t_s(b.t_ns), pressure_pa: b.pressure_pa, temperature_c: opt(b.temperature_c) };
                    write_lazily(&ds, &mut baro, &row, &mut failed);
                    x.baro += 1;
                }
                Err(_) => x.undecodable += 1,
            },
            m::topics::MAG => match json::from_json::<m::MagSample>(data) {
                Ok(s) if s.flags & flags::DEVICE_FAULT != 0 => x.mag_flagged += 1,
                Ok(s) => {
                    write_lazily(&ds, &mut mag, &MagRow { t: t_s(s.t_ns), flux_ut: s.flux_ut }, &mut failed);
                    x.mag += 1;
                }
                Err(_) => x.undecodable += 1,
            },
            _ => {}
        }
        if failed.is_some() { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
    })?;
    if let Some(e) = failed {
        return Err(e);
    }
    imu.finish().map_err(io_err)?;
    gps.finish().map_err(io_err)?;
    if let Some(w) = baro {
        w.finish().map_err(io_err)?;
    }
    if let Some(w) = mag {
        w.finish().map_err(io_err)?;
    }
    if x.imu == 0 {
        return Err(RecordError::Export(format!("the recording has no {} messages to play", m::topics::IMU)));
    }
    Ok(x)
}
