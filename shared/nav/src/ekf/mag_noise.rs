//! The magnetometer's white noise as its readings show it: the second difference of three
//! evenly spaced readings, m(k) − 2 m(k−1) + m(k−2), has variance 6σ² for white noise σ,
//! whereas the field a turning car sees changes smoothly between readings (at 18 °/s and 10 Hz
//! the second difference of a 20 µT horizontal field is about 0.02 µT; its first difference
//! would be 0.6 µT). Averaged plainly over the first readings, then over about half a minute;
//! a difference far above the mean (a step in the field: a magnet, a current switched on) counts
//! as 9× the mean at most. Readings further apart than a quarter of a second are not used: over a
//! second a turn's onset bends the field's path by microteslas. Pure: the filter feeds it every
//! reading.

use nalgebra::Vector3;

/// How long the running mean of the squared second differences spans (s).
pub const MAG_NOISE_AVERAGING_S: f64 = 30.0;
/// Readings further apart than this (s) are not a sequence: the estimate starts again from
/// the next three (and a magnetometer slower than 4 Hz gets no estimate: `mag.noise_ut` alone).
const MAX_READING_GAP_S: f64 = 0.25;
/// The two intervals of a second difference must agree within this fraction (else a missed
/// reading would count the field's change as noise).
const EVEN_SPACING: f64 = 0.1;
/// A squared second difference counts as this many times the running mean at most, once the
/// mean rests on this many.
const OUTLIER_CLIP: f64 = 9.0;
const CLIP_AFTER: u32 = 20;

#[derive(Debug, Clone, Default, PartialEq)]
pub struct MagNoise {
    /// The last two readings: (event time ns, flux µT).
    last: [Option<(i64, Vector3<f64>)>; 2],
    /// Running mean of the squared second differences per axis (µT²), and how many it rests on
    /// (saturating).
    mean_d2: Option<Vector3<f64>>,
    n: u32,
}

impl MagNoise {
    /// A reading at `t_ns` (calibrated flux, body, µT). Time going backwards, a repeated stamp
    /// or a gap starts the sequence again from this reading; a reading that is not a number is
    /// ignored.
    pub fn on_reading(&mut self, t_ns: i64, m: &Vector3<f64>) {
        if !m.iter().all(|v| v.is_finite()) {
            return;
        }
        let [a, b] = self.last;
        if let (Some((t2, m2)), Some((t1, m1))) = (a, b) {
            let (dt1, dt2) = (crate::time::dt_s(t2, t1), crate::time::dt_s(t1, t_ns));
            if dt1 > 0.0 && dt2 > 0.0 && dt1.max(dt2) <= MAX_READING_GAP_S && (dt1 - dt2).abs() <= EVEN_SPACING * dt1 {
                let mut d2 = (m - 2.0 * m1 + m2).map(|v| v * v);
                self.n = self.n.saturating_add(1);
                // plain average at first, then a running mean over the averaging time
                let gain = (dt2 / MAG_NOISE_AVERAGING_S).max(1.0 / f64::from(self.n)).min(1.0);
                self.mean_d2 = Some(match self.mean_d2 {
                    Some(mean) => {
                        if self.n > CLIP_AFTER {
                            d2 = d2.zip_map(&mean, |d, m| d.min(OUTLIER_CLIP * m));
                        }
                        mean + (d2 - mean) * gain
                    }
                    None => d2,
                });
            }
        }
        let gap = b.is_none_or(|(t1, _)| {
            let dt = crate::time::dt_s(t1, t_ns);
            !(dt > 0.0 && dt <= MAX_READING_GAP_S)
        });
        self.last = if gap { [None, Some((t_ns, *m))] } else { [b, Some((t_ns, *m))] };
    }

    /// The white noise's 1-σ per axis (µT), once a second difference has been seen.
    pub fn sigma_ut(&self) -> Option<Vector3<f64>> {
        self.mean_d2.map(|d| d.map(|v| (v / 6.0).sqrt()))
    }

    /// The running mean a checkpoint keeps (µT² per axis; `None`: nothing measured yet).
    pub fn mean_square_difference(&self) -> Option<[f64; 3]> {
        self.mean_d2.map(Into::into)
    }

