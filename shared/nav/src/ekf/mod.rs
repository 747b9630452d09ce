//! The filter stage (paper sec. 5, extended): a 32-state error-state EKF over the strapdown's
//! states. It propagates the error estimate and its covariance with Φ = I + FΔt + F²Δt²/2,
//! fuses GPS position/velocity (lever arm, correlated error state), baro height (bias state),
//! magnetic heading (hard- and soft-iron states), and, for a car, the non-holonomic constraint
//! in the vehicle's axes (the IMU's mounting: two states) and zero velocity/rate updates at
//! stops, each behind an innovation gate in σ; the GPS time offset is a state too. Its corrections are the
//! control signals u of eq. 17: the full estimate for the closed-loop filter, the paper's
//! fractions for the `paper` filter. A correction made at t is applied by the strapdown at its
//! first epoch ≥ t + D and taken out of the estimate at that same epoch here, so the estimate
//! always describes the states the strapdown actually publishes.
//!
//! The covariance is predicted on a fixed event-time schedule (`ekf.predict_interval_s`, the
//! IMU's quantities averaged over it); a measurement in between is fused against the latest
//! prediction, at most one interval old — for a car's dynamics the gain hardly notices, and the
//! filter's cost no longer grows with the number of sensors.

pub mod aiding;
pub mod checkpoint;
mod course;
mod faults;
pub mod mag_noise;
mod measurements;
pub mod model;
pub mod sparse;
pub mod state;
pub mod update;

use crate::config::{FilterKind, NavConfig};
use crate::mag_aiding::MagCalibration;
use crate::messages::{EkfOutput, Faults, HeadingSource, InsCorrection, InsPhase, InsState, OutputLead};
use model::{LoopGains, ModelInputs};
use nalgebra::Vector3;
use state::{ATT, BA, BARO, BG, Block, Cov, GM, MAG, MOUNT, POS, SG, SOFT, SQUAT, StateVec, TOFF, VEL, VLAT};
use std::collections::VecDeque;
use strapnav_earth::gravity::normal_gravity;
use strapnav_earth::magnetic::{CivilDate, MagneticField, magnetic_field};
use update::{FilterError, Outcome, ScalarObs, check_covariance, scalar_update};

/// The smallest 1-σ a GPS fix's position is taken with (m): a receiver reporting less (an RTK
/// fix, or a bogus 0) would make the filter trust it beyond the INS's own consistency.
pub const MIN_POSITION_SIGMA_M: f64 = 0.05;
/// The smallest 1-σ a GPS fix's velocity is taken with (m/s), for the same reason.
pub const MIN_VELOCITY_SIGMA_M_S: f64 = 0.01;
/// The smallest share of the GPS error taken as correlated when the height reference's σ is
/// derived from it (keeps the division finite for `gps.correlated_fraction` = 0).
pub const MIN_CORRELATED_FRACTION: f64 = 0.01;

/// How far a measurement may be from the newest INS state (ns of event time): in event-time
/// order it is never older and at most one IMU period newer; live, a source that stalled
/// longer, or a measurement whose states were lost, is skipped.
pub const MAX_MEASUREMENT_AGE_NS: i64 = 500_000_000;

/// What the filter counted.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EkfStats {
    pub initialisations: u64,
    pub predictions: u64,
    pub gps_fused: u64,
    pub gps_rejected: u64,
    pub gps_resets: u64,
    pub gps_velocity_rejected: u64,
    /// fixes whose positions were rejected but whose velocity, agreeing with the INS, was fused
    pub gps_velocity_only: u64,
    pub baro_fused: u64,
    pub baro_rejected: u64,
    pub mag_fused: u64,
    pub mag_rejected: u64,
    pub nhc_fused: u64,
    pub nhc_rejected: u64,
    pub zupt_fused: u64,
    pub zupt_rejected: u64,
    pub filter_errors: u64,
    /// measurements too old for the newest INS state (a live source stalled), skipped
    pub stale_measurements: u64,
    /// measurements far ahead of the newest INS state (the states between were lost: a live
    /// queue overflowed), skipped
    pub measurements_without_state: u64,
    /// gaps in the INS states longer than [`MAX_MEASUREMENT_AGE_NS`] (states lost on the way);
    /// the covariance is predicted across each
    pub ins_gaps: u64,
    /// restarts resumed from a checkpoint
    pub resumes: u64,
    /// corrections the strapdown applied later than t + D (live, under load); each is taken
    /// out of the error state only when an INS state shows it applied
    pub late_corrections: u64,
    /// GPS fixes whose velocity repeated the previous fix's while the position moved (frozen)
    pub gps_velocity_frozen: u64,
    /// baro readings not fused because the sensor repeats itself (frozen)
    pub baro_frozen: u64,
    /// baro bias re-estimated after a step (heights rejected for `baro.rebias_after_s`)
    pub baro_rebiased: u64,
    /// magnetometer readings whose field strength or dip is off the World Magnetic Model
    pub mag_disturbed: u64,
    /// magnetometer readings not fused while the IMU was distrusted (its attitude a guess)
    pub mag_imu_held: u64,
    /// INS height found wrong (baro rejected for long, GPS height agreeing with the baro):
    /// its variance opened to the barometer
    pub height_reopened: u64,
    /// heading set from the GPS course (unknown before, or found wrong)
    pub heading_resets: u64,
    /// the latest estimates of the GPS time offset (s: how much later than the IMU's clock
    /// the GPS stamps its fixes) and of the IMU mounting (roll, pitch, yaw from the vehicle,
    /// deg)
    pub gps_time_offset_s: f64,
    /// estimated lag of the GPS velocity behind its position, beyond `gps.velocity_latency_s` (s)
    pub gps_velocity_latency_s: f64,
    pub mounting_deg: [f64; 3],
    /// the suspension's pitch per m/s² of longitudinal acceleration (deg per m/s²), as
    /// configured plus as estimated
    pub pitch_per_accel_deg_s2: f64,
    /// the magnetometer's noise as its readings show it (µT per axis; 0: none measured)
    pub mag_noise_ut: [f64; 3],
}

