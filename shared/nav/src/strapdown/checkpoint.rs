//! What a restarted strapdown needs to go on navigating without re-aligning: its navigation
//! state, the sensor errors it corrects, the references of its damping loops, where the
//! filter's corrections are, and the last IMU sample (to bridge the time it was away). Its
//! short-lived parts start afresh: the stationary detector's window, the coning memory, the
//! PI aiding's integrator.

use super::Strapdown;
use crate::mechanization::{Mechanization, NavState};
use crate::messages::{EkfOutput, InsCorrection, InsPhase, OutputLead};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use strapnav_earth::Geodetic;

/// The strapdown's state after the IMU sample at `t_ns`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    pub t_ns: i64,
    /// true: navigating; false: fine alignment
    pub navigating: bool,
    pub align_epoch: u32,
    pub align_start_ns: i64,
    pub lat_rad: f64,
    pub lon_rad: f64,
    pub h_m: f64,
    pub vel_ned_m_s: [f64; 3],
    /// body-to-NED attitude, w x y z
    pub q_bn: [f64; 4],
    pub gyro_bias_rad_s: [f64; 3],
    pub accel_bias_m_s2: [f64; 3],
    pub gyro_scale: [f64; 3],
    pub baro_reference_m: Option<f64>,
    pub ins_height_reference_m: f64,
    pub applied_through: u64,
    pub seq: u64,
    /// the last IMU sample, corrected (body FRD rad/s, m/s²), and its interval (s)
    pub last_w_b: [f64; 3],
    pub last_f_b: [f64; 3],
    pub last_dt_s: f64,
    /// the last filter output applied: its output offset (the `paper` filter's) and 1-σ
    pub last_output: Option<LastOutput>,
}

/// The parts of the last applied filter output a solution is published with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LastOutput {
    pub t_ns: i64,
    pub seq: u64,
    /// δp NED m, δv NED m/s, δψ rad (the offset's other parts are zero)
    pub offset: [f64; 9],
    pub std: [f64; 15],
    /// the solution's lead: s, δv NED m/s, δψ rad (see [`OutputLead`])
    pub lead: [f64; 7],
}

/// Why a checkpoint cannot be resumed from.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ResumeError {
    #[error("the checkpoint holds a value that is not finite")]
    NotFinite,
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::from(a)
}

impl Strapdown {
    /// The checkpoint to resume from, once it mechanizes (fine alignment or navigating).
    pub fn checkpoint(&self) -> Option<Checkpoint> {
        let m = self.mech.as_ref()?;
        let navigating = match self.phase {
            InsPhase::Navigating => true,
            InsPhase::Fine => false,
            InsPhase::Waiting | InsPhase::Coarse => return None,
        };
        let q = m.state.q_bn.into_inner();
        let last_output = self.last_output.map(|o| {
            let mut offset = [0.0; 9];
            offset[..3].copy_from_slice(o.output_offset.d_pos_ned.as_slice());
            offset[3..6].copy_from_slice(o.output_offset.d_vel_ned.as_slice());
            offset[6..].copy_from_slice(o.output_offset.d_att.as_slice());
            let mut std = [0.0; 15];
            for (k, v) in
                [o.std_pos_ned, o.std_vel_ned, o.std_att, o.std_gyro_bias, o.std_accel_bias].iter().enumerate()
            {
                std[3 * k..3 * k + 3].copy_from_slice(v.as_slice());
            }
            let mut lead = [0.0; 7];
            lead[0] = o.lead.s;
            lead[1..4].copy_from_slice(o.lead.d_vel_ned.as_slice());
            lead[4..].copy_from_slice(o.lead.d_att.as_slice());
            LastOutput { t_ns: o.t_ns, seq: o.seq, offset, std, lead }
        });
        Some(Checkpoint {
            t_ns: self.last_t_ns?,
            navigating,
            align_epoch: self.align_epoch,
            align_start_ns: self.align_start_ns,
            lat_rad: m.state.pos.lat_rad,
            lon_rad: m.state.pos.lon_rad,
            h_m: m.state.pos.h_m,
            vel_ned_m_s: m.state.vel_ned.into(),
            q_bn: [q.w, q.i, q.j, q.k],
            gyro_bias_rad_s: self.gyro_bias.into(),
            accel_bias_m_s2: self.accel_bias.into(),
            gyro_scale: self.gyro_scale.into(),
            baro_reference_m: self.baro_reference_m,
            ins_height_reference_m: self.ins_height_reference_m,
            applied_through: self.applied_through,
            seq: self.seq,
            last_w_b: self.last_w_b.into(),
            last_f_b: self.last_f_b.into(),
            last_dt_s: self.last_dt,
            last_output,
        })
    }

