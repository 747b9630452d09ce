//! The simulated sensor errors have the configured statistics: each test runs the scenario
//! twice in lockstep, once perfect, and measures the difference.

use strapnav_earth::Geodetic;
use strapnav_earth::atmosphere::pressure_at_altitude;
use strapnav_earth::geodesy::ned_difference;
use strapnav_sim::scenario::Segment;
use strapnav_sim::truth::TruthGenerator;
use strapnav_sim::{Epoch, Scenario, SensorSet, Simulation};

/// A parked car for `seconds`, cheap to integrate.
fn parked(seconds: f64) -> Scenario {
    let mut s = Scenario::paper();
    s.vehicle.segments.clear();
    s.vehicle.alignment_s = seconds;
    s.vehicle.end_s = seconds;
    s.checkpoints.clear();
    s.gps.outages.clear();
    s.scenario.substeps = 2;
    s
}

fn lockstep(s: &Scenario, seed: u64, sensors: SensorSet, mut f: impl FnMut(&Epoch, &Epoch)) {
    let mut ideal = s.clone();
    ideal.scenario.perfect = true;
    let mut a = Simulation::new(s, seed, sensors).unwrap();
    let mut b = Simulation::new(&ideal, seed, sensors).unwrap();
    while let (Some(x), Some(y)) = (a.next_epoch().unwrap(), b.next_epoch().unwrap()) {
        f(&x, &y);
    }
}

#[derive(Default)]
struct Stats {
    n: f64,
    sum: f64,
    sum2: f64,
}

impl Stats {
    fn push(&mut self, x: f64) {
        self.n += 1.0;
        self.sum += x;
        self.sum2 += x * x;
    }
    fn mean(&self) -> f64 {
        self.sum / self.n
    }
    fn std(&self) -> f64 {
        (self.sum2 / self.n - self.mean().powi(2)).max(0.0).sqrt()
    }
}

fn autocorrelation(x: &[f64], lag: usize) -> f64 {
    let m = x.iter().sum::<f64>() / x.len() as f64;
    let var: f64 = x.iter().map(|v| (v - m).powi(2)).sum();
    let cov: f64 = x.windows(lag + 1).map(|w| (w[0] - m) * (w[lag] - m)).sum();
    cov / var
}

const IMU_ONLY: SensorSet = SensorSet { imu: true, gps: false, baro: false, mag: false };

#[test]
fn imu_bias_scale_factor_and_white_noise_match_tables_1_and_2() {
    let mut s = parked(100.0);
    s.imu.vibration.enabled = false;
    s.imu.gyro_random_walk_deg_s_sqrt_s = [0.0; 3];
    s.imu.accel_random_walk_m_s2_sqrt_s = [0.0; 3];
    let dt = 1.0 / s.scenario.imu_rate_hz as f64;
    let mut g: [Stats; 3] = Default::default();
    let mut a: [Stats; 3] = Default::default();
    lockstep(&s, 7, IMU_ONLY, |x, y| {
        if let (Some(m), Some(i)) = (&x.imu, &y.imu) {
            for k in 0..3 {
                g[k].push(m.gyro_rad_s[k] - (1.0 + s.imu.gyro_scale_factor[k]) * i.gyro_rad_s[k]);
                a[k].push(m.accel_m_s2[k] - (1.0 + s.imu.accel_scale_factor[k]) * i.accel_m_s2[k]);
            }
        }
    });
    for k in 0..3 {
        let sg = s.imu.gyro_white_deg_sqrt_s[k].to_radians() / dt.sqrt();
        let sa = s.imu.accel_white_m_s_sqrt_s[k] / dt.sqrt();
        let n = g[k].n.sqrt();
        println!(
            "axis {k}: gyro bias {:.4e} rad/s (table {:.4e}), white {:.3e} deg/√s (table {:.3e}); accel bias {:.4e} m/s² (table {:.4e}), white {:.3e} m/s/√s (table {:.3e})",
            g[k].mean(),
            s.imu.gyro_bias_rad_s[k],
            g[k].std().to_degrees() * dt.sqrt(),
            s.imu.gyro_white_deg_sqrt_s[k],
            a[k].mean(),
            s.imu.accel_bias_m_s2[k],
            a[k].std() * dt.sqrt(),
            s.imu.accel_white_m_s_sqrt_s[k]
        );
        assert!((g[k].mean() - s.imu.gyro_bias_rad_s[k]).abs() < 4.0 * sg / n, "gyro {k} bias {}", g[k].mean());
        assert!((a[k].mean() - s.imu.accel_bias_m_s2[k]).abs() < 4.0 * sa / n, "accel {k} bias {}", a[k].mean());
        assert!((g[k].std() / sg - 1.0).abs() < 0.04, "gyro {k} noise {} vs {sg}", g[k].std());
        assert!((a[k].std() / sa - 1.0).abs() < 0.04, "accel {k} noise {} vs {sa}", a[k].std());
    }
}

