//! The filter's measurements: GPS position and velocity (lever arm, correlated error, gate and
//! re-anchoring), barometric height, magnetic heading, and the land vehicle's own constraints.
//! What each fault found here leads to is in `faults`.

use super::faults::frozen_run_length;
use super::{
    Ekf, FAULT_FLAG_HOLD_NS, MAX_MEASUREMENT_AGE_NS, MIN_POSITION_SIGMA_M, MIN_VELOCITY_SIGMA_M_S, aiding, state,
    update,
};
use crate::messages::{Faults, InsPhase, InsState};
use crate::types::{BaroSample, GpsFix, InputError, MagSample};
use nalgebra::Vector3;
use state::{TOFF, VLAT};

use strapnav_earth::atmosphere::altitude_from_pressure;
use strapnav_earth::earth_rate_ned;
use strapnav_earth::geodesy::ned_difference;
use strapnav_earth::gravity::normal_gravity;

impl Ekf {
    pub(super) fn vehicle_aiding(&mut self, s: &InsState) {
        let c_bn = s.q_bn.to_rotation_matrix().into_inner();
        let speed = s.vel_ned.norm();
        if s.stationary && self.cfg.zupt.enabled {
            let mut obs = aiding::vehicle::zupt(&s.vel_ned, self.cfg.zupt.velocity_sigma_m_s);
            let w_earth_b = c_bn.transpose() * earth_rate_ned(s.pos.lat_rad);
            obs.extend(aiding::vehicle::zaru(
                &self.last_mean_w_b,
                &w_earth_b,
                &s.gyro_scale,
                // an idling engine's vibration leaves the interval's mean rate uncertain
                self.cfg.zupt.rate_sigma_deg_s.to_radians().hypot(self.last_mean_w_sigma),
            ));
            let (f, r) = self.fuse(&obs, 5.0);
            self.stats.zupt_fused += u64::from(f);
            self.stats.zupt_rejected += u64::from(r);
        } else if self.cfg.nhc.enabled && speed > self.cfg.nhc.min_speed_m_s {
            let n = &self.cfg.nhc;
            // the body pitches on its suspension when the car speeds up or brakes (nose up,
            // nose down), so its velocity leaves the body's x axis by k·a (rad, k a state)
            let g_ned = Vector3::new(0.0, 0.0, normal_gravity(s.pos.lat_rad, s.pos.h_m));
            let a_b = c_bn.transpose() * (self.last_mean_f_ned + g_ned);
            let a_v = self.mount.matrix() * a_b;
            let estimated = n.pitch_per_accel_sigma_deg_s2 > 0.0;
            // and its tyres slip in a turn: the velocity leaves the body's axis sideways
            let slip = n.slip_per_lateral_accel_deg_s2.to_radians() * a_b.y.abs();
            let sigma_lateral = n.sigma_lateral_m_s.hypot(speed * slip);
            let obs = aiding::vehicle::nhc(
                &c_bn,
                self.mount.matrix(),
                &s.vel_ned,
                &self.last_mean_w_b,
                &Vector3::from(n.lever_arm_m),
                aiding::vehicle::Squat { rad_per_m_s2: self.squat_rad_per_m_s2, accel_m_s2: a_v.x, estimated },
                sigma_lateral,
                n.sigma_vertical_m_s,
            );
            let (f, r) = self.fuse(&obs, 5.0);
            self.stats.nhc_fused += u64::from(f);
            self.stats.nhc_rejected += u64::from(r);
        }
    }

