//! Vehicle sections: stationary alignment and detection, the non-holonomic constraint and the
//! zero-velocity and zero-rate updates.

use serde::{Deserialize, Serialize};

/// `[align]`: stationary alignment (paper sec. 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AlignConfig {
    /// Duration of the stationary alignment (s); the paper's is 6 min.
    pub duration_s: f64,
    /// Motion before this much alignment (s) restarts it; after, it ends the alignment early
    /// and navigation begins (a driver rarely waits the full six minutes). 0: any stop long
    /// enough to level ([`Self::min_coarse_s`]) is used.
    pub min_duration_s: f64,
    /// Averaging time of the coarse levelling and azimuth at its start (s).
    pub coarse_s: f64,
    /// The shortest stop that levels (s): the vehicle driving off after this much averaging
    /// ends the coarse alignment with what it has; before it, the alignment starts again.
    pub min_coarse_s: f64,
    /// Initialise in motion when no stop comes: position and velocity from GPS, heading from
    /// its course, pitch from the climb, roll from gravity with the turn's centripetal
    /// acceleration taken out.
    pub in_motion: bool,
    /// Horizontal GPS speed (m/s) from which the course gives the heading (in-motion start,
    /// heading resets): slower, a car's course is too noisy or it may be reversing.
    pub course_speed_min_m_s: f64,
    /// ...and the largest yaw rate (deg/s) at which it does (straight enough for no slip).
    pub course_rate_max_deg_s: f64,
    /// Heading 1-σ (deg) from the GPS course, and when nothing gave a heading (no
    /// magnetometer at a stop: `heading_without_mag_deg` is a guess).
    pub course_heading_sigma_deg: f64,
    pub unknown_heading_sigma_deg: f64,
    /// Tilt 1-σ (deg) of an in-motion start.
    pub in_motion_tilt_sigma_deg: f64,
    /// INS heading and GPS course this far apart (deg), with the INS velocity disagreeing with
    /// GPS, for three fixes in a row: the heading is wrong (a magnetometer that lied, a guess):
    /// it is reset to the course.
    pub course_reset_deg: f64,
    /// Stationary detector: window (s), std of |f| (m/s²) and of each gyro (deg/s) inside it.
    pub window_s: f64,
    pub accel_std_max_m_s2: f64,
    pub gyro_std_max_deg_s: f64,
    /// The same limits while a GPS velocity says the vehicle stands (an idling engine shakes
    /// a roof IMU by degrees per second); the mean-shift test still catches a pull-away.
    pub idle_accel_std_max_m_s2: f64,
    pub idle_gyro_std_max_deg_s: f64,
    /// Largest shift of the window's mean specific force from the stop's (m/s²): catches a
    /// smooth pull-away before it shows as vibration.
    pub accel_shift_max_m_s2: f64,
    /// Time the readings must hold still before a stop is declared (s).
    pub settle_s: f64,
    /// Largest speed of a stationary vehicle (m/s), from GPS when present, else the INS.
    pub speed_max_m_s: f64,
    /// Without GPS the INS speed is only known to its filter 1-σ: the speed test then also
    /// passes within this many σ (a stop reached during an outage shows the INS's own
    /// velocity error as speed; the IMU tests still have to see the vehicle still).
    pub speed_sigmas: f64,
    /// ...but never above this speed (m/s): a car cruising smoothly is as quiet as a parked
    /// one, and late in a long outage the allowance alone would take it for parked.
    pub speed_allowance_max_m_s: f64,
    /// Heading used when there is no magnetometer (deg, true).
    pub heading_without_mag_deg: f64,
    /// Initial attitude 1-σ after coarse alignment: tilt, heading (deg).
    pub tilt_sigma_deg: f64,
    pub heading_sigma_deg: f64,
}

