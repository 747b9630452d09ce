//! The paper's experiment as the defaults of every scenario key: its sensors (Tables 1 and 2,
//! BMP180, TCM2-50), a parked start near Belgrade and the route of its drive.

use super::*;

impl Default for General {
    fn default() -> Self {
        Self {
            name: "paper".into(),
            description: "The paper's experiment: 6 min stationary alignment, then 9 min of driving with turns, \
                          a stop and a height profile down-up-back, GPS removed five times"
                .into(),
            date: CivilDate { year: 2026, month: 6, day: 1 },
            imu_rate_hz: 100,
            substeps: 10,
            perfect: false,
        }
    }
}

impl Default for Start {
    fn default() -> Self {
        // a road near Belgrade (the paper's authors' city), parked on a slight slope and bank
        Self {
            lat_deg: 44.7866,
            lon_deg: 20.4489,
            h_m: 160.0,
            yaw_deg: 35.0,
            grade_pct: 1.2,
            bank_deg: -0.8,
            geoid_undulation_m: 44.5,
        }
    }
}

impl Default for Vehicle {
    fn default() -> Self {
        // (duration s, end speed m/s, turn deg, end grade %): down to −11.6 m, up to +12.5 m
        // at t = 568 s, back to the start height; a 10 s stop at 474 s; the outages fall on turns.
        const ROUTE: &[(f64, f64, f64, f64)] = &[
            (15.0, 10.0, 0.0, -2.0),
            (30.0, 12.0, 0.0, -3.0),
            (12.0, 9.0, 90.0, 0.0),
            (30.0, 14.0, 0.0, 0.0),
            (12.0, 11.0, -60.0, 0.0),
            (15.0, 0.0, 0.0, 0.0),
            (10.0, 0.0, 0.0, 0.0),
            (12.0, 11.0, 0.0, 3.0),
            (30.0, 13.0, 0.0, 4.0),
            (12.0, 10.0, 90.0, 3.0),
            (30.0, 14.0, 0.0, 0.0),
            (32.0, 14.0, 0.0, -1.0),
            (15.0, 12.0, -45.0, -1.5),
            (15.0, 10.0, 70.0, -1.5),
            (30.0, 15.0, 0.0, -1.0),
            (30.0, 15.0, 0.0, 0.0),
            (10.0, 13.0, -40.0, 0.0),
            (10.0, 13.0, 40.0, 0.0),
            (30.0, 8.0, 0.0, 1.0),
            (30.0, 12.0, 0.0, 1.0),
            (20.0, 12.0, 0.0, 0.0),
            (12.0, 9.0, -90.0, 0.0),
            (28.0, 13.0, 0.0, -1.0),
            (15.0, 11.0, 60.0, -1.0),
            (10.0, 12.0, 0.0, 0.0),
            (15.0, 10.0, -80.0, 0.0),
            (15.0, 8.0, 0.0, 0.0),
            (12.0, 0.0, 0.0, 0.0),
        ];
        Self {
            alignment_s: 360.0,
            end_s: 900.0,
            roll_per_lateral_accel_deg: 0.5,
            pitch_per_accel_deg: 0.3,
            slip_per_lateral_accel_deg: 0.0,
            max_yaw_rate_deg_s: 18.0,
            max_grade_pct: 15.0,
            segments: ROUTE
                .iter()
                .map(|&(duration_s, speed_mps, turn_deg, grade)| Segment {
                    duration_s,
                    speed_mps,
                    turn_deg,
                    grade_pct: Some(grade),
                    bank_deg: None,
                })
                .collect(),
        }
    }
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            scenario: General::default(),
            start: Start::default(),
            vehicle: Vehicle::default(),
            checkpoints: [("CP1", 445.0), ("CP2", 560.0), ("CP3", 690.0), ("CP4", 850.0)]
                .iter()
                .map(|&(n, t)| Checkpoint { name: n.into(), t })
                .collect(),
            imu: Imu::default(),
            gps: Gps::default(),
            baro: Baro::default(),
            mag: Mag::default(),
        }
    }
}

