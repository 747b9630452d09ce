//! ROS 2 bags in MCAP (rosbag2's default storage) with CDR messages: `sensor_msgs/msg/Imu`,
//! `NavSatFix`, `MagneticField` and `FluidPressure`, into a dataset directory.
//!
//! Frames and units: ROS's REP 103 puts a body's axes Forward-Left-Up and the world East-North-
//! Up; ours are FRD and NED. The IMU's and the magnetometer's vectors map onto body FRD by
//! `axes` (default `x,-y,-z`: a sensor frame that is the ROS body frame); a `NavSatFix` is
//! latitude, longitude (deg) and its altitude above the WGS-84 ellipsoid, its covariance ENU
//! (m²), which gives the horizontal and vertical 1-σ. Magnetic flux T → µT. Times: each
//! message's header stamp (the bag's log time where the stamp is 0), from the first IMU stamp.
//!
//! Refused, with a message naming it: a topic of another type than expected, a bag with no IMU,
//! a sensor whose topic is ambiguous (several channels of its type: name it with an option).
//! Left out and counted: messages that do not decode, fixes without a fix or an altitude,
//! samples not after the one before them (time order).

use super::cdr::{Cdr, CdrError, header};
use crate::RecordError;
use std::collections::BTreeMap;
use std::path::Path;
use strapnav_io::import::{AxisMap, ImportSummary};
use strapnav_io::{BaroRow, Dataset, DatasetMeta, FORMAT_VERSION, GpsFixData, GpsRow, ImuRow, MagRow};

pub const IMU: &str = "sensor_msgs/msg/Imu";
pub const NAVSATFIX: &str = "sensor_msgs/msg/NavSatFix";
pub const MAGNETIC_FIELD: &str = "sensor_msgs/msg/MagneticField";
pub const FLUID_PRESSURE: &str = "sensor_msgs/msg/FluidPressure";

/// ROS body FLU → FRD.
pub const FLU_TO_FRD: &str = "x,-y,-z";

/// Which topic carries each sensor (`imu`, `gps`, `mag`, `baro` → topic name); a sensor not
/// named is the bag's only channel of its type, if it has one.
#[derive(Debug, Clone, Default)]
pub struct Ros2Options {
    pub topics: BTreeMap<String, String>,
    pub axes: Option<AxisMap>,
}

fn err(path: &Path, message: impl Into<String>) -> RecordError {
    RecordError::Export(format!("{}: {}", path.display(), message.into()))
}

struct Channel {
    topic: String,
    schema: String,
}

/// The topic of `sensor` (type `schema`): named by the options, or the only one of its type.
fn pick(
    path: &Path,
    channels: &[Channel],
    o: &Ros2Options,
    sensor: &str,
    schema: &str,
) -> Result<Option<String>, RecordError> {
    if let Some(t) = o.topics.get(sensor) {
        return match channels.iter().find(|c| &c.topic == t) {
            None => Err(err(path, format!("--topic {sensor}={t}: no such topic; the bag has {}", list(channels)))),
            Some(c) if c.schema != schema => {
                Err(err(path, format!("--topic {sensor}={t}: its type is {}, not {schema}", c.schema)))
            }
            Some(_) => Ok(Some(t.clone())),
        };
    }
    let mut of: Vec<&Channel> = channels.iter().filter(|c| c.schema == schema).collect();
    of.sort_by(|a, b| a.topic.cmp(&b.topic));
    match of.as_slice() {
        [] => Ok(None),
        [one] => Ok(Some(one.topic.clone())),
        many => Err(err(
            path,
            format!(
                "{} topics are {schema} ({}): name the {sensor}'s with --topic {sensor}=NAME",
                many.len(),
                many.iter().map(|c| c.topic.as_str()).collect::<Vec<_>>().join(", ")
            ),
        )),
    }
}

fn list(channels: &[Channel]) -> String {
    channels.iter().map(|c| format!("{} ({})", c.topic, c.schema)).collect::<Vec<_>>().join(", ")
}

/// One decoded sample: its time (ns) and row values.
enum Sample {
    Imu([f64; 3], [f64; 3]),
    Fix(Option<GpsFixData>),
    Mag([f64; 3]),
    Baro(f64),
}

