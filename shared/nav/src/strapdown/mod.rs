//! The strapdown stage: alignment, mechanization at the IMU rate, the paper's damping loops
//! and PI magnetometer aiding (`paper` filter), and the filter's corrections, applied at the
//! first IMU epoch at or after their time plus the delay D.

use crate::alignment::CoarseSums;
use crate::config::{FilterKind, NavConfig};
use crate::damping::{self, GyroDamping};
use crate::mag_aiding::{MagCalibration, PiAiding};
use crate::mechanization::{Forcing, Increment, Mechanization, NavState};
use crate::messages::{EkfOutput, Faults, HeadingSource, InsCorrection, InsPhase, InsState};
use crate::stationary::{StationaryDetector, Thresholds};
use crate::types::{BaroSample, GpsFix, ImuSample, InputError, MagSample};
use nalgebra::Vector3;
use std::collections::VecDeque;

mod align;
pub mod checkpoint;
pub mod imu_check;
use imu_check::{ImuCheck, Limits};
use strapnav_earth::atmosphere::altitude_from_pressure;
use strapnav_earth::magnetic::{CivilDate, MagneticField};
use strapnav_earth::{Geodetic, radii};

/// What the strapdown counted.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StrapdownStats {
    pub imu_samples: u64,
    pub refused: u64,
    pub gaps: u64,
    /// IMU time bridged over gaps in the turn the vehicle was in (s).
    pub bridged_s: f64,
    pub align_restarts: u64,
    /// Alignments cut short (after the minimum time) because the vehicle drove off.
    pub alignments_ended_by_motion: u64,
    pub corrections_applied: u64,
    pub stale_outputs_dropped: u64,
    /// Why the World Magnetic Model could not be used (declination then 0 unless configured).
    pub magnetic_model_error: Option<String>,
    /// Set when the samples arrive at a rate other than `imu.rate_hz` (the alignment's windows
    /// and the stationary detector are sized from it).
    pub imu_rate_mismatch: Option<String>,
    /// restarts resumed from a checkpoint
    pub resumes: u64,
    /// Samples whose angular rate and specific force repeat the previous sample's bit for bit
    /// (stale reads of the sensor: real MEMS noise never repeats six channels exactly); they
    /// are integrated as the held values they are, and counted.
    pub repeated: u64,
    /// Samples with a channel at its rail or stuck (held at its last good value).
    pub held_samples: u64,
    /// Which channels were held, how often: "gz 200, ax 3" (filled by [`Strapdown::stats`]).
    pub held_channels: String,
    /// IMU time of gaps mechanized straight at constant speed, beyond [`MAX_BRIDGE_S`] (s).
    pub coasted_s: f64,
    /// Navigation started in motion (no stop long enough to level).
    pub in_motion_starts: u64,
}

/// Above this share of repeated IMU samples the run says so (a sensor read faster than it
/// updates, a logging bug).
pub const REPEATED_SHARE_NOTED: f64 = 0.005;

impl StrapdownStats {
    /// A line on repeated (stale) IMU samples, when they are more than
    /// [`REPEATED_SHARE_NOTED`] of the samples.
    pub fn repeated_note(&self) -> Option<String> {
        let share = self.repeated as f64 / self.imu_samples.max(1) as f64;
        (self.repeated >= 10 && share > REPEATED_SHARE_NOTED).then(|| {
            format!(
                "{} of {} IMU samples ({:.1} %) repeat the previous sample exactly: stale sensor reads, held rather \
                 than new measurements (check the IMU's output rate against the logging rate)",
                self.repeated,
                self.imu_samples,
                100.0 * share
            )
        })
    }
}

/// Samples over which the IMU rate is checked against `imu.rate_hz`.
const RATE_CHECK_SAMPLES: u64 = 200;

/// How long a gap keeps the turn the vehicle was in (s): a car's turns last seconds, and
/// after that it is more likely going straight.
pub const MAX_BRIDGE_S: f64 = 2.0;

/// The longest gap mechanized (s), straight at constant speed beyond [`MAX_BRIDGE_S`]; the
/// rest is only counted.
pub const MAX_COAST_S: f64 = 30.0;

