//! A Bosch BMP180 on I²C (`/dev/i2c-N`, or the emulator's chip model on a socket), read at a
//! fixed rate.

use super::i2c_link::SocketI2c;
use super::{Device, DeviceError, Stamper};
use crate::source::Sample;
use embedded_hal::delay::DelayNs;
use embedded_hal::i2c::I2c;
use std::time::{Duration, Instant};
use strapnav_bus::mono_ns;
use strapnav_devices::bmp180::{self, Bmp180};

/// The conversion waits the datasheet asks for.
struct Wait;
impl DelayNs for Wait {
    fn delay_ns(&mut self, ns: u32) {
        std::thread::sleep(Duration::from_nanos(u64::from(ns)));
    }
}

pub struct Barometer<I: I2c> {
    chip: Bmp180<I>,
    what: String,
    period: Duration,
    next: Instant,
    stamper: Stamper,
}

fn bus_error<E: std::fmt::Debug>(what: &str) -> impl FnOnce(bmp180::Error<E>) -> DeviceError + '_ {
    move |e| DeviceError::Device { path: what.to_string(), message: e.to_string() }
}

impl Barometer<SocketI2c> {
    /// The bus named by `bus`: `/dev/i2c-N` or `emulator:PATH`.
    pub fn open(
        bus: &str,
        address: u8,
        oss: u8,
        rate_hz: f64,
        stamper: Stamper,
    ) -> Result<Box<dyn Device>, DeviceError> {
        let period = Duration::from_secs_f64(1.0 / rate_hz);
        match bus.strip_prefix("emulator:") {
            Some(path) => {
                let link = SocketI2c::connect(std::path::Path::new(path))
                    .map_err(DeviceError::io(std::path::Path::new(path), "connect"))?;
                let what = format!("BMP180 (chip model) on {path}");
                let chip = Bmp180::new(link, address, oss).map_err(bus_error(&what))?;
                Ok(Box::new(Barometer { chip, what, period, next: Instant::now(), stamper }))
            }
            None => {
                let i2c = linux_embedded_hal::I2cdev::new(bus)
                    .map_err(|e| DeviceError::Device { path: bus.to_string(), message: format!("cannot open: {e}") })?;
                let what = format!("BMP180 at {address:#04x} on {bus}");
                let chip = Bmp180::new(i2c, address, oss).map_err(bus_error(&what))?;
                Ok(Box::new(Barometer { chip, what, period, next: Instant::now(), stamper }))
            }
        }
    }
}

impl<I: I2c> Device for Barometer<I> {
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
        let m = self.chip.read(&mut Wait).map_err(bus_error(&self.what))?;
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
