//! The error state's layout: named index ranges, never bare indices.
//!
//! Convention: true = nominal + δ for every state; attitude C_true = (I + [ψ×]) C_nominal with
//! ψ a small NED rotation vector.

use nalgebra::{SMatrix, SVector};

/// A contiguous block of the state vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Block {
    pub start: usize,
    pub len: usize,
}

impl Block {
    pub const fn at(self, k: usize) -> usize {
        self.start + k
    }
    pub fn range(self) -> std::ops::Range<usize> {
        self.start..self.start + self.len
    }
}

/// Position error, NED (m).
pub const POS: Block = Block { start: 0, len: 3 };
/// Velocity error, NED (m/s).
pub const VEL: Block = Block { start: 3, len: 3 };
/// Attitude error ψ, NED (rad).
pub const ATT: Block = Block { start: 6, len: 3 };
/// Gyro bias, body (rad/s).
pub const BG: Block = Block { start: 9, len: 3 };
/// Accelerometer bias, body (m/s²).
pub const BA: Block = Block { start: 12, len: 3 };
/// Gyro scale factor, body (fraction).
pub const SG: Block = Block { start: 15, len: 3 };
/// GPS position error (first-order Gauss-Markov), NED (m).
pub const GM: Block = Block { start: 18, len: 3 };
/// Magnetometer residual hard iron, body (µT).
pub const MAG: Block = Block { start: 21, len: 3 };
/// Barometer bias: baro height minus true height (m).
pub const BARO: Block = Block { start: 24, len: 1 };
/// Magnetometer residual soft iron in the body's horizontal plane: the symmetric, trace-free
/// distortion [[d, e], [e, −d]] of the body x-y flux (fraction). Its trace scales the field and
/// leaves the heading alone, so it is not a state.
pub const SOFT: Block = Block { start: 25, len: 2 };
/// IMU mounting error: the small rotation (pitch, yaw: about the IMU's y and z axes, rad) that
/// completes the estimated IMU-to-vehicle rotation, M = M̂ (I + [δμ×]) with δμ = (0, pitch,
/// yaw). The non-holonomic constraint holds in the vehicle's axes; roll about the forward axis
/// leaves it alone, so it is not a state.
pub const MOUNT: Block = Block { start: 27, len: 2 };
/// GPS time offset (s): how much later than the IMU's clock the GPS stamps its fixes (a
/// logger's delay on either side): the fix stamped t is of the INS state at t − offset.
pub const TOFF: Block = Block { start: 29, len: 1 };
/// GPS velocity latency (s): how much older a fix's velocity is than its position (receivers
/// filter their Doppler velocity), beyond `gps.velocity_latency_s`: its velocity is of the
/// INS state at t − offset − latency.
pub const VLAT: Block = Block { start: 30, len: 1 };
/// The suspension's pitch compliance (rad per m/s²) beyond the configured
/// `nhc.pitch_per_accel_deg_s2`: a car's body pitches nose up when it speeds up and dives when
/// it brakes, by about this × its longitudinal acceleration, so its velocity leaves the body's
/// x axis by that angle. The vertical constraint expects it.
pub const SQUAT: Block = Block { start: 31, len: 1 };
/// Number of states.
pub const N: usize = 32;

/// All blocks with their names (for messages and tests).
pub const BLOCKS: [(&str, Block); 14] = [
    ("pos", POS),
    ("vel", VEL),
    ("att", ATT),
    ("bg", BG),
    ("ba", BA),
    ("sg", SG),
    ("gm", GM),
    ("mag", MAG),
    ("baro", BARO),
    ("soft", SOFT),
    ("mount", MOUNT),
    ("toff", TOFF),
    ("vlat", VLAT),
    ("squat", SQUAT),
];

pub type StateVec = SVector<f64, N>;
pub type Cov = SMatrix<f64, N, N>;