/// An IMU silent this long when another sensor's measurement comes is bridged to it (ns): the
/// filter compares a measurement with an INS state at most this far away
/// ([`crate::ekf::MAX_MEASUREMENT_AGE_NS`]), and live, an IMU this far behind the other
/// sensors is not merely a queue that lags.
pub const SILENCE_BRIDGED_NS: i64 = crate::ekf::MAX_MEASUREMENT_AGE_NS;

/// How long after its last held or missing sample the IMU stays flagged (ns): what was held
/// is in the solution until the filter has corrected it.
pub const IMU_FLAG_HOLD_NS: i64 = 1_000_000_000;

/// Deterministic sensor corrections from calibration (paper sec. 1).
#[derive(Debug, Clone, Copy)]
struct Calibration {
    gyro_bias: Vector3<f64>,
    gyro_scale: Vector3<f64>,
    accel_bias: Vector3<f64>,
    accel_scale: Vector3<f64>,
}

impl Calibration {
    fn gyro(&self, w: &Vector3<f64>) -> Vector3<f64> {
        (w - self.gyro_bias).component_div(&self.gyro_scale.add_scalar(1.0))
    }
    fn accel(&self, f: &Vector3<f64>) -> Vector3<f64> {
        (f - self.accel_bias).component_div(&self.accel_scale.add_scalar(1.0))
    }
}

/// Time-stamped last value of an input.
#[derive(Debug, Clone, Copy)]
struct Last<T> {
    t_ns: i64,
    value: T,
}

pub struct Strapdown {
    cfg: NavConfig,
    date: CivilDate,
    cal: Calibration,
    mag_cal: MagCalibration,
    field: Option<MagneticField>,
    phase: InsPhase,
    align_epoch: u32,
    align_start_ns: i64,
    coarse: CoarseSums,
    mech: Option<Mechanization>,
    gyro_bias: Vector3<f64>,
    accel_bias: Vector3<f64>,
    gyro_scale: Vector3<f64>,
    last_t_ns: Option<i64>,
    /// While a gap is being bridged: the time of the last sample that came (ns)
    gap_from_ns: Option<i64>,
    first_t_ns: Option<i64>,
    nominal_dt: f64,
    detector: StationaryDetector,
    stationary: bool,
    last_gps: Option<Last<GpsFix>>,
    gps_velocity_seen: bool,
    /// the last speed verdict of the stationary test (held while the speed is unknown)
    speed_small: bool,
    last_baro_m: Option<Last<f64>>,
    baro_reference_m: Option<f64>,
    ins_height_reference_m: f64,
    pending: VecDeque<EkfOutput>,
    delay_ns: i64,
    applied_through: u64,
    last_output: Option<EkfOutput>,
    seq: u64,
    /// resumed from a checkpoint, no state published since (the next one says so)
    resumed: bool,
    pi: Option<PiAiding>,
    gyro_damping: Option<GyroDamping>,
    last_f_b: Vector3<f64>,
    last_w_b: Vector3<f64>,
    /// the last accepted sample as measured (angular rate, specific force): repeats are stale
    last_raw: Option<(Vector3<f64>, Vector3<f64>)>,
    last_dt: f64,
    imu_check: ImuCheck,
    /// time mechanized on held values since the last state (s)
    held_s: f64,
    /// the IMU is flagged through this time
    imu_flagged_until_ns: Option<i64>,
    /// running means (≈ 0.5 s) of the calibrated specific force and rate, and their samples:
    /// the in-motion start's levelling
    recent_f: Vector3<f64>,
    recent_w: Vector3<f64>,
    recent_n: u64,
    /// the current alignment's stationary averaging time (s) and heading source
    align_s: f64,
    heading_source: HeadingSource,
    pub stats: StrapdownStats,
}

