//! Device sources: the paper's sensors (and their successors) on real wires. Each device is
//! opened, read with a timeout (the driver's loop sleeps on the device's file descriptor and
//! sends heartbeats between samples), and re-opened with back-off after it went away.
//!
//! **Time.** Every sample is stamped on the host's CLOCK_MONOTONIC (ns) when its last byte
//! arrived (an IIO hardware timestamp on that clock where the device gives one), minus the
//! sensor's configured latency (`[imu|gps|baro|mag].latency_s`). A device run's event time *is*
//! CLOCK_MONOTONIC: `solution.csv`'s `t` is seconds since the host booted, the same clock for
//! every driver. (Emulated devices may play at `--speed X`; the run's clock is then X ×
//! CLOCK_MONOTONIC.) The GNSS receiver's own time (GPS time of week, UTC) is logged beside it.

mod bmp;
mod gnss;
pub mod i2c_link;
mod iio;
mod serial;
mod tcm2;

use crate::run::{Protocol, Sensor, SourceSpec};
use crate::source::Sample;
use nalgebra::{Matrix3, Vector3};
use std::time::Duration;
use strapnav_devices::Defects;

#[derive(Debug, thiserror::Error)]
pub enum DeviceError {
    #[error("{path}: {what}: {source}")]
    Io { path: String, what: &'static str, source: std::io::Error },
    #[error("{path}: {message}")]
    Device { path: String, message: String },
    #[error("{path}: no data for {secs:.1} s")]
    Silent { path: String, secs: f64 },
}

impl DeviceError {
    pub(crate) fn io(path: &std::path::Path, what: &'static str) -> impl FnOnce(std::io::Error) -> DeviceError {
        let path = path.display().to_string();
        move |source| DeviceError::Io { path, what, source }
    }
}

/// An open device.
pub trait Device {
    /// Wait up to `timeout` for data; push the samples it completed (stamped, in order).
    /// An error means the device is gone (unplugged, read failing, silent too long).
    fn read(&mut self, timeout: Duration, out: &mut Vec<Sample>) -> Result<(), DeviceError>;
    /// What the decoder skipped so far (serial protocols).
    fn defects(&self) -> Option<Defects> {
        None
    }
    /// What it is, for the log.
    fn describe(&self) -> String;
}

/// Body FRD from the sensor's axes: a signed permutation (`["x", "-y", "-z"]`: body x is the
/// sensor's x, body y its −y, body z its −z: a FLU sensor in an FRD body) or a rotation
/// matrix (body = R · sensor, rows orthonormal, det +1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axes(pub Matrix3<f64>);

impl Axes {
    pub fn from_spec(axes: Option<&[String; 3]>, rotation: Option<&[[f64; 3]; 3]>) -> Result<Self, String> {
        match (axes, rotation) {
            (Some(_), Some(_)) => Err("axes and rotation both given: one of them".into()),
            (None, None) => Ok(Axes(Matrix3::identity())),
            (Some(a), None) => {
                let mut m = Matrix3::zeros();
                for (row, name) in a.iter().enumerate() {
                    let n = name.trim();
                    let (sign, axis) = match n.strip_prefix('-') {
                        Some(rest) => (-1.0, rest),
                        None => (1.0, n.strip_prefix('+').unwrap_or(n)),
                    };
                    let col = match axis {
                        "x" => 0,
                        "y" => 1,
                        "z" => 2,
                        _ => {
                            return Err(format!(
                                "{name:?}: x, y or z with an optional sign (e.g. [\"x\", \"-y\", \"-z\"])"
                            ));
                        }
                    };
                    m[(row, col)] = sign;
                }
                Self::checked(m)
            }
            (None, Some(r)) => Self::checked(Matrix3::from_fn(|i, j| r[i][j])),
        }
    }

    fn checked(m: Matrix3<f64>) -> Result<Self, String> {
        let orthonormal = (m * m.transpose() - Matrix3::identity()).abs().max() < 1e-6;
        if !m.iter().all(|x| x.is_finite()) || !orthonormal {
            let rows: Vec<String> = m.row_iter().map(|r| format!("[{}, {}, {}]", r[0], r[1], r[2])).collect();
            return Err(format!("[{}] is not a rotation (each sensor axis once; rows orthonormal)", rows.join(", ")));
        }
        if m.determinant() < 0.0 {
            return Err("a mirror (determinant −1): flip one more axis's sign".into());
        }
        Ok(Axes(m))
    }

