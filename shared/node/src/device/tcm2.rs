//! A PNI TCM2 compass on a serial line: its flux, in the body's axes.

use super::serial::Serial;
use super::{Axes, Device, DeviceError, Stamper};
use crate::source::Sample;
use std::path::Path;
use std::time::Duration;
use strapnav_bus::mono_ns;
use strapnav_devices::{Defects, tcm2};

pub struct Compass {
    line: Serial,
    decoder: tcm2::Decoder,
    axes: Axes,
    scale: f64,
    stamper: Stamper,
    /// readings the device marked distorted or out of range (left out)
    pub flagged: u64,
    /// output words without the three flux fields (the device's configuration)
    pub no_flux: u64,
}

impl Compass {
    pub fn open(path: &Path, baud: u32, axes: Axes, scale: f64, stamper: Stamper) -> Result<Self, DeviceError> {
        Ok(Self {
            line: Serial::open(path, baud)?,
            decoder: tcm2::Decoder::new(),
            axes,
            scale,
            stamper,
            flagged: 0,
            no_flux: 0,
        })
    }
}

impl Device for Compass {
    fn read(&mut self, timeout: Duration, out: &mut Vec<Sample>) -> Result<(), DeviceError> {
        let bytes = self.line.read(timeout)?;
        let now = mono_ns();
        if bytes.is_empty() {
            return Ok(());
        }
        self.decoder.push(bytes);
        while let Some(r) = self.decoder.next_reading() {
            let Some(flux) = r.flux else {
                self.no_flux += 1;
                if self.no_flux == 1 {
                    tracing::warn!(
                        "{}: output words carry no X, Y, Z flux: enable the magnetometer output",
                        self.line.path().display()
                    );
                }
                continue;
            };
            // the device says its field is distorted or beyond range: passed on flagged (the
            // filter leaves it out and flags the magnetometer)
            let mut flags = 0;
            if !r.flux_ok() {
                flags = strapnav_msgs::flags::DEVICE_FAULT;
                self.flagged += 1;
                if self.flagged == 1 || self.flagged.is_power_of_two() {
                    tracing::warn!(
                        "{}: error code E{:03X}: {} readings flagged",
                        self.line.path().display(),
                        r.error,
                        self.flagged
                    );
                }
            }
            let b = self.axes.body(flux.map(|x| x * self.scale));
            out.push(Sample::Mag(strapnav_msgs::MagSample {
                t_ns: self.stamper.stamp(now),
                flux_ut: b,
                flags,
                ..Default::default()
            }));
        }
        Ok(())
    }

    fn defects(&self) -> Option<Defects> {
        Some(*self.decoder.defects())
    }

    fn describe(&self) -> String {
        format!("TCM2 compass on {}", self.line.path().display())
    }
}