#[derive(Debug, Clone, Copy, Default)]
struct Accum {
    n: u32,
    sum_f_ned: Vector3<f64>,
    sum_w_b: Vector3<f64>,
    /// sum of the rates' squares (rad²/s²): their scatter within the interval
    sum_w_b2: Vector3<f64>,
    /// sums of the body specific force and its squares: its scatter
    sum_f_b: Vector3<f64>,
    sum_f_b2: Vector3<f64>,
    /// time the strapdown mechanized on held values (s)
    held_s: f64,
}

/// Time constant of the running mean of the IMU's measured white noise (s).
pub const WHITE_NOISE_AVERAGING_S: f64 = 2.0;

/// How long a fault seen in one measurement keeps its sensor flagged without a good one (ns).
pub const FAULT_FLAG_HOLD_NS: i64 = 1_000_000_000;

/// Per aiding sensor, when its latest fault was seen and how long it stays flagged.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct FaultState {
    pub gps_until_ns: Option<i64>,
    pub baro_until_ns: Option<i64>,
    pub mag_until_ns: Option<i64>,
    /// consecutive identical baro readings, and the last one
    pub baro_repeats: u32,
    /// consecutive reading pairs seen outside a frozen run, and how many were identical: how
    /// often this sensor repeats by chance (its resolution against its noise)
    pub baro_pairs: u64,
    pub baro_equal_pairs: u64,
    pub last_pressure_pa: Option<f64>,
    /// the first of the current run of rejected baro heights
    pub first_baro_rejection_ns: Option<i64>,
    /// the last fix's velocity and position (a frozen velocity repeats while the position moves)
    pub last_gps_velocity: Option<(Vector3<f64>, strapnav_earth::Geodetic)>,
    /// the last usable fix's height above the INS's (m, up) and its 1-σ: what arbitrates
    /// between a stepped barometer and a wrong INS height
    pub last_gps_height: Option<(i64, f64, f64)>,
}

/// The IMU-to-vehicle rotation `nhc.mounting_deg` gives.
fn configured_mount(cfg: &NavConfig) -> nalgebra::Rotation3<f64> {
    let [r, p, y] = cfg.nhc.mounting_deg.map(f64::to_radians);
    nalgebra::Rotation3::from_euler_angles(r, p, y)
}

/// The INS part of the error state as a correction.
pub(crate) fn correction_of(x: &StateVec) -> InsCorrection {
    let b = |blk: Block| Vector3::new(x[blk.at(0)], x[blk.at(1)], x[blk.at(2)]);
    InsCorrection {
        d_pos_ned: b(POS),
        d_vel_ned: b(VEL),
        d_att: b(ATT),
        d_gyro_bias: b(BG),
        d_accel_bias: b(BA),
        d_gyro_scale: b(SG),
    }
}

pub(crate) fn subtract(x: &mut StateVec, c: &InsCorrection) {
    for (blk, v) in [
        (POS, c.d_pos_ned),
        (VEL, c.d_vel_ned),
        (ATT, c.d_att),
        (BG, c.d_gyro_bias),
        (BA, c.d_accel_bias),
        (SG, c.d_gyro_scale),
    ] {
        for k in 0..3 {
            x[blk.at(k)] -= v[k];
        }
    }
}