impl Strapdown {
    /// `date`: the day of the data, for the magnetic model.
    pub fn new(cfg: &NavConfig, date: CivilDate) -> Self {
        let c = &cfg.imu;
        let window = ((cfg.align.window_s * c.rate_hz).round() as usize).max(2);
        let paper = cfg.filter == FilterKind::Paper;
        Self {
            cfg: cfg.clone(),
            date,
            cal: Calibration {
                gyro_bias: c.gyro_bias_rad_s.into(),
                gyro_scale: c.gyro_scale_factor.into(),
                accel_bias: c.accel_bias_m_s2.into(),
                accel_scale: c.accel_scale_factor.into(),
            },
            mag_cal: MagCalibration::from_config(cfg.mag.hard_iron_ut, cfg.mag.soft_iron),
            field: None,
            phase: InsPhase::Waiting,
            align_epoch: 0,
            align_start_ns: 0,
            coarse: CoarseSums::default(),
            mech: None,
            gyro_bias: Vector3::zeros(),
            accel_bias: Vector3::zeros(),
            gyro_scale: Vector3::zeros(),
            last_t_ns: None,
            gap_from_ns: None,
            first_t_ns: None,
            nominal_dt: 1.0 / c.rate_hz,
            detector: StationaryDetector::new(Thresholds {
                len: window,
                accel_std_max: cfg.align.accel_std_max_m_s2,
                gyro_std_max: cfg.align.gyro_std_max_deg_s.to_radians(),
                idle_accel_std_max: cfg.align.idle_accel_std_max_m_s2,
                idle_gyro_std_max: cfg.align.idle_gyro_std_max_deg_s.to_radians(),
                shift_max: cfg.align.accel_shift_max_m_s2,
                settle: ((cfg.align.settle_s * c.rate_hz).round() as usize).max(1),
                // the reference follows drifts slower than ~10 s
                reference_gain: 1.0 / (10.0 * c.rate_hz),
            }),
            stationary: false,
            last_gps: None,
            gps_velocity_seen: false,
            speed_small: false,
            last_baro_m: None,
            baro_reference_m: None,
            ins_height_reference_m: 0.0,
            pending: VecDeque::new(),
            delay_ns: cfg.correction_delay_ns(),
            applied_through: 0,
            last_output: None,
            seq: 0,
            resumed: false,
            pi: (paper && cfg.mag.enabled).then(|| PiAiding::new(cfg.paper.kp, cfg.paper.ki)),
            gyro_damping: (paper && cfg.paper.gyro_damping).then(|| GyroDamping::new(cfg.paper.kg)),
            last_f_b: Vector3::zeros(),
            last_w_b: Vector3::zeros(),
            last_raw: None,
            last_dt: 0.0,
            imu_check: ImuCheck::new(Limits {
                gyro_range_rad_s: (c.gyro_range_deg_s > 0.0).then(|| c.gyro_range_deg_s.to_radians()),
                accel_range_m_s2: (c.accel_range_m_s2 > 0.0).then_some(c.accel_range_m_s2),
                stuck_samples: c.stuck_samples,
                rate_hz: c.rate_hz,
            }),
            held_s: 0.0,
            imu_flagged_until_ns: None,
            recent_f: Vector3::zeros(),
            recent_w: Vector3::zeros(),
            recent_n: 0,
            align_s: 0.0,
            heading_source: HeadingSource::Unknown,
            stats: StrapdownStats::default(),
        }
    }

    pub fn phase(&self) -> InsPhase {
        self.phase
    }

    /// The configuration it runs with.
    pub fn config(&self) -> &NavConfig {
        &self.cfg
    }

    /// The last filter output applied (its 1-σ and output offset belong to the solution).
    pub fn last_output(&self) -> Option<&EkfOutput> {
        self.last_output.as_ref()
    }

    /// The magnetic field used (after the coarse alignment).
    pub fn magnetic_field(&self) -> Option<&MagneticField> {
        self.field.as_ref()
    }

    fn declination(&self) -> f64 {
        self.cfg.declination_rad(self.field.as_ref())
    }

    /// The last usable fix, while GPS is present at `t_ns`.
    fn gps_present(&self, t_ns: i64) -> Option<&GpsFix> {
        let last = self.last_gps.as_ref();
        last.filter(|g| self.cfg.gps_present(Some(g.t_ns), t_ns)).map(|g| &g.value)
    }

    /// A GPS report.
    pub fn on_gps(&mut self, fix: &GpsFix) -> Result<bool, InputError> {
        fix.validate()?;
        if !self.cfg.gps_usable(fix) {
            return Ok(false);
        }
        if self.phase == InsPhase::Coarse {
            self.coarse.n_gps += 1;
            self.coarse.gps_ecef += fix.pos.to_ecef();
        }
        self.gps_velocity_seen |= fix.vel_ned_m_s.is_some();
        self.last_gps = Some(Last { t_ns: fix.t_ns, value: *fix });
        Ok(true)
    }