#[test]
fn imu_random_walk_increments_match_the_tables() {
    let mut s = parked(100.0);
    s.imu.vibration.enabled = false;
    s.imu.gyro_white_deg_sqrt_s = [0.0; 3];
    s.imu.accel_white_m_s_sqrt_s = [0.0; 3];
    let dt = 1.0 / s.scenario.imu_rate_hz as f64;
    let (mut g, mut a): ([Stats; 3], [Stats; 3]) = Default::default();
    let mut prev: Option<([f64; 3], [f64; 3])> = None;
    lockstep(&s, 8, IMU_ONLY, |x, y| {
        if let (Some(m), Some(i)) = (&x.imu, &y.imu) {
            let eg: [f64; 3] =
                std::array::from_fn(|k| m.gyro_rad_s[k] - (1.0 + s.imu.gyro_scale_factor[k]) * i.gyro_rad_s[k]);
            let ea: [f64; 3] =
                std::array::from_fn(|k| m.accel_m_s2[k] - (1.0 + s.imu.accel_scale_factor[k]) * i.accel_m_s2[k]);
            if let Some((pg, pa)) = prev {
                for k in 0..3 {
                    g[k].push(eg[k] - pg[k]);
                    a[k].push(ea[k] - pa[k]);
                }
            }
            prev = Some((eg, ea));
        }
    });
    for k in 0..3 {
        let wg = s.imu.gyro_random_walk_deg_s_sqrt_s[k].to_radians() * dt.sqrt();
        let wa = s.imu.accel_random_walk_m_s2_sqrt_s[k] * dt.sqrt();
        println!(
            "axis {k}: gyro random walk {:.3e} deg/s/√s (table {:.3e}); accel random walk {:.3e} m/s²/√s (table {:.3e})",
            g[k].std().to_degrees() / dt.sqrt(),
            s.imu.gyro_random_walk_deg_s_sqrt_s[k],
            a[k].std() / dt.sqrt(),
            s.imu.accel_random_walk_m_s2_sqrt_s[k]
        );
        assert!((g[k].std() / wg - 1.0).abs() < 0.04, "gyro {k} walk {} vs {wg}", g[k].std());
        assert!((a[k].std() / wa - 1.0).abs() < 0.04, "accel {k} walk {} vs {wa}", a[k].std());
    }
}

#[test]
fn gps_position_error_is_gauss_markov_correlated_not_white() {
    let mut s = parked(3600.0);
    s.gps.position_white_m = [0.0; 3];
    let sensors = SensorSet { imu: false, gps: true, baro: false, mag: false };
    let (mut north, mut east, mut down, mut vn) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut reported = None;
    for seed in 1..=4 {
        let (mut n1, mut e1, mut d1) = (Vec::new(), Vec::new(), Vec::new());
        lockstep(&s, seed, sensors, |x, y| {
            if let (Some(m), Some(i)) = (x.gps.and_then(|g| g.fix), y.gps.and_then(|g| g.fix)) {
                let d = ned_difference(
                    &Geodetic::from_degrees(i.lat_deg, i.lon_deg, i.h_m),
                    &Geodetic::from_degrees(m.lat_deg, m.lon_deg, m.h_m),
                );
                n1.push(d.x);
                e1.push(d.y);
                d1.push(d.z);
                vn.push(m.vel_ned_m_s.unwrap()[0] - i.vel_ned_m_s.unwrap()[0]);
                reported = Some((m.hacc_m.unwrap(), m.vacc_m.unwrap(), m.sacc_m_s.unwrap()));
            }
        });
        // correlation per run (runs are independent)
        let tau = s.gps.position_tau_s;
        let rho1 = autocorrelation(&n1, 1);
        assert!((rho1 - (-1.0 / tau).exp()).abs() < 0.01, "lag-1 correlation {rho1}");
        north.extend(n1);
        east.extend(e1);
        down.extend(d1);
    }
    let std = |v: &[f64]| {
        let mut st = Stats::default();
        v.iter().for_each(|x| st.push(*x));
        st.std()
    };
    let sig = s.gps.position_sigma_m;
    println!(
        "GPS position error σ N/E/D {:.2}/{:.2}/{:.2} m (configured {:?}), velocity σ N {:.3} m/s (configured {})",
        std(&north),
        std(&east),
        std(&down),
        sig,
        std(&vn),
        s.gps.velocity_sigma_m_s[0]
    );
    // 4 h of a 60 s process: ~240 independent values, so ±15 %
    assert!((std(&north) / sig[0] - 1.0).abs() < 0.15, "north {}", std(&north));
    assert!((std(&east) / sig[1] - 1.0).abs() < 0.15, "east {}", std(&east));
    assert!((std(&down) / sig[2] - 1.0).abs() < 0.15, "down {}", std(&down));
    assert!((std(&vn) / s.gps.velocity_sigma_m_s[0] - 1.0).abs() < 0.03, "vn {}", std(&vn));
    assert!(autocorrelation(&vn, 1).abs() < 0.05, "velocity noise is white");
    let (hacc, vacc, sacc) = reported.unwrap();
    assert!((hacc - 2.0).abs() < 1e-9 && (vacc - 3.5).abs() < 1e-9 && (sacc - 0.07).abs() < 1e-9);
}

