//! `strapnav emulate DATASET --link DIR`: a dataset played as the devices' own byte streams,
//! so the real drivers run without hardware. `DIR/gps` (UBX NAV-PVT or NMEA) and `DIR/mag`
//! (TCM2 output words) are pseudo-terminals; `DIR/imu/` is an IIO device's sysfs folder with
//! `DIR/imu/iio:device0` its capture stream; `DIR/baro.i2c` is an I²C bus (a socket) with a
//! register-level BMP180 on it. Samples go out when they fall due on CLOCK_MONOTONIC, the
//! clock the drivers stamp with; `DIR/clock.toml` says how the dataset's time maps onto it.
//! Faults on request: garbage bytes and corrupted frames, a device unplugged for a while.

mod iio;
mod pty;
mod wire;

use anyhow::{Context, Result, bail};
use embedded_hal::i2c::{ErrorType, I2c, Operation};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use strapnav_bus::{mono_ns, termination_requested};
use strapnav_devices::{bmp180, bmp280};

/// The barometer chip the emulator's I²C bus carries.
enum Baro {
    Bmp180(bmp180::ChipModel),
    Bmp280(Box<bmp280::ChipModel>),
}

impl Baro {
    fn set(&mut self, unplugged: bool, temperature_c: f64, pressure_pa: f64) {
        match self {
            Baro::Bmp180(c) => {
                c.unplugged = unplugged;
                c.set_conditions(temperature_c, pressure_pa);
            }
            Baro::Bmp280(c) => {
                c.unplugged = unplugged;
                c.set_conditions(temperature_c, pressure_pa);
            }
        }
    }
}

impl ErrorType for Baro {
    type Error = bmp180::ModelError;
}

impl I2c for Baro {
    fn transaction(&mut self, address: u8, operations: &mut [Operation<'_>]) -> Result<(), Self::Error> {
        match self {
            Baro::Bmp180(c) => c.transaction(address, operations),
            Baro::Bmp280(c) => c.transaction(address, operations),
        }
    }
}
use strapnav_io::{BaroRow, Dataset, GpsRow, ImuRow, MagRow};

/// A device's absence: unplugged at dataset time `from_s` for `secs`.
#[derive(Debug, Clone, PartialEq)]
pub struct Unplug {
    pub device: String,
    pub from_s: f64,
    pub secs: f64,
}

impl std::str::FromStr for Unplug {
    type Err = String;
    /// `gps:600:10`
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || "DEVICE:FROM_S:SECONDS, e.g. gps:600:10 (devices: gps, mag, imu, baro; SECONDS > 0)".to_string();
        let mut it = s.split(':');
        let (Some(d), Some(a), Some(b), None) = (it.next(), it.next(), it.next(), it.next()) else { return Err(bad()) };
        let (Ok(from_s), Ok(secs)) = (a.parse::<f64>(), b.parse::<f64>()) else { return Err(bad()) };
        if !(["gps", "mag", "imu", "baro"].contains(&d) && from_s.is_finite() && secs.is_finite() && secs > 0.0) {
            return Err(bad());
        }
        Ok(Self { device: d.to_string(), from_s, secs })
    }
}

/// `FROM_S:SECONDS`.
pub fn window(s: &str) -> Result<(f64, f64), String> {
    let bad = || "FROM_S:SECONDS, e.g. 700:20 (SECONDS > 0)".to_string();
    let (a, b) = s.split_once(':').ok_or_else(bad)?;
    let (a, b) = (a.parse::<f64>().map_err(|_| bad())?, b.parse::<f64>().map_err(|_| bad())?);
    if a.is_finite() && b.is_finite() && b > 0.0 { Ok((a, b)) } else { Err(bad()) }
}

pub struct Options {
    pub dataset: PathBuf,
    pub link: PathBuf,
    pub speed: f64,
    /// `ubx` or `nmea`
    pub gps: String,
    /// `bmp180` or `bmp280`: the chip on the I²C bus
    pub baro: String,
    /// Probability per frame of garbage before it, and (half of it) of a corrupted frame.
    pub garbage: f64,
    /// Probability per frame (and IMU record) of its loss.
    pub drop: f64,
    pub unplug: Vec<Unplug>,
    /// Windows `[from_s, from_s + secs)` of dataset time in which the compass raises its
    /// distortion flag (E001).
    pub distort: Vec<(f64, f64)>,
    /// Wait this long (s of wall time) before the dataset's first sample.
    pub lead_s: f64,
}