/// `[nhc]`: non-holonomic constraint of a car (no sideslip, no vertical body velocity).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NhcConfig {
    /// Off for vehicles that slide or fly.
    pub enabled: bool,
    /// 1-σ of the lateral and vertical body velocity (m/s): suspension, slip, road.
    pub sigma_lateral_m_s: f64,
    pub sigma_vertical_m_s: f64,
    /// Body pitch on the suspension per m/s² of longitudinal acceleration (deg per m/s²;
    /// about 2°/g for a car; nose up when speeding up): the velocity leaves the body's x axis
    /// by that angle × the acceleration, and the vertical constraint expects it. The filter
    /// estimates the rest (one state) starting from this value.
    pub pitch_per_accel_deg_s2: f64,
    /// 1-σ of `pitch_per_accel_deg_s2` (deg per m/s²); 0: known, not estimated.
    pub pitch_per_accel_sigma_deg_s2: f64,
    /// The tyres' side slip per m/s² of lateral acceleration (deg per m/s²; a passenger car's
    /// rear axle: about 0.3, from its load over the tyres' cornering stiffness): in a turn the
    /// lateral constraint's σ widens by speed × that angle, since the velocity leaves the body's
    /// axis by it for as long as the turn lasts.
    pub slip_per_lateral_accel_deg_s2: f64,
    /// Point of the constraint (rear axle centre) in body FRD relative to the IMU (m).
    pub lever_arm_m: [f64; 3],
    /// Below this speed the constraint is left to the zero-velocity update (m/s).
    pub min_speed_m_s: f64,
    /// How the IMU sits in the vehicle as far as known: roll, pitch, yaw (deg, ZYX) of its
    /// axes from the vehicle's forward, right, down.
    pub mounting_deg: [f64; 3],
    /// Estimate the rest of the mounting's pitch and yaw (two filter states) with this 1-σ
    /// (deg); 0: the mounting is known.
    pub mounting_sigma_deg: f64,
}

/// `[zupt]`: zero-velocity and zero-rate updates when stopped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ZuptConfig {
    pub enabled: bool,
    pub velocity_sigma_m_s: f64,
    /// Zero-rate update 1-σ of the mean rate over one filter step (deg/s).
    pub rate_sigma_deg_s: f64,
}

impl Default for AlignConfig {
    fn default() -> Self {
        Self {
            duration_s: 360.0,
            min_duration_s: 0.0,
            coarse_s: 10.0,
            min_coarse_s: 2.0,
            in_motion: true,
            course_speed_min_m_s: 5.0,
            course_rate_max_deg_s: 10.0,
            course_heading_sigma_deg: 5.0,
            unknown_heading_sigma_deg: 30.0,
            in_motion_tilt_sigma_deg: 2.0,
            course_reset_deg: 30.0,
            window_s: 0.5,
            accel_std_max_m_s2: 0.25,
            gyro_std_max_deg_s: 1.0,
            idle_accel_std_max_m_s2: 1.0,
            idle_gyro_std_max_deg_s: 6.0,
            accel_shift_max_m_s2: 0.05,
            settle_s: 1.0,
            speed_max_m_s: 0.5,
            speed_sigmas: 3.0,
            speed_allowance_max_m_s: 2.0,
            heading_without_mag_deg: 0.0,
            tilt_sigma_deg: 1.0,
            heading_sigma_deg: 5.0,
        }
    }
}

impl Default for NhcConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            sigma_lateral_m_s: 0.1,
            sigma_vertical_m_s: 0.1,
            pitch_per_accel_deg_s2: 0.2,
            pitch_per_accel_sigma_deg_s2: 0.2,
            slip_per_lateral_accel_deg_s2: 0.3,
            lever_arm_m: [0.0; 3],
            min_speed_m_s: 1.0,
            mounting_deg: [0.0; 3],
            mounting_sigma_deg: 2.0,
        }
    }
}

impl Default for ZuptConfig {
    fn default() -> Self {
        Self { enabled: true, velocity_sigma_m_s: 0.02, rate_sigma_deg_s: 0.2 }
    }
}