pub struct Ekf {
    cfg: NavConfig,
    date: CivilDate,
    delay_ns: i64,
    interval_ns: i64,
    active: bool,
    align_epoch: u32,
    x: StateVec,
    p: Cov,
    t_p: i64,
    next_predict_ns: i64,
    acc: Accum,
    last_mean_w_b: Vector3<f64>,
    /// 1-σ of that mean from the samples' scatter (rad/s)
    last_mean_w_sigma: f64,
    /// white noise densities seen in the IMU's output (accelerometer, gyro; running means)
    measured_white: Option<(Vector3<f64>, Vector3<f64>)>,
    /// mean specific force over the last prediction interval (NED, m/s²)
    last_mean_f_ned: Vector3<f64>,
    /// mean specific force over the last prediction interval (body, m/s²) and its samples
    last_mean_f_b: Vector3<f64>,
    last_interval_n: u32,
    ins: Option<InsState>,
    /// corrections sent and not yet seen applied: (apply at, seq, correction)
    pending: VecDeque<(i64, u64, InsCorrection)>,
    /// the last late correction counted (each is counted once)
    late_counted: Option<u64>,
    gm: Vector3<f64>,
    gm_sigma: Vector3<f64>,
    mag_bias: Vector3<f64>,
    /// estimated residual soft iron [d, e] of the body's horizontal plane (see [`SOFT`])
    mag_soft: [f64; 2],
    /// estimated IMU-to-vehicle rotation (see [`MOUNT`])
    mount: nalgebra::Rotation3<f64>,
    /// estimated GPS time offset (s, see [`TOFF`])
    time_offset_s: f64,
    /// the GPS velocity's estimated lag behind its position, beyond the configured (s)
    velocity_lag_s: f64,
    /// the suspension's pitch compliance (rad per m/s²; configured + estimated, see [`SQUAT`])
    squat_rad_per_m_s2: f64,
    mag_cal: MagCalibration,
    baro_bias: Option<f64>,
    field: Option<MagneticField>,
    last_mag_ns: Option<i64>,
    /// the magnetometer's white noise as its readings show it
    mag_noise: mag_noise::MagNoise,
    last_gps_ns: Option<i64>,
    consecutive_gps_rejections: u32,
    /// event time of the first of the current run of rejected fixes
    first_gps_rejection_ns: Option<i64>,
    seq: u64,
    out: Vec<EkfOutput>,
    epoch_flags: (bool, bool),
    /// resumed from a checkpoint; the next INS state finishes it
    resuming: bool,
    pub(crate) faults: FaultState,
    /// something has given the heading (magnetometer, GPS course): else the first straight
    /// drive's course sets it
    heading_observed: bool,
    /// consecutive fixes whose course disagrees with the INS heading and velocity
    course_disagreements: u32,
    /// the record for the smoother, when one was asked for (see [`crate::smoother`])
    smoothing: Option<Box<crate::smoother::SmootherLog>>,
    pub stats: EkfStats,
}

impl Ekf {
    pub fn new(cfg: &NavConfig, date: CivilDate) -> Self {
        let hs = cfg.gps.default_hacc_m * cfg.gps.correlated_fraction.sqrt();
        let vs = cfg.gps.default_vacc_m * cfg.gps.correlated_fraction.sqrt();
        Self {
            cfg: cfg.clone(),
            date,
            delay_ns: cfg.correction_delay_ns(),
            interval_ns: crate::config::duration_ns(cfg.ekf.predict_interval_s),
            active: false,
            align_epoch: 0,
            x: StateVec::zeros(),
            p: Cov::zeros(),
            t_p: 0,
            next_predict_ns: 0,
            acc: Accum::default(),
            last_mean_w_b: Vector3::zeros(),
            last_mean_w_sigma: 0.0,
            measured_white: None,
            last_mean_f_ned: Vector3::zeros(),
            last_mean_f_b: Vector3::zeros(),
            last_interval_n: 0,
            ins: None,
            pending: VecDeque::new(),
            late_counted: None,
            gm: Vector3::zeros(),
            gm_sigma: Vector3::new(hs, hs, vs),
            mag_bias: Vector3::zeros(),
            mag_soft: [0.0; 2],
            mount: configured_mount(cfg),
            time_offset_s: 0.0,
            velocity_lag_s: 0.0,
            squat_rad_per_m_s2: cfg.nhc.pitch_per_accel_deg_s2.to_radians(),
            mag_cal: MagCalibration::from_config(cfg.mag.hard_iron_ut, cfg.mag.soft_iron),
            baro_bias: None,
            field: None,
            last_mag_ns: None,
            mag_noise: mag_noise::MagNoise::default(),
            last_gps_ns: None,
            consecutive_gps_rejections: 0,
            first_gps_rejection_ns: None,
            seq: 0,
            out: Vec::new(),
            epoch_flags: (false, false),
            resuming: false,
            faults: FaultState::default(),
            heading_observed: false,
            course_disagreements: 0,
            smoothing: None,
            stats: EkfStats::default(),
        }
    }

    /// Record every epoch for a smoother from now on (offline: it keeps ~12 KB per epoch).
    pub fn record_for_smoothing(&mut self) {
        self.smoothing.get_or_insert_with(Box::default);
    }

    /// The smoother's record so far, ended with the current estimate; None unless asked for.
    pub fn take_smoother_log(&mut self) -> Option<crate::smoother::SmootherLog> {
        let mut log = self.smoothing.take()?;
        log.finish(&self.x, &self.p);
        Some(*log)
    }