fn decode(schema: &str, data: &[u8], axes: &AxisMap) -> Result<(i64, Sample), CdrError> {
    let mut c = Cdr::new(data)?;
    let (stamp, _frame) = header(&mut c)?;
    let s = match schema {
        IMU => {
            let _orientation = c.f64s::<4>()?;
            let _cov = c.f64s::<9>()?;
            let w = c.f64s::<3>()?;
            let _cov = c.f64s::<9>()?;
            let a = c.f64s::<3>()?;
            Sample::Imu(axes.apply(&w), axes.apply(&a))
        }
        NAVSATFIX => {
            let status = c.i8()?;
            let _service = c.u16()?;
            let (lat, lon, alt) = (c.f64()?, c.f64()?, c.f64()?);
            let cov = c.f64s::<9>()?;
            let cov_type = c.u8()?;
            let sigma = |v: f64| (cov_type > 0 && v.is_finite() && v > 0.0).then(|| v.sqrt());
            let ok = status >= 0 && lat.is_finite() && lon.is_finite() && alt.is_finite();
            Sample::Fix(ok.then(|| GpsFixData {
                lat_deg: lat,
                lon_deg: lon,
                h_m: alt,
                vel_ned_m_s: None,
                hacc_m: sigma((cov[0] + cov[4]) / 2.0),
                vacc_m: sigma(cov[8]),
                sacc_m_s: None,
            }))
        }
        MAGNETIC_FIELD => Sample::Mag(axes.apply(&c.f64s::<3>()?).map(|b| b * 1e6)),
        _ => Sample::Baro(c.f64()?),
    };
    Ok((stamp, s))
}

/// One sensor's file of the dataset from its samples (`required`: written even when empty, as
/// `imu.csv` and `gps.csv` must be); the rows written.
fn write_stream<R: strapnav_io::Record>(
    ds: &Dataset,
    samples: &[(f64, &Sample)],
    required: bool,
    row: impl Fn(f64, &Sample) -> Option<R>,
) -> Result<u64, RecordError> {
    let io = |e: &dyn std::fmt::Display| RecordError::Export(e.to_string());
    if samples.is_empty() && !required {
        return Ok(0);
    }
    let mut w = ds.writer::<R>().map_err(|e| io(&e))?;
    let mut n = 0;
    for r in samples.iter().filter_map(|(t, s)| row(*t, s)) {
        w.write(&r).map_err(|e| io(&e))?;
        n += 1;
    }
    w.finish().map_err(|e| io(&e))?;
    Ok(n)
}

