//! An IIO IMU's kernel interface, in a folder: `DIR/imu/` shaped like
//! `/sys/bus/iio/devices/iio:deviceN` (scan_elements, scales, the timestamp clock, the sampling
//! frequency, buffer/enable), and `DIR/imu/iio:device0`, a FIFO standing in for the character
//! device, carrying the same records a kernel driver's buffer would. 32-bit channels (as the
//! ADIS16475's): the paper's small noise survives the quantisation.

use anyhow::{Context, Result, bail};
use std::fs::File;
use std::io::Write;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use strapnav_devices::iio::{Channel, Layout, ScanType};

/// rad/s and m/s² per count of the emulated channels.
pub const GYRO_SCALE: f64 = 1e-8;
pub const ACCEL_SCALE: f64 = 1e-7;
const CHANNELS: [(&str, u32); 7] = [
    ("anglvel_x", 0),
    ("anglvel_y", 1),
    ("anglvel_z", 2),
    ("accel_x", 3),
    ("accel_y", 4),
    ("accel_z", 5),
    ("timestamp", 6),
];

pub struct Iio {
    pub dir: PathBuf,
    fifo: File,
    layout: Layout,
    /// records the reader had no room for (the kernel buffer overflowing)
    pub overflowed: u64,
}

fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, format!("{text}\n")).with_context(|| format!("cannot write {}", path.display()))
}

impl Iio {
    pub fn create(dir: &Path, rate_hz: f64) -> Result<Self> {
        let _ = std::fs::remove_dir_all(dir);
        std::fs::create_dir_all(dir.join("scan_elements"))?;
        std::fs::create_dir_all(dir.join("buffer"))?;
        let mut channels = Vec::new();
        for (name, index) in CHANNELS {
            let ty = if name == "timestamp" { "le:s64/64>>0" } else { "le:s32/32>>0" };
            write(&dir.join(format!("scan_elements/in_{name}_en")), "1")?;
            write(&dir.join(format!("scan_elements/in_{name}_index")), &index.to_string())?;
            write(&dir.join(format!("scan_elements/in_{name}_type")), ty)?;
            let scale = if name.starts_with("anglvel") { GYRO_SCALE } else { ACCEL_SCALE };
            let scan = ScanType::parse(ty).map_err(anyhow::Error::msg)?;
            channels.push(Channel { name: name.into(), index, scan, scale, offset: 0.0 });
        }
        write(&dir.join("in_anglvel_scale"), &format!("{GYRO_SCALE:e}"))?;
        write(&dir.join("in_accel_scale"), &format!("{ACCEL_SCALE:e}"))?;
        write(&dir.join("current_timestamp_clock"), "monotonic")?;
        write(&dir.join("sampling_frequency"), &format!("{rate_hz}"))?;
        write(&dir.join("name"), "strapnav-emulated-imu")?;
        write(&dir.join("buffer/enable"), "1")?;
        write(&dir.join("buffer/length"), "512")?;
        let dev = dir.join("iio:device0");
        let c = std::ffi::CString::new(dev.as_os_str().as_encoded_bytes())?;
        // SAFETY: mkfifo on a NUL-terminated path we own
        if unsafe { libc::mkfifo(c.as_ptr(), 0o600) } != 0 {
            bail!("cannot make the FIFO {}: {}", dev.display(), std::io::Error::last_os_error());
        }
        // read-write: opening never waits for the driver, and the FIFO stays up while it
        // re-opens; non-blocking: a reader that does not keep up loses records, as from a
        // kernel buffer
        let fifo = std::fs::OpenOptions::new().read(true).write(true).custom_flags(libc::O_NONBLOCK).open(&dev)?;
        let layout = Layout::new(channels).map_err(anyhow::Error::msg)?;
        Ok(Self { dir: dir.to_path_buf(), fifo, layout, overflowed: 0 })
    }

    /// One sample, stamped `mono_ns` on CLOCK_MONOTONIC.
    pub fn send(&mut self, gyro_rad_s: [f64; 3], accel_m_s2: [f64; 3], mono_ns: i64) {
        let mut raws: Vec<i64> = gyro_rad_s.iter().map(|g| (g / GYRO_SCALE).round() as i64).collect();
        raws.extend(accel_m_s2.iter().map(|a| (a / ACCEL_SCALE).round() as i64));
        raws.push(mono_ns);
        let rec = self.layout.encode(&raws);
        if self.fifo.write(&rec).map_or(true, |n| n < rec.len()) {
            self.overflowed += 1;
        }
    }
}

impl Drop for Iio {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}