#[test]
fn baro_has_the_configured_offset_drift_noise_and_resolution() {
    let s = parked(600.0);
    let sensors = SensorSet { imu: false, gps: false, baro: true, mag: false };
    let mut st = Stats::default();
    let mut quantized = true;
    lockstep(&s, 3, sensors, |x, y| {
        if let (Some(m), Some(i)) = (&x.baro, &y.baro) {
            st.push(m.pressure_pa - i.pressure_pa - s.baro.drift_pa_per_s * m.t);
            quantized &= (m.pressure_pa / s.baro.quantum_pa).fract() == 0.0;
        }
    });
    let q = s.baro.quantum_pa;
    let sigma = (s.baro.noise_pa.powi(2) + q * q / 12.0).sqrt();
    println!(
        "baro offset {:.2} Pa (configured {}), noise {:.2} Pa (configured {sigma:.2} with quantisation)",
        st.mean(),
        s.baro.offset_pa,
        st.std()
    );
    assert!((st.mean() - s.baro.offset_pa).abs() < 4.0 * sigma / st.n.sqrt(), "offset {}", st.mean());
    assert!((st.std() / sigma - 1.0).abs() < 0.04, "noise {}", st.std());
    assert!(quantized);
    // and the ideal barometer reads the standard atmosphere at the height above mean sea level
    let mut b = Simulation::new(
        &{
            let mut p = s.clone();
            p.scenario.perfect = true;
            p
        },
        1,
        sensors,
    )
    .unwrap();
    let e = b.next_epoch().unwrap().unwrap();
    let expect = pressure_at_altitude(s.start.h_m - s.start.geoid_undulation_m);
    assert!((e.baro.unwrap().pressure_pa - expect).abs() < 1e-9);
}

#[test]
#[allow(clippy::needless_range_loop)]
fn magnetometer_applies_soft_and_hard_iron_and_noise() {
    let s = parked(600.0);
    let sensors = SensorSet { imu: false, gps: false, baro: false, mag: true };
    let mut st: [Stats; 3] = Default::default();
    lockstep(&s, 4, sensors, |x, y| {
        if let (Some(m), Some(i)) = (&x.mag, &y.mag) {
            for k in 0..3 {
                let expect: f64 =
                    (0..3).map(|j| s.mag.soft_iron[k][j] * i.flux_ut[j]).sum::<f64>() + s.mag.hard_iron_ut[k];
                st[k].push(m.flux_ut[k] - expect);
            }
        }
    });
    let sigma = (s.mag.noise_ut.powi(2) + s.mag.quantum_ut.powi(2) / 12.0).sqrt();
    for (k, st) in st.iter().enumerate() {
        println!("mag axis {k}: residual mean {:.4} µT, noise {:.4} µT (configured {sigma:.4})", st.mean(), st.std());
        assert!(st.mean().abs() < 4.0 * sigma / st.n.sqrt(), "axis {k} mean {}", st.mean());
        assert!((st.std() / sigma - 1.0).abs() < 0.05, "axis {k} noise {}", st.std());
    }
}

#[test]
fn a_car_imu_is_never_quiet_and_vibrates_more_on_the_road() {
    // the paper scenario without white noise: what is left at standstill is engine vibration
    let mut s = Scenario::paper();
    s.imu.accel_white_m_s_sqrt_s = [0.0; 3];
    let (mut parked, mut driving) = (Stats::default(), Stats::default());
    lockstep(&s, 5, IMU_ONLY, |x, y| {
        if let (Some(m), Some(i)) = (&x.imu, &y.imu) {
            let d = m.accel_m_s2[2] - i.accel_m_s2[2];
            let v = x.truth.vel_ned_m_s[0].hypot(x.truth.vel_ned_m_s[1]);
            if x.t > 10.0 && x.t < 350.0 {
                parked.push(d);
            } else if v > 12.0 {
                driving.push(d);
            }
        }
    });
    // the engine tone (0.10 m/s² at 26.7 Hz, ×0.89 by the 10 ms averaging) gives ~0.063 RMS
    println!("accel z vibration RMS: parked {:.3} m/s², driving > 12 m/s {:.3} m/s²", parked.std(), driving.std());
    assert!(parked.std() > 0.04 && parked.std() < 0.1, "standstill vibration {}", parked.std());
    assert!(driving.std() > 3.0 * parked.std(), "road vibration {} vs {}", driving.std(), parked.std());
}