    /// A barometer reading.
    pub fn on_baro(&mut self, b: &BaroSample) -> Result<bool, InputError> {
        b.validate()?;
        if !self.cfg.baro.enabled {
            return Ok(false);
        }
        let h = altitude_from_pressure(b.pressure_pa);
        if self.phase == InsPhase::Coarse {
            self.coarse.n_baro += 1;
            self.coarse.baro_height += h;
        }
        self.last_baro_m = Some(Last { t_ns: b.t_ns, value: h });
        Ok(true)
    }

    /// A magnetometer reading.
    pub fn on_mag(&mut self, m: &MagSample) -> Result<bool, InputError> {
        m.validate()?;
        if !self.cfg.mag.enabled {
            return Ok(false);
        }
        if m.device_fault {
            // the sensor says its field is not the Earth's: neither levelled on nor steered by
            if let Some(pi) = &mut self.pi {
                pi.clear_mag();
            }
            return Ok(true);
        }
        if self.phase == InsPhase::Coarse {
            self.coarse.n_mag += 1;
            self.coarse.mag += m.flux_ut;
        }
        let cal = self.mag_cal.apply(&m.flux_ut);
        // the paper's PI aiding steers the attitude with the field itself: never with one the
        // filter distrusts, or that is off the World Magnetic Model (its FDI, here)
        let distrusted = self.last_output.is_some_and(|o| o.faults.contains(Faults::MAG))
            || match (&self.mech, &self.field) {
                (Some(mech), Some(field)) => crate::mag_aiding::field_disturbed(
                    &mech.state.q_bn,
                    &cal,
                    &field.b_ned_ut,
                    self.cfg.mag.norm_tolerance,
                    self.cfg.mag.dip_tolerance_deg.to_radians(),
                ),
                _ => false,
            };
        if let Some(pi) = &mut self.pi {
            if distrusted {
                pi.clear_mag();
            } else {
                pi.on_mag(&cal);
            }
        }
        Ok(true)
    }

    /// A filter output: applied at the first IMU epoch ≥ its time + D.
    pub fn on_ekf(&mut self, out: &EkfOutput) {
        self.pending.push_back(*out);
    }

    /// One IMU sample: returns the INS state at its epoch (every accepted sample gives one).
    pub fn on_imu(&mut self, s: &ImuSample) -> Result<InsState, InputError> {
        s.validate().inspect_err(|_| self.stats.refused += 1)?;
        if let Some(prev) = self.last_t_ns
            && s.t_ns <= prev
        {
            self.stats.refused += 1;
            return Err(InputError::TimeNotIncreasing { sensor: "imu", t_ns: s.t_ns, previous_ns: prev });
        }
        let mut dt = match self.last_t_ns {
            None => self.nominal_dt,
            Some(prev) => crate::time::dt_s(prev, s.t_ns),
        };
        if dt > self.cfg.imu.max_gap_s {
            self.open_gap(s.t_ns);
            // the samples that never came: the last one held (the vehicle goes on moving), then
            // this one over the nominal interval
            self.bridge(dt - self.nominal_dt, s.t_ns);
            dt = self.nominal_dt;
        }
        self.gap_from_ns = None;
        self.last_t_ns = Some(s.t_ns);
        let first = *self.first_t_ns.get_or_insert(s.t_ns);
        self.stats.imu_samples += 1;
        let raw = (s.gyro_rad_s, s.accel_m_s2);
        if self.last_raw.replace(raw) == Some(raw) {
            self.stats.repeated += 1;
        }
        if self.stats.imu_samples == RATE_CHECK_SAMPLES + 1 && self.stats.gaps == 0 {
            let rate = RATE_CHECK_SAMPLES as f64 / crate::time::dt_s(first, s.t_ns).max(1e-9);
            let configured = 1.0 / self.nominal_dt;
            if (rate / configured - 1.0).abs() > 0.25 {
                self.stats.imu_rate_mismatch = Some(format!(
                    "IMU samples arrive at {rate:.0} Hz but imu.rate_hz = {configured}: set imu.rate_hz (alignment and stationary detection are sized from it)"
                ));
            }
        }
        let t_ns = s.t_ns;

        let checked = self.imu_check.check(&s.gyro_rad_s, &s.accel_m_s2);
        if checked.held != 0 {
            self.stats.held_samples += 1;
            self.held_s += dt;
            self.imu_flagged_until_ns = Some(t_ns + IMU_FLAG_HOLD_NS);
        }
        let w_c = self.cal.gyro(&checked.gyro);
        let f_c = self.cal.accel(&checked.accel);
        let speed_small = self.speed_small(t_ns);
        self.speed_small = speed_small;
        // held values are quiet by construction: they say nothing about standing still
        let slow_by_gps = self.gps_present(t_ns).is_some_and(|g| g.vel_ned_m_s.is_some());
        self.stationary = checked.held == 0 && self.detector.push(&f_c, &w_c, speed_small, slow_by_gps);

        self.track_recent(&f_c, &w_c);
        self.advance_alignment(t_ns, &f_c, &w_c);

        // corrected rate and specific force
        let mut w_b = (w_c - self.gyro_bias).component_div(&self.gyro_scale.add_scalar(1.0));
        let f_b = f_c - self.accel_bias;
        if let Some(d) = &mut self.gyro_damping {
            w_b = d.apply(&w_b);
        }
        self.last_f_b = f_b;
        self.last_w_b = w_b;
        self.last_dt = dt;

        let mechanizing = self.mechanizing();
        if mechanizing {
            let forcing = self.forcing(t_ns, &f_b, &w_b, dt);
            let mut w_int = w_b;
            if let (Some(pi), Some(m)) = (&mut self.pi, &self.mech) {
                w_int += pi.correction(&m.state.q_bn, &f_b, self.stationary, dt);
            }
            // a rail recognised late takes back what its first samples added (see ImuCheck)
            let w_back = checked.take_back_gyro.component_div(&self.gyro_scale.add_scalar(1.0));
            let f_back = checked.take_back_accel;
            if let Some(m) = &mut self.mech {
                m.step(&Increment { dtheta: (w_int - w_back) * dt, dv: (f_b - f_back) * dt, dt }, &forcing);
            }
            self.apply_due_outputs(t_ns);
        } else {
            // nothing to correct yet; outputs of an older alignment are dropped on arrival
            self.pending.retain(|o| o.t_ns >= t_ns);
        }
        Ok(self.state(t_ns))
    }