    /// The estimate is about to jump where no linear model follows it (a heading set afresh, a
    /// resumed checkpoint): the smoother does not carry information across. A re-anchored
    /// position or a re-biased barometer is a linear jump, which the backward pass crosses
    /// like an update (it bridges the outage that ended in it).
    pub(crate) fn smoother_reset(&mut self) {
        if let Some(l) = self.smoothing.as_deref_mut() {
            l.reset();
        }
    }

    /// Outputs produced since the last call, in order.
    pub fn take_outputs(&mut self) -> std::vec::Drain<'_, EkfOutput> {
        self.out.drain(..)
    }

    /// True once initialised on an aligned strapdown.
    pub fn is_active(&self) -> bool {
        self.active
    }

    /// Current error-state covariance (tests and diagnostics).
    pub fn covariance(&self) -> &Cov {
        &self.p
    }

    /// Current nominal GPS error, magnetometer hard iron and baro bias estimates.
    pub fn auxiliary_estimates(&self) -> (Vector3<f64>, Vector3<f64>, Option<f64>) {
        (self.gm + Vector3::new(self.x[GM.at(0)], self.x[GM.at(1)], self.x[GM.at(2)]), self.mag_bias, self.baro_bias)
    }

    /// Current estimate of the GPS time offset (s): how much later than the IMU's clock the
    /// GPS stamps its fixes.
    pub fn time_offset_estimate(&self) -> f64 {
        self.time_offset_s + self.x[TOFF.start]
    }

    /// Current estimate of the IMU mounting: roll, pitch, yaw (rad) of the IMU's axes from the
    /// vehicle's (see [`state::MOUNT`]).
    pub fn mounting_estimate(&self) -> Vector3<f64> {
        let d = Vector3::new(0.0, self.x[MOUNT.at(0)], self.x[MOUNT.at(1)]);
        let (r, p, y) = (self.mount * nalgebra::Rotation3::new(d)).euler_angles();
        Vector3::new(r, p, y)
    }

    /// Current estimate of the horizontal soft iron [d, e] (see [`state::SOFT`]).
    pub fn soft_iron_estimate(&self) -> [f64; 2] {
        std::array::from_fn(|k| self.mag_soft[k] + self.x[SOFT.at(k)])
    }

    fn declination(&self) -> f64 {
        self.cfg.declination_rad(self.field.as_ref())
    }

    /// The inputs distrusted at `t_ns`: the aiding sensors' recent faults, and the IMU's as
    /// the last state said.
    pub fn faults_at(&self, t_ns: i64) -> Faults {
        let on = |u: Option<i64>| u.is_some_and(|u| t_ns <= u);
        let f = &self.faults;
        Faults::NONE
            .with(Faults::GPS, on(f.gps_until_ns))
            .with(Faults::BARO, on(f.baro_until_ns))
            .with(Faults::MAG, on(f.mag_until_ns))
            | self.ins.map_or(Faults::NONE, |s| s.faults)
    }

    fn gps_present(&self, t_ns: i64) -> bool {
        self.cfg.gps_present(self.last_gps_ns, t_ns)
    }

    fn initialise(&mut self, s: &InsState) {
        if let Some(l) = self.smoothing.as_deref_mut() {
            l.close(&self.x, &self.p, None);
        }
        let c = &self.cfg;
        self.stats.initialisations += 1;
        self.active = true;
        self.align_epoch = s.align_epoch;
        self.x = StateVec::zeros();
        let mut d = StateVec::zeros();
        let set = |d: &mut StateVec, blk: Block, v: [f64; 3]| {
            for k in 0..blk.len {
                d[blk.at(k)] = v[k] * v[k];
            }
        };
        let ps = c.ekf.initial_position_sigma_m;
        // what the alignment knows: levelled at a stop or in motion; heading from the
        // magnetometer, the GPS course, or nothing
        let in_motion = s.align_s <= 0.0;
        let tilt = if in_motion { c.align.in_motion_tilt_sigma_deg } else { c.align.tilt_sigma_deg }.to_radians();
        let head = match s.heading_source {
            HeadingSource::Magnetometer => c.align.heading_sigma_deg,
            HeadingSource::Course => c.align.course_heading_sigma_deg,
            HeadingSource::Unknown => c.align.unknown_heading_sigma_deg,
        }
        .to_radians();
        self.heading_observed = s.heading_source != HeadingSource::Unknown;
        self.course_disagreements = 0;
        let vs = if in_motion {
            c.ekf.initial_velocity_sigma_m_s.max(c.gps.default_sacc_m_s * 2.0)
        } else {
            c.ekf.initial_velocity_sigma_m_s
        };
        set(&mut d, POS, [ps; 3]);
        set(&mut d, VEL, [vs; 3]);
        set(&mut d, ATT, [tilt, tilt, head]);
        set(&mut d, BG, [c.imu.gyro_bias_sigma_rad_s; 3]);
        set(&mut d, BA, c.imu.accel_bias_sigma_m_s2);
        if c.ekf.estimate_gyro_scale {
            set(&mut d, SG, c.imu.gyro_scale_sigma);
        }
        set(&mut d, GM, self.gm_sigma.into());
        if c.mag.enabled && c.mag.estimate_hard_iron {
            set(&mut d, MAG, [c.mag.hard_iron_sigma_ut; 3]);
        }
        if c.mag.enabled && c.mag.estimate_soft_iron {
            set(&mut d, SOFT, [c.mag.soft_iron_sigma; 3]);
        }
        // the paper's method has neither the mounting nor the time offset. Its filter learns
        // the mounting's pitch (a pitched IMU turns the vertical constraint into a lie: a real
        // phone mount at −4°, 15 s outage drift 32 m without it) but not its yaw or the time
        // offset, into which its partly fed-back errors leak (20 seeds of the paper scenario:
        // a yaw mounting "found" 15° off, east outage drift 1.8 → 3.2 m)
        if c.nhc.enabled {
            let m = c.nhc.mounting_sigma_deg.to_radians();
            let yaw = if c.filter == FilterKind::Eskf { m } else { 0.0 };
            set(&mut d, MOUNT, [m, yaw, 0.0]);
        }
        let (toff, vlat) = self.timing_sigmas();
        set(&mut d, TOFF, [toff; 3]);
        set(&mut d, VLAT, [vlat; 3]);
        if c.nhc.enabled {
            set(&mut d, SQUAT, [c.nhc.pitch_per_accel_sigma_deg_s2.to_radians(); 3]);
        }
        // the height reference came from the GPS heights averaged over the coarse alignment,
        // whose error is the receiver's vertical error: that is the baro bias's uncertainty
        let vacc =
            c.gps.default_vacc_m.max(self.gm_sigma.z / c.gps.correlated_fraction.max(MIN_CORRELATED_FRACTION).sqrt());
        d[POS.at(2)] = vacc * vacc;
        d[BARO.start] = vacc * vacc;
        self.p = Cov::from_diagonal(&d);
        self.t_p = s.t_ns;
        self.next_predict_ns = s.t_ns + self.interval_ns;
        self.acc = Accum::default();
        self.pending.clear();
        self.gm = Vector3::zeros();
        self.mag_bias = Vector3::zeros();
        self.mag_soft = [0.0; 2];
        self.mount = configured_mount(c);
        self.time_offset_s = 0.0;
        self.velocity_lag_s = 0.0;
        self.squat_rad_per_m_s2 = c.nhc.pitch_per_accel_deg_s2.to_radians();
        self.baro_bias = s.baro_reference_m.map(|b| b - s.pos.h_m);
        if self.field.is_none() {
            self.field = magnetic_field(&s.pos, self.date).ok();
        }
        self.consecutive_gps_rejections = 0;
        self.first_gps_rejection_ns = None;
        if let Some(l) = self.smoothing.as_deref_mut() {
            l.open(s.t_ns, &self.x, &self.p, true);
        }
    }

    fn loop_gains(&self, t_ns: i64) -> LoopGains {
        if self.cfg.filter != FilterKind::Paper {
            return LoopGains::default();
        }
        let p = &self.cfg.paper;
        let gps = self.gps_present(t_ns);
        let gain = self.loop_gain(gps);
        let baro = self.cfg.baro.enabled && self.baro_bias.is_some();
        LoopGains {
            c1: if baro { gain * p.c1 } else { 0.0 },
            c2: if baro { gain * p.c2 } else { 0.0 },
            k1n: if gps { p.k1n } else { 0.0 },
            k2n: if gps { p.k2n } else { 0.0 },
            k1e: if gps { p.k1e } else { 0.0 },
            k2e: if gps { p.k2e } else { 0.0 },
        }
    }

    /// The paper's loop-gain multiplier now (1 before any INS state).
    fn loop_gain(&self, gps_present: bool) -> f64 {
        match &self.ins {
            Some(s) => self.cfg.loop_gain(gps_present, s.stationary, s.w_b.z),
            None => 1.0,
        }
    }

    fn predict_to(&mut self, t_ns: i64) {
        let Some(s) = self.ins else { return };
        if t_ns <= self.t_p {
            return;
        }
        let dt = crate::time::dt_s(self.t_p, t_ns);
        let c_bn = s.q_bn.to_rotation_matrix().into_inner();
        let (f_ned, w_b) = if self.acc.n > 0 {
            (self.acc.sum_f_ned / self.acc.n as f64, self.acc.sum_w_b / self.acc.n as f64)
        } else {
            (c_bn * s.f_b, s.w_b)
        };
        self.measure_white(dt);
        let m = ModelInputs {
            measured_white: self.measured_white.filter(|_| self.cfg.ekf.adapt_imu_noise),
            lat_rad: s.pos.lat_rad,
            h_m: s.pos.h_m,
            v_ned: s.vel_ned,
            c_bn,
            f_ned,
            w_b,
            gyro_scale: s.gyro_scale,
        };
        let loops = self.loop_gains(t_ns);
        let f = model::system_matrix(&m, &self.cfg, &loops);
        let a = f.transition_minus_identity(dt);
        if let Some(l) = self.smoothing.as_deref_mut() {
            l.close(&self.x, &self.p, Some(&a));
        }
        self.x = a.apply_plus_identity(&self.x);
        let mut q = model::process_noise(&m, &self.cfg, dt, &self.gm_sigma, &loops);
        if self.acc.held_s > 0.0 {
            // held rates and specific forces (a gap, a railed channel) are guesses: the attitude
            // and velocity errors walk by their σ over each second held, the position by the
            // velocity's walk integrated (white acceleration of density σ² over T: T, T²/2, T³/3)
            let (w, f) = (self.cfg.imu.hold_rate_sigma_deg_s.to_radians(), self.cfg.imu.hold_accel_sigma_m_s2);
            let t = self.acc.held_s;
            for k in 0..3 {
                let (a, v, p) = (ATT.at(k), VEL.at(k), POS.at(k));
                q[(a, a)] += w * w * t;
                q[(v, v)] += f * f * t;
                q[(p, p)] += f * f * t * t * t / 3.0;
                q[(p, v)] += f * f * t * t / 2.0;
                q[(v, p)] += f * f * t * t / 2.0;
            }
        }
        let p = a.congruence_plus_identity(&self.p) + q;
        self.p = (p + p.transpose()) * 0.5;
        if let Some(l) = self.smoothing.as_deref_mut() {
            l.open(t_ns, &self.x, &self.p, false);
        }
        // the nominal GPS error decays like the process it models
        for (g, tau) in self.gm.iter_mut().zip(self.cfg.gps.correlation_times()) {
            *g *= (-dt / tau).exp();
        }
        // how well the interval's mean rate is known: the samples' scatter (vibration) over √n
        self.last_mean_w_sigma = if self.acc.n > 1 {
            let n = f64::from(self.acc.n);
            let var = (self.acc.sum_w_b2 / n - w_b.component_mul(&w_b)).map(|v| v.max(0.0));
            (var.max() / n).sqrt()
        } else {
            0.0
        };
        self.t_p = t_ns;
        self.last_mean_w_b = w_b;
        self.last_mean_f_ned = f_ned;
        self.last_mean_f_b = if self.acc.n > 0 { self.acc.sum_f_b / f64::from(self.acc.n) } else { s.f_b };
        self.last_interval_n = self.acc.n;
        self.acc = Accum::default();
        self.stats.predictions += 1;
        if let Err(e) = check_covariance(&self.p) {
            self.recover(e, &s);
        }
    }

    /// The IMU's white noise as its output shows it over the interval (`dt` s): each sample's
    /// scatter about the interval's mean, times √(sample interval), averaged over ~2 s. An
    /// engine's and the road's vibration is in it, which is what the process noise must
    /// carry (a datasheet's figures are for a sensor on a bench).
    fn measure_white(&mut self, dt: f64) {
        let a = &self.acc;
        if a.n < 3 || dt.is_nan() || dt <= 0.0 {
            return;
        }
        let n = f64::from(a.n);
        let sample_dt = dt / n;
        let density = |sum: &Vector3<f64>, sum2: &Vector3<f64>| {
            let mean = sum / n;
            (sum2 / n - mean.component_mul(&mean)).map(|v| (v.max(0.0) * n / (n - 1.0) * sample_dt).sqrt())
        };
        let now = (density(&a.sum_f_b, &a.sum_f_b2), density(&a.sum_w_b, &a.sum_w_b2));
        let gain = (dt / WHITE_NOISE_AVERAGING_S).min(1.0);
        self.measured_white = Some(match self.measured_white {
            Some((f, w)) => (f + (now.0 - f) * gain, w + (now.1 - w) * gain),
            None => now,
        });
    }

    /// A covariance that can no longer be one: start the filter again from this state.
    fn recover(&mut self, _e: FilterError, s: &InsState) {
        self.stats.filter_errors += 1;
        let field = self.field.take();
        self.initialise(s);
        self.field = field;
    }

    /// Fuse observations one by one; returns (fused, rejected).
    fn fuse(&mut self, obs: &[ScalarObs], gate: f64) -> (u32, u32) {
        let (mut fused, mut rejected) = (0, 0);
        for o in obs {
            match scalar_update(&mut self.x, &mut self.p, o, gate) {
                Ok(Outcome::Fused { .. }) => fused += 1,
                Ok(Outcome::Rejected { .. }) => rejected += 1,
                Err(_) => {
                    self.stats.filter_errors += 1;
                    rejected += 1;
                }
            }
        }
        (fused, rejected)
    }

    /// An INS state (every IMU epoch).
    pub fn on_ins(&mut self, s: &InsState) {
        if matches!(s.phase, InsPhase::Waiting | InsPhase::Coarse) {
            self.active = false;
            self.ins = Some(*s);
            return;
        }
        if !self.active || s.align_epoch != self.align_epoch {
            self.ins = Some(*s);
            self.initialise(s);
            self.emit(s.t_ns);
            return;
        }
        self.finish_resume(s);
        if self.ins.is_some_and(|p| s.t_ns - p.t_ns > MAX_MEASUREMENT_AGE_NS) {
            self.stats.ins_gaps += 1;
        }
        self.acc.n += 1;
        self.acc.sum_f_ned += s.q_bn * s.f_b;
        self.acc.sum_w_b += s.w_b;
        self.acc.sum_w_b2 += s.w_b.component_mul(&s.w_b);
        self.acc.sum_f_b += s.f_b;
        self.acc.sum_f_b2 += s.f_b.component_mul(&s.f_b);
        self.acc.held_s += s.held_s;
        self.ins = Some(*s);
        let periodic = s.t_ns >= self.next_predict_ns;
        if periodic {
            self.predict_to(s.t_ns);
        }
        // a correction leaves the error state when the INS state shows it applied: at t + D in
        // replay, later when a live strapdown received it late (counted)
        while let Some(&(at, seq, c)) = self.pending.front() {
            if s.applied_through < seq {
                if at <= s.t_ns && self.late_counted.is_none_or(|k| k != seq) {
                    self.stats.late_corrections += 1;
                    self.late_counted = Some(seq);
                }
                break;
            }
            self.pending.pop_front();
            subtract(&mut self.x, &c);
            if let Some(l) = self.smoothing.as_deref_mut() {
                l.applied(s.t_ns, &c);
            }
        }
        if periodic {
            self.next_predict_ns = s.t_ns + self.interval_ns;
            self.vehicle_aiding(s);
            self.emit(s.t_ns);
        }
    }

    /// Inject the filter-owned states, send the INS correction not yet sent, report 1-σ.
    fn emit(&mut self, t_ns: i64) {
        let before = self.smoothing.is_some().then_some(self.x);
        for k in 0..3 {
            self.gm[k] += self.x[GM.at(k)];
            self.x[GM.at(k)] = 0.0;
            self.mag_bias[k] += self.x[MAG.at(k)];
            self.x[MAG.at(k)] = 0.0;
        }
        for k in 0..SOFT.len {
            self.mag_soft[k] += self.x[SOFT.at(k)];
            self.x[SOFT.at(k)] = 0.0;
        }
        self.time_offset_s += self.x[TOFF.start];
        self.x[TOFF.start] = 0.0;
        self.velocity_lag_s += self.x[VLAT.start];
        self.x[VLAT.start] = 0.0;
        self.squat_rad_per_m_s2 += self.x[SQUAT.start];
        self.x[SQUAT.start] = 0.0;
        let d_mount = Vector3::new(0.0, self.x[MOUNT.at(0)], self.x[MOUNT.at(1)]);
        if d_mount != Vector3::zeros() {
            self.mount *= nalgebra::Rotation3::new(d_mount);
            self.x[MOUNT.at(0)] = 0.0;
            self.x[MOUNT.at(1)] = 0.0;
        }
        if let Some(b) = &mut self.baro_bias {
            *b += self.x[BARO.start];
        }
        self.x[BARO.start] = 0.0;
        if let (Some(l), Some(before)) = (self.smoothing.as_deref_mut(), before) {
            l.neutral(&(self.x - before));
        }

        let mut remaining = self.x;
        for (_, _, c) in &self.pending {
            subtract(&mut remaining, c);
        }
        let remaining = correction_of(&remaining);
        let (u, offset) = match self.cfg.filter {
            FilterKind::Eskf => (remaining, InsCorrection::default()),
            FilterKind::Paper => {
                // our reading of eqs. 17–21: position, heading and the sensor errors are
                // corrected in full (eqs. 20, 21); velocity and the tilt through the control
                // signals u = k·δx̂ (k_NKF, k_EKF, k_DKF; roll/pitch k_att), the rest of them only
                // in the published solution
                let p = &self.cfg.paper;
                let g = self.loop_gain(self.gps_present(t_ns));
                let k = Vector3::new(p.k_nkf, p.k_ekf, p.k_dkf) * g;
                let k_att = (p.k_att * g).min(1.0);
                let u = InsCorrection {
                    d_vel_ned: remaining.d_vel_ned.component_mul(&k),
                    d_att: Vector3::new(remaining.d_att.x * k_att, remaining.d_att.y * k_att, remaining.d_att.z),
                    ..remaining
                };
                let rest = InsCorrection {
                    d_vel_ned: remaining.d_vel_ned - u.d_vel_ned,
                    d_att: remaining.d_att - u.d_att,
                    ..Default::default()
                };
                (u, rest)
            }
        };
        let lead = self.output_lead();
        if let Some(l) = self.smoothing.as_deref_mut() {
            l.offset(t_ns + self.delay_ns, &offset);
            l.lead(t_ns + self.delay_ns, &lead);
        }
        self.seq += 1;
        if !u.is_zero() {
            self.pending.push_back((t_ns + self.delay_ns, self.seq, u));
        }
        let sd = |blk: Block| {
            Vector3::new(
                self.p[(blk.at(0), blk.at(0))].sqrt(),
                self.p[(blk.at(1), blk.at(1))].sqrt(),
                self.p[(blk.at(2), blk.at(2))].sqrt(),
            )
        };
        let (std_pos, std_vel) = if lead.s > 0.0 { self.led_sigmas(&lead) } else { (sd(POS), sd(VEL)) };
        let (fused, rejected) = std::mem::take(&mut self.epoch_flags);
        self.stats.gps_time_offset_s = self.time_offset_s;
        self.stats.gps_velocity_latency_s = self.velocity_lag_s;
        self.stats.pitch_per_accel_deg_s2 = self.squat_rad_per_m_s2.to_degrees();
        // (what the flux vector is weighted with: reported only where it is used)
        let used = self.cfg.fuses_mag_vector() && self.cfg.mag.adapt_noise;
        self.stats.mag_noise_ut = self.mag_noise.sigma_ut().filter(|_| used).map_or([0.0; 3], Into::into);
        self.stats.mounting_deg = {
            let (r, p, y) = self.mount.euler_angles();
            [r, p, y].map(f64::to_degrees)
        };
        self.out.push(EkfOutput {
            t_ns,
            seq: self.seq,
            correction: u,
            output_offset: offset,
            std_pos_ned: std_pos,
            std_vel_ned: std_vel,
            std_att: sd(ATT),
            std_gyro_bias: sd(BG),
            std_accel_bias: sd(BA),
            gps_rejected: rejected,
            gps_fused: fused,
            diverged: std_pos.max() > self.cfg.ekf.diverged_position_sigma_m,
            faults: self.faults_at(t_ns),
            lead,
        });
    }

    /// Prior 1-σ of the GPS time offset and of its velocity's lag (s): zero where they are not
    /// estimated (the `paper` filter; a lag σ of zero).
    pub(super) fn timing_sigmas(&self) -> (f64, f64) {
        let c = &self.cfg;
        if c.filter != FilterKind::Eskf {
            return (0.0, 0.0);
        }
        (c.gps.time_offset_sigma_s, if c.estimates_velocity_lag() { c.gps.velocity_latency_sigma_s } else { 0.0 })
    }

    /// The acceleration (NED, m/s²: specific force plus gravity) over the last prediction
    /// interval's length up to the state `s`: the body's specific force of the current
    /// interval's samples, the rest at the last interval's mean, turned by the attitude of `s`
    /// (one that a heading reset has just turned holds): one sample's is shaken by the engine
    /// and the road.
    fn recent_accel_ned(&self, s: &InsState) -> Vector3<f64> {
        let g_ned = Vector3::new(0.0, 0.0, normal_gravity(s.pos.lat_rad, s.pos.h_m));
        let (n_now, n_last) = (f64::from(self.acc.n), f64::from(self.last_interval_n));
        let f_b = if n_now + n_last == 0.0 {
            s.f_b
        } else {
            let from_last = (n_last - n_now).max(0.0);
            (self.acc.sum_f_b + self.last_mean_f_b * from_last) / (n_now + from_last)
        };
        s.q_bn * f_b + g_ned
    }

    /// How far the published solution goes ahead of the IMU's stamp (see [`OutputLead`]): the
    /// IMU's clock behind the GPS's by the estimated offset, or nothing.
    fn output_lead(&self) -> OutputLead {
        let s = -self.time_offset_s;
        let Some(ins) = self.ins.filter(|_| s > 0.0) else { return OutputLead::default() };
        // the earth's and transport rates over a fraction of a second are micro-radians: left out
        let mut d_vel_ned = self.recent_accel_ned(&ins) * s;
        // a car's vertical acceleration is below what a tenth of a second of vibration lets one
        // see (leading vD by it doubled the vD error's growth when the IMU was 0.2 s late)
        d_vel_ned.z = 0.0;
        OutputLead { s, d_vel_ned, d_att: ins.q_bn * self.last_mean_w_b * s }
    }

    /// 1-σ of the led position and velocity (NED, see [`OutputLead::sigma`]): the position's
    /// rate is the velocity, the velocity's the lead's acceleration.
    fn led_sigmas(&self, lead: &OutputLead) -> (Vector3<f64>, Vector3<f64>) {
        let v = self.ins.map_or_else(Vector3::zeros, |s| s.vel_ned);
        let a = lead.d_vel_ned / lead.s;
        let t = TOFF.start;
        let sigma = |blk: Block, rate: &Vector3<f64>| {
            Vector3::from_fn(|k, _| {
                let i = blk.at(k);
                OutputLead::sigma(self.p[(i, i)], rate[k], self.p[(t, t)], self.p[(i, t)])
            })
        };
        (sigma(POS, &v), sigma(VEL, &a))
    }
}
