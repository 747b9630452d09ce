//! Messages ↔ navigation-core types. The wire carries the core's values unchanged (f64 bit
//! for bit), so the distributed pipeline computes exactly what the in-process one does.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use strapnav_earth::Geodetic;
use strapnav_msgs as m;
use strapnav_nav::messages::{self as n, InsCorrection, InsPhase};
use strapnav_nav::pipeline::Solution;

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn opt(x: f64) -> Option<f64> {
    (!x.is_nan()).then_some(x)
}

fn nan(x: Option<f64>) -> f64 {
    x.unwrap_or(f64::NAN)
}

pub fn imu_to_msg(s: &strapnav_nav::ImuSample) -> m::ImuSample {
    m::ImuSample {
        t_ns: s.t_ns,
        gyro_rad_s: s.gyro_rad_s.into(),
        accel_m_s2: s.accel_m_s2.into(),
        ..Default::default()
    }
}

pub fn imu_from_msg(s: &m::ImuSample) -> strapnav_nav::ImuSample {
    strapnav_nav::ImuSample { t_ns: s.t_ns, gyro_rad_s: v3(s.gyro_rad_s), accel_m_s2: v3(s.accel_m_s2) }
}

pub fn gps_to_msg(f: &strapnav_nav::GpsFix) -> m::GpsFix {
    m::GpsFix {
        t_ns: f.t_ns,
        fix: u32::from(f.valid),
        lat_rad: f.pos.lat_rad,
        lon_rad: f.pos.lon_rad,
        h_m: f.pos.h_m,
        vel_ned_m_s: f.vel_ned_m_s.map(Into::into).unwrap_or([f64::NAN; 3]),
        hacc_m: nan(f.hacc_m),
        vacc_m: nan(f.vacc_m),
        sacc_m_s: nan(f.sacc_m_s),
        ..Default::default()
    }
}

pub fn gps_from_msg(f: &m::GpsFix) -> strapnav_nav::GpsFix {
    let vel = (!f.vel_ned_m_s[0].is_nan()).then(|| v3(f.vel_ned_m_s));
    strapnav_nav::GpsFix {
        t_ns: f.t_ns,
        valid: f.fix != 0,
        pos: Geodetic { lat_rad: f.lat_rad, lon_rad: f.lon_rad, h_m: f.h_m },
        vel_ned_m_s: vel,
        hacc_m: opt(f.hacc_m),
        vacc_m: opt(f.vacc_m),
        sacc_m_s: opt(f.sacc_m_s),
    }
}

pub fn baro_to_msg(b: &strapnav_nav::BaroSample) -> m::BaroSample {
    m::BaroSample {
        t_ns: b.t_ns,
        pressure_pa: b.pressure_pa,
        temperature_c: nan(b.temperature_c),
        ..Default::default()
    }
}

pub fn baro_from_msg(b: &m::BaroSample) -> strapnav_nav::BaroSample {
    strapnav_nav::BaroSample { t_ns: b.t_ns, pressure_pa: b.pressure_pa, temperature_c: opt(b.temperature_c) }
}

pub fn mag_to_msg(s: &strapnav_nav::MagSample) -> m::MagSample {
    let flags = if s.device_fault { m::flags::DEVICE_FAULT } else { 0 };
    m::MagSample { t_ns: s.t_ns, flux_ut: s.flux_ut.into(), flags, ..Default::default() }
}

pub fn mag_from_msg(s: &m::MagSample) -> strapnav_nav::MagSample {
    strapnav_nav::MagSample {
        t_ns: s.t_ns,
        flux_ut: v3(s.flux_ut),
        device_fault: s.flags & m::flags::DEVICE_FAULT != 0,
    }
}

fn phase_code(p: InsPhase) -> u32 {
    match p {
        InsPhase::Waiting => 0,
        InsPhase::Coarse => 1,
        InsPhase::Fine => 2,
        InsPhase::Navigating => 3,
    }
}

fn phase_of(c: u32) -> InsPhase {
    match c {
        1 => InsPhase::Coarse,
        2 => InsPhase::Fine,
        3 => InsPhase::Navigating,
        _ => InsPhase::Waiting,
    }
}

