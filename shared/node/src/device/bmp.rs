//! A Bosch barometer on I²C (`/dev/i2c-N`, or the emulator's chip model on a socket), read at
//! a fixed rate: the BMP180 (the paper's) or its successor the BMP280.

use super::i2c_link::SocketI2c;
use super::{Device, DeviceError, Stamper};
use crate::source::Sample;
use embedded_hal::delay::DelayNs;
use embedded_hal::i2c::I2c;
use std::time::{Duration, Instant};
use strapnav_bus::mono_ns;
use strapnav_devices::bmp180::{Bmp180, Measurement};
use strapnav_devices::bmp280::Bmp280;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Chip {
    Bmp180,
    Bmp280,
}

/// The conversion waits the datasheets ask for.
struct Wait;
impl DelayNs for Wait {
    fn delay_ns(&mut self, ns: u32) {
        std::thread::sleep(Duration::from_nanos(u64::from(ns)));
    }
}

/// One compensated reading, whichever the chip.
trait Read {
    fn measure(&mut self) -> Result<Measurement, String>;
}

impl<I: I2c> Read for Bmp180<I> {
    fn measure(&mut self) -> Result<Measurement, String> {
        self.read(&mut Wait).map_err(|e| e.to_string())
    }
}

impl<I: I2c> Read for Bmp280<I> {
    fn measure(&mut self) -> Result<Measurement, String> {
        self.read(&mut Wait).map_err(|e| e.to_string())
    }
}

pub struct Barometer {
    chip: Box<dyn Read>,
    what: String,
    period: Duration,
    next: Instant,
    stamper: Stamper,
}

fn on<I: I2c + 'static>(i2c: I, chip: Chip, address: u8, oss: u8, what: &str) -> Result<Box<dyn Read>, DeviceError> {
    let bad = |message: String| DeviceError::Device { path: what.to_string(), message };
    Ok(match chip {
        Chip::Bmp180 => Box::new(Bmp180::new(i2c, address, oss).map_err(|e| bad(e.to_string()))?),
        Chip::Bmp280 => Box::new(Bmp280::new(i2c, address, oss).map_err(|e| bad(e.to_string()))?),
    })
}

/// The chip on the bus `bus` names: `/dev/i2c-N` or `emulator:PATH`.
pub fn open(
    chip: Chip,
    bus: &str,
    address: u8,
    oss: u8,
    rate_hz: f64,
    stamper: Stamper,
) -> Result<Box<dyn Device>, DeviceError> {
    let period = Duration::from_secs_f64(1.0 / rate_hz);
    let name = match chip {
        Chip::Bmp180 => "BMP180",
        Chip::Bmp280 => "BMP280",
    };
    let (reader, what) = match bus.strip_prefix("emulator:") {
        Some(path) => {
            let p = std::path::Path::new(path);
            let link = SocketI2c::connect(p).map_err(DeviceError::io(p, "connect"))?;
            let what = format!("{name} (chip model) on {path}");
            (on(link, chip, address, oss, &what)?, what)
        }
        None => {
            let i2c = linux_embedded_hal::I2cdev::new(bus)
                .map_err(|e| DeviceError::Device { path: bus.to_string(), message: format!("cannot open: {e}") })?;
            let what = format!("{name} at {address:#04x} on {bus}");
            (on(i2c, chip, address, oss, &what)?, what)
        }
    };
    Ok(Box::new(Barometer { chip: reader, what, period, next: Instant::now(), stamper }))
}

impl Device for Barometer {
    fn read(&mut self, timeout: Duration, out: &mut Vec<Sample>) -> Result<(), DeviceError> {
        let now = Instant::now();
        if now < self.next {
            let wait = (self.next - now).min(timeout);
            std::thread::sleep(wait);
            if Instant::now() < self.next {
                return Ok(());
            }
        }
        // the next reading one period on, or now if the driver fell behind
        self.next = (self.next + self.period).max(Instant::now());
        let m = self.chip.measure().map_err(|message| DeviceError::Device { path: self.what.clone(), message })?;
        out.push(Sample::Baro(strapnav_msgs::BaroSample {
            t_ns: self.stamper.stamp(mono_ns()),
            pressure_pa: m.pressure_pa,
            temperature_c: m.temperature_c,
            ..Default::default()
        }));
        Ok(())
    }

    fn describe(&self) -> String {
        self.what.clone()
    }
}