    /// Whether samples move the navigation state (fine alignment or navigating, with a state).
    fn mechanizing(&self) -> bool {
        matches!(self.phase, InsPhase::Fine | InsPhase::Navigating) && self.mech.is_some()
    }

    /// A gap is found at `t_ns` (once per gap, however many pieces bridge it): counted, and
    /// the IMU flagged.
    fn open_gap(&mut self, t_ns: i64) {
        if self.gap_from_ns.is_none() {
            self.stats.gaps += 1;
            self.gap_from_ns = self.last_t_ns;
        }
        self.imu_flagged_until_ns = Some(t_ns + IMU_FLAG_HOLD_NS);
    }

    /// Another sensor's measurement at `t_ns` (one it takes) while the IMU is silent. Inputs
    /// come in event-time order (IMU first at equal time), so every IMU sample before `t_ns`
    /// has come: a silence longer than [`SILENCE_BRIDGED_NS`] is a gap, known now rather than
    /// when the IMU returns. From then on it is bridged to each measurement (see
    /// [`Self::bridge`]) and the state there returned, flagged, so the filter can fuse the
    /// measurement and the solution goes on, flagged, through the gap. None when the IMU is
    /// not silent, before navigation, or past [`MAX_COAST_S`].
    ///
    /// (A checkpoint taken at a bridged state is of its time; checkpoints are written live
    /// only, where nothing is bridged before the IMU returns.)
    pub fn bridge_to(&mut self, t_ns: i64) -> Option<InsState> {
        let mechanizing = self.mechanizing();
        let prev = self.last_t_ns?;
        let silent_s = crate::time::dt_s(prev, t_ns);
        let coasting_s = crate::time::dt_s(self.gap_from_ns.unwrap_or(prev), t_ns);
        let silent = if self.gap_from_ns.is_some() { t_ns > prev } else { t_ns - prev > SILENCE_BRIDGED_NS };
        if !mechanizing || !silent || coasting_s > MAX_COAST_S {
            return None;
        }
        self.open_gap(t_ns);
        // held values say nothing about standing still
        self.stationary = false;
        self.bridge(silent_s, t_ns);
        self.last_t_ns = Some(t_ns);
        self.last_dt = silent_s;
        self.apply_due_outputs(t_ns);
        Some(self.state(t_ns))
    }