fn quat(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

fn unquat(q: [f64; 4]) -> UnitQuaternion<f64> {
    // the quaternion was unit when sent: keep its bits (no renormalisation)
    UnitQuaternion::new_unchecked(Quaternion::new(q[0], q[1], q[2], q[3]))
}

pub fn ins_to_msg(s: &n::InsState) -> m::InsState {
    m::InsState {
        t_ns: s.t_ns,
        phase: phase_code(s.phase),
        align_epoch: s.align_epoch,
        stationary: u32::from(s.stationary),
        lat_rad: s.pos.lat_rad,
        lon_rad: s.pos.lon_rad,
        h_m: s.pos.h_m,
        vel_ned_m_s: s.vel_ned.into(),
        q_bn: quat(&s.q_bn),
        f_b: s.f_b.into(),
        w_b: s.w_b.into(),
        dt_s: s.dt_s,
        gyro_bias_rad_s: s.gyro_bias.into(),
        accel_bias_m_s2: s.accel_bias.into(),
        gyro_scale: s.gyro_scale.into(),
        baro_reference_m: nan(s.baro_reference_m),
        applied_through: s.applied_through,
        flags: if s.resumed { m::flags::RESUMED } else { 0 },
        held_s: s.held_s,
        align_s: s.align_s,
        faults: s.faults.bits(),
        heading_source: match s.heading_source {
            n::HeadingSource::Unknown => 0,
            n::HeadingSource::Magnetometer => 1,
            n::HeadingSource::Course => 2,
        },
        ..Default::default()
    }
}

pub fn ins_from_msg(s: &m::InsState) -> n::InsState {
    n::InsState {
        t_ns: s.t_ns,
        seq: s.seq,
        phase: phase_of(s.phase),
        align_epoch: s.align_epoch,
        pos: Geodetic { lat_rad: s.lat_rad, lon_rad: s.lon_rad, h_m: s.h_m },
        vel_ned: v3(s.vel_ned_m_s),
        q_bn: unquat(s.q_bn),
        f_b: v3(s.f_b),
        w_b: v3(s.w_b),
        dt_s: s.dt_s,
        gyro_bias: v3(s.gyro_bias_rad_s),
        accel_bias: v3(s.accel_bias_m_s2),
        gyro_scale: v3(s.gyro_scale),
        stationary: s.stationary != 0,
        baro_reference_m: opt(s.baro_reference_m),
        applied_through: s.applied_through,
        resumed: s.flags & m::flags::RESUMED != 0,
        faults: n::Faults::from_bits(s.faults),
        held_s: s.held_s,
        align_s: s.align_s,
        heading_source: match s.heading_source {
            1 => n::HeadingSource::Magnetometer,
            2 => n::HeadingSource::Course,
            _ => n::HeadingSource::Unknown,
        },
    }
}

fn pack(c: &InsCorrection) -> [f64; 18] {
    let mut a = [0.0; 18];
    for (k, v) in [c.d_pos_ned, c.d_vel_ned, c.d_att, c.d_gyro_bias, c.d_accel_bias, c.d_gyro_scale].iter().enumerate()
    {
        a[3 * k..3 * k + 3].copy_from_slice(v.as_slice());
    }
    a
}

fn unpack(a: &[f64; 18]) -> InsCorrection {
    let b = |k: usize| Vector3::new(a[3 * k], a[3 * k + 1], a[3 * k + 2]);
    InsCorrection {
        d_pos_ned: b(0),
        d_vel_ned: b(1),
        d_att: b(2),
        d_gyro_bias: b(3),
        d_accel_bias: b(4),
        d_gyro_scale: b(5),
    }
}

pub fn ekf_to_msg(o: &n::EkfOutput, progress_ns: i64) -> m::EkfOutput {
    m::EkfOutput {
        t_ns: o.t_ns,
        gps_rejected: u32::from(o.gps_rejected),
        gps_fused: u32::from(o.gps_fused),
        diverged: u32::from(o.diverged),
        progress_ns,
        output_seq: o.seq,
        correction: pack(&o.correction),
        output_offset: pack(&o.output_offset),
        std_pos_ned_m: o.std_pos_ned.into(),
        std_vel_ned_m_s: o.std_vel_ned.into(),
        std_att_rad: o.std_att.into(),
        std_gyro_bias_rad_s: o.std_gyro_bias.into(),
        std_accel_bias_m_s2: o.std_accel_bias.into(),
        faults: o.faults.bits(),
        lead_s: o.lead.s,
        lead_d_vel_ned_m_s: o.lead.d_vel_ned.into(),
        lead_d_att_ned_rad: o.lead.d_att.into(),
        ..Default::default()
    }
}

pub fn ekf_from_msg(o: &m::EkfOutput) -> n::EkfOutput {
    n::EkfOutput {
        t_ns: o.t_ns,
        seq: o.output_seq,
        correction: unpack(&o.correction),
        output_offset: unpack(&o.output_offset),
        std_pos_ned: v3(o.std_pos_ned_m),
        std_vel_ned: v3(o.std_vel_ned_m_s),
        std_att: v3(o.std_att_rad),
        std_gyro_bias: v3(o.std_gyro_bias_rad_s),
        std_accel_bias: v3(o.std_accel_bias_m_s2),
        gps_rejected: o.gps_rejected != 0,
        gps_fused: o.gps_fused != 0,
        diverged: o.diverged != 0,
        faults: n::Faults::from_bits(o.faults),
        lead: n::OutputLead { s: o.lead_s, d_vel_ned: v3(o.lead_d_vel_ned_m_s), d_att: v3(o.lead_d_att_ned_rad) },
    }
}

pub fn solution_to_msg(s: &Solution, phase: InsPhase) -> m::NavSolution {
    let (roll, pitch, yaw) = s.q_bn.euler_angles();
    m::NavSolution {
        t_ns: s.t_ns,
        phase: phase_code(phase),
        lat_rad: s.pos.lat_rad,
        lon_rad: s.pos.lon_rad,
        h_m: s.pos.h_m,
        vel_ned_m_s: s.vel_ned.into(),
        q_bn: quat(&s.q_bn),
        roll_rad: roll,
        pitch_rad: pitch,
        yaw_rad: yaw,
        std_pos_ned_m: s.std_pos_ned.map(Into::into).unwrap_or([f64::NAN; 3]),
        std_vel_ned_m_s: s.std_vel_ned.map(Into::into).unwrap_or([f64::NAN; 3]),
        std_att_ned_rad: s.std_att_ned.map(Into::into).unwrap_or([f64::NAN; 3]),
        faults: s.faults.bits(),
        ..Default::default()
    }
}

pub fn solution_from_msg(s: &m::NavSolution, mode: n::Mode) -> Solution {
    let std = |a: [f64; 3]| (!a[0].is_nan()).then(|| v3(a));
    Solution {
        t_ns: s.t_ns,
        pos: Geodetic { lat_rad: s.lat_rad, lon_rad: s.lon_rad, h_m: s.h_m },
        vel_ned: v3(s.vel_ned_m_s),
        q_bn: unquat(s.q_bn),
        mode,
        std_pos_ned: std(s.std_pos_ned_m),
        std_vel_ned: std(s.std_vel_ned_m_s),
        std_att_ned: std(s.std_att_ned_rad),
        faults: n::Faults::from_bits(s.faults),
    }
}

/// The wire code of a mode (the contract's [`m::mode`]).
pub fn mode_code(mode: n::Mode) -> u32 {
    match mode {
        n::Mode::Startup => m::mode::STARTUP,
        n::Mode::Align => m::mode::ALIGN,
        n::Mode::Nav => m::mode::NAV,
        n::Mode::Outage => m::mode::OUTAGE,
        n::Mode::Fault => m::mode::FAULT,
    }
}

/// The mode of a wire code; an unknown code is FAULT (never NAV by accident).
pub fn mode_of(code: u32) -> n::Mode {
    match code {
        m::mode::STARTUP => n::Mode::Startup,
        m::mode::ALIGN => n::Mode::Align,
        m::mode::NAV => n::Mode::Nav,
        m::mode::OUTAGE => n::Mode::Outage,
        _ => n::Mode::Fault,
    }
}

/// Every reason with its wire code (the contract's [`m::reason`]).
pub const REASONS: [(n::Reason, u32); 17] = [
    (n::Reason::AlignmentStarted, m::reason::ALIGNMENT_STARTED),
    (n::Reason::AlignmentRestarted, m::reason::ALIGNMENT_RESTARTED),
    (n::Reason::Aligned, m::reason::ALIGNED),
    (n::Reason::AlignedWithoutGps, m::reason::ALIGNED_WITHOUT_GPS),
    (n::Reason::GpsTimeout, m::reason::GPS_TIMEOUT),
    (n::Reason::GpsInvalid, m::reason::GPS_INVALID),
    (n::Reason::GpsPoorAccuracy, m::reason::GPS_POOR_ACCURACY),
    (n::Reason::GpsRejected, m::reason::GPS_REJECTED),
    (n::Reason::GpsRecovered, m::reason::GPS_RECOVERED),
    (n::Reason::ImuStale, m::reason::IMU_STALE),
    (n::Reason::ImuRecovered, m::reason::IMU_RECOVERED),
    (n::Reason::FilterDiverged, m::reason::FILTER_DIVERGED),
    (n::Reason::FilterStalled, m::reason::FILTER_STALLED),
    (n::Reason::FilterResumed, m::reason::FILTER_RESUMED),
    (n::Reason::StrapdownStalled, m::reason::STRAPDOWN_STALLED),
    (n::Reason::StrapdownResumed, m::reason::STRAPDOWN_RESUMED),
    (n::Reason::FilterCorrected, m::reason::FILTER_CORRECTED),
];

/// The wire code of a reason.
pub fn reason_code(reason: n::Reason) -> u32 {
    // exhaustive: a new reason does not compile until it has its code here
    match reason {
        n::Reason::AlignmentStarted => m::reason::ALIGNMENT_STARTED,
        n::Reason::AlignmentRestarted => m::reason::ALIGNMENT_RESTARTED,
        n::Reason::Aligned => m::reason::ALIGNED,
        n::Reason::AlignedWithoutGps => m::reason::ALIGNED_WITHOUT_GPS,
        n::Reason::GpsTimeout => m::reason::GPS_TIMEOUT,
        n::Reason::GpsInvalid => m::reason::GPS_INVALID,
        n::Reason::GpsPoorAccuracy => m::reason::GPS_POOR_ACCURACY,
        n::Reason::GpsRejected => m::reason::GPS_REJECTED,
        n::Reason::GpsRecovered => m::reason::GPS_RECOVERED,
        n::Reason::ImuStale => m::reason::IMU_STALE,
        n::Reason::ImuRecovered => m::reason::IMU_RECOVERED,
        n::Reason::FilterDiverged => m::reason::FILTER_DIVERGED,
        n::Reason::FilterStalled => m::reason::FILTER_STALLED,
        n::Reason::FilterResumed => m::reason::FILTER_RESUMED,
        n::Reason::StrapdownStalled => m::reason::STRAPDOWN_STALLED,
        n::Reason::StrapdownResumed => m::reason::STRAPDOWN_RESUMED,
        n::Reason::FilterCorrected => m::reason::FILTER_CORRECTED,
    }
}

/// The reason of a wire code (`None`: unknown, e.g. from a newer publisher).
pub fn reason_of(code: u32) -> Option<n::Reason> {
    REASONS.iter().find(|(_, c)| *c == code).map(|(r, _)| *r)
}

pub fn mode_to_msg(c: &n::ModeChange) -> m::ModeChange {
    m::ModeChange { t_ns: c.t_ns, mode: mode_code(c.mode), reason: reason_code(c.reason), ..Default::default() }
}

pub fn mode_from_msg(c: &m::ModeChange) -> n::ModeChange {
    n::ModeChange {
        t_ns: c.t_ns,
        mode: mode_of(c.mode),
        reason: reason_of(c.reason).unwrap_or(n::Reason::FilterDiverged),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_mode_and_reason_has_its_own_wire_code_and_comes_back() {
        for mode in [n::Mode::Startup, n::Mode::Align, n::Mode::Nav, n::Mode::Outage, n::Mode::Fault] {
            assert_eq!(mode_of(mode_code(mode)), mode);
            assert_eq!(m::mode::NAMES[mode_code(mode) as usize].to_lowercase(), format!("{mode:?}").to_lowercase());
        }
        let mut codes: Vec<u32> = REASONS.iter().map(|(_, c)| *c).collect();
        codes.sort();
        codes.dedup();
        assert_eq!(codes.len(), REASONS.len(), "a code used twice");
        for (reason, code) in REASONS {
            assert_eq!(reason_code(reason), code);
            assert_eq!(reason_of(code), Some(reason));
            // the contract's name is the reason's, in SCREAMING_SNAKE_CASE
            let snake: String = format!("{reason:?}")
                .chars()
                .flat_map(|c| if c.is_uppercase() { vec!['_', c] } else { vec![c.to_ascii_uppercase()] })
                .collect();
            assert_eq!(m::reason::NAMES[code as usize], snake.trim_start_matches('_'));
        }
    }

    #[test]
    fn the_client_docs_list_every_reason_with_its_code_name_and_wording() {
        let doc = include_str!("../../../docs/clients.md");
        for (reason, code) in REASONS {
            let row = format!("| {code} | {} | {} |", m::reason::NAMES[code as usize], reason.describe());
            assert!(doc.contains(&row), "docs/clients.md lacks the row {row}");
        }
        for (code, name) in m::mode::NAMES.iter().enumerate() {
            assert!(doc.contains(&format!("| {code} | {name} | ")), "docs/clients.md lacks mode {code} {name}");
        }
    }

    #[test]
    fn an_unknown_mode_code_is_never_read_as_navigating() {
        assert_eq!(mode_of(99), n::Mode::Fault);
        assert_eq!(reason_of(99), None);
    }

    #[test]
    fn the_three_fault_tables_agree_bit_for_bit() {
        // the core's set, the wire's bits and the solution file's names are kept apart by
        // layer: one order for all three
        let core = [n::Faults::IMU, n::Faults::GPS, n::Faults::BARO, n::Faults::MAG];
        let wire = [m::faults::IMU, m::faults::GPS, m::faults::BARO, m::faults::MAG];
        for (k, (c, w)) in core.iter().zip(wire).enumerate() {
            assert_eq!(c.bits(), w);
            assert_eq!(strapnav_io::faults::names(w), strapnav_io::faults::NAMES[k]);
        }
    }
}
