//! The run file: what `strapnav run` tells every process of a run (bus isolation, timing,
//! sources, the navigation configuration, who subscribes to what, where output goes).

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
/// The run file's `[bus]`: the bus's own configuration, as every process opens it.
pub use strapnav_bus::BusConfig;
use strapnav_earth::magnetic::CivilDate;
use strapnav_nav::NavConfig;

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{path}: cannot read: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("{path}: cannot write: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    #[error("{path}: {message}")]
    Parse { path: PathBuf, message: String },
}

/// A sensor stream of the run. Read from its name as a string, so a configuration error
/// inside `[sources.imu]` can name the table it is in.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    Hash,
    Serialize,
    Deserialize,
    strum::IntoStaticStr,
    strum::EnumString,
    strum::VariantArray,
)]
#[serde(rename_all = "lowercase", try_from = "String")]
#[strum(serialize_all = "lowercase")]
pub enum Sensor {
    Imu,
    Gps,
    Baro,
    Mag,
}

impl Sensor {
    /// Every sensor, in stream-priority order.
    pub const ALL: &'static [Sensor] = <Sensor as strum::VariantArray>::VARIANTS;
    pub fn name(self) -> &'static str {
        self.into()
    }
    pub fn topic(self) -> &'static str {
        match self {
            Sensor::Imu => strapnav_msgs::topics::IMU,
            Sensor::Gps => strapnav_msgs::topics::GPS,
            Sensor::Baro => strapnav_msgs::topics::BARO,
            Sensor::Mag => strapnav_msgs::topics::MAG,
        }
    }
}

impl TryFrom<String> for Sensor {
    type Error = String;
    fn try_from(s: String) -> Result<Self, String> {
        s.parse().map_err(|_| {
            let names: Vec<&str> = Sensor::ALL.iter().map(|x| x.name()).collect();
            format!("{s:?} is not one of {}", names.join(", "))
        })
    }
}

/// Where a driver's samples come from: a file, the simulator, or a device
/// ([`crate::device`]). A run's sources are either all devices (event time is the host's
/// CLOCK_MONOTONIC) or none (event time is the data's).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum SourceSpec {
    /// The sensor's file of a dataset directory.
    Dataset { dir: PathBuf },
    /// The simulator: the shared scenario (`paper` or a file) and seed, so several drivers
    /// simulate one vehicle.
    Sim { scenario: String, seed: u64 },
    /// A device on a serial line: a GNSS receiver speaking `ubx` or `nmea`, a PNI compass
    /// speaking `tcm2`.
    Serial {
        /// the port (`/dev/ttyACM0`, `/dev/serial/by-id/…`, a pseudo-terminal)
        path: PathBuf,
        protocol: Protocol,
        #[serde(default = "default_baud")]
        baud: u32,
        /// UBX: set the measurement rate and turn NAV-PVT on at start-up (and after a
        /// replug); off leaves the receiver as it is configured
        #[serde(default)]
        configure: bool,
        /// UBX `configure`: solutions per second
        #[serde(default = "default_gnss_rate")]
        rate_hz: f64,
        /// magnetometer: body FRD axes from the sensor's ([`crate::device::Axes`])
        #[serde(default)]
        axes: Option<[String; 3]>,
        #[serde(default)]
        rotation: Option<[[f64; 3]; 3]>,
        /// magnetometer: µT per unit of the device's output (1: it is set to µT)
        #[serde(default = "one")]
        scale: f64,
    },
    /// A Linux IIO IMU, buffered capture.
    Iio {
        /// the device's sysfs folder (`/sys/bus/iio/devices/iio:device0`)
        sysfs: PathBuf,
        /// its character device (`/dev/iio:device0`)
        dev: PathBuf,
        /// enable the channels and the buffer through sysfs at start-up (needs write access;
        /// off: set up beforehand, e.g. by a udev rule)
        #[serde(default)]
        setup: bool,
        #[serde(default)]
        axes: Option<[String; 3]>,
        #[serde(default)]
        rotation: Option<[[f64; 3]; 3]>,
    },
    /// A Bosch BMP280 on I²C (the BMP180's successor), read in forced mode.
    Bmp280 {
        /// `/dev/i2c-N`, or `emulator:PATH`
        bus: String,
        #[serde(default = "default_bmp280_address")]
        address: u8,
        /// pressure oversampling ×1, 2, 4, 8 or 16
        #[serde(default = "default_bmp280_oversampling")]
        oversampling: u8,
        #[serde(default = "default_baro_rate")]
        rate_hz: f64,
    },
    /// A Bosch BMP180 on I²C.
    Bmp180 {
        /// `/dev/i2c-N`, or `emulator:PATH` (the device emulator's chip model on a socket)
        bus: String,
        #[serde(default = "default_bmp_address")]
        address: u8,
        /// 0..=3 (3: ultra high resolution, 25.5 ms a reading)
        #[serde(default = "default_oversampling")]
        oversampling: u8,
        /// readings per second
        #[serde(default = "default_baro_rate")]
        rate_hz: f64,
    },
}