/// Import the ROS 2 bag `src` (an `.mcap` file, or a rosbag2 directory holding one) into the new
/// dataset directory `out`.
pub fn import(src: &Path, out: &Path, o: &Ros2Options) -> Result<ImportSummary, RecordError> {
    let file = if src.is_dir() {
        let mut found: Vec<_> = std::fs::read_dir(src)
            .map_err(|source| RecordError::Io { path: src.into(), error: source })?
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
            .collect();
        found.sort();
        match found.as_slice() {
            [one] => one.clone(),
            [] => {
                return Err(err(
                    src,
                    "no .mcap file in the bag directory (rosbag2's sqlite3 storage is not read: convert with `ros2 bag convert`)",
                ));
            }
            _ => return Err(err(src, "several .mcap files (a split bag): merge them with `ros2 bag convert` first")),
        }
    } else {
        src.to_path_buf()
    };
    let bytes = std::fs::read(&file).map_err(|source| RecordError::Io { path: file.clone(), error: source })?;
    let mcap_err = |e: mcap::McapError| err(&file, format!("not an MCAP file: {e}"));
    let summary = mcap::Summary::read(&bytes).map_err(mcap_err)?;
    let channels: Vec<Channel> = match &summary {
        Some(s) => s
            .channels
            .values()
            .map(|c| Channel {
                topic: c.topic.clone(),
                schema: c.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default(),
            })
            .collect::<Vec<_>>(),
        None => return Err(err(&file, "no summary section (an unfinished recording): recover it with `mcap recover`")),
    };
    let mut channels = channels;
    channels.sort_by(|a, b| a.topic.cmp(&b.topic));
    let axes = o.axes.unwrap_or_else(|| FLU_TO_FRD.parse().unwrap_or(AxisMap::IDENTITY));
    for k in o.topics.keys() {
        if !["imu", "gps", "mag", "baro"].contains(&k.as_str()) {
            return Err(err(&file, format!("--topic {k}=…: the sensors are imu, gps, mag, baro")));
        }
    }
    let mut wanted: BTreeMap<String, (&str, &'static str)> = BTreeMap::new();
    for (sensor, schema) in [("imu", IMU), ("gps", NAVSATFIX), ("mag", MAGNETIC_FIELD), ("baro", FLUID_PRESSURE)] {
        if let Some(t) = pick(&file, &channels, o, sensor, schema)? {
            wanted.insert(t, (sensor, schema));
        }
    }
    if !wanted.values().any(|(s, _)| *s == "imu") {
        return Err(err(&file, format!("no {IMU} topic; the bag has {}", list(&channels))));
    }
    let mut sum = ImportSummary::default();
    let mut streams: BTreeMap<&str, Vec<(i64, Sample)>> = BTreeMap::new();
    let (mut undecodable, mut first_bad) = (0u64, None);
    for m in mcap::MessageStream::new(&bytes).map_err(mcap_err)? {
        let m = m.map_err(mcap_err)?;
        let Some((sensor, schema)) = wanted.get(&m.channel.topic) else { continue };
        if m.channel.message_encoding != "cdr" {
            return Err(err(
                &file,
                format!("{}: message encoding {:?}, not cdr", m.channel.topic, m.channel.message_encoding),
            ));
        }
        match decode(schema, &m.data, &axes) {
            Ok((stamp, s)) => {
                let t = if stamp != 0 { stamp } else { m.log_time as i64 };
                streams.entry(sensor).or_default().push((t, s));
            }
            Err(e) => {
                undecodable += 1;
                first_bad.get_or_insert(format!("{} at {} ns: {e}", m.channel.topic, m.log_time));
            }
        }
    }
    if undecodable > 0 {
        sum.notes.push(format!(
            "{undecodable} messages did not decode and are left out (the first: {})",
            first_bad.unwrap_or_default()
        ));
    }
    for v in streams.values_mut() {
        v.sort_by_key(|(t, _)| *t);
    }
    let Some(t0) = streams.get("imu").and_then(|v| v.first()).map(|(t, _)| *t) else {
        return Err(err(&file, "its IMU topic has no message that decodes"));
    };
    // stamps after 2001 are taken for UNIX time (a ROS clock); the date is the magnetic model's
    let date = (t0 > 1_000_000_000_000_000_000)
        .then(|| strapnav_earth::magnetic::CivilDate::from_days_since_1970(t0.div_euclid(86_400_000_000_000)));
    let ds = Dataset::create(
        out,
        DatasetMeta {
            format: FORMAT_VERSION,
            name: file.file_stem().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
            description: Some(format!("imported from the ROS 2 bag {}; t = 0 at the stamp {t0} ns", file.display())),
            date,
        },
    )
    .map_err(|e| RecordError::Export(e.to_string()))?;
    let t_s = |t: i64| (t - t0) as f64 / 1e9;
    let mut repeated = 0u64;
    // each stream strictly increasing: a repeated stamp is one sample said twice
    let mut rows = |k: &str| -> Vec<(f64, &Sample)> {
        let mut out: Vec<(f64, &Sample)> = Vec::new();
        for (t, s) in streams.get(k).map(Vec::as_slice).unwrap_or_default() {
            if out.last().is_some_and(|(l, _)| *l >= t_s(*t)) {
                repeated += 1;
                continue;
            }
            out.push((t_s(*t), s));
        }
        out
    };
    let imu_rows = rows("imu");
    let gps_rows = rows("gps");
    let mag_rows = rows("mag");
    let baro_rows = rows("baro");
    sum.imu_rows = write_stream(&ds, &imu_rows, true, |t, s| match s {
        Sample::Imu(g, a) => Some(ImuRow { t, gyro_rad_s: *g, accel_m_s2: *a }),
        _ => None,
    })?;
    sum.gps_rows = write_stream(&ds, &gps_rows, true, |t, s| match s {
        Sample::Fix(fix) => Some(GpsRow { t, fix: *fix }),
        _ => None,
    })?;
    let no_fix = gps_rows.iter().filter(|(_, s)| matches!(s, Sample::Fix(None))).count();
    sum.mag_rows = write_stream(&ds, &mag_rows, false, |t, s| match s {
        Sample::Mag(b) => Some(MagRow { t, flux_ut: *b }),
        _ => None,
    })?;
    sum.baro_rows = write_stream(&ds, &baro_rows, false, |t, s| match s {
        Sample::Baro(p) => Some(BaroRow { t, pressure_pa: *p, temperature_c: None }),
        _ => None,
    })?;
    let topic_of =
        |s: &str| wanted.iter().find(|(_, (k, _))| *k == s).map(|(t, _)| t.clone()).unwrap_or_else(|| "—".into());
    sum.notes.push(format!(
        "topics: imu {}, gps {}, mag {}, baro {}; IMU and magnetometer axes as body FRD: {axes}",
        topic_of("imu"),
        topic_of("gps"),
        topic_of("mag"),
        topic_of("baro")
    ));
    if gps_rows.is_empty() {
        sum.notes.push(format!("no {NAVSATFIX} topic: the dataset has no GPS fixes (gps.csv is empty)"));
    } else {
        sum.notes.push("NavSatFix carries no velocity: the GPS rows have none (the filter uses positions only)".into());
    }
    if no_fix > 0 {
        sum.notes.push(format!("{no_fix} NavSatFix messages without a fix or an altitude: rows without a fix"));
    }
    if repeated > 0 {
        sum.notes.push(format!("{repeated} samples not after the one before them on their topic left out"));
    }
    Ok(sum)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Whatever bytes a bag holds, decoding them as any sensor message is an answer, not a panic.
        #[test]
        fn any_bytes_decode_or_fail_cleanly(bytes in proptest::collection::vec(any::<u8>(), 0..600), k in 0usize..4) {
            let schema = [IMU, NAVSATFIX, MAGNETIC_FIELD, FLUID_PRESSURE][k];
            let axes: AxisMap = FLU_TO_FRD.parse().unwrap();
            let _ = decode(schema, &bytes, &axes);
            // and with a valid little-endian header in front
            let mut b = vec![0, 1, 0, 0];
            b.extend(&bytes);
            let _ = decode(schema, &b, &axes);
        }
    }
}
