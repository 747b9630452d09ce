//! The error-state model: ẋ = F x + G w (paper eq. 13, extended), Φ = I + FΔt + F²Δt²/2
//! (eq. 15), and the discrete process noise from the sensor specifications.

use super::sparse::Sparse;
use super::state::{ATT, BA, BARO, BG, Cov, GM, MAG, MOUNT, POS, SG, SOFT, SQUAT, TOFF, VEL, VLAT};
use crate::config::NavConfig;
use nalgebra::{Matrix3, Vector3};
use strapnav_earth::gravity::normal_gravity_dh;
use strapnav_earth::{OMEGA_IE, earth_rate_ned, radii, transport_rate_ned};

/// What F depends on, averaged over the prediction interval.
#[derive(Debug, Clone, Copy)]
pub struct ModelInputs {
    pub lat_rad: f64,
    pub h_m: f64,
    pub v_ned: Vector3<f64>,
    /// Body-to-NED rotation.
    pub c_bn: Matrix3<f64>,
    /// Mean specific force in NED (m/s²).
    pub f_ned: Vector3<f64>,
    /// Mean corrected angular rate ω_ib^b (rad/s).
    pub w_b: Vector3<f64>,
    /// Gyro scale factor in use.
    pub gyro_scale: Vector3<f64>,
    /// White noise densities measured in the IMU's own output (accelerometer m/s/√s, gyro
    /// rad/√s, body axes): vibration the datasheet does not know; the process noise takes the
    /// larger of these and the configured ones.
    pub measured_white: Option<(Vector3<f64>, Vector3<f64>)>,
}

/// The paper profile's loop gains inside the error model (sec. 3), already scaled.
#[derive(Debug, Clone, Copy, Default)]
pub struct LoopGains {
    pub c1: f64,
    pub c2: f64,
    pub k1n: f64,
    pub k2n: f64,
    pub k1e: f64,
    pub k2e: f64,
}

fn put3(f: &mut Sparse, r0: usize, c0: usize, m: &Matrix3<f64>) {
    for i in 0..3 {
        for j in 0..3 {
            f.push(r0 + i, c0 + j, m[(i, j)]);
        }
    }
}

/// ∂ω_en/∂v (1/m).
fn d_transport_dv(lat: f64, h: f64) -> Matrix3<f64> {
    let (r_m, r_n) = radii(lat);
    Matrix3::new(0.0, 1.0 / (r_n + h), 0.0, -1.0 / (r_m + h), 0.0, 0.0, 0.0, -lat.tan() / (r_n + h), 0.0)
}

/// The system matrix F of the error state.
pub fn system_matrix(m: &ModelInputs, cfg: &NavConfig, loops: &LoopGains) -> Sparse {
    let mut f = Sparse::with_capacity(96);
    let (r_m, _) = radii(m.lat_rad);
    let w_ie = earth_rate_ned(m.lat_rad);
    let w_en = transport_rate_ned(m.lat_rad, m.h_m, &m.v_ned);
    let w_in = w_ie + w_en;
    let dwen_dv = d_transport_dv(m.lat_rad, m.h_m);
    // ∂ω_ie/∂(north error in metres)
    let dwie_dn = Vector3::new(-m.lat_rad.sin(), 0.0, -m.lat_rad.cos()) * (OMEGA_IE / (r_m + m.h_m));
    let v_x = m.v_ned.cross_matrix();

    // position: δṗ = δv (plus the paper's vertical loop)
    for k in 0..3 {
        f.push(POS.at(k), VEL.at(k), 1.0);
    }
    f.push(POS.at(2), POS.at(2), -loops.c1);

    // velocity: δv̇ = −[fⁿ×]ψ − C δb_a − [(2ω_ie+ω_en)×]δv + [v×](2δω_ie + δω_en) + δg
    put3(&mut f, VEL.start, ATT.start, &(-m.f_ned.cross_matrix()));
    put3(&mut f, VEL.start, BA.start, &(-m.c_bn));
    let mut fvv = -(2.0 * w_ie + w_en).cross_matrix() + v_x * dwen_dv;
    fvv[(0, 0)] -= loops.k1n;
    fvv[(1, 1)] -= loops.k1e;
    put3(&mut f, VEL.start, VEL.start, &fvv);
    let dv_dn = v_x * (2.0 * dwie_dn);
    for i in 0..3 {
        f.push(VEL.at(i), POS.at(0), dv_dn[i]);
    }
    // gravity falls with height: δg_D = (∂g/∂h) δh = −(∂g/∂h) δD; the loop adds −C2 δD
    f.push(VEL.at(2), POS.at(2), -normal_gravity_dh(m.lat_rad, m.h_m) - loops.c2);

    // attitude: ψ̇ = −[ω_in×]ψ − C D δb_g − C D diag(ω̂) δs − δω_in, D = diag(1/(1+s))
    put3(&mut f, ATT.start, ATT.start, &(-w_in.cross_matrix()));
    let d = Matrix3::from_diagonal(&m.gyro_scale.map(|s| 1.0 / (1.0 + s)));
    put3(&mut f, ATT.start, BG.start, &(-m.c_bn * d));
    if cfg.ekf.estimate_gyro_scale {
        put3(&mut f, ATT.start, SG.start, &(-m.c_bn * d * Matrix3::from_diagonal(&m.w_b)));
    }
    let mut fav = -dwen_dv;
    // the paper's K2 terms stiffen the Schuler coupling
    fav[(0, 1)] -= loops.k2e * dwen_dv[(0, 1)];
    fav[(1, 0)] -= loops.k2n * dwen_dv[(1, 0)];
    put3(&mut f, ATT.start, VEL.start, &fav);
    for i in 0..3 {
        f.push(ATT.at(i), POS.at(0), -dwie_dn[i]);
    }

    // GPS position error: first-order Gauss-Markov
    for (k, tau) in cfg.gps.correlation_times().iter().enumerate() {
        f.push(GM.at(k), GM.at(k), -1.0 / tau);
    }
    f
}

