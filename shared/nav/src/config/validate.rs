//! Values the core relies on, checked once when a configuration is read or overridden.

// validation writes `!(x > 0.0)` on purpose: a NaN must fail it
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::{ConfigError, ImuConfig, NavConfig};

impl NavConfig {
    /// Check values the core relies on.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |m: String| Err(ConfigError::Invalid(m));
        if ImuConfig::of_model(&self.imu.model).is_none() {
            return bad(format!("imu.model = {:?}: known models are {}", self.imu.model, super::IMU_MODELS.join(", ")));
        }
        if !(self.imu.rate_hz > 0.0 && self.imu.rate_hz <= 10_000.0) {
            return bad(format!("imu.rate_hz = {} must be in (0, 10000]", self.imu.rate_hz));
        }
        if !(self.align.duration_s >= 0.0 && self.align.coarse_s > 0.0 && self.align.window_s > 0.0) {
            return bad("align.duration_s must be ≥ 0, align.coarse_s and align.window_s > 0".into());
        }
        if !(self.align.speed_sigmas >= 0.0
            && self.align.speed_allowance_max_m_s >= 0.0
            && self.nhc.slip_per_lateral_accel_deg_s2 >= 0.0)
        {
            return bad("align.speed_sigmas, align.speed_allowance_max_m_s and nhc.slip_per_lateral_accel_deg_s2 \
                 must be ≥ 0"
                .into());
        }
        for (key, v) in [
            ("nhc.pitch_per_accel_deg_s2", self.nhc.pitch_per_accel_deg_s2),
            ("nhc.pitch_per_accel_sigma_deg_s2", self.nhc.pitch_per_accel_sigma_deg_s2),
        ] {
            // a car pitches a fraction of a degree per m/s²: beyond 2 is not a car's
            if !(0.0..=2.0).contains(&v) {
                return bad(format!("{key} = {v} must be in [0, 2] (deg per m/s²)"));
            }
        }
        if self.align.coarse_s > self.align.duration_s && self.align.duration_s > 0.0 {
            return bad(format!(
                "align.coarse_s = {} exceeds align.duration_s = {}",
                self.align.coarse_s, self.align.duration_s
            ));
        }
        if !(self.ekf.predict_interval_s > 0.0 && self.ekf.predict_interval_s <= 1.0) {
            return bad("ekf.predict_interval_s must be in (0, 1]".into());
        }
        let d = self.ekf.correction_delay_s;
        if !(d > 0.0 && d <= 1.0) {
            return bad(format!(
                "ekf.correction_delay_s = {d} must be in (0, 1] (the strapdown needs at least one IMU period)"
            ));
        }
        if d * self.imu.rate_hz < 1.0 {
            return bad(format!("ekf.correction_delay_s = {d} is shorter than one IMU period"));
        }
        if !(self.gps.timeout_s > 0.0
            && self.gps.correlation_time_s > 0.0
            && self.gps.vertical_correlation_time_s > 0.0)
        {
            return bad("gps.timeout_s and the gps correlation times must be > 0".into());
        }
        if !(0.0..=0.99).contains(&self.gps.correlated_fraction) {
            return bad("gps.correlated_fraction must be in [0, 0.99]".into());
        }
        for (name, v) in [
            ("imu.latency_s", self.imu.latency_s),
            ("gps.latency_s", self.gps.latency_s),
            ("baro.latency_s", self.baro.latency_s),
            ("mag.latency_s", self.mag.latency_s),
        ] {
            if !(0.0..=10.0).contains(&v) {
                return bad(format!("{name} = {v} must be in [0, 10] s"));
            }
        }
        if !(0.0..=1.0).contains(&self.gps.time_offset_sigma_s) {
            return bad(format!("gps.time_offset_sigma_s = {} must be in [0, 1] s", self.gps.time_offset_sigma_s));
        }
        if !(0.0..=10.0).contains(&self.nhc.mounting_sigma_deg) {
            return bad(format!("nhc.mounting_sigma_deg = {} must be in [0, 10]°", self.nhc.mounting_sigma_deg));
        }
        if !(0.0..=1.0).contains(&self.gps.velocity_latency_sigma_s) {
            return bad(format!(
                "gps.velocity_latency_sigma_s = {} must be in [0, 1] s",
                self.gps.velocity_latency_sigma_s
            ));
        }
        if !(0.0..=1.0).contains(&self.gps.velocity_latency_s) {
            return bad(format!("gps.velocity_latency_s = {} must be in [0, 1] s", self.gps.velocity_latency_s));
        }
        if !(self.imu.gyro_range_deg_s >= 0.0 && self.imu.accel_range_m_s2 >= 0.0) {
            return bad("imu.gyro_range_deg_s and imu.accel_range_m_s2 must be ≥ 0 (0: unknown)".into());
        }
        for (name, v) in
            [("imu.stuck_samples", self.imu.stuck_samples), ("baro.frozen_samples", self.baro.frozen_samples)]
        {
            if v < 3 {
                return bad(format!("{name} = {v} must be ≥ 3 (fewer repeats happen by chance)"));
            }
        }
        if self.output.decimation == 0 {
            return bad("output.decimation must be ≥ 1".into());
        }
        let positive = [
            ("gps.gate_sigma", self.gps.gate_sigma),
            ("gps.reanchor_after_s", self.gps.reanchor_after_s),
            ("baro.noise_m", self.baro.noise_m),
            ("baro.gate_sigma", self.baro.gate_sigma),
            ("mag.heading_sigma_deg", self.mag.heading_sigma_deg),
            ("mag.gate_sigma", self.mag.gate_sigma),
            ("mag.max_rate_hz", self.mag.max_rate_hz),
            ("mag.noise_ut", self.mag.noise_ut),
            ("nhc.sigma_lateral_m_s", self.nhc.sigma_lateral_m_s),
            ("nhc.sigma_vertical_m_s", self.nhc.sigma_vertical_m_s),
            ("zupt.velocity_sigma_m_s", self.zupt.velocity_sigma_m_s),
            ("zupt.rate_sigma_deg_s", self.zupt.rate_sigma_deg_s),
            ("gps.default_hacc_m", self.gps.default_hacc_m),
            ("gps.default_vacc_m", self.gps.default_vacc_m),
            ("gps.default_sacc_m_s", self.gps.default_sacc_m_s),
            ("supervisor.imu_stale_s", self.supervisor.imu_stale_s),
            ("supervisor.stall_s", self.supervisor.stall_s),
            ("imu.hold_rate_sigma_deg_s", self.imu.hold_rate_sigma_deg_s),
            ("imu.hold_accel_sigma_m_s2", self.imu.hold_accel_sigma_m_s2),
            ("baro.rebias_after_s", self.baro.rebias_after_s),
            ("mag.norm_tolerance", self.mag.norm_tolerance),
            ("mag.dip_tolerance_deg", self.mag.dip_tolerance_deg),
            ("align.min_coarse_s", self.align.min_coarse_s),
            ("align.course_speed_min_m_s", self.align.course_speed_min_m_s),
            ("align.course_rate_max_deg_s", self.align.course_rate_max_deg_s),
            ("align.course_heading_sigma_deg", self.align.course_heading_sigma_deg),
            ("align.unknown_heading_sigma_deg", self.align.unknown_heading_sigma_deg),
            ("align.in_motion_tilt_sigma_deg", self.align.in_motion_tilt_sigma_deg),
            ("align.course_reset_deg", self.align.course_reset_deg),
        ];
        for (name, v) in positive {
            if !(v > 0.0) {
                return bad(format!("{name} = {v} must be > 0"));
            }
        }
        if let Some(m) = self.numbers_problem() {
            return bad(m);
        }
        Ok(())
    }

    /// Every number of the configuration by its key: none may be NaN, and a 1-σ (a key naming
    /// a `sigma`, not a gate's, or one of [`NOISE_KEYS`]) must be finite and ≥ 0 (0: known):
    /// an infinite one makes every update of its sensor a failed one. (Elsewhere, as for a
    /// gate or a time limit, an infinite value means "never".)
    fn numbers_problem(&self) -> Option<String> {
        /// The 1-σ keys whose names do not say `sigma`.
        const NOISE_KEYS: [&str; 5] =
            ["baro.noise_m", "mag.noise_ut", "gps.default_hacc_m", "gps.default_vacc_m", "gps.default_sacc_m_s"];
        fn walk(prefix: &str, v: &toml::Value) -> Option<String> {
            match v {
                toml::Value::Table(t) => t
                    .iter()
                    .find_map(|(k, v)| walk(&if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") }, v)),
                toml::Value::Array(a) => a.iter().find_map(|v| walk(prefix, v)),
                toml::Value::Float(x) if x.is_nan() => Some(format!("{prefix} = nan is not a number")),
                toml::Value::Float(x) => {
                    let leaf = prefix.rsplit('.').next().unwrap_or(prefix);
                    let sigma = (leaf.contains("sigma") && !leaf.starts_with("gate_") && !leaf.ends_with("sigmas"))
                        || NOISE_KEYS.contains(&prefix);
                    (sigma && !(x.is_finite() && *x >= 0.0)).then(|| format!("{prefix} = {x} must be a finite 1-σ ≥ 0"))
                }
                _ => None,
            }
        }
        toml::Value::try_from(self).ok().and_then(|v| walk("", &v))
    }
}