    /// A GPS report.
    pub fn on_gps(&mut self, fix: &GpsFix) -> Result<(), InputError> {
        fix.validate()?;
        let g = self.cfg.gps.clone();
        let hacc = fix.hacc_m.unwrap_or(g.default_hacc_m).max(MIN_POSITION_SIGMA_M);
        if !self.cfg.gps_usable(fix) {
            return Ok(());
        }
        self.last_gps_ns = Some(fix.t_ns);
        let Some(s) = self.ins_for(fix.t_ns) else { return Ok(()) };
        let vacc = fix.vacc_m.unwrap_or(g.default_vacc_m).max(MIN_POSITION_SIGMA_M);
        let sacc = fix.sacc_m_s.unwrap_or(g.default_sacc_m_s).max(MIN_VELOCITY_SIGMA_M_S);
        let frac = g.correlated_fraction;
        self.gm_sigma = Vector3::new(hacc, hacc, vacc) * frac.sqrt();
        let white = Vector3::new(hacc, hacc, vacc) * (1.0 - frac).sqrt();

        let c_bn = s.q_bn.to_rotation_matrix().into_inner();
        let lever = c_bn * Vector3::from(g.lever_arm_m);
        // the fix stamped t is of the INS state at t − the GPS time offset
        let tau = self.time_offset_s;
        let dt = crate::time::dt_s(s.t_ns, fix.t_ns) - tau;
        let p_ins = crate::strapdown::offset_geodetic_small(&s.pos, &(s.vel_ned * dt));
        let accel_ned = s.q_bn * s.f_b + Vector3::new(0.0, 0.0, normal_gravity(s.pos.lat_rad, s.pos.h_m));
        let nominal = crate::strapdown::offset_geodetic_small(&p_ins, &(lever + self.gm));
        let residual = ned_difference(&nominal, &fix.pos);
        self.faults.last_gps_height = Some((fix.t_ns, -residual.z, vacc));
        if s.phase == InsPhase::Navigating && self.heading_from_course(&s, fix, &residual, hacc, sacc) {
            // the heading, velocity and position were wrong: they are GPS's now
            self.consecutive_gps_rejections = 0;
            self.first_gps_rejection_ns = None;
            self.epoch_flags = (true, false);
            self.emit(fix.t_ns);
            return Ok(());
        }
        let mut obs = aiding::gps::position(&residual, &lever, &white);
        // a later offset puts the INS position further back: ∂/∂offset = −v
        for (k, o) in obs.iter_mut().enumerate() {
            o.h.push((TOFF.start, -s.vel_ned[k]));
        }
        // the barometer carries the height while navigating, unless it is distrusted
        let baro_sound = self.baro_bias.is_some() && !self.faults_at(fix.t_ns).contains(Faults::BARO);
        if s.phase == InsPhase::Navigating && !g.height_while_navigating && baro_sound {
            obs.truncate(2);
        }
        // the fix is judged as a whole on its horizontal innovations
        let worst = obs[..2]
            .iter()
            .map(|o| {
                let (nu, sv) = update::innovation(&self.x, &self.p, o);
                nu * nu / sv
            })
            .fold(0.0, f64::max);
        let mut rejected = false;
        let lever_v = c_bn * self.last_mean_w_b.cross(&Vector3::from(g.lever_arm_m));
        // the INS velocity at the time the fix's velocity is of (its latency before the fix),
        // from the state's acceleration (specific force plus gravity, NED)
        let lag = g.velocity_latency_s + self.velocity_lag_s;
        let v_ins = if lag != 0.0 || tau != 0.0 {
            let back_s = crate::time::dt_s(fix.t_ns, s.t_ns) + lag + tau;
            s.vel_ned - accel_ned * back_s
        } else {
            s.vel_ned
        };
        let frozen = self.velocity_frozen(fix);
        let vel_obs = fix.vel_ned_m_s.filter(|_| g.use_velocity && !frozen).map(|v| {
            let mut obs = aiding::gps::velocity(&(v - (v_ins + lever_v)), &lever_v, sacc);
            // a later offset or a longer lag: the velocity of an earlier INS state
            for (k, o) in obs.iter_mut().enumerate() {
                o.h.push((TOFF.start, -accel_ned[k]));
                o.h.push((VLAT.start, -accel_ned[k]));
            }
            obs
        });
        if worst > g.gate_sigma * g.gate_sigma {
            rejected = true;
            self.stats.gps_rejected += 1;
            self.consecutive_gps_rejections += 1;
            let first = *self.first_gps_rejection_ns.get_or_insert(fix.t_ns);
            // the fix's velocity agreeing with the INS says the INS is sound: its positions are
            // what is wrong, believed only once rejected for `reanchor_after_s`
            let velocity_agrees = vel_obs.as_ref().is_some_and(|obs| {
                obs.iter().all(|o| {
                    let (nu, sv) = update::innovation(&self.x, &self.p, o);
                    nu * nu / sv <= g.gate_sigma * g.gate_sigma
                })
            });
            let long_enough = crate::time::dt_s(first, fix.t_ns) >= g.reanchor_after_s;
            if self.consecutive_gps_rejections >= g.reset_after_rejections && (!velocity_agrees || long_enough) {
                self.reanchor(&residual, &Vector3::new(hacc, hacc, vacc));
            } else if velocity_agrees && let Some(obs) = &vel_obs {
                // a receiver's velocity (Doppler) does not share its position's error: fused on
                // its own, it keeps the INS from drifting while the positions are refused
                let (fused, _) = self.fuse(obs, g.gate_sigma);
                self.stats.gps_velocity_only += u64::from(fused > 0);
            }
        } else {
            self.consecutive_gps_rejections = 0;
            self.first_gps_rejection_ns = None;
            let (fused, _) = self.fuse(&obs, g.gate_sigma);
            self.stats.gps_fused += u64::from(fused > 0);
            if let Some(obs) = &vel_obs {
                let (_, r) = self.fuse(obs, g.gate_sigma);
                self.stats.gps_velocity_rejected += u64::from(r);
            }
        }
        if rejected || frozen {
            self.faults.gps_until_ns = Some(fix.t_ns + self.cfg.gps_timeout_ns().max(FAULT_FLAG_HOLD_NS));
        } else {
            self.faults.gps_until_ns = None;
        }
        self.epoch_flags = (!rejected, rejected);
        self.emit(fix.t_ns);
        Ok(())
    }

