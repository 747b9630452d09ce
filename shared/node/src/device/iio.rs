//! A Linux IIO IMU, buffered capture: the scan's layout from sysfs (`scan_elements/`), the
//! records from the character device. Rates in rad/s and specific force in m/s² (the IIO
//! units), turned into the body's axes.

use super::{Axes, Device, DeviceError, SILENT_AFTER, Stamper};
use crate::source::Sample;
use std::fs::File;
use std::io::Read;
use std::os::fd::AsRawFd;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use strapnav_bus::mono_ns;
use strapnav_devices::iio::{Channel, Layout, ScanType};

/// The channels read, in the order the sample takes them.
const AXES: [&str; 6] = ["anglvel_x", "anglvel_y", "anglvel_z", "accel_x", "accel_y", "accel_z"];

pub struct Imu {
    dev: PathBuf,
    file: File,
    layout: Layout,
    /// positions of [`AXES`] in the layout
    at: [usize; 6],
    /// the timestamp channel's clock is CLOCK_REALTIME (the kernel's default) rather than
    /// CLOCK_MONOTONIC
    realtime_stamps: Option<bool>,
    period_ns: i64,
    axes: Axes,
    stamper: Stamper,
    buf: Vec<u8>,
    heard: Instant,
}

fn read_text(path: &Path) -> Result<String, DeviceError> {
    std::fs::read_to_string(path).map(|s| s.trim().to_string()).map_err(DeviceError::io(path, "read"))
}

fn write_text(path: &Path, text: &str) -> Result<(), DeviceError> {
    std::fs::write(path, text).map_err(DeviceError::io(path, "write (setup needs write access to sysfs)"))
}

fn number(path: &Path) -> Result<f64, DeviceError> {
    let t = read_text(path)?;
    t.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| DeviceError::Device {
        path: path.display().to_string(),
        message: format!("{t:?} is not a number"),
    })
}

/// `in_<name>_<what>`, or the type's shared `in_<type>_<what>` (`in_anglvel_scale`).
fn attribute(sysfs: &Path, name: &str, what: &str) -> Option<PathBuf> {
    let own = sysfs.join(format!("in_{name}_{what}"));
    if own.is_file() {
        return Some(own);
    }
    let ty = name.rsplit_once('_').map_or(name, |(t, _)| t);
    Some(sysfs.join(format!("in_{ty}_{what}"))).filter(|p| p.is_file())
}

fn channels(sysfs: &Path) -> Result<Vec<Channel>, DeviceError> {
    let scan = sysfs.join("scan_elements");
    let entries = std::fs::read_dir(&scan).map_err(DeviceError::io(&scan, "list"))?;
    let mut out = Vec::new();
    for e in entries.flatten() {
        let file = e.file_name().to_string_lossy().to_string();
        let Some(name) = file.strip_prefix("in_").and_then(|f| f.strip_suffix("_en")) else { continue };
        if read_text(&e.path())? != "1" {
            continue;
        }
        let index = number(&scan.join(format!("in_{name}_index")))? as u32;
        let ty_path = scan.join(format!("in_{name}_type"));
        let scan_type = ScanType::parse(&read_text(&ty_path)?)
            .map_err(|err| DeviceError::Device { path: ty_path.display().to_string(), message: err.to_string() })?;
        let scale = match attribute(sysfs, name, "scale") {
            Some(p) => number(&p)?,
            None => 1.0,
        };
        let offset = match attribute(sysfs, name, "offset") {
            Some(p) => number(&p)?,
            None => 0.0,
        };
        out.push(Channel { name: name.to_string(), index, scan: scan_type, scale, offset });
    }
    Ok(out)
}

/// Enable the six axes and the timestamp, and the buffer.
fn setup(sysfs: &Path) -> Result<(), DeviceError> {
    write_text(&sysfs.join("buffer/enable"), "0")?;
    for name in AXES.iter().chain(&["timestamp"]) {
        let en = sysfs.join(format!("scan_elements/in_{name}_en"));
        if en.is_file() {
            write_text(&en, "1")?;
        }
    }
    write_text(&sysfs.join("buffer/enable"), "1")
}

