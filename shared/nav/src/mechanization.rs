//! Strapdown mechanization at the IMU rate (paper sec. 2): quaternion attitude updated with the
//! Bortz rotation vector and the two-sample coning correction, velocity with rotation and
//! sculling corrections, Coriolis, transport rate and WGS-84 normal gravity, position from the
//! NED velocity through the radii of curvature.

use crate::attitude::rotation;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use strapnav_earth::{Geodetic, earth_rate_ned, normal_gravity, radii, transport_rate_ned};

/// The navigation state the mechanization integrates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavState {
    pub pos: Geodetic,
    /// NED velocity (m/s).
    pub vel_ned: Vector3<f64>,
    /// Body-to-NED attitude.
    pub q_bn: UnitQuaternion<f64>,
}

/// One IMU interval, corrected for the estimated sensor errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Increment {
    /// Angle increment Δθ = ∫ω_ib^b dt (rad).
    pub dtheta: Vector3<f64>,
    /// Velocity increment Δv = ∫f^b dt in body axes (m/s).
    pub dv: Vector3<f64>,
    /// Interval length (s).
    pub dt: f64,
}

/// Extra terms added to the navigation equations by the damping loops (paper sec. 3).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Forcing {
    /// Added to dv/dt (NED, m/s²).
    pub accel_ned: Vector3<f64>,
    /// Added to dh/dt (m/s).
    pub climb_m_s: f64,
    /// Rotation rate applied to the navigation-frame attitude (NED, rad/s).
    pub tilt_rate_ned: Vector3<f64>,
}

/// The integrator: state plus the memory the coning/sculling terms and the mid-interval
/// extrapolation need.
#[derive(Debug, Clone)]
pub struct Mechanization {
    pub state: NavState,
    prev: Option<Increment>,
    v_prev: Vector3<f64>,
}

impl Mechanization {
    pub fn new(state: NavState) -> Self {
        Self { v_prev: state.vel_ned, state, prev: None }
    }

    /// Replace the state (after a correction), keeping the increment memory.
    pub fn set_state(&mut self, state: NavState) {
        // the velocity history follows the correction, so the mid-interval extrapolation
        // does not see a jump
        self.v_prev += state.vel_ned - self.state.vel_ned;
        self.state = state;
    }

    /// Integrate one interval.
    pub fn step(&mut self, inc: &Increment, forcing: &Forcing) {
        let dt = inc.dt;
        let s = &self.state;
        let prev = self.prev.unwrap_or(*inc);
        // mid-interval navigation quantities, extrapolated from the last two epochs
        let v_mid = s.vel_ned + 0.5 * (s.vel_ned - self.v_prev);
        let (r_m, _) = radii(s.pos.lat_rad);
        let h_mid = s.pos.h_m - 0.5 * v_mid.z * dt;
        let lat_mid = s.pos.lat_rad + 0.5 * v_mid.x / (r_m + h_mid) * dt;
        let w_ie = earth_rate_ned(lat_mid);
        let w_en = transport_rate_ned(lat_mid, h_mid, &v_mid);
        let zeta = (w_ie + w_en) * dt;

        // velocity: body increment with rotation and sculling terms, rotated by the attitude at
        // the start of the interval and the half navigation-frame rotation
        let (dth, dv) = (inc.dtheta, inc.dv);
        let dv_b = dv + 0.5 * dth.cross(&dv) + (prev.dtheta.cross(&dv) + prev.dv.cross(&dth)) / 12.0;
        let dv_n = (Matrix3::identity() - 0.5 * zeta.cross_matrix()) * (s.q_bn * dv_b);
        let g = Vector3::new(0.0, 0.0, normal_gravity(lat_mid, h_mid));
        let v_new = s.vel_ned + dv_n + (g - (2.0 * w_ie + w_en).cross(&v_mid) + forcing.accel_ned) * dt;

        // attitude: Bortz rotation vector with the two-sample coning correction, then the
        // rotation of the navigation frame (and any damping tilt)
        let q_new = attitude_step(&s.q_bn, &prev.dtheta, &dth, &(zeta - forcing.tilt_rate_ned * dt));

        // position: trapezoidal in velocity
        let v_avg = 0.5 * (s.vel_ned + v_new);
        let h_new = s.pos.h_m + (-v_avg.z + forcing.climb_m_s) * dt;
        let h_avg = 0.5 * (s.pos.h_m + h_new);
        let lat_new = s.pos.lat_rad + v_avg.x / (r_m + h_avg) * dt;
        let lat_avg = 0.5 * (s.pos.lat_rad + lat_new);
        let (_, r_n_avg) = radii(lat_avg);
        let lon_new = s.pos.lon_rad + v_avg.y / ((r_n_avg + h_avg) * lat_avg.cos()) * dt;

        self.v_prev = s.vel_ned;
        self.state = NavState {
            pos: Geodetic { lat_rad: lat_new, lon_rad: wrap_lon(lon_new), h_m: h_new },
            vel_ned: v_new,
            q_bn: UnitQuaternion::new_normalize(q_new.into_inner()),
        };
        self.prev = Some(*inc);
    }
}

/// Attitude update over one interval: the body rotation from the Bortz rotation vector with the
/// two-sample coning correction φ = Δθ_k + (1/12) Δθ_{k−1} × Δθ_k, and the rotation `zeta` (rad,
/// NED) of the navigation frame over the interval: q_k = q(−ζ) ⊗ q_{k−1} ⊗ q(φ).
pub fn attitude_step(
    q_bn: &UnitQuaternion<f64>,
    prev_dtheta: &Vector3<f64>,
    dtheta: &Vector3<f64>,
    zeta: &Vector3<f64>,
) -> UnitQuaternion<f64> {
    let phi = dtheta + prev_dtheta.cross(dtheta) / 12.0;
    rotation(&(-zeta)) * q_bn * rotation(&phi)
}

fn wrap_lon(lon: f64) -> f64 {
    strapnav_earth::geodesy::wrap_pi(lon)
}