/// A serial device's protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, strum::IntoStaticStr)]
#[serde(rename_all = "lowercase")]
#[strum(serialize_all = "lowercase")]
pub enum Protocol {
    Ubx,
    Nmea,
    Tcm2,
}

fn default_baud() -> u32 {
    115_200
}
fn default_gnss_rate() -> f64 {
    5.0
}
fn one() -> f64 {
    1.0
}
fn default_bmp_address() -> u8 {
    0x77
}
fn default_oversampling() -> u8 {
    3
}
fn default_bmp280_address() -> u8 {
    0x76
}
fn default_bmp280_oversampling() -> u8 {
    16
}
fn default_baro_rate() -> f64 {
    10.0
}

impl SourceSpec {
    /// A device (its samples are stamped on the host's monotonic clock as they arrive).
    pub fn is_device(&self) -> bool {
        !matches!(self, SourceSpec::Dataset { .. } | SourceSpec::Sim { .. })
    }

    /// A one-line error naming the key for a value that cannot work for `sensor`.
    pub fn check(&self, sensor: Sensor) -> Result<(), String> {
        let key = |k: &str| format!("sources.{}.{k}", sensor.name());
        let axes_ok = |axes: &Option<[String; 3]>, rotation: &Option<[[f64; 3]; 3]>| {
            crate::device::Axes::from_spec(axes.as_ref(), rotation.as_ref())
                .map(|_| ())
                .map_err(|e| format!("{}: {e}", key(if axes.is_none() { "rotation" } else { "axes" })))
        };
        match self {
            SourceSpec::Dataset { .. } | SourceSpec::Sim { .. } => Ok(()),
            SourceSpec::Serial { protocol, baud, rate_hz, axes, rotation, scale, .. } => {
                let fits = match protocol {
                    Protocol::Ubx | Protocol::Nmea => sensor == Sensor::Gps,
                    Protocol::Tcm2 => sensor == Sensor::Mag,
                };
                if !fits {
                    let p: &str = protocol.into();
                    return Err(format!(
                        "{} = {p:?}: not a protocol of the {} (gps: ubx, nmea; mag: tcm2)",
                        key("protocol"),
                        sensor.name()
                    ));
                }
                if *baud == 0 {
                    return Err(format!("{} = 0: a baud rate (e.g. 9600, 115200)", key("baud")));
                }
                if !(rate_hz.is_finite() && (0.1..=50.0).contains(rate_hz)) {
                    return Err(format!("{} = {rate_hz}: solutions per second, 0.1..=50", key("rate_hz")));
                }
                if !(scale.is_finite() && *scale > 0.0) {
                    return Err(format!("{} = {scale}: µT per unit of the output, > 0", key("scale")));
                }
                axes_ok(axes, rotation)
            }
            SourceSpec::Iio { axes, rotation, .. } => {
                if sensor != Sensor::Imu {
                    return Err(format!("sources.{}.kind = \"iio\": IIO capture is the IMU's source", sensor.name()));
                }
                axes_ok(axes, rotation)
            }
            SourceSpec::Bmp280 { bus, address, oversampling, rate_hz } => {
                if sensor != Sensor::Baro {
                    return Err(format!("sources.{}.kind = \"bmp280\": the BMP280 is a barometer", sensor.name()));
                }
                if bus.is_empty() {
                    return Err(format!("{}: /dev/i2c-N or emulator:PATH", key("bus")));
                }
                if *address > 0x7F {
                    return Err(format!(
                        "{} = {address:#x}: a 7-bit I²C address (0x76, or 0x77 with SDO high)",
                        key("address")
                    ));
                }
                if ![1, 2, 4, 8, 16].contains(oversampling) {
                    return Err(format!("{} = {oversampling}: ×1, 2, 4, 8 or 16", key("oversampling")));
                }
                // a reading at ×16 takes 41 ms
                if !(rate_hz.is_finite() && (0.1..=20.0).contains(rate_hz)) {
                    return Err(format!("{} = {rate_hz}: readings per second, 0.1..=20", key("rate_hz")));
                }
                Ok(())
            }
            SourceSpec::Bmp180 { bus, address, oversampling, rate_hz } => {
                if sensor != Sensor::Baro {
                    return Err(format!("sources.{}.kind = \"bmp180\": the BMP180 is a barometer", sensor.name()));
                }
                if bus.is_empty() {
                    return Err(format!("{}: /dev/i2c-N or emulator:PATH", key("bus")));
                }
                if *address > 0x7F {
                    return Err(format!(
                        "{} = {address:#x}: a 7-bit I²C address (the BMP180's is 0x77)",
                        key("address")
                    ));
                }
                if *oversampling > 3 {
                    return Err(format!("{} = {oversampling}: 0..=3", key("oversampling")));
                }
                // a reading at oversampling 3 takes 30 ms
                if !(rate_hz.is_finite() && (0.1..=30.0).contains(rate_hz)) {
                    return Err(format!("{} = {rate_hz}: readings per second, 0.1..=30", key("rate_hz")));
                }
                Ok(())
            }
        }
    }
}