    pub fn body(&self, v: [f64; 3]) -> [f64; 3] {
        (self.0 * Vector3::from(v)).into()
    }
}

/// Reception stamps on the run's clock: `speed` × CLOCK_MONOTONIC minus the latency, strictly
/// increasing (two samples completed by one read are a nanosecond apart). `speed` is 1 for
/// real devices; the device emulator can play faster, and the run's clock runs as fast.
#[derive(Debug, Clone, Copy)]
pub struct Stamper {
    latency_ns: i64,
    speed: f64,
    last: i64,
}

/// Event time (ns) of monotonic time `mono_ns` in a device run at `speed`.
pub fn event_ns(mono_ns: i64, speed: f64) -> i64 {
    if speed == 1.0 { mono_ns } else { (mono_ns as f64 * speed) as i64 }
}

impl Stamper {
    pub fn new(latency_ns: i64, speed: f64) -> Self {
        Self { latency_ns, speed, last: i64::MIN }
    }

    /// The stamp of a sample that arrived (or that the device stamped) at `mono_ns`.
    pub fn stamp(&mut self, mono_ns: i64) -> i64 {
        let t = (event_ns(mono_ns, self.speed) - self.latency_ns).max(self.last.saturating_add(1));
        self.last = t;
        t
    }
}

/// Silence this long from a device that was sending is taken for its loss (a receiver at
/// 1 Hz, a compass at 1–10 Hz, an IMU at 100 Hz all say something every second).
pub const SILENT_AFTER: Duration = Duration::from_secs(3);

/// Open the device `spec` names for `sensor`.
pub fn open(sensor: Sensor, spec: &SourceSpec, latency_ns: i64, speed: f64) -> Result<Box<dyn Device>, DeviceError> {
    let stamper = Stamper::new(latency_ns, speed);
    let bad = |message: String| DeviceError::Device { path: format!("sources.{}", sensor.name()), message };
    spec.check(sensor).map_err(bad)?;
    match spec {
        SourceSpec::Serial { path, protocol, baud, configure, rate_hz, axes, rotation, scale } => match protocol {
            Protocol::Ubx | Protocol::Nmea => {
                Ok(Box::new(gnss::Receiver::open(path, *baud, *protocol, configure.then_some(*rate_hz), stamper)?))
            }
            Protocol::Tcm2 => {
                let axes = Axes::from_spec(axes.as_ref(), rotation.as_ref()).map_err(bad)?;
                Ok(Box::new(tcm2::Compass::open(path, *baud, axes, *scale, stamper)?))
            }
        },
        SourceSpec::Iio { sysfs, dev, setup, axes, rotation } => {
            let axes = Axes::from_spec(axes.as_ref(), rotation.as_ref()).map_err(bad)?;
            Ok(Box::new(iio::Imu::open(sysfs, dev, *setup, axes, stamper)?))
        }
        SourceSpec::Bmp180 { bus, address, oversampling, rate_hz } => {
            bmp::open(bmp::Chip::Bmp180, bus, *address, *oversampling, *rate_hz, stamper)
        }
        SourceSpec::Bmp280 { bus, address, oversampling, rate_hz } => {
            bmp::open(bmp::Chip::Bmp280, bus, *address, *oversampling, *rate_hz, stamper)
        }
        SourceSpec::Dataset { .. } | SourceSpec::Sim { .. } => Err(bad("not a device".into())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_as_signed_permutations_and_rotations() {
        let flu = ["x".to_string(), "-y".to_string(), "-z".to_string()];
        let a = Axes::from_spec(Some(&flu), None).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(a.body([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0]);
        let swap = ["y".to_string(), "x".to_string(), "-z".to_string()];
        let a = Axes::from_spec(Some(&swap), None).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(a.body([1.0, 2.0, 3.0]), [2.0, 1.0, -3.0]);
        for bad in [["x", "x", "z"], ["x", "y", "-z"], ["x", "y", "w"]] {
            let bad = bad.map(String::from);
            assert!(Axes::from_spec(Some(&bad), None).is_err(), "{bad:?}");
        }
        let r = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
        assert!(Axes::from_spec(None, Some(&r)).is_ok());
        assert!(Axes::from_spec(None, Some(&[[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])).is_err());
        assert!(Axes::from_spec(Some(&flu), Some(&r)).is_err());
    }

    #[test]
    fn stamps_increase() {
        let mut s = Stamper::new(5, 1.0);
        assert_eq!(s.stamp(100), 95);
        assert_eq!(s.stamp(100), 96);
        assert_eq!(s.stamp(50), 97);
        assert_eq!(s.stamp(200), 195);
        let mut s = Stamper::new(5, 10.0);
        assert_eq!(s.stamp(100), 995);
    }
}
