//! The vehicle's motion as smooth analytic functions of time: horizontal speed, heading, road
//! grade and bank, each moving between segment end values along a quintic "smootherstep"
//! (continuous up to the second derivative, so the angular rate and the specific force are
//! continuous and their interval means are integrated exactly).

use crate::scenario::Scenario;
use nalgebra::{Rotation3, Vector3};

/// Quintic smootherstep s(τ) = 6τ⁵ − 15τ⁴ + 10τ³ and its first two derivatives.
fn smootherstep(tau: f64) -> (f64, f64, f64) {
    let t = tau.clamp(0.0, 1.0);
    let t2 = t * t;
    let s = t2 * t * (10.0 - 15.0 * t + 6.0 * t2);
    let ds = 30.0 * t2 * (1.0 - t) * (1.0 - t);
    let dds = 60.0 * t * (1.0 - t) * (1.0 - 2.0 * t);
    (s, ds, dds)
}

#[derive(Debug, Clone, Copy)]
struct Piece {
    t0: f64,
    duration: f64,
    /// start values: speed (m/s), heading (rad), grade (tan of the road angle), bank (rad)
    v0: f64,
    psi0: f64,
    g0: f64,
    b0: f64,
    /// changes over the piece
    dv: f64,
    dpsi: f64,
    dg: f64,
    db: f64,
}

/// Kinematics at one instant: everything the navigation equations need, analytically.
#[derive(Debug, Clone, Copy)]
pub struct Kinematics {
    /// NED velocity (m/s) and its time derivative (m/s²).
    pub v_ned: Vector3<f64>,
    pub v_ned_dot: Vector3<f64>,
    /// Euler angles ZYX (rad) and their rates (rad/s).
    pub roll: f64,
    pub pitch: f64,
    pub yaw: f64,
    pub roll_dot: f64,
    pub pitch_dot: f64,
    pub yaw_dot: f64,
    /// Horizontal speed (m/s).
    pub speed: f64,
}

impl Kinematics {
    /// Body-to-navigation rotation C_b^n.
    pub fn c_bn(&self) -> Rotation3<f64> {
        Rotation3::from_euler_angles(self.roll, self.pitch, self.yaw)
    }

    /// Body rate relative to the navigation frame ω_nb^b (rad/s), from the Euler rates (ZYX).
    pub fn omega_nb_b(&self) -> Vector3<f64> {
        let (sr, cr) = self.roll.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        Vector3::new(
            self.roll_dot - self.yaw_dot * sp,
            self.pitch_dot * cr + self.yaw_dot * sr * cp,
            -self.pitch_dot * sr + self.yaw_dot * cr * cp,
        )
    }
}

/// The whole drive as a sequence of pieces (a stationary alignment, the segments, a final
/// standstill).
#[derive(Debug, Clone)]
pub struct Profile {
    pieces: Vec<Piece>,
    /// body roll per lateral acceleration (rad per m/s²) and pitch per longitudinal (rad per m/s²)
    k_roll: f64,
    k_pitch: f64,
    /// side slip per lateral acceleration (rad per m/s²)
    k_slip: f64,
}

/// Builds the pieces one after another, each starting where the previous one ended.
struct Builder {
    pieces: Vec<Piece>,
    t: f64,
    speed: f64,
    psi: f64,
    grade: f64,
    bank: f64,
}

impl Builder {
    fn push(&mut self, duration: f64, speed: f64, dpsi: f64, grade: f64, bank: f64) {
        if duration > 0.0 {
            self.pieces.push(Piece {
                t0: self.t,
                duration,
                v0: self.speed,
                psi0: self.psi,
                g0: self.grade,
                b0: self.bank,
                dv: speed - self.speed,
                dpsi,
                dg: grade - self.grade,
                db: bank - self.bank,
            });
        }
        self.t += duration;
        self.speed = speed;
        self.psi += dpsi;
        self.grade = grade;
        self.bank = bank;
    }
}