/// What went out, for the closing line (and a test to compare with the drivers' counts).
#[derive(Debug, Default)]
struct Sent {
    frames: [u64; 4],
    dropped: u64,
    garbage_bytes: u64,
    corrupted: u64,
    unplugged: u64,
}

/// The next row of each stream, merged in time order.
enum Row {
    Imu(ImuRow),
    Gps(GpsRow),
    Baro(BaroRow),
    Mag(MagRow),
}

struct Streams {
    imu: Option<strapnav_io::CsvReader<ImuRow>>,
    gps: Option<strapnav_io::CsvReader<GpsRow>>,
    baro: Option<strapnav_io::CsvReader<BaroRow>>,
    mag: Option<strapnav_io::CsvReader<MagRow>>,
    heads: [Option<(f64, usize)>; 4],
    rows: Vec<Option<Row>>,
}

fn next_of<R: strapnav_io::Record>(r: &mut Option<strapnav_io::CsvReader<R>>) -> Option<R> {
    let reader = r.as_mut()?;
    reader.by_ref().flatten().next()
}

impl Streams {
    fn open(ds: &Dataset) -> Result<Self> {
        let mut s = Self {
            imu: ds.optional_reader()?,
            gps: ds.optional_reader()?,
            baro: ds.optional_reader()?,
            mag: ds.optional_reader()?,
            heads: [None; 4],
            rows: vec![None, None, None, None],
        };
        for k in 0..4 {
            s.refill(k);
        }
        Ok(s)
    }

    fn refill(&mut self, k: usize) {
        let row = match k {
            0 => next_of(&mut self.imu).map(Row::Imu),
            1 => next_of(&mut self.gps).map(Row::Gps),
            2 => next_of(&mut self.baro).map(Row::Baro),
            _ => next_of(&mut self.mag).map(Row::Mag),
        };
        self.heads[k] = row.as_ref().map(|r| {
            let t = match r {
                Row::Imu(x) => x.t,
                Row::Gps(x) => x.t,
                Row::Baro(x) => x.t,
                Row::Mag(x) => x.t,
            };
            (t, k)
        });
        self.rows[k] = row;
    }

    fn next(&mut self) -> Option<(f64, Row)> {
        let (t, k) = self.heads.iter().flatten().copied().min_by(|a, b| a.0.total_cmp(&b.0))?;
        let row = self.rows[k].take()?;
        self.refill(k);
        Some((t, row))
    }
}

fn unplugged(o: &Options, device: &str, t: f64) -> bool {
    o.unplug.iter().any(|u| u.device == device && t >= u.from_s && t < u.from_s + u.secs)
}

/// A small deterministic generator for the injected garbage (xorshift).
struct Noise(u64);
impl Noise {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn chance(&mut self, p: f64) -> bool {
        (self.next() % 1_000_000) as f64 / 1e6 < p
    }
}

/// A frame lost, garbage before a frame and a corrupted frame, as the options ask; false: the
/// frame is lost.
fn damage(o: &Options, noise: &mut Noise, frame: &mut Vec<u8>, sent: &mut Sent) -> bool {
    if o.drop > 0.0 && noise.chance(o.drop) {
        sent.dropped += 1;
        return false;
    }
    if noise.chance(o.garbage) {
        // bytes a line picks up: never a frame's start
        let n = 5 + (noise.next() % 30) as usize;
        let junk: Vec<u8> = (0..n)
            .map(|_| (noise.next() % 256) as u8)
            .map(|b| if matches!(b, 0xB5 | b'$' | b'!') { 0x00 } else { b })
            .collect();
        sent.garbage_bytes += n as u64;
        frame.splice(0..0, junk);
    }
    if noise.chance(o.garbage / 2.0) && frame.len() > 12 {
        let k = frame.len() - 6;
        frame[k] ^= 0x20;
        sent.corrupted += 1;
    }
    true
}