/// Random walk of the gyro scale-factor errors ((fraction)²/s): slow, temperature-driven.
pub const GYRO_SCALE_WALK_PER_S: f64 = 1e-10;
/// Random walk of the residual hard iron (µT²/s): lets the estimate follow a vehicle's slowly
/// changing magnetic signature.
pub const HARD_IRON_WALK_UT2_PER_S: f64 = 1e-4;
/// Random walk of the residual soft iron ((fraction)²/s).
pub const SOFT_IRON_WALK_PER_S: f64 = 1e-9;
/// Random walk of the IMU mounting (rad²/s): a bracket is fixed; what it allows is a settling
/// of (0.03°)² an hour, so that once learnt it stops absorbing heading error.
pub const MOUNTING_WALK_RAD2_PER_S: f64 = 1e-10;
/// Random walk of the suspension's pitch compliance ((rad per m/s²)²/s): a car's springs and
/// load change slowly; (0.01° per m/s²)² an hour.
pub const SQUAT_WALK_PER_S: f64 = 1e-11;
/// Random walk of the GPS time offset (s²/s): a logger's delay is nearly constant; (6 ms)² an
/// hour.
pub const TIME_OFFSET_WALK_S2_PER_S: f64 = 1e-8;
/// The share of the baro noise variance the paper's vertical loop passes into height and vD
/// (its error is low-pass filtered by the loop: (0.2)² of the white noise per unit gain).
pub const BARO_LOOP_NOISE_SHARE: f64 = 0.04;

/// Discrete process noise over `dt` (s): sensor white noise rotated into NED, bias random
/// walks, the GPS Gauss-Markov driving noise for the given per-axis σ (m), the baro bias walk.
pub fn process_noise(m: &ModelInputs, cfg: &NavConfig, dt: f64, gm_sigma_ned: &Vector3<f64>, loops: &LoopGains) -> Cov {
    let mut q = Cov::zeros();
    let c = &m.c_bn;
    let imu = &cfg.imu;
    let d2r = |v: [f64; 3]| Vector3::from(v).map(f64::to_radians);
    let sq = |v: Vector3<f64>| v.component_mul(&v);
    let (mut va, mut vg) = (sq(Vector3::from(imu.accel_white_m_s_sqrt_s)), sq(d2r(imu.gyro_white_deg_sqrt_s)));
    if let Some((a, g)) = &m.measured_white {
        va = va.sup(&sq(*a));
        vg = vg.sup(&sq(*g));
    }
    let extra_v = cfg.ekf.velocity_noise_m_s_sqrt_s.powi(2);
    let extra_a = cfg.ekf.attitude_noise_deg_sqrt_s.to_radians().powi(2);
    let qv = c * Matrix3::from_diagonal(&va) * c.transpose() + Matrix3::identity() * extra_v;
    let qa = c * Matrix3::from_diagonal(&vg) * c.transpose() + Matrix3::identity() * extra_a;
    q.fixed_view_mut::<3, 3>(VEL.start, VEL.start).copy_from(&(qv * dt));
    q.fixed_view_mut::<3, 3>(ATT.start, ATT.start).copy_from(&(qa * dt));
    let wg = sq(d2r(imu.gyro_bias_walk_deg_s_sqrt_s));
    let wa = sq(Vector3::from(imu.accel_bias_walk_m_s2_sqrt_s));
    for k in 0..3 {
        q[(BG.at(k), BG.at(k))] = wg[k] * dt;
        q[(BA.at(k), BA.at(k))] = wa[k] * dt;
        q[(SG.at(k), SG.at(k))] = GYRO_SCALE_WALK_PER_S * dt;
        q[(GM.at(k), GM.at(k))] = 2.0 * gm_sigma_ned[k].powi(2) / cfg.gps.correlation_times()[k] * dt;
        q[(MAG.at(k), MAG.at(k))] = HARD_IRON_WALK_UT2_PER_S * dt;
    }
    for k in 0..SOFT.len {
        q[(SOFT.at(k), SOFT.at(k))] = SOFT_IRON_WALK_PER_S * dt;
    }
    for k in 0..MOUNT.len {
        q[(MOUNT.at(k), MOUNT.at(k))] = MOUNTING_WALK_RAD2_PER_S * dt;
    }
    q[(TOFF.start, TOFF.start)] = TIME_OFFSET_WALK_S2_PER_S * dt;
    if cfg.nhc.enabled && cfg.nhc.pitch_per_accel_sigma_deg_s2 > 0.0 {
        q[(SQUAT.start, SQUAT.start)] = SQUAT_WALK_PER_S * dt;
    }
    // (estimated only by the closed-loop filter, and only when asked for: else it stays 0)
    if cfg.estimates_velocity_lag() {
        q[(VLAT.start, VLAT.start)] = TIME_OFFSET_WALK_S2_PER_S * dt;
    }
    q[(BARO.start, BARO.start)] = cfg.baro.bias_walk_m_sqrt_s.powi(2) * dt;
    // the paper's vertical loop feeds baro noise into height and vD
    if loops.c1 != 0.0 || loops.c2 != 0.0 {
        let rb = cfg.baro.noise_m.powi(2) * BARO_LOOP_NOISE_SHARE;
        q[(POS.at(2), POS.at(2))] += loops.c1 * loops.c1 * rb * dt;
        q[(VEL.at(2), VEL.at(2))] += loops.c2 * loops.c2 * rb * dt;
    }
    q
}
