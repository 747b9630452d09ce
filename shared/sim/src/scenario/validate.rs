//! What the simulation relies on, checked when a scenario is read.

// validation writes `!(x > 0.0)` on purpose: a NaN must fail it
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::{Scenario, ScenarioError};

impl Scenario {
    /// Check everything that the simulation relies on.
    pub fn validate(&self, origin: &str) -> Result<(), ScenarioError> {
        let bad = |message: String| Err(ScenarioError::Invalid { origin: origin.to_string(), message });
        let g = &self.scenario;
        if g.imu_rate_hz == 0 || g.imu_rate_hz > 10_000 {
            return bad(format!("scenario.imu_rate_hz = {} must be in 1..=10000", g.imu_rate_hz));
        }
        if g.substeps < 2 || !g.substeps.is_multiple_of(2) || g.substeps > 100 {
            return bad(format!("scenario.substeps = {} must be even and in 2..=100", g.substeps));
        }
        for (name, rate) in [("gps", self.gps.rate_hz), ("baro", self.baro.rate_hz), ("mag", self.mag.rate_hz)] {
            if rate == 0 || !g.imu_rate_hz.is_multiple_of(rate) {
                return bad(format!("{name}.rate_hz = {rate} must divide scenario.imu_rate_hz = {}", g.imu_rate_hz));
            }
        }
        let st = &self.start;
        if !(-85.0..=85.0).contains(&st.lat_deg) || !(-180.0..=180.0).contains(&st.lon_deg) {
            return bad(format!(
                "start position {}°, {}° is outside ±85° latitude, ±180° longitude",
                st.lat_deg, st.lon_deg
            ));
        }
        if !(-400.0..=8000.0).contains(&st.h_m) {
            return bad(format!("start.h_m = {} is outside −400..8000 m", st.h_m));
        }
        let v = &self.vehicle;
        if !(v.alignment_s >= 0.0) {
            return bad("vehicle.alignment_s must be ≥ 0".into());
        }
        let driving: f64 = v.segments.iter().map(|s| s.duration_s).sum();
        if !(v.end_s + 1e-9 >= v.alignment_s + driving) {
            return bad(format!(
                "vehicle.end_s = {} is shorter than the alignment ({} s) plus the segments ({driving} s)",
                v.end_s, v.alignment_s
            ));
        }
        let mut speed = 0.0f64;
        let mut grade = st.grade_pct;
        for (i, s) in v.segments.iter().enumerate() {
            let n = i + 1;
            if !(s.duration_s > 0.0) {
                return bad(format!("vehicle.segment {n}: duration_s must be > 0"));
            }
            if !(s.speed_mps >= 0.0 && s.speed_mps <= 70.0) {
                return bad(format!("vehicle.segment {n}: speed_mps = {} outside 0..70", s.speed_mps));
            }
            // smootherstep peak rate is 1.875 × the mean rate
            let peak_yaw = 1.875 * s.turn_deg.abs() / s.duration_s;
            if peak_yaw > v.max_yaw_rate_deg_s {
                return bad(format!(
                    "vehicle.segment {n}: turn of {}° in {} s peaks at {peak_yaw:.1}°/s, above vehicle.max_yaw_rate_deg_s = {}",
                    s.turn_deg, s.duration_s, v.max_yaw_rate_deg_s
                ));
            }
            if s.turn_deg != 0.0 && speed.min(s.speed_mps) < 1.0 {
                return bad(format!("vehicle.segment {n}: a turn needs the vehicle moving (≥ 1 m/s) at both ends"));
            }
            let g1 = s.grade_pct.unwrap_or(grade);
            if g1.abs() > v.max_grade_pct {
                return bad(format!("vehicle.segment {n}: grade {g1}% exceeds vehicle.max_grade_pct"));
            }
            speed = s.speed_mps;
            grade = g1;
        }
        for c in &self.checkpoints {
            if !(c.t >= 0.0 && c.t <= v.end_s) || c.name.is_empty() || c.name.contains(',') {
                return bad(format!(
                    "checkpoint {:?} at t = {}: needs a name without commas and 0 ≤ t ≤ end_s",
                    c.name, c.t
                ));
            }
        }
        for w in &self.gps.outages {
            if !(w[0] < w[1]) {
                return bad(format!("gps.outages: window {w:?} must have from < to"));
            }
        }
        if !(self.gps.position_tau_s > 0.0) {
            return bad("gps.position_tau_s must be > 0".into());
        }
        if self.imu.gyro_range_deg_s <= 0.0 || self.imu.accel_range_m_s2 <= 0.0 {
            return bad("imu ranges must be > 0".into());
        }
        let vib = &self.imu.vibration;
        if vib.enabled
            && (vib.idle_rpm <= 0.0
                || vib.cylinders == 0
                || vib.road_ref_speed_mps <= 0.0
                || !(vib.road_band_hz[0] > 0.0 && vib.road_band_hz[0] < vib.road_band_hz[1]))
        {
            return bad(
                "imu.vibration: idle_rpm, cylinders, road_ref_speed_mps must be > 0 and road_band_hz ascending".into(),
            );
        }
        if self.baro.quantum_pa < 0.0 || self.mag.quantum_ut < 0.0 || self.baro.temperature_quantum_c < 0.0 {
            return bad("quantum values must be ≥ 0".into());
        }
        Ok(())
    }
}