#[test]
fn gyros_saturate_at_their_range() {
    let mut s = Scenario::paper();
    s.vehicle.max_yaw_rate_deg_s = 60.0;
    s.vehicle.segments = vec![
        Segment { duration_s: 10.0, speed_mps: 10.0, turn_deg: 0.0, grade_pct: None, bank_deg: None },
        Segment { duration_s: 6.0, speed_mps: 10.0, turn_deg: 120.0, grade_pct: None, bank_deg: None },
    ];
    s.vehicle.alignment_s = 1.0;
    s.vehicle.end_s = 20.0;
    s.checkpoints.clear();
    let range = s.imu.gyro_range_deg_s.to_radians();
    let (mut max_true, mut max_meas) = (0.0f64, 0.0f64);
    lockstep(&s, 6, IMU_ONLY, |x, y| {
        if let (Some(m), Some(i)) = (&x.imu, &y.imu) {
            max_true = max_true.max(i.gyro_rad_s[2].abs());
            max_meas = max_meas.max(m.gyro_rad_s[2].abs());
        }
    });
    assert!(max_true > 1.5 * range, "the turn exceeds the range: {}", max_true.to_degrees());
    assert!(max_meas <= range + 1e-12, "clipped at the range: {}", max_meas.to_degrees());
}

#[test]
fn same_seed_same_data_other_seed_other_data() {
    let s = Scenario::paper();
    let take = |seed| {
        let mut sim = Simulation::new(&s, seed, SensorSet::ALL).unwrap();
        let mut rows = Vec::new();
        for _ in 0..3000 {
            let e = sim.next_epoch().unwrap().unwrap();
            rows.push(format!("{:?}{:?}{:?}{:?}", e.imu, e.gps, e.baro, e.mag));
        }
        rows
    };
    assert_eq!(take(11), take(11));
    assert_ne!(take(11), take(12));
}

#[test]
fn the_paper_drive_has_the_papers_shape() {
    let s = Scenario::paper();
    let mut g = TruthGenerator::new(&s, false);
    let h0 = s.start.h_m;
    let (mut still_since, mut longest_stop) = (None::<f64>, 0.0f64);
    let (mut h_min, mut t_min, mut h_max, mut t_max) = (0.0f64, 0.0, 0.0f64, 0.0);
    let (mut max_yaw_rate, mut max_accel, mut moving) = (0.0f64, 0.0f64, 0.0);
    let mut last = g.state();
    while g.epoch() < 90_000 {
        let (_, st) = g.step();
        let speed = st.kin.speed;
        if st.t > s.vehicle.alignment_s + 1.0 && st.t < s.vehicle.end_s - 20.0 {
            if speed < 1e-9 {
                let since = *still_since.get_or_insert(st.t);
                longest_stop = longest_stop.max(st.t - since);
            } else {
                still_since = None;
            }
        }
        if speed > 0.0 {
            moving += 0.01;
        }
        let dh = st.pos.h_m - h0;
        if dh < h_min {
            (h_min, t_min) = (dh, st.t);
        }
        if dh > h_max {
            (h_max, t_max) = (dh, st.t);
        }
        max_yaw_rate = max_yaw_rate.max(st.kin.yaw_dot.abs().to_degrees());
        max_accel = max_accel.max(((st.kin.speed - last.kin.speed) / 0.01).abs());
        last = st;
    }
    let end_h = last.pos.h_m - h0;
    assert!((last.t - 900.0).abs() < 1e-9);
    assert!(longest_stop >= 5.0, "a real stop: {longest_stop} s");
    assert!(moving > 480.0, "driving for {moving} s");
    assert!(
        h_min < -5.0 && h_max > 5.0 && t_min < t_max,
        "down first ({h_min} m at {t_min} s), then up ({h_max} m at {t_max} s)"
    );
    assert!(end_h.abs() < 1.0, "back at the start height: {end_h} m");
    assert!(max_yaw_rate < 20.0, "turns within the gyro range: {max_yaw_rate} °/s");
    assert!(max_accel < 3.0, "car-like accelerations: {max_accel} m/s²");
    assert_eq!(s.checkpoints.len(), 4);
}