    /// The INS state a measurement at `t_ns` is compared with: the newest, which in event-time
    /// order is the one at or just before it. A measurement further from it than
    /// [`MAX_MEASUREMENT_AGE_NS`] is skipped and counted: older (a live source that stalled),
    /// or newer (the states between were lost on the way: a live queue overflowed while the
    /// filter was stopped). Neither can be compared with a state that far away.
    fn ins_for(&mut self, t_ns: i64) -> Option<InsState> {
        let s = self.ins.filter(|_| self.active)?;
        if s.t_ns - t_ns > MAX_MEASUREMENT_AGE_NS {
            self.stats.stale_measurements += 1;
            return None;
        }
        if t_ns - s.t_ns > MAX_MEASUREMENT_AGE_NS {
            self.stats.measurements_without_state += 1;
            return None;
        }
        Some(s)
    }

    /// A barometer reading.
    pub fn on_baro(&mut self, b: &BaroSample) -> Result<(), InputError> {
        b.validate()?;
        let (Some(s), Some(bias)) = (self.ins_for(b.t_ns), self.baro_bias) else { return Ok(()) };
        if !self.cfg.baro.enabled {
            return Ok(());
        }
        let min_run = self.cfg.baro.frozen_samples;
        let f = &mut self.faults;
        let same = f.last_pressure_pa.replace(b.pressure_pa).is_some_and(|p| p.to_bits() == b.pressure_pa.to_bits());
        f.baro_repeats = if same { f.baro_repeats + 1 } else { 0 };
        let frozen_run = frozen_run_length(f.baro_pairs, f.baro_equal_pairs, min_run);
        if f.baro_repeats + 1 < frozen_run {
            f.baro_pairs += 1;
            f.baro_equal_pairs += u64::from(same);
        }
        if f.baro_repeats + 1 >= frozen_run {
            // frozen: its heights say nothing (GPS height carries the vertical meanwhile)
            self.stats.baro_frozen += 1;
            f.baro_until_ns = Some(b.t_ns + FAULT_FLAG_HOLD_NS);
            f.first_baro_rejection_ns = None;
            return Ok(());
        }
        let dt = crate::time::dt_s(s.t_ns, b.t_ns);
        let h_ins = s.pos.h_m - s.vel_ned.z * dt;
        let residual = altitude_from_pressure(b.pressure_pa) - (h_ins + bias);
        let (fused, r) = self.fuse(&[aiding::baro::height(residual, self.cfg.baro.noise_m)], self.cfg.baro.gate_sigma);
        self.stats.baro_fused += u64::from(fused);
        self.stats.baro_rejected += u64::from(r);
        if r > 0 {
            let first = *self.faults.first_baro_rejection_ns.get_or_insert(b.t_ns);
            // two in a row make a fault (one is noise's tail)
            if b.t_ns > first {
                self.faults.baro_until_ns = Some(b.t_ns + FAULT_FLAG_HOLD_NS);
            }
            // rejected for long: GPS height says who is wrong. Far from the barometer: it
            // stepped, its bias starts afresh; near it: the INS height is what is wrong (after
            // a gap), and it opens to the barometer again
            let gps = self.faults.last_gps_height.filter(|(t, _, _)| self.cfg.gps_present(Some(*t), b.t_ns));
            if crate::time::dt_s(first, b.t_ns) >= self.cfg.baro.rebias_after_s
                && let Some((_, gps_up, vacc)) = gps
            {
                if (residual - gps_up).abs() > 2.0 * vacc {
                    self.rebias_baro(residual);
                } else {
                    self.open_height(residual);
                }
            }
        } else {
            self.faults.first_baro_rejection_ns = None;
            self.faults.baro_until_ns = None;
        }
        self.emit(b.t_ns);
        Ok(())
    }