impl Profile {
    pub fn new(s: &Scenario) -> Self {
        let v = &s.vehicle;
        let mut b = Builder {
            pieces: Vec::with_capacity(v.segments.len() + 2),
            t: 0.0,
            speed: 0.0,
            psi: s.start.yaw_deg.to_radians(),
            grade: s.start.grade_pct / 100.0,
            bank: s.start.bank_deg.to_radians(),
        };
        let (g, bk) = (b.grade, b.bank);
        b.push(v.alignment_s, 0.0, 0.0, g, bk);
        for seg in &v.segments {
            let g1 = seg.grade_pct.map(|p| p / 100.0).unwrap_or(b.grade);
            let b1 = seg.bank_deg.map(f64::to_radians).unwrap_or(b.bank);
            b.push(seg.duration_s, seg.speed_mps, seg.turn_deg.to_radians(), g1, b1);
        }
        // hold the last state to the end (and a little beyond, for evaluation at end_s)
        let rest = (v.end_s - b.t).max(0.0) + 1.0;
        let (sp, g, bk) = (b.speed, b.grade, b.bank);
        b.push(rest, sp, 0.0, g, bk);
        Self {
            pieces: b.pieces,
            k_roll: v.roll_per_lateral_accel_deg.to_radians(),
            k_pitch: v.pitch_per_accel_deg.to_radians(),
            k_slip: v.slip_per_lateral_accel_deg.to_radians(),
        }
    }

    fn piece(&self, t: f64) -> &Piece {
        // pieces are few (tens): a binary search on the start times
        let i = self.pieces.partition_point(|p| p.t0 <= t).saturating_sub(1);
        &self.pieces[i.min(self.pieces.len() - 1)]
    }

    /// The kinematics at time `t` (s).
    pub fn at(&self, t: f64) -> Kinematics {
        let p = self.piece(t);
        let tau = (t - p.t0) / p.duration;
        let (s, ds, dds) = smootherstep(tau);
        let (ds, dds) = (ds / p.duration, dds / (p.duration * p.duration));
        let speed = p.v0 + p.dv * s;
        let speed_dot = p.dv * ds;
        let speed_ddot = p.dv * dds;
        let psi = p.psi0 + p.dpsi * s;
        let psi_dot = p.dpsi * ds;
        let psi_ddot = p.dpsi * dds;
        let grade = p.g0 + p.dg * s;
        let grade_dot = p.dg * ds;
        let bank = p.b0 + p.db * s;
        let bank_dot = p.db * ds;

        let (sp, cp) = psi.sin_cos();
        let v_ned = Vector3::new(speed * cp, speed * sp, -speed * grade);
        let v_ned_dot = Vector3::new(
            speed_dot * cp - speed * psi_dot * sp,
            speed_dot * sp + speed * psi_dot * cp,
            -(speed_dot * grade + speed * grade_dot),
        );
        // the body leans out of a turn (centripetal acceleration v·ψ̇ to the right for ψ̇ > 0),
        // yaws into it by the tyres' slip angle (its velocity, the course ψ, points outwards of
        // its heading), and pitches up when accelerating
        let a_lat = speed * psi_dot;
        let a_lat_dot = speed_dot * psi_dot + speed * psi_ddot;
        Kinematics {
            v_ned,
            v_ned_dot,
            roll: bank - self.k_roll * a_lat,
            pitch: grade.atan() + self.k_pitch * speed_dot,
            yaw: psi + self.k_slip * a_lat,
            roll_dot: bank_dot - self.k_roll * a_lat_dot,
            pitch_dot: grade_dot / (1.0 + grade * grade) + self.k_pitch * speed_ddot,
            yaw_dot: psi_dot + self.k_slip * a_lat_dot,
            speed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smootherstep_derivatives_match_finite_differences() {
        for tau in [0.1, 0.3, 0.5, 0.77, 0.95] {
            let h = 1e-6;
            let (a, _, _) = smootherstep(tau - h);
            let (b, _, _) = smootherstep(tau + h);
            let (_, ds, dds) = smootherstep(tau);
            assert!(((b - a) / (2.0 * h) - ds).abs() < 1e-6);
            let (_, da, _) = smootherstep(tau - h);
            let (_, db, _) = smootherstep(tau + h);
            assert!(((db - da) / (2.0 * h) - dds).abs() < 1e-5);
        }
    }

    #[test]
    fn analytic_rates_match_finite_differences_along_the_paper_route() {
        let p = Profile::new(&Scenario::paper());
        let h = 1e-5;
        for t in [365.0, 410.3, 455.2, 490.0, 531.7, 612.4, 705.5, 797.1, 862.0] {
            let k = p.at(t);
            let (a, b) = (p.at(t - h), p.at(t + h));
            let d = |x: f64, y: f64| (y - x) / (2.0 * h);
            assert!((d(a.roll, b.roll) - k.roll_dot).abs() < 1e-7, "roll at {t}");
            assert!((d(a.pitch, b.pitch) - k.pitch_dot).abs() < 1e-7, "pitch at {t}");
            assert!((d(a.yaw, b.yaw) - k.yaw_dot).abs() < 1e-7, "yaw at {t}");
            let vd = (b.v_ned - a.v_ned) / (2.0 * h);
            assert!((vd - k.v_ned_dot).norm() < 1e-6, "v at {t}");
        }
    }
}
