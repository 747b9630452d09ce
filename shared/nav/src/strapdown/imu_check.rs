//! IMU channel checks: a channel at its rail (the configured full scale) or stuck (the same
//! value sample after sample while the sensor's noise would move it) is not a measurement. It
//! is held at the mean of its last good values (a single sample carries the engine's and the
//! road's vibration, which held for seconds becomes degrees), and the epoch is reported as
//! held so that the filter's covariance grows by what the guess may cost and the solution
//! flags the IMU.

use nalgebra::Vector3;

/// Gyro x, y, z then accelerometer x, y, z.
const CHANNELS: usize = 6;

/// Names of the channels, for logs.
pub const CHANNEL_NAMES: [&str; CHANNELS] = ["gx", "gy", "gz", "ax", "ay", "az"];

/// A value at or beyond this share of the full scale is at the rail.
const RAIL_SHARE: f64 = 0.999;

/// The checks' settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Full scale (rad/s) and (m/s²); `None`: unknown.
    pub gyro_range_rad_s: Option<f64>,
    pub accel_range_m_s2: Option<f64>,
    /// Run length of identical values that makes a channel stuck.
    pub stuck_samples: u32,
    /// The IMU's nominal rate (Hz): the held value's mean spans [`HOLD_MEAN_S`] at it.
    pub rate_hz: f64,
}

/// One sample after the checks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Checked {
    /// Angular rate (rad/s) and specific force (m/s²), body FRD, bad channels held.
    pub gyro: Vector3<f64>,
    pub accel: Vector3<f64>,
    /// Channels held at this sample (bit k: [`CHANNEL_NAMES`]\[k\]); 0 when all measured.
    pub held: u8,
    /// What the samples passed on as measured before a rail was recognised added beyond the
    /// held value (rad/s and m/s², in sample units): the integration takes it back with this
    /// sample (the held values above stay what they are, for everything else that reads them).
    pub take_back_gyro: Vector3<f64>,
    pub take_back_accel: Vector3<f64>,
}

/// A channel repeating a value beyond every value it gave before, this many samples in a row,
/// is at a rail (of unknown range): no noise repeats a new extreme.
const EXTREME_RUN: u32 = 3;

/// Samples before the extreme rule applies (the channel's range of values is learnt first).
const EXTREME_AFTER_SAMPLES: u64 = 500;

/// Time constant of the held value's running mean (s): shorter than a car's manoeuvres,
/// longer than its vibration's periods.
pub const HOLD_MEAN_S: f64 = 0.1;

/// Per-channel run lengths and last good values.
#[derive(Debug, Clone, PartialEq)]
pub struct ImuCheck {
    limits: Limits,
    samples: u64,
    last: [f64; CHANNELS],
    /// the last sample's channel was held
    last_held: [bool; CHANNELS],
    /// repeats of the channel's current value (0: it just changed)
    run: [u32; CHANNELS],
    /// the running mean of the channel's trusted values before its current run
    good: [f64; CHANNELS],
    /// each good sample's weight in that mean (from the rate and [`HOLD_MEAN_S`])
    mean_weight: f64,
    /// the largest magnitude among the channel's trusted values
    max_abs: [f64; CHANNELS],
    /// samples with a channel held, per channel
    pub held_samples: [u64; CHANNELS],
}

impl ImuCheck {
    pub fn new(limits: Limits) -> Self {
        let rate = if limits.rate_hz.is_finite() && limits.rate_hz > 0.0 { limits.rate_hz } else { 100.0 };
        Self {
            mean_weight: 1.0 - (-1.0 / (rate * HOLD_MEAN_S)).exp(),
            limits,
            samples: 0,
            last: [0.0; CHANNELS],
            last_held: [false; CHANNELS],
            run: [0; CHANNELS],
            good: [0.0; CHANNELS],
            max_abs: [0.0; CHANNELS],
            held_samples: [0; CHANNELS],
        }
    }

    fn range(&self, k: usize) -> Option<f64> {
        if k < 3 { self.limits.gyro_range_rad_s } else { self.limits.accel_range_m_s2 }
    }

    /// Check one sample (finite values: validated before).
    pub fn check(&mut self, gyro: &Vector3<f64>, accel: &Vector3<f64>) -> Checked {
        let v = [gyro.x, gyro.y, gyro.z, accel.x, accel.y, accel.z];
        let mut out = v;
        let mut take_back = [0.0; CHANNELS];
        let mut held = 0u8;
        let first = self.samples == 0;
        self.samples += 1;
        for k in 0..CHANNELS {
            if first {
                self.good[k] = v[k];
                continue;
            }
            if self.last[k].to_bits() == v[k].to_bits() {
                self.run[k] = self.run[k].saturating_add(1);
            } else {
                // the run that ended was a measurement unless it was held: its `run + 1`
                // samples enter the running mean
                if !self.last_held[k] {
                    let keep = (1.0 - self.mean_weight).powi(self.run[k].saturating_add(1).min(100_000) as i32);
                    self.good[k] = self.last[k] + (self.good[k] - self.last[k]) * keep;
                    self.max_abs[k] = self.max_abs[k].max(self.last[k].abs());
                }
                self.run[k] = 0;
            }
            let len = self.run[k].saturating_add(1);
            let stuck = len >= self.limits.stuck_samples;
            let extreme = self.samples > EXTREME_AFTER_SAMPLES && len >= EXTREME_RUN && v[k].abs() > self.max_abs[k];
            let rail = self.range(k).is_some_and(|r| v[k].abs() >= r * RAIL_SHARE);
            let was_held = self.last_held[k];
            self.last_held[k] = stuck || extreme || rail;
            if self.last_held[k] {
                out[k] = self.good[k];
                // a rail found by its repeats was passed on as measured for the run's first
                // samples (those since the extreme rule applies): this one takes their excess
                // back, so that what the strapdown integrates over the run is the held value
                if extreme && !was_held {
                    let passed = u64::from(len - 1).min(self.samples.saturating_sub(EXTREME_AFTER_SAMPLES + 1));
                    take_back[k] = passed as f64 * (v[k] - self.good[k]);
                }
                held |= 1 << k;
                self.held_samples[k] += 1;
            }
        }
        self.last = v;
        Checked {
            gyro: Vector3::new(out[0], out[1], out[2]),
            accel: Vector3::new(out[3], out[4], out[5]),
            held,
            take_back_gyro: Vector3::new(take_back[0], take_back[1], take_back[2]),
            take_back_accel: Vector3::new(take_back[3], take_back[4], take_back[5]),
        }
    }