/// Faults a driver injects into its stream (testing a deployment on real or simulated data).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Faults {
    /// Event-time windows `[from_s, to_s)` (s, the stream's clock) in which the driver sends
    /// nothing but heartbeats: a GPS outage, a dead sensor.
    #[serde(default)]
    pub blackout_s: Vec<[f64; 2]>,
}

impl Faults {
    /// True when a sample at `t_ns` falls in a blackout window.
    pub fn withholds(&self, t_ns: i64) -> bool {
        let t = t_ns as f64 / 1e9;
        self.blackout_s.iter().any(|[a, b]| t >= *a && t < *b)
    }

    pub fn check(&self, sensor: &str) -> Result<(), String> {
        for [a, b] in &self.blackout_s {
            if !(a.is_finite() && b.is_finite() && a < b) {
                return Err(format!("faults.{sensor}.blackout_s: [{a}, {b}] is not a window (from < to, finite)"));
            }
        }
        Ok(())
    }
}

/// Live: how long an input waits for the other streams to reach its time, by default (ms of
/// wall time): long enough to ride out a loaded machine's scheduling jitter; it costs latency
/// only while a stream is silent.
pub const WATERMARK_BUDGET_MS: f64 = 200.0;

/// Live: how often a driver with nothing to send says how far it is, by default (s of event
/// time): ten times a second keeps every consumer's watermark within 0.1 s of the present.
pub const HEARTBEAT_S: f64 = 0.1;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Timing {
    /// Replay as fast as the pipeline can go (lossless, back-pressure, deterministic).
    pub fast: bool,
    /// Otherwise pace at `speed` × real time.
    pub speed: f64,
    /// Live: how long a measurement waits for the strapdown's state of its time before it is
    /// taken anyway (ms, wall clock).
    pub watermark_budget_ms: f64,
    /// Live: a driver with nothing to send reports progress this often (s of event time).
    pub heartbeat_s: f64,
    /// Live: the run's clock. Event time `origin_ns` is due at `epoch_mono_ns` on the host's
    /// monotonic clock, and every later time at `speed` × real time from there, for every
    /// driver alike (a restarted one rejoins the others' timeline instead of lagging). The
    /// launcher publishes both on `sys/start` once every driver is connected (so no process's
    /// start-up eats into the data); the run file holds the origin, and 0 for the epoch.
    #[serde(default)]
    pub epoch_mono_ns: i64,
    #[serde(default)]
    pub origin_ns: i64,
    /// Write latency traces (`OUT/<process>.trace.csv`, see `trace`).
    #[serde(default)]
    pub trace: bool,
}

