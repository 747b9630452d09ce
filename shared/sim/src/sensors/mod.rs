//! Sensor models: each turns the truth into what its sensor would report, with its own
//! seeded random stream (so simulating one sensor alone gives the same numbers as simulating
//! all of them together, which lets four driver processes simulate one vehicle).

pub mod baro;
pub mod gps;
pub mod imu;
pub mod mag;
pub mod vibration;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Random stream identifiers: one per model.
#[derive(Debug, Clone, Copy)]
#[repr(u64)]
pub enum Stream {
    Imu = 1,
    Gps = 2,
    Baro = 3,
    Mag = 4,
    Vibration = 5,
}

/// The seeded generator of one stream.
pub fn stream_rng(seed: u64, stream: Stream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream as u64);
    rng
}

/// One standard normal draw.
pub fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// Round `x` to a multiple of `q` (no rounding for `q` = 0).
pub fn quantize(x: f64, q: f64) -> f64 {
    if q <= 0.0 {
        return x;
    }
    // divide by 1/q when that is an integer: 212 / 10 prints as 21.2, 212 × 0.1 does not
    let inv = 1.0 / q;
    if (inv - inv.round()).abs() < 1e-9 { (x * inv).round() / inv.round() } else { (x / q).round() * q }
}
