//! A GNSS receiver on a serial line: u-blox UBX (NAV-PVT) or NMEA 0183.

use super::serial::Serial;
use super::{Device, DeviceError, Stamper};
use crate::run::Protocol;
use crate::source::Sample;
use std::path::Path;
use std::time::Duration;
use strapnav_bus::mono_ns;
use strapnav_devices::{Defects, GnssFix, nmea, ubx};

enum Decoder {
    Ubx(ubx::Framer),
    Nmea(nmea::Decoder),
}

/// The receiver's own time onto the host's monotonic clock. A fix reaches the host some
/// milliseconds after its time of validity (the receiver's computation, the serial line, the
/// read loop), never before: the smallest (reception − receiver time) seen is the clocks'
/// offset, and each fix is stamped at its time of validity on the host clock. The offset may
/// grow by the clocks' relative drift (50 ppm allowed); a receiver time that jumps (a restart,
/// the week's or day's wrap) starts the estimate afresh.
#[derive(Debug, Default)]
pub struct TimeMap {
    offset_ns: Option<i64>,
    last_ns: i64,
}

const DRIFT_ALLOWED: f64 = 50e-6;

impl TimeMap {
    /// Host monotonic time (ns) of receiver time `receiver_s`, received at `mono_ns`.
    pub fn map(&mut self, receiver_s: f64, mono_ns: i64) -> i64 {
        let r = (receiver_s * 1e9) as i64;
        let seen = mono_ns - r;
        let elapsed = r - self.last_ns;
        self.offset_ns = match self.offset_ns {
            // a jump back, or more than a minute on: not the same timeline
            Some(o) if (0..60_000_000_000).contains(&elapsed) && seen > o - 1_000_000_000 => {
                let allowed = o + (elapsed as f64 * DRIFT_ALLOWED) as i64;
                // late by more than a second for good: the host clock stepped; start again
                Some(if seen - allowed > 1_000_000_000 { seen } else { allowed.min(seen) })
            }
            _ => Some(seen),
        };
        self.last_ns = r;
        r + self.offset_ns.unwrap_or(seen)
    }
}

pub struct Receiver {
    line: Serial,
    time: TimeMap,
    decoder: Decoder,
    stamper: Stamper,
    /// configuration messages the receiver has not acknowledged yet
    unacked: Vec<(u8, u8)>,
    fixes: u64,
}

impl Receiver {
    /// Open the port; UBX with `configure`: set the rate (solutions per second) and turn
    /// NAV-PVT on (acknowledgements are checked as they come).
    pub fn open(
        path: &Path,
        baud: u32,
        protocol: Protocol,
        configure: Option<f64>,
        stamper: Stamper,
    ) -> Result<Self, DeviceError> {
        let mut line = Serial::open(path, baud)?;
        let decoder = match protocol {
            Protocol::Nmea => Decoder::Nmea(nmea::Decoder::new()),
            _ => Decoder::Ubx(ubx::Framer::new()),
        };
        let mut unacked = Vec::new();
        if let (Decoder::Ubx(_), Some(rate_hz)) = (&decoder, configure) {
            let period_ms = (1000.0 / rate_hz).round().clamp(20.0, 10_000.0) as u16;
            line.write(&ubx::cfg_rate(period_ms))?;
            line.write(&ubx::cfg_msg(ubx::NAV_PVT.0, ubx::NAV_PVT.1, 1))?;
            unacked = vec![ubx::CFG_RATE, ubx::CFG_MSG];
        }
        Ok(Self { line, time: TimeMap::default(), decoder, stamper, unacked, fixes: 0 })
    }