    /// Mechanize `missing_s` of IMU samples that never arrived (a gap) as a car moves when
    /// nothing is known: constant speed, level attitude kept, and the turn it was in (its rate
    /// about the vertical, held up to [`MAX_BRIDGE_S`] into the gap, then straight), in steps
    /// of the nominal interval, up to [`MAX_COAST_S`] into the gap; beyond that only counted.
    /// The time goes into the next state's `held_s`, so the filter's covariance grows by what
    /// the guess may cost.
    fn bridge(&mut self, missing_s: f64, t_ns: i64) {
        let mechanizing = self.mechanizing();
        if !mechanizing || missing_s.is_nan() || missing_s <= 0.0 {
            return;
        }
        // how far into the gap its earlier pieces went
        let before_s = match (self.gap_from_ns, self.last_t_ns) {
            (Some(from), Some(last)) => crate::time::dt_s(from, last).max(0.0),
            _ => 0.0,
        };
        let Some(m) = &self.mech else { return };
        let turn_rate = (m.state.q_bn * self.last_w_b).z;
        let turning = missing_s.min((MAX_BRIDGE_S - before_s).max(0.0));
        let straight = (missing_s - turning).min(MAX_COAST_S - before_s - turning).max(0.0);
        for (span, rate) in [(turning, turn_rate), (straight, 0.0)] {
            if span > 0.0 {
                self.mechanize_held(span, t_ns, |m: &Mechanization| {
                    let s = &m.state;
                    let w_ned = Vector3::new(0.0, 0.0, rate);
                    let g = strapnav_earth::gravity::normal_gravity(s.pos.lat_rad, s.pos.h_m);
                    // the specific force of a turn at constant speed: centripetal minus gravity
                    let f_ned = w_ned.cross(&s.vel_ned) - Vector3::new(0.0, 0.0, g);
                    (s.q_bn.inverse() * f_ned, s.q_bn.inverse() * w_ned)
                });
            }
        }
        self.stats.bridged_s += turning;
        self.stats.coasted_s += straight;
        self.held_s += turning + straight;
    }

    /// The held specific force and rate (body) of the last bridged step: what the next state
    /// says the IMU gave (the filter's acceleration and rate come from it).
    fn record_held(&mut self, f_b: Vector3<f64>, w_b: Vector3<f64>) {
        self.last_f_b = f_b;
        self.last_w_b = w_b;
    }

    /// Mechanize `span_s` in nominal steps with the (specific force, rate) `held` gives.
    fn mechanize_held(
        &mut self,
        span_s: f64,
        t_ns: i64,
        held: impl Fn(&Mechanization) -> (Vector3<f64>, Vector3<f64>),
    ) {
        let steps = (span_s / self.nominal_dt).ceil().max(1.0);
        let h = span_s / steps;
        for _ in 0..steps as u64 {
            let Some(m) = &self.mech else { return };
            let (f_b, w_b) = held(m);
            let forcing = self.forcing(t_ns, &f_b, &w_b, h);
            if let Some(m) = &mut self.mech {
                m.step(&Increment { dtheta: w_b * h, dv: f_b * h, dt: h }, &forcing);
            }
            self.record_held(f_b, w_b);
        }
    }

    /// The paper's loops (nothing for the closed-loop filter).
    fn forcing(&self, t_ns: i64, _f_b: &Vector3<f64>, w_b: &Vector3<f64>, _dt: f64) -> Forcing {
        let mut total = Forcing::default();
        if self.cfg.filter != FilterKind::Paper {
            return total;
        }
        let Some(m) = &self.mech else { return total };
        let p = &self.cfg.paper;
        let gps = self.gps_present(t_ns).copied();
        let gain = self.cfg.loop_gain(gps.is_some(), self.stationary, w_b.z);
        if let (Some(b), Some(reference)) = (self.last_baro_m, self.baro_reference_m) {
            let h_baro = b.value - reference + self.ins_height_reference_m;
            total = damping::add(&total, &damping::vertical(p, gain, h_baro - m.state.pos.h_m));
        }
        if let Some(v) = gps.and_then(|g| g.vel_ned_m_s) {
            let (r_m, r_n) = radii(m.state.pos.lat_rad);
            let r = (r_m * r_n).sqrt() + m.state.pos.h_m;
            total = damping::add(&total, &damping::horizontal(p, &(m.state.vel_ned - v), r));
        }
        total
    }