pub fn emulate(o: &Options) -> Result<()> {
    if !(o.speed.is_finite() && o.speed > 0.0) {
        bail!("--speed {}: a positive factor of real time", o.speed);
    }
    for (name, p) in [("--garbage", o.garbage), ("--drop", o.drop)] {
        if !(0.0..=1.0).contains(&p) {
            bail!("{name} {p}: a probability per frame, 0..=1");
        }
    }
    let ubx = match o.gps.as_str() {
        "ubx" => true,
        "nmea" => false,
        other => bail!("--gps {other:?}: ubx or nmea"),
    };
    let ds = Dataset::open(&o.dataset)?;
    std::fs::create_dir_all(&o.link).with_context(|| format!("cannot create {}", o.link.display()))?;
    let link = o.link.canonicalize()?;
    let mut streams = Streams::open(&ds)?;
    let Some(t0) = streams.heads.iter().flatten().map(|h| h.0).min_by(f64::total_cmp) else {
        bail!("{}: no samples to play", o.dataset.display());
    };
    let imu_rate = 100.0;
    let mut imu = if streams.imu.is_some() { Some(iio::Iio::create(&link.join("imu"), imu_rate)?) } else { None };
    let gps_link = link.join("gps");
    let mag_link = link.join("mag");
    let mut gps = if streams.gps.is_some() { Some(pty::Pty::open(&gps_link)?) } else { None };
    let mut mag = if streams.mag.is_some() { Some(pty::Pty::open(&mag_link)?) } else { None };
    // the barometer: a chip model on a socket bus, served by a thread
    let chip = Arc::new(Mutex::new(match o.baro.as_str() {
        "bmp180" => Baro::Bmp180(bmp180::ChipModel::new(bmp180::Calibration::DATASHEET)),
        "bmp280" => Baro::Bmp280(Box::new(bmp280::ChipModel::new(bmp280::Calibration::DATASHEET))),
        other => bail!("--baro {other:?}: bmp180 or bmp280"),
    }));
    let stop = Arc::new(AtomicBool::new(false));
    let i2c_path = link.join("baro.i2c");
    let server = if streams.baro.is_some() {
        let _ = std::fs::remove_file(&i2c_path);
        let listener = std::os::unix::net::UnixListener::bind(&i2c_path)
            .with_context(|| format!("cannot listen on {}", i2c_path.display()))?;
        let (chip, stop) = (chip.clone(), stop.clone());
        Some(std::thread::spawn(move || {
            strapnav_node::device::i2c_link::serve(&listener, &chip, &|| stop.load(Ordering::Relaxed));
        }))
    } else {
        None
    };
    let mono0 = mono_ns() + (o.lead_s * 1e9) as i64;
    let due = |t: f64| mono0 + ((t - t0) / o.speed * 1e9) as i64;
    // a device run's clock is speed × CLOCK_MONOTONIC: the dataset's time is that less the offset
    let offset_s = mono0 as f64 / 1e9 * o.speed - t0;
    std::fs::write(
        link.join("clock.toml"),
        format!(
            "# dataset time t = dataset_t0_s + (CLOCK_MONOTONIC s - mono_t0_s) * speed\n\
             dataset_t0_s = {t0}\nmono_t0_s = {}\nspeed = {}\n\
             # a device run at the same --speed: dataset time = solution time - time_offset_s\n\
             # (strapnav eval DATASET SOLUTION --time-offset {offset_s})\ntime_offset_s = {offset_s}\n",
            mono0 as f64 / 1e9,
            o.speed
        ),
    )?;
    eprintln!(
        "strapnav emulate: {} as devices in {} (gps {}: {} → {}; mag: {}; imu: {}; baro: emulator:{}); the first sample in {:.1} s",
        o.dataset.display(),
        link.display(),
        o.gps,
        gps_link.display(),
        gps.as_ref().map_or("-".into(), |p| p.slave_path.display().to_string()),
        mag_link.display(),
        link.join("imu").display(),
        i2c_path.display(),
        o.lead_s
    );
    let mut sent = Sent::default();
    let mut noise = Noise(0x9E37_79B9_7F4A_7C15);
    let mut was_out = [false; 4];
    let mut interrupted = false;
    // a receiver reports every epoch, a fix or not: the dataset's GPS gaps (outages) become
    // no-fix epochs at the receiver's period
    let mut gps_last: Option<f64> = None;
    let mut gps_period = 1.0f64;
    let mut pending: Vec<(f64, Row)> = Vec::new();
    loop {
        let (t, row) = match pending.pop() {
            Some(x) => x,
            None => match streams.next() {
                Some(x) => x,
                None => break,
            },
        };
        if let (Some(last), Row::Imu(_) | Row::Baro(_) | Row::Mag(_)) = (gps_last, &row) {
            let next_gps = streams.heads[1].map(|h| h.0);
            if t >= last + 1.5 * gps_period && next_gps.is_none_or(|g| g > t) {
                let no_fix = last + gps_period;
                pending.push((t, row));
                pending.push((no_fix, Row::Gps(GpsRow { t: no_fix, fix: None })));
                continue;
            }
        }
        if let Row::Gps(r) = &row {
            // the receiver's period: the shortest interval between its epochs so far
            if let Some(last) = gps_last {
                gps_period = gps_period.min((r.t - last).clamp(0.05, 10.0));
            }
            gps_last = Some(r.t);
        }
        if termination_requested() {
            interrupted = true;
            break;
        }
        let wait = due(t) - mono_ns();
        if wait > 0 {
            // pacing the playback (a tool's timer, not a synchronisation)
            std::thread::sleep(std::time::Duration::from_nanos(wait as u64));
        }
        let stamp = due(t);
        match row {
            Row::Imu(r) => {
                // unplugged: the device's folder and capture stream are gone, as a USB IMU's are
                let out = unplugged(o, "imu", t);
                if out != was_out[0] {
                    was_out[0] = out;
                    imu = if out { None } else { Some(iio::Iio::create(&link.join("imu"), imu_rate)?) };
                }
                if let Some(d) = imu.as_mut() {
                    if o.drop > 0.0 && noise.chance(o.drop) {
                        sent.dropped += 1;
                    } else {
                        d.send(r.gyro_rad_s, r.accel_m_s2, stamp);
                        sent.frames[0] += 1;
                    }
                }
            }
            Row::Gps(r) => {
                let out = unplugged(o, "gps", t);
                if out != was_out[1] {
                    was_out[1] = out;
                    if out {
                        eprintln!("strapnav emulate: GPS unplugged at t = {t:.1} s");
                        gps = None;
                        sent.unplugged += 1;
                    } else {
                        eprintln!("strapnav emulate: GPS plugged in again at t = {t:.1} s");
                        gps = Some(pty::Pty::open(&gps_link)?);
                    }
                }
                if let Some(p) = gps.as_mut() {
                    // the driver's configuration: accepted (ACK-ACK), as a receiver would
                    let asked = p.received();
                    if ubx && !asked.is_empty() {
                        p.send(&wire::acks(&asked));
                    }
                    for mut frame in if ubx { wire::nav_pvt(&r) } else { wire::nmea_epoch(&r) } {
                        if damage(o, &mut noise, &mut frame, &mut sent) {
                            p.send(&frame);
                            sent.frames[1] += 1;
                        }
                    }
                }
            }
            Row::Baro(r) => {
                if let Ok(mut c) = chip.lock() {
                    c.set(unplugged(o, "baro", t), r.temperature_c.unwrap_or(15.0), r.pressure_pa);
                    sent.frames[2] += 1;
                }
            }
            Row::Mag(r) => {
                let out = unplugged(o, "mag", t);
                if out != was_out[3] {
                    was_out[3] = out;
                    mag = if out { None } else { Some(pty::Pty::open(&mag_link)?) };
                }
                if let Some(p) = mag.as_mut() {
                    let distorted = o.distort.iter().any(|(a, d)| t >= *a && t < a + d);
                    let mut frame = wire::tcm2(&r, distorted);
                    if damage(o, &mut noise, &mut frame, &mut sent) {
                        p.send(&frame);
                        sent.frames[3] += 1;
                    }
                }
            }
        }
    }
    stop.store(true, Ordering::Relaxed);
    // wake the server's accept so it sees the stop
    let _ = std::os::unix::net::UnixStream::connect(&i2c_path);
    if let Some(s) = server {
        let _ = s.join();
    }
    let _ = std::fs::remove_file(&i2c_path);
    let overflow = imu.as_ref().map_or(0, |d| d.overflowed)
        + gps.as_ref().map_or(0, |p| p.overflowed)
        + mag.as_ref().map_or(0, |p| p.overflowed);
    drop((imu, gps, mag));
    eprintln!(
        "strapnav emulate: {}; sent imu {} gps {} baro {} mag {} frames; {} dropped, {} garbage bytes, {} corrupted frames, {} unplugs; {} bytes/records the drivers did not take in time",
        if interrupted { "interrupted" } else { "the dataset's end" },
        sent.frames[0],
        sent.frames[1],
        sent.frames[2],
        sent.frames[3],
        sent.dropped,
        sent.garbage_bytes,
        sent.corrupted,
        sent.unplugged,
        overflow
    );
    Ok(())
}