    /// Go on from `c` (a restarted strapdown): the next IMU sample continues the navigation,
    /// the time it was away bridged with the last sample held (as any IMU gap).
    pub fn resume(&mut self, c: &Checkpoint) -> Result<(), ResumeError> {
        let finite = [c.lat_rad, c.lon_rad, c.h_m, c.last_dt_s, c.ins_height_reference_m]
            .iter()
            .chain(c.vel_ned_m_s.iter())
            .chain(c.q_bn.iter())
            .chain(c.gyro_bias_rad_s.iter())
            .chain(c.accel_bias_m_s2.iter())
            .chain(c.gyro_scale.iter())
            .chain(c.last_w_b.iter())
            .chain(c.last_f_b.iter())
            .chain(c.last_output.iter().flat_map(|o| o.offset.iter().chain(&o.std).chain(&o.lead)))
            .all(|v| v.is_finite());
        if !finite || c.q_bn.iter().all(|v| *v == 0.0) {
            return Err(ResumeError::NotFinite);
        }
        let pos = Geodetic { lat_rad: c.lat_rad, lon_rad: c.lon_rad, h_m: c.h_m };
        let q = UnitQuaternion::from_quaternion(Quaternion::new(c.q_bn[0], c.q_bn[1], c.q_bn[2], c.q_bn[3]));
        self.mech = Some(Mechanization::new(NavState { pos, vel_ned: v3(c.vel_ned_m_s), q_bn: q }));
        self.phase = if c.navigating { InsPhase::Navigating } else { InsPhase::Fine };
        self.align_epoch = c.align_epoch;
        self.align_start_ns = c.align_start_ns;
        self.gyro_bias = v3(c.gyro_bias_rad_s);
        self.accel_bias = v3(c.accel_bias_m_s2);
        self.gyro_scale = v3(c.gyro_scale);
        self.baro_reference_m = c.baro_reference_m;
        self.ins_height_reference_m = c.ins_height_reference_m;
        self.applied_through = c.applied_through;
        self.seq = c.seq;
        self.resumed = true;
        self.last_t_ns = Some(c.t_ns);
        self.first_t_ns = Some(c.t_ns);
        self.last_w_b = v3(c.last_w_b);
        self.last_f_b = v3(c.last_f_b);
        self.last_dt = c.last_dt_s;
        self.last_output = c.last_output.as_ref().map(|o| {
            let s = |k: usize| Vector3::new(o.std[3 * k], o.std[3 * k + 1], o.std[3 * k + 2]);
            EkfOutput {
                t_ns: o.t_ns,
                seq: o.seq,
                output_offset: InsCorrection {
                    d_pos_ned: Vector3::new(o.offset[0], o.offset[1], o.offset[2]),
                    d_vel_ned: Vector3::new(o.offset[3], o.offset[4], o.offset[5]),
                    d_att: Vector3::new(o.offset[6], o.offset[7], o.offset[8]),
                    ..Default::default()
                },
                std_pos_ned: s(0),
                std_vel_ned: s(1),
                std_att: s(2),
                std_gyro_bias: s(3),
                std_accel_bias: s(4),
                lead: OutputLead {
                    s: o.lead[0],
                    d_vel_ned: Vector3::new(o.lead[1], o.lead[2], o.lead[3]),
                    d_att: Vector3::new(o.lead[4], o.lead[5], o.lead[6]),
                },
                ..Default::default()
            }
        });
        if self.field.is_none() {
            match strapnav_earth::magnetic::magnetic_field(&pos, self.date) {
                Ok(f) => self.field = Some(f),
                Err(e) => self.stats.magnetic_model_error = Some(e.to_string()),
            }
        }
        let declination = self.declination();
        if let Some(pi) = &mut self.pi {
            pi.set_declination(declination);
        }
        self.stats.resumes += 1;
        Ok(())
    }
}