    /// Go on from a checkpoint's running mean (the readings before it are not kept: the next
    /// three start the sequence again).
    pub fn restore(&mut self, mean_d2: Option<[f64; 3]>) {
        *self = Self::default();
        self.mean_d2 = mean_d2.map(Vector3::from);
        if self.mean_d2.is_some() {
            self.n = u32::MAX;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    /// A small deterministic normal generator (Box–Muller over a linear congruential stream).
    struct Normal(u64);
    impl Normal {
        fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        fn sample(&mut self) -> f64 {
            let (u, v) = (self.uniform(), self.uniform());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        }
    }

    /// The field of a car turning at 15 °/s, `t` s into the turn (body, µT).
    fn turning(b_ned: &Vector3<f64>, t: f64) -> Vector3<f64> {
        UnitQuaternion::from_euler_angles(0.0, 0.0, (15.0 * t).to_radians()).inverse() * b_ned
    }

    #[test]
    fn recovers_the_white_noise_of_a_turning_car() {
        // 10 Hz readings of a 50 µT field while the car turns at 15 °/s, then stops, with
        // 0.1 µT of white noise on each axis
        let b_ned = Vector3::new(24.0, 3.0, -44.0);
        let mut rng = Normal(7);
        let mut est = MagNoise::default();
        for k in 0..3000 {
            let t = k as f64 * 0.1;
            let yaw = if t < 150.0 { (15.0 * t).to_radians() } else { 150.0 * 15f64.to_radians() };
            let m = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw).inverse() * b_ned
                + Vector3::new(rng.sample(), rng.sample(), rng.sample()) * 0.1;
            est.on_reading((t * 1e9) as i64, &m);
        }
        let s = est.sigma_ut().unwrap();
        for k in 0..3 {
            assert!((s[k] - 0.1).abs() < 0.015, "axis {k}: {} µT measured, 0.1 simulated", s[k]);
        }
        // and while it turns
        let mut in_turn = MagNoise::default();
        for k in 0..1500 {
            let t = k as f64 * 0.1;
            let m = turning(&b_ned, t) + Vector3::new(rng.sample(), rng.sample(), rng.sample()) * 0.1;
            in_turn.on_reading((t * 1e9) as i64, &m);
        }
        let s = in_turn.sigma_ut().unwrap();
        assert!((0..3).all(|k| (s[k] - 0.1).abs() < 0.015), "turning: {s:?} µT measured, 0.1 simulated");
        // the same turn without noise: what is measured is the turn's, well below the noise
        let mut quiet = MagNoise::default();
        for k in 0..1500 {
            let t = k as f64 * 0.1;
            quiet.on_reading((t * 1e9) as i64, &turning(&b_ned, t));
        }
        assert!(quiet.sigma_ut().unwrap().max() < 0.02, "{:?}", quiet.sigma_ut());
    }

    #[test]
    fn a_missed_reading_is_not_noise() {
        // turning at 15 °/s: a reading missed makes one interval twice the other; the field's
        // change over it must not count
        let b_ned = Vector3::new(24.0, 3.0, -44.0);
        let mut est = MagNoise::default();
        for k in (0..600).filter(|k| k % 7 != 3) {
            let t = k as f64 * 0.1;
            est.on_reading((t * 1e9) as i64, &turning(&b_ned, t));
        }
        assert!(est.sigma_ut().unwrap().max() < 0.02, "{:?}", est.sigma_ut());
    }

    #[test]
    fn bad_numbers_time_going_back_and_steps_do_not_count_as_noise() {
        let s = |k: i64| k * 100_000_000;
        let at = |k: i64| Vector3::new(20.0 + 0.001 * k as f64, 1.0, -45.0);
        let mut est = MagNoise::default();
        for k in 0..300 {
            est.on_reading(s(k), &at(k));
        }
        let quiet = est.clone();
        assert!(quiet.sigma_ut().unwrap().max() < 1e-6);
        // not a number, 0.1 s after the last reading: ignored
        est.on_reading(s(300), &Vector3::new(f64::NAN, 1.0, -45.0));
        assert_eq!(est, quiet);
        // a stamp repeated, then time going back: no difference formed, the sequence restarts
        est.on_reading(s(299), &(at(299) + Vector3::repeat(5.0)));
        est.on_reading(s(250), &(at(250) - Vector3::repeat(5.0)));
        assert_eq!(est.sigma_ut(), quiet.sigma_ut());
        // a 15 µT step in the field counts as nine times the mean at most: still quiet
        let mut stepped = quiet.clone();
        for k in 300..310 {
            stepped.on_reading(s(k), &(at(k) + Vector3::new(if k >= 305 { 15.0 } else { 0.0 }, 0.0, 0.0)));
        }
        assert!(stepped.sigma_ut().unwrap().x < 1e-5, "{:?}", stepped.sigma_ut());
        // a checkpoint's mean round-trips exactly
        let mut restored = MagNoise::default();
        restored.restore(stepped.mean_square_difference());
        assert_eq!(restored.mean_square_difference(), stepped.mean_square_difference());
    }
}