const NO_MISALIGNMENT: [[f64; 3]; 3] = [[0.0; 3]; 3];

impl Default for Imu {
    fn default() -> Self {
        Self {
            perfect: false,
            gyro_bias_rad_s: [9e-3, 5.075e-3, 6.515e-3],
            gyro_scale_factor: [-6.49e-2, -4.99e-3, 1.72e-2],
            gyro_white_deg_sqrt_s: [9.79e-4, 1.3e-2, 7.9e-4],
            gyro_random_walk_deg_s_sqrt_s: [8.4e-3, 8.71e-3, 8.555e-3],
            gyro_misalignment_rad: NO_MISALIGNMENT,
            gyro_range_deg_s: 20.0,
            accel_bias_m_s2: [-7.17e-3, -7.506e-3, 8.25e-2],
            accel_scale_factor: [-1.03e-3, -4.49e-3, -5.88e-3],
            accel_white_m_s_sqrt_s: [6.14e-4, 7.34e-4, 2.18e-3],
            accel_random_walk_m_s2_sqrt_s: [6.48e-4, 5.73e-4, 1.94e-3],
            accel_misalignment_rad: NO_MISALIGNMENT,
            accel_range_m_s2: 20.0,
            mounting_deg: [0.0; 3],
            vibration: Vibration::default(),
        }
    }
}

impl Default for Vibration {
    fn default() -> Self {
        // a petrol four-cylinder car: idle 800 rpm → 26.7 Hz firing tone; road vibration
        // ~0.4 m/s² RMS vertical at 15 m/s, 4–30 Hz (wheel hop, road texture). The body's own
        // bounce and pitch modes (1–2 Hz) move the whole vehicle: they belong to the truth
        // trajectory, not to the sensor error, and are not simulated.
        Self {
            enabled: true,
            idle_rpm: 800.0,
            rpm_per_mps: 110.0,
            max_rpm: 3000.0,
            cylinders: 4,
            engine_accel_m_s2: [0.04, 0.05, 0.10],
            engine_gyro_deg_s: [0.05, 0.04, 0.02],
            road_accel_rms_m_s2: [0.15, 0.20, 0.40],
            road_gyro_rms_deg_s: [0.35, 0.40, 0.15],
            road_ref_speed_mps: 15.0,
            road_band_hz: [4.0, 30.0],
            road_tones: 24,
        }
    }
}

impl Default for Gps {
    fn default() -> Self {
        Self {
            perfect: false,
            rate_hz: 1,
            position_sigma_m: [2.0, 2.0, 3.5],
            position_tau_s: 60.0,
            position_white_m: [0.3, 0.3, 0.5],
            velocity_sigma_m_s: [0.07, 0.07, 0.10],
            lever_arm_m: [0.0, 0.0, 0.0],
            outages: vec![[620.0, 625.0], [700.0, 705.0], [795.0, 800.0], [840.0, 850.0], [860.0, 885.0]],
            outage_rows: OutageRows::Gap,
        }
    }
}

impl Default for Baro {
    fn default() -> Self {
        Self {
            perfect: false,
            rate_hz: 25,
            offset_pa: 120.0,
            drift_pa_per_s: 0.01,
            noise_pa: 3.0,
            quantum_pa: 1.0,
            temperature_offset_c: 7.0,
            temperature_quantum_c: 0.1,
        }
    }
}

impl Default for Mag {
    fn default() -> Self {
        Self {
            perfect: false,
            rate_hz: 10,
            noise_ut: 0.1,
            hard_iron_ut: [0.8, -0.5, 0.4],
            soft_iron: [[1.02, 0.015, 0.0], [0.015, 0.985, 0.0], [0.0, 0.0, 1.0]],
            quantum_ut: 0.01,
        }
    }
}
