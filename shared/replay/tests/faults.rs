//! Fault detection and isolation, one fault at a time on the paper's drive while navigating:
//! each is flagged in the solution's `faults` within a second of its start, and the solution's
//! errors stay near the clean run's.

mod common;

use common::*;
use nalgebra::Vector3;
use strapnav_nav::messages::Faults;
use strapnav_nav::pipeline::{Input, Solution};
use strapnav_nav::{NavConfig, PipelineStats};
use strapnav_sim::Scenario;

const S: i64 = 1_000_000_000;
/// The fault starts here (navigating since 360 s, turns and climbs around it).
const START: i64 = 500 * S;

/// The paper's drive to 600 s (before its outages).
fn drive() -> Scenario {
    drive_until(600.0)
}

/// Largest horizontal and vertical error (m) and yaw error (deg) of the rows in `window` (ns).
fn worst(run: &Run, sol: &[Solution], window: std::ops::Range<i64>) -> (f64, f64, f64) {
    sol.iter().filter(|x| window.contains(&x.t_ns)).fold((0.0, 0.0, 0.0), |(h, v, y), x| {
        let (p, _, a) = errors(run, x);
        (h.max(p[0].hypot(p[1])), v.max(p[2].abs()), y.max(a[2].abs().to_degrees()))
    })
}

/// The first row flagging `f` at or after `from` (ns).
fn first_flag(sol: &[Solution], f: Faults, from: i64) -> Option<i64> {
    sol.iter().find(|x| x.t_ns >= from && x.faults.contains(f)).map(|x| x.t_ns)
}

struct Outcome {
    clean: (f64, f64, f64),
    faulty: (f64, f64, f64),
    flagged_after_s: Option<f64>,
    stats: PipelineStats,
    flags_clean: usize,
}

/// Solve the drive clean and with `inject` applied to its inputs; errors over `window`.
fn compare(seed: u64, flag: Faults, window: std::ops::Range<i64>, inject: impl Fn(&mut Vec<Input>)) -> Outcome {
    let run = simulate(&drive(), seed);
    let cfg = NavConfig::default();
    let (clean_sol, _) = solve(&run, &cfg);
    let mut inputs = run.inputs.clone();
    inject(&mut inputs);
    let (sol, stats) = solve_inputs(&inputs, &cfg, run.scenario.scenario.date);
    Outcome {
        clean: worst(&run, &clean_sol, window.clone()),
        faulty: worst(&run, &sol, window),
        flagged_after_s: first_flag(&sol, flag, START).map(|t| (t - START) as f64 / 1e9),
        stats,
        flags_clean: clean_sol.iter().filter(|x| !x.faults.is_empty()).count(),
    }
}

fn report(name: &str, o: &Outcome) {
    eprintln!(
        "{name}: flagged after {:?} s; worst horiz/vert/yaw clean {:.2} m {:.2} m {:.2}° faulty {:.2} m {:.2} m {:.2}°; clean rows flagged {}",
        o.flagged_after_s, o.clean.0, o.clean.1, o.clean.2, o.faulty.0, o.faulty.1, o.faulty.2, o.flags_clean
    );
}

fn in_window(t_ns: i64, from: i64, secs: f64) -> bool {
    t_ns >= from && t_ns < from + (secs * 1e9) as i64
}

#[test]
fn a_frozen_barometer_is_flagged_and_gps_carries_the_height() {
    let o = compare(71, Faults::BARO, START..START + 80 * S, |inputs| {
        let mut held = None;
        for i in inputs.iter_mut() {
            if let Input::Baro(b) = i
                && in_window(b.t_ns, START, 60.0)
            {
                b.pressure_pa = *held.get_or_insert(b.pressure_pa);
            }
        }
    });
    report("baro frozen 60 s", &o);
    assert!(o.stats.ekf.baro_frozen > 1000, "{:?}", o.stats.ekf);
    assert!(o.flagged_after_s.is_some_and(|t| t <= 1.0));
    assert!(o.faulty.1 <= 1.2 * o.clean.1 + 1.0);
}

#[test]
fn a_barometer_step_is_flagged_and_rebiased() {
    let o = compare(72, Faults::BARO, START..START + 80 * S, |inputs| {
        for i in inputs.iter_mut() {
            if let Input::Baro(b) = i
                && b.t_ns >= START
            {
                b.pressure_pa += 300.0;
            }
        }
    });
    report("baro +300 Pa", &o);
    assert!(o.flagged_after_s.is_some_and(|t| t <= 1.0));
    assert!(o.stats.ekf.baro_rebiased >= 1, "{:?}", o.stats.ekf);
    assert!(o.faulty.1 <= 1.2 * o.clean.1 + 1.0);
}