impl Timing {
    /// The live latency budget in ns (a negative or non-finite value: none).
    pub fn watermark_budget_ns(&self) -> u64 {
        let ns = self.watermark_budget_ms * 1e6;
        if ns.is_finite() && ns > 0.0 { ns as u64 } else { 0 }
    }
}

impl Timing {
    /// Monotonic time at which event time `t_ns` is due (live).
    pub fn due_mono_ns(&self, t_ns: i64) -> i64 {
        self.epoch_mono_ns + ((t_ns - self.origin_ns) as f64 / self.speed.max(1e-6)) as i64
    }

    /// Event time on the run's clock at monotonic time `mono_ns` (live).
    pub fn event_ns(&self, mono_ns: i64) -> i64 {
        self.origin_ns + ((mono_ns - self.epoch_mono_ns) as f64 * self.speed.max(1e-6)) as i64
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutSection {
    pub dir: PathBuf,
    /// The recorder's message log.
    pub log: PathBuf,
}

/// The whole run file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// Process id of the launcher running it (watchers such as `strapnav echo` tell a run
    /// still going from one that ended); 0: unknown.
    #[serde(default)]
    pub launcher_pid: u32,
    pub bus: BusConfig,
    pub timing: Timing,
    /// The day of the data (magnetic model).
    pub date: CivilDate,
    /// Sources of the sensor streams present in this run.
    pub sources: BTreeMap<Sensor, SourceSpec>,
    /// Faults injected per stream (none by default).
    #[serde(default)]
    pub faults: BTreeMap<Sensor, Faults>,
    /// Expected subscribers per topic name (the publishers' start-up handshake).
    pub subscribers: BTreeMap<String, usize>,
    pub out: OutSection,
    pub nav: NavConfig,
}

impl RunSpec {
    pub fn load(path: &Path) -> Result<Self, RunError> {
        let text = std::fs::read_to_string(path).map_err(|source| RunError::Read { path: path.into(), source })?;
        toml::from_str(&text).map_err(|e| RunError::Parse { path: path.into(), message: e.to_string() })
    }

    pub fn save(&self, path: &Path) -> Result<(), RunError> {
        let text = toml::to_string(self).map_err(|e| RunError::Parse { path: path.into(), message: e.to_string() })?;
        std::fs::write(path, text).map_err(|source| RunError::Write { path: path.into(), source })
    }

    pub fn bus_config(&self) -> BusConfig {
        self.bus.clone()
    }

    /// Sensor streams present, in priority order.
    pub fn sensors(&self) -> Vec<Sensor> {
        self.sources.keys().copied().collect()
    }

    /// Expected subscribers of `topic` (0 when none is configured).
    pub fn expected(&self, topic: &str) -> usize {
        self.subscribers.get(topic).copied().unwrap_or(0)
    }
}