    /// A magnetometer reading.
    pub fn on_mag(&mut self, m: &MagSample) -> Result<(), InputError> {
        m.validate()?;
        let mc = self.cfg.mag.clone();
        let (Some(s), Some(field)) = (self.ins_for(m.t_ns), self.field) else { return Ok(()) };
        if !mc.enabled {
            return Ok(());
        }
        if m.device_fault {
            // the sensor says its field is not the Earth's: flagged as a disturbance is
            self.stats.mag_disturbed += 1;
            self.faults.mag_until_ns = Some(m.t_ns + FAULT_FLAG_HOLD_NS);
            return Ok(());
        }
        let calibrated = self.mag_cal.apply(&m.flux_ut);
        // (before the estimated iron comes out: its estimate's steps are not the sensor's noise)
        self.mag_noise.on_reading(m.t_ns, &calibrated);
        let min_gap = (1e9 / mc.max_rate_hz) as i64;
        if self.last_mag_ns.is_some_and(|t| m.t_ns - t < min_gap - 1_000) {
            return Ok(());
        }
        self.last_mag_ns = Some(m.t_ns);
        if s.faults.contains(Faults::IMU) {
            // the attitude is the strapdown's guess (a gap bridged, a channel held), its error
            // no white walk the filter's model describes: the flux would turn it by gains
            // computed for one, and cost the heading more than it gives (measured on the paper
            // drive, worst yaw: a 5 s gap 0.52° fused at 1 Hz, 0.41° left out, 0.42° without
            // the gap; every channel railed 2 s 0.77° against 0.51°, clean 0.35°). Either filter;
            // the strapdown's own magnetometer aiding (`paper`) is its own. After the IMU is
            // back the flux is fused again.
            self.stats.mag_imu_held += 1;
            return Ok(());
        }
        let m_cal = aiding::mag::undistort(&(calibrated - self.mag_bias), &self.mag_soft);
        if self.field_disturbed(&s, &m_cal, &field) {
            self.stats.mag_disturbed += 1;
            self.faults.mag_until_ns = Some(m.t_ns + FAULT_FLAG_HOLD_NS);
            return Ok(());
        }
        let estimated = aiding::mag::Estimated { hard_iron: mc.estimate_hard_iron, soft_iron: mc.estimate_soft_iron };
        let obs = if self.cfg.fuses_mag_vector() {
            let measured = self.mag_noise.sigma_ut().filter(|_| mc.adapt_noise);
            let sigma_ut = measured.map_or(Vector3::repeat(mc.noise_ut), |s| s.sup(&Vector3::repeat(mc.noise_ut)));
            aiding::mag::vector_obs(&s.q_bn, &m_cal, &field.b_ned_ut, &sigma_ut, estimated)
        } else {
            let sigma_rad = mc.heading_sigma_deg.to_radians();
            aiding::mag::heading_obs(&s.q_bn, &m_cal, &field.b_ned_ut, self.declination(), sigma_rad, estimated)
                .map(|o| vec![o])
        };
        let Some(obs) = obs else { return Ok(()) };
        // a reading counts once: fused if any of its observations was, rejected if any was
        let (f, r) = self.fuse(&obs, mc.gate_sigma);
        self.stats.mag_fused += u64::from(f > 0);
        self.stats.mag_rejected += u64::from(r > 0);
        self.faults.mag_until_ns = (r > 0).then_some(m.t_ns + FAULT_FLAG_HOLD_NS);
        self.emit(m.t_ns);
        Ok(())
    }
}