#[test]
fn a_gyro_at_its_rail_is_held_and_flagged() {
    let rail = 20f64.to_radians();
    let o = compare(73, Faults::IMU, START..START + 60 * S, |inputs| {
        for i in inputs.iter_mut() {
            if let Input::Imu(s) = i
                && in_window(s.t_ns, START, 2.0)
            {
                s.gyro_rad_s.z = rail;
            }
        }
    });
    report("z gyro at +20°/s 2 s", &o);
    assert!(o.flagged_after_s.is_some_and(|t| t <= 1.0));
    // the z gyro, and only it, held for the 200 samples at the rail
    assert!(o.stats.strapdown.held_channels.starts_with("gz "), "{:?}", o.stats.strapdown);
    assert!(!o.stats.strapdown.held_channels.contains(','), "{:?}", o.stats.strapdown);
    assert!(o.faulty.0 <= 1.2 * o.clean.0 + 1.0);
}

#[test]
fn every_imu_channel_at_its_rail_is_held_and_flagged() {
    let o = compare(74, Faults::IMU, START..START + 60 * S, |inputs| {
        for i in inputs.iter_mut() {
            if let Input::Imu(s) = i
                && in_window(s.t_ns, START, 2.0)
            {
                s.gyro_rad_s = Vector3::repeat(20f64.to_radians());
                s.accel_m_s2 = Vector3::repeat(20.0);
            }
        }
    });
    report("all IMU at rails 2 s", &o);
    assert!(o.flagged_after_s.is_some_and(|t| t <= 1.0));
    assert!(o.faulty.0 <= 1.2 * o.clean.0 + 2.0);
}

#[test]
fn an_imu_gap_is_bridged_and_flagged() {
    let drop_gap =
        |inputs: &mut Vec<Input>| inputs.retain(|i| !matches!(i, Input::Imu(s) if in_window(s.t_ns, START, 5.0)));
    let o = compare(75, Faults::IMU, START..START + 60 * S, drop_gap);
    report("IMU gap 5 s", &o);
    // known at the first measurement after the IMU fell silent for half a second
    assert!(o.flagged_after_s.is_some_and(|t| t <= 1.0));
    assert_eq!(o.stats.strapdown.gaps, 1, "{:?}", o.stats.strapdown);
    assert!(o.faulty.0 <= 1.2 * o.clean.0 + 0.5);
    // the flux is not fused against the guessed attitude (1 Hz: the gap's readings and those
    // of the second after it)
    assert!((4..=7).contains(&o.stats.ekf.mag_imu_held), "{:?}", o.stats.ekf);
    assert!(o.faulty.2 <= 1.2 * o.clean.2 + 0.1, "yaw {:.2}° against {:.2}° clean", o.faulty.2, o.clean.2);

    // the solution goes on through the gap (bridged to each measurement, which the filter
    // fuses), flagged, its σ growing to cover what the guess costs
    let run = simulate(&drive(), 75);
    let mut inputs = run.inputs.clone();
    drop_gap(&mut inputs);
    let (sol, _) = solve_inputs(&inputs, &NavConfig::default(), run.scenario.scenario.date);
    let gap: Vec<_> = sol.iter().filter(|x| in_window(x.t_ns, START + S / 2, 4.5)).collect();
    let (mut worst_h, mut worst_yaw) = (0.0f64, 0.0f64);
    for x in &gap {
        assert!(x.faults.contains(Faults::IMU), "t {} not flagged", x.t_ns);
        let (p, _, a) = errors(&run, x);
        let (Some(sp), Some(sa)) = (x.std_pos_ned, x.std_roll_pitch_yaw()) else { panic!("no σ at {}", x.t_ns) };
        worst_h = worst_h.max(p[0].hypot(p[1]) / sp[0].hypot(sp[1]));
        worst_yaw = worst_yaw.max(a[2].abs() / sa[2]);
    }
    eprintln!("{} rows in the gap; worst error/σ horizontal {worst_h:.2}, yaw {worst_yaw:.2}", gap.len());
    assert!(gap.len() >= 4, "{} rows in the gap (a GPS fix a second)", gap.len());
    assert!(worst_h < 3.0 && worst_yaw < 3.0);
}