    fn sample(&mut self, f: &GnssFix, t_ns: i64) -> Sample {
        self.fixes += 1;
        if self.fixes == 1 {
            tracing::info!(
                "{}: first fix ({}; GPS time of week {:?} s, UTC {:?} s of day)",
                self.line.path().display(),
                if f.valid { "valid" } else { "not valid yet" },
                f.time_of_week_s,
                f.utc_day_s
            );
        }
        // u-blox never reports a zero accuracy: zero (or less) is "not given"
        let nan = |x: f64| if x.is_finite() && x > 0.0 { x } else { f64::NAN };
        Sample::Gps(strapnav_msgs::GpsFix {
            t_ns,
            fix: u32::from(f.valid),
            lat_rad: f.lat_deg.to_radians(),
            lon_rad: f.lon_deg.to_radians(),
            h_m: f.h_m,
            vel_ned_m_s: f.vel_ned_m_s,
            hacc_m: nan(f.hacc_m),
            vacc_m: nan(f.vacc_m),
            sacc_m_s: nan(f.sacc_m_s),
            ..Default::default()
        })
    }
}

impl Device for Receiver {
    fn read(&mut self, timeout: Duration, out: &mut Vec<Sample>) -> Result<(), DeviceError> {
        let bytes = self.line.read(timeout)?;
        let now = mono_ns();
        if bytes.is_empty() {
            return Ok(());
        }
        let mut fixes = Vec::new();
        match &mut self.decoder {
            Decoder::Ubx(fr) => {
                fr.push(bytes);
                while let Some(m) = fr.next_message() {
                    match m {
                        ubx::Message::NavPvt(p) => fixes.push(p.to_fix()),
                        ubx::Message::Ack { class, id, accepted } => {
                            self.unacked.retain(|c| *c != (class, id));
                            if !accepted {
                                tracing::warn!(
                                    "{}: the receiver refused configuration {class:#04x} {id:#04x} (NAK): it keeps its own",
                                    self.line.path().display()
                                );
                            }
                        }
                    }
                }
            }
            Decoder::Nmea(d) => {
                d.push(bytes);
                while let Some(f) = d.next_fix() {
                    fixes.push(f);
                }
            }
        }
        // the clocks' offset from every fix of this read first (a backlog's last fix is the
        // least delayed), then each fix at its time of validity on the host clock
        for f in &fixes {
            if let Some(r) = f.time_of_week_s.or(f.utc_day_s) {
                self.time.map(r, now);
            }
        }
        for f in fixes {
            let at = match f.time_of_week_s.or(f.utc_day_s) {
                Some(r) => self.time.map(r, now).min(now),
                None => now,
            };
            let t = self.stamper.stamp(at);
            let s = self.sample(&f, t);
            out.push(s);
        }
        Ok(())
    }

    fn defects(&self) -> Option<Defects> {
        Some(match &self.decoder {
            Decoder::Ubx(f) => *f.defects(),
            Decoder::Nmea(d) => *d.defects(),
        })
    }

    fn describe(&self) -> String {
        let p = match self.decoder {
            Decoder::Ubx(_) => "UBX",
            Decoder::Nmea(_) => "NMEA",
        };
        format!("{p} receiver on {}", self.line.path().display())
    }
}

#[cfg(test)]
mod tests {
    use super::TimeMap;

    #[test]
    fn the_time_map_takes_the_least_delay_and_follows_jumps() {
        let mut m = TimeMap::default();
        let base = 5_000_000_000_000i64;
        // fixes at 1 Hz, received 10–40 ms late
        let delays = [30, 10, 40, 25, 12, 33];
        let mut out = Vec::new();
        for (k, d) in delays.iter().enumerate() {
            out.push(m.map(100.0 + k as f64, base + k as i64 * 1_000_000_000 + d * 1_000_000));
        }
        // from the second fix on, each is stamped within the drift allowance of its true time
        for (k, t) in out.iter().enumerate().skip(1) {
            let truth = base - 100_000_000_000 + (100 + k as i64) * 1_000_000_000 + 10_000_000;
            assert!((t - truth).abs() < 1_000_000, "fix {k}: {t} vs {truth}");
        }
        // the receiver restarted: its time jumped back; the map starts again
        let t = m.map(3.0, base + 10_000_000_000);
        assert_eq!(t, base + 10_000_000_000);
    }
}