    /// The channels held so far, as "gz 200, ax 3" (empty when none).
    pub fn summary(&self) -> String {
        let parts: Vec<String> = (0..CHANNELS)
            .filter(|&k| self.held_samples[k] > 0)
            .map(|k| format!("{} {}", CHANNEL_NAMES[k], self.held_samples[k]))
            .collect();
        parts.join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits(range: Option<f64>) -> Limits {
        Limits { gyro_range_rad_s: range, accel_range_m_s2: None, stuck_samples: 5, rate_hz: 100.0 }
    }

    fn noisy(k: u32) -> (Vector3<f64>, Vector3<f64>) {
        let e = f64::from(k % 7) * 1e-4;
        (Vector3::new(0.01 + e, -0.02 - e, 0.05 + e), Vector3::new(0.1 - e, 0.2 + e, -9.8 + e))
    }

    #[test]
    fn a_stuck_channel_is_held_at_the_mean_of_its_last_good_values() {
        let mut c = ImuCheck::new(limits(None));
        for k in 0..10 {
            let (g, a) = noisy(k);
            assert_eq!(c.check(&g, &a).held, 0);
        }
        // the running mean of the good values before the run
        let g_good = (1..10).fold(noisy(0).0.z, |m, k| m + (noisy(k).0.z - m) * c.mean_weight);
        let mut held = Vec::new();
        for k in 10..30 {
            let (mut g, a) = noisy(k);
            g.z = 0.349; // the rail, repeated
            let out = c.check(&g, &a);
            held.push(out.held);
            if out.held != 0 {
                assert!((out.gyro.z - g_good).abs() < 1e-15, "held at the mean before the run");
                assert_eq!(out.accel, a, "the other channels are measured");
            }
        }
        // the run becomes stuck at its 5th sample, and stays held while it lasts
        assert!(held[..4].iter().all(|&h| h == 0));
        assert!(held[4..].iter().all(|&h| h == 1 << 2), "{held:?}");
        assert_eq!(c.summary(), "gz 16");
        // it moves again: measured again
        let (g, a) = noisy(31);
        assert_eq!(c.check(&g, &a).held, 0);
    }

    #[test]
    fn a_channel_at_its_configured_rail_is_held_at_once() {
        let mut c = ImuCheck::new(limits(Some(0.349)));
        let (g, a) = noisy(0);
        c.check(&g, &a);
        let (mut g2, a2) = noisy(1);
        g2.x = 0.35;
        let out = c.check(&g2, &a2);
        assert_eq!(out.held, 1);
        assert_eq!(out.gyro.x, g.x, "held at the only good value");
    }

    #[test]
    fn a_rail_found_by_its_repeats_takes_back_what_its_first_samples_added() {
        let mut c = ImuCheck::new(limits(None));
        for k in 0..600 {
            let (g, a) = noisy(k);
            assert_eq!(c.check(&g, &a).held, 0);
        }
        let (mut sum, mut held) = (0.0, Vec::new());
        for k in 600..610 {
            let (mut g, a) = noisy(k);
            g.z = 0.349; // a new extreme, repeated: the rail of an unknown range
            let out = c.check(&g, &a);
            sum += out.gyro.z - out.take_back_gyro.z;
            held.push(out.held);
            if out.held != 0 {
                assert!(out.gyro.z.abs() < 0.1, "the held value itself is no spike: {}", out.gyro.z);
            }
        }
        // the first two pass as measured, the third is held and takes them back
        assert_eq!(held[..2], [0, 0]);
        assert!(held[2..].iter().all(|&h| h == 1 << 2), "{held:?}");
        let mean = (1..600).fold(noisy(0).0.z, |m, k| m + (noisy(k).0.z - m) * c.mean_weight);
        assert!((sum - 10.0 * mean).abs() < 1e-12, "integrated {sum} against {} held", 10.0 * mean);
    }

    #[test]
    fn short_repeats_are_measurements() {
        // a coarsely quantised channel repeats a few times: not stuck
        let mut c = ImuCheck::new(limits(None));
        for k in 0..100u32 {
            let (mut g, a) = noisy(k);
            g.y = f64::from(k / 3) * 1e-3;
            assert_eq!(c.check(&g, &a).held, 0);
        }
    }
}