    fn apply_due_outputs(&mut self, t_ns: i64) {
        while let Some(o) = self.pending.front() {
            if o.t_ns + self.delay_ns > t_ns {
                break;
            }
            let Some(o) = self.pending.pop_front() else { break };
            if o.t_ns < self.align_start_ns {
                self.stats.stale_outputs_dropped += 1;
                continue;
            }
            if let Some(m) = &mut self.mech {
                let c = &o.correction;
                if !c.is_zero() {
                    let s = m.state;
                    let pos = offset_geodetic_small(&s.pos, &c.d_pos_ned);
                    let q = crate::attitude::rotation(&c.d_att) * s.q_bn;
                    m.set_state(NavState { pos, vel_ned: s.vel_ned + c.d_vel_ned, q_bn: q });
                    self.gyro_bias += c.d_gyro_bias;
                    self.accel_bias += c.d_accel_bias;
                    self.gyro_scale += c.d_gyro_scale;
                    self.stats.corrections_applied += 1;
                }
            }
            self.applied_through = o.seq;
            self.last_output = Some(o);
        }
    }

    /// Whether the strapdown knows where it is (mechanizing, or holding a GPS fix).
    pub fn has_position(&self) -> bool {
        self.mech.is_some() || self.last_gps.is_some()
    }

    fn state(&mut self, t_ns: i64) -> InsState {
        self.seq += 1;
        let (pos, vel, q) = match (&self.mech, &self.last_gps) {
            (Some(m), _) => (m.state.pos, m.state.vel_ned, m.state.q_bn),
            (None, Some(g)) => (g.value.pos, Vector3::zeros(), nalgebra::UnitQuaternion::identity()),
            (None, None) => (Geodetic::default(), Vector3::zeros(), nalgebra::UnitQuaternion::identity()),
        };
        InsState {
            t_ns,
            seq: self.seq,
            phase: if self.mech.is_some() { self.phase } else { self.phase.min_waiting() },
            align_epoch: self.align_epoch,
            pos,
            vel_ned: vel,
            q_bn: q,
            f_b: self.last_f_b,
            w_b: self.last_w_b,
            dt_s: self.last_dt,
            gyro_bias: self.gyro_bias,
            accel_bias: self.accel_bias,
            gyro_scale: self.gyro_scale,
            stationary: self.stationary,
            baro_reference_m: self.baro_reference_m,
            applied_through: self.applied_through,
            resumed: std::mem::take(&mut self.resumed),
            faults: Faults::NONE.with(Faults::IMU, self.imu_flagged_until_ns.is_some_and(|u| t_ns <= u)),
            held_s: std::mem::take(&mut self.held_s),
            align_s: self.align_s,
            heading_source: self.heading_source,
        }
    }

    /// The counters, with which channels were held.
    pub fn stats(&self) -> StrapdownStats {
        StrapdownStats { held_channels: self.imu_check.summary(), ..self.stats.clone() }
    }

    /// Apply an offset to the solution (paper profile: the estimate not fed back).
    pub fn corrected(
        &self,
        s: &InsState,
        offset: &InsCorrection,
    ) -> (Geodetic, Vector3<f64>, nalgebra::UnitQuaternion<f64>) {
        if offset.is_zero() {
            return (s.pos, s.vel_ned, s.q_bn);
        }
        (
            offset_geodetic_small(&s.pos, &offset.d_pos_ned),
            s.vel_ned + offset.d_vel_ned,
            crate::attitude::rotation(&offset.d_att) * s.q_bn,
        )
    }
}

impl InsPhase {
    /// Without a mechanization the phase is at most `Coarse`.
    fn min_waiting(self) -> InsPhase {
        match self {
            InsPhase::Waiting | InsPhase::Coarse => self,
            _ => InsPhase::Coarse,
        }
    }
}

/// Move `p` by a small NED offset (m) through the radii of curvature.
pub fn offset_geodetic_small(p: &Geodetic, d: &Vector3<f64>) -> Geodetic {
    let (r_m, r_n) = radii(p.lat_rad);
    Geodetic {
        lat_rad: p.lat_rad + d.x / (r_m + p.h_m),
        lon_rad: p.lon_rad + d.y / ((r_n + p.h_m) * p.lat_rad.cos()),
        h_m: p.h_m - d.z,
    }
}