impl Imu {
    pub fn open(sysfs: &Path, dev: &Path, do_setup: bool, axes: Axes, stamper: Stamper) -> Result<Self, DeviceError> {
        if do_setup {
            setup(sysfs)?;
        }
        let layout = Layout::new(channels(sysfs)?)
            .map_err(|e| DeviceError::Device { path: sysfs.display().to_string(), message: e.to_string() })?;
        let mut at = [0usize; 6];
        for (k, name) in AXES.iter().enumerate() {
            at[k] = layout.find(name).ok_or_else(|| DeviceError::Device {
                path: sysfs.display().to_string(),
                message: format!("channel {name} is not enabled in scan_elements (setup = true enables it)"),
            })?;
        }
        let realtime_stamps = layout
            .find("timestamp")
            .map(|_| read_text(&sysfs.join("current_timestamp_clock")).map_or(true, |c| c != "monotonic"));
        let rate = number(&sysfs.join("sampling_frequency")).unwrap_or(100.0).max(1.0);
        let file = std::fs::OpenOptions::new()
            .read(true)
            .custom_flags(libc::O_NONBLOCK)
            .open(dev)
            .map_err(DeviceError::io(dev, "open"))?;
        Ok(Self {
            dev: dev.to_path_buf(),
            file,
            layout,
            at,
            realtime_stamps,
            period_ns: (1e9 / rate) as i64,
            axes,
            stamper,
            buf: Vec::new(),
            heard: Instant::now(),
        })
    }

    /// Wait for the device to be readable (the kernel's buffer reached its watermark).
    fn wait(&self, timeout: Duration) -> Result<bool, DeviceError> {
        let mut pfd = libc::pollfd { fd: self.file.as_raw_fd(), events: libc::POLLIN, revents: 0 };
        let ms = timeout.as_millis().min(i32::MAX as u128) as i32;
        // SAFETY: poll(2) on one pollfd we own, for at most `ms`
        let rc = unsafe { libc::poll(&mut pfd, 1, ms) };
        if rc < 0 {
            let e = std::io::Error::last_os_error();
            return if e.kind() == std::io::ErrorKind::Interrupted {
                Ok(false)
            } else {
                Err(DeviceError::io(&self.dev, "poll")(e))
            };
        }
        if pfd.revents & (libc::POLLERR | libc::POLLNVAL) != 0
            || (pfd.revents & libc::POLLHUP != 0 && pfd.revents & libc::POLLIN == 0)
        {
            return Err(DeviceError::Device { path: self.dev.display().to_string(), message: "gone (hang-up)".into() });
        }
        Ok(rc > 0)
    }
}

impl Device for Imu {
    fn read(&mut self, timeout: Duration, out: &mut Vec<Sample>) -> Result<(), DeviceError> {
        if !self.wait(timeout)? {
            if self.heard.elapsed() > SILENT_AFTER {
                return Err(DeviceError::Silent {
                    path: self.dev.display().to_string(),
                    secs: self.heard.elapsed().as_secs_f64(),
                });
            }
            return Ok(());
        }
        let mut chunk = [0u8; 4096];
        let n = match self.file.read(&mut chunk) {
            Ok(0) => {
                return Err(DeviceError::Device { path: self.dev.display().to_string(), message: "closed".into() });
            }
            Ok(n) => n,
            Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::Interrupted) => {
                return Ok(());
            }
            Err(e) => return Err(DeviceError::io(&self.dev, "read")(e)),
        };
        let now = mono_ns();
        self.heard = Instant::now();
        self.buf.extend_from_slice(&chunk[..n]);
        let size = self.layout.record_bytes;
        let records = self.buf.len() / size;
        // CLOCK_REALTIME stamps onto CLOCK_MONOTONIC
        let realtime_to_mono = match self.realtime_stamps {
            Some(true) => {
                let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
                // SAFETY: clock_gettime writes the timespec we own
                unsafe { libc::clock_gettime(libc::CLOCK_REALTIME, &mut ts) };
                ts.tv_sec * 1_000_000_000 + ts.tv_nsec - now
            }
            _ => 0,
        };
        for k in 0..records {
            let rec = &self.buf[k * size..(k + 1) * size];
            let Ok(v) = self.layout.decode(rec) else { continue };
            let t = match self.layout.timestamp_ns(rec) {
                Some(ts) => ts - realtime_to_mono,
                // no hardware stamp: the records of one read are a sample period apart
                None => now - (records - 1 - k) as i64 * self.period_ns,
            };
            let gyro = self.axes.body([v[self.at[0]], v[self.at[1]], v[self.at[2]]]);
            let accel = self.axes.body([v[self.at[3]], v[self.at[4]], v[self.at[5]]]);
            out.push(Sample::Imu(strapnav_msgs::ImuSample {
                t_ns: self.stamper.stamp(t),
                gyro_rad_s: gyro,
                accel_m_s2: accel,
                ..Default::default()
            }));
        }
        self.buf.drain(..records * size);
        Ok(())
    }

    fn describe(&self) -> String {
        format!(
            "IIO IMU {} ({} channels, {}-byte records)",
            self.dev.display(),
            self.layout.channels.len(),
            self.layout.record_bytes
        )
    }
}