#[test]
fn a_gps_jump_is_flagged() {
    let o = compare(76, Faults::GPS, START..START + 40 * S, |inputs| {
        for i in inputs.iter_mut() {
            if let Input::Gps(f) = i
                && in_window(f.t_ns, START, 8.0)
            {
                f.pos = strapnav_earth::offset_geodetic(&f.pos, &Vector3::new(100.0, 0.0, 0.0));
            }
        }
    });
    report("GPS 100 m for 8 fixes", &o);
    assert!(o.flagged_after_s.is_some_and(|t| t <= 1.0));
    assert!(o.faulty.0 <= 1.2 * o.clean.0 + 1.0);
}

#[test]
fn a_frozen_gps_velocity_is_flagged_and_not_fused() {
    let o = compare(77, Faults::GPS, START..START + 60 * S, |inputs| {
        let mut held = None;
        for i in inputs.iter_mut() {
            if let Input::Gps(f) = i
                && in_window(f.t_ns, START, 30.0)
            {
                f.vel_ned_m_s = *held.get_or_insert(f.vel_ned_m_s);
            }
        }
    });
    report("GPS velocity frozen 30 s", &o);
    assert!(o.stats.ekf.gps_velocity_frozen >= 25, "{:?}", o.stats.ekf);
    // the first wrong velocity is the second fix's (1 Hz): flagged within a second of it
    assert!(o.flagged_after_s.is_some_and(|t| t <= 2.0));
    assert!(o.faulty.0 <= 1.2 * o.clean.0 + 1.0);
}

#[test]
fn a_magnetic_disturbance_is_flagged() {
    let o = compare(78, Faults::MAG, START..START + 80 * S, |inputs| {
        for i in inputs.iter_mut() {
            if let Input::Mag(m) = i
                && in_window(m.t_ns, START, 60.0)
            {
                m.flux_ut.x += 15.0;
            }
        }
    });
    report("mag +15 µT 60 s", &o);
    assert!(o.flagged_after_s.is_some_and(|t| t <= 1.0));
    assert!(o.faulty.2 <= 1.2 * o.clean.2 + 0.5);
}

#[test]
fn readings_the_magnetometer_itself_flags_are_not_used_and_flag_it() {
    // a TCM2's distortion flag for 60 s (its driver passes the readings on marked), the flux
    // itself 15 µT off meanwhile: nothing of it reaches the heading
    let o = compare(78, Faults::MAG, START..START + 80 * S, |inputs| {
        for i in inputs.iter_mut() {
            if let Input::Mag(m) = i
                && in_window(m.t_ns, START, 60.0)
            {
                m.flux_ut.x += 15.0;
                m.device_fault = true;
            }
        }
    });
    report("mag flagged by the device 60 s", &o);
    assert!(o.flagged_after_s.is_some_and(|t| t <= 1.0));
    assert!(o.faulty.2 <= 1.2 * o.clean.2 + 0.1, "yaw {:.2}° against {:.2}° clean", o.faulty.2, o.clean.2);
    assert!(o.stats.ekf.mag_disturbed >= 60, "{:?}", o.stats.ekf);
}

#[test]
fn a_magnetometer_erring_slowly_does_not_take_the_heading() {
    // ±1.5 µT on the horizontal flux, wandering over 90 and 130 s: no state models it, the
    // field's strength and dip hardly change (no fault to flag), and each fused reading is
    // taken as independent. At one reading a second the heading holds; at ten (the sensor's
    // rate) the filter believes it ten times over and the heading goes with it
    let run = simulate(&drive(), 81);
    let mut inputs = run.inputs.clone();
    for i in inputs.iter_mut() {
        if let Input::Mag(m) = i {
            let t = m.t_ns as f64 / 1e9;
            m.flux_ut.x += 1.5 * (std::f64::consts::TAU * t / 90.0).sin();
            m.flux_ut.y += 1.5 * (std::f64::consts::TAU * t / 130.0).cos();
        }
    }
    let yaw_rms = |cfg: &NavConfig| {
        let (sol, _) = solve_inputs(&inputs, cfg, run.scenario.scenario.date);
        let e: Vec<f64> = sol.iter().filter(|x| x.t_ns >= 360 * S).map(|x| errors(&run, x).2[2].to_degrees()).collect();
        (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt()
    };
    let at_default = yaw_rms(&NavConfig::default());
    let mut fast = NavConfig::default();
    fast.mag.max_rate_hz = 10.0;
    let at_ten = yaw_rms(&fast);
    eprintln!("magnetometer ±1.5 µT wandering: yaw RMS {at_default:.2}° at 1 Hz, {at_ten:.2}° at 10 Hz");
    assert!(at_default < 1.5, "yaw RMS {at_default:.2}° (the error is ~4° of heading at its worst)");
    assert!(at_ten > 2.0 * at_default, "at 10 Hz: {at_ten:.2}° against {at_default:.2}°");
}
