//! Row ↔ core conversions: the only place degrees and seconds meet radians and nanoseconds.

use nalgebra::Vector3;
use strapnav_earth::Geodetic;
use strapnav_io::{BaroRow, GpsRow, ImuRow, MagRow, Mode as RowMode, SolutionRow};
use strapnav_nav::messages::Mode;
use strapnav_nav::pipeline::{Input, Solution};
use strapnav_nav::time::{ns_to_s, s_to_ns};
use strapnav_nav::{BaroSample, GpsFix, ImuSample, MagSample};

/// A row of a sensor file as a core input; `None` when its time is not representable.
pub trait ToInput {
    fn to_input(&self) -> Option<Input>;
}

impl ToInput for ImuRow {
    fn to_input(&self) -> Option<Input> {
        Some(Input::Imu(ImuSample {
            t_ns: s_to_ns(self.t)?,
            gyro_rad_s: self.gyro_rad_s.into(),
            accel_m_s2: self.accel_m_s2.into(),
        }))
    }
}

impl ToInput for GpsRow {
    fn to_input(&self) -> Option<Input> {
        let t_ns = s_to_ns(self.t)?;
        Some(Input::Gps(match &self.fix {
            None => GpsFix::no_fix(t_ns),
            Some(f) => GpsFix {
                t_ns,
                valid: true,
                pos: Geodetic::from_degrees(f.lat_deg, f.lon_deg, f.h_m),
                vel_ned_m_s: f.vel_ned_m_s.map(Vector3::from),
                hacc_m: f.hacc_m,
                vacc_m: f.vacc_m,
                sacc_m_s: f.sacc_m_s,
            },
        }))
    }
}

impl ToInput for BaroRow {
    fn to_input(&self) -> Option<Input> {
        Some(Input::Baro(BaroSample {
            t_ns: s_to_ns(self.t)?,
            pressure_pa: self.pressure_pa,
            temperature_c: self.temperature_c,
        }))
    }
}

impl ToInput for MagRow {
    fn to_input(&self) -> Option<Input> {
        Some(Input::Mag(MagSample { t_ns: s_to_ns(self.t)?, flux_ut: self.flux_ut.into(), device_fault: false }))
    }
}

/// Convert any sensor row.
pub fn to_input<R: ToInput>(row: &R) -> Option<Input> {
    row.to_input()
}

/// The solution file's mode for a core mode (STARTUP is reported as ALIGN).
pub fn row_mode(m: Mode) -> RowMode {
    match m {
        Mode::Startup | Mode::Align => RowMode::Align,
        Mode::Nav => RowMode::Nav,
        Mode::Outage => RowMode::Outage,
        Mode::Fault => RowMode::Fault,
    }
}

/// A solution as a `solution.csv` row (degrees, yaw 0..360).
pub fn solution_row(s: &Solution) -> SolutionRow {
    let (roll, pitch, yaw) = s.q_bn.euler_angles();
    let std3 = |v: Option<Vector3<f64>>| match v {
        Some(v) => [Some(v.x), Some(v.y), Some(v.z)],
        None => [None; 3],
    };
    SolutionRow {
        t: ns_to_s(s.t_ns),
        lat_deg: s.pos.lat_rad.to_degrees(),
        lon_deg: s.pos.lon_rad.to_degrees(),
        h_m: s.pos.h_m,
        vel_ned_m_s: s.vel_ned.into(),
        roll_deg: roll.to_degrees(),
        pitch_deg: pitch.to_degrees(),
        yaw_deg: yaw.to_degrees().rem_euclid(360.0),
        mode: row_mode(s.mode),
        std_ned_m: std3(s.std_pos_ned),
        std_vel_ned_m_s: std3(s.std_vel_ned),
        std_att_deg: std3(s.std_roll_pitch_yaw().map(|v| v.map(f64::to_degrees))),
        faults: s.faults.bits(),
    }
}
