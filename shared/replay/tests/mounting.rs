//! An IMU that does not sit square in the car (a roof or dashboard mount: degrees of pitch and
//! yaw from the vehicle's axes): the non-holonomic constraint holds for the vehicle, not for
//! the IMU, and the filter estimates the mounting instead of bending the attitude to it. And a
//! body that pitches on its suspension when the car speeds up or brakes: the filter estimates
//! by how much instead of bending the pitch to a velocity along the body's axis.

mod common;

use common::*;
use strapnav_nav::NavConfig;
use strapnav_nav::pipeline::Solution;
use strapnav_sim::Scenario;

/// RMS over the paper's outages of the horizontal drift (error minus the error at the
/// outage's start), N and E (m), and the RMS yaw error while navigating (deg).
fn drift_and_yaw(run: &Run, sol: &[Solution]) -> ([f64; 2], f64) {
    let (mut y2, mut m) = (0.0f64, 0.0f64);
    for x in sol.iter().filter(|x| x.t_ns >= 400_000_000_000) {
        let (_, _, a) = errors(run, x);
        y2 += a[2].to_degrees().powi(2);
        m += 1.0;
    }
    (outage_drift(run, sol), (y2 / m.max(1.0)).sqrt())
}

#[test]
fn a_skewed_imu_mounting_is_estimated() {
    let square = simulate(&Scenario::paper(), 91);
    let mut skewed = Scenario::paper();
    skewed.imu.mounting_deg = [0.0, 6.8, 5.35];
    let skewed = simulate(&skewed, 91);
    let cfg = NavConfig::default();
    let (sol_square, _) = solve(&square, &cfg);
    let (sol_skewed, stats) = solve(&skewed, &cfg);
    let (d_square, y_square) = drift_and_yaw(&square, &sol_square);
    let (d_skewed, y_skewed) = drift_and_yaw(&skewed, &sol_skewed);
    eprintln!("square: drift N/E {d_square:.2?} m, yaw RMS {y_square:.2}°; skewed: {d_skewed:.2?} m, {y_skewed:.2}°");
    eprintln!("{:?}", stats.ekf);
    for k in 0..2 {
        assert!(d_skewed[k] < 1.2 * d_square[k] + 0.2, "drift {d_skewed:?} vs square {d_square:?}");
    }
    assert!(y_skewed < 1.2 * y_square + 0.1);
    // and the mounting found: pitch 6.8°, yaw 5.35°
    let mut p = strapnav_nav::Pipeline::new(&cfg, skewed.scenario.scenario.date).unwrap();
    for i in &skewed.inputs {
        p.push(i);
        p.take_solutions();
    }
    let m = p.ekf().mounting_estimate().map(f64::to_degrees);
    eprintln!("mounting estimate roll/pitch/yaw {m:.2}°");
    assert!((m.y - 6.8).abs() < 0.5 && (m.z - 5.35).abs() < 0.5, "{m:?}");
}

/// RMS pitch error while navigating (deg).
fn pitch_rms(run: &Run, sol: &[Solution]) -> f64 {
    let (mut p2, mut m) = (0.0f64, 0.0f64);
    for x in sol.iter().filter(|x| x.t_ns >= 400_000_000_000) {
        let (_, _, a) = errors(run, x);
        p2 += a[1].to_degrees().powi(2);
        m += 1.0;
    }
    (p2 / m.max(1.0)).sqrt()
}

#[test]
fn the_suspensions_pitch_is_estimated() {
    // the paper's car (its body pitches 0.3° per m/s² of longitudinal acceleration, nose up
    // speeding up) drives its route to the stop at 474 s, waits 20 s, and speeds up to 15 m/s
    // into a 40 s outage
    let drive = |pitch_per_accel_deg: f64| {
        let mut s = drive_until(474.0);
        s.vehicle.pitch_per_accel_deg = pitch_per_accel_deg;
        for (duration_s, speed_mps) in [(20.0, 0.0), (15.0, 15.0), (35.0, 15.0)] {
            s.vehicle.segments.push(strapnav_sim::scenario::Segment {
                duration_s,
                speed_mps,
                turn_deg: 0.0,
                grade_pct: None,
                bank_deg: None,
            });
        }
        s.vehicle.end_s = 544.0;
        s.gps.outages = vec![[498.0, 538.0]];
        simulate(&s, 92)
    };
    let (squatting, stiff) = (drive(0.3), drive(0.0));
    let cfg = NavConfig::default();
    // the constraint blind to it: the velocity along the body's axis
    let mut blind = cfg.clone();
    blind.nhc.pitch_per_accel_deg_s2 = 0.0;
    blind.nhc.pitch_per_accel_sigma_deg_s2 = 0.0;
    let (sol, stats) = solve(&squatting, &cfg);
    let (sol_blind, _) = solve(&squatting, &blind);
    let (sol_stiff, stats_stiff) = solve(&stiff, &cfg);
    let hypot = |d: [f64; 2]| d[0].hypot(d[1]);
    let (d, d_blind, d_stiff) =
        (outage_drift(&squatting, &sol), outage_drift(&squatting, &sol_blind), outage_drift(&stiff, &sol_stiff));
    let (p, p_blind) = (pitch_rms(&squatting, &sol), pitch_rms(&squatting, &sol_blind));
    let (k, k_stiff) = (stats.ekf.pitch_per_accel_deg_s2, stats_stiff.ekf.pitch_per_accel_deg_s2);
    eprintln!(
        "squatting car: found {k:.3}°/(m/s²) (0.3), drift N/E {d:.2?} m, pitch RMS {p:.3}°; the constraint blind \
         to it: {d_blind:.2?} m, {p_blind:.3}°; a stiff car: found {k_stiff:.3} (0), drift {d_stiff:.2?} m"
    );
    assert!((k - 0.3).abs() < 0.1, "found {k:.3}°/(m/s²) where the car pitches 0.3");
    assert!(k_stiff.abs() < 0.1, "found {k_stiff:.3}°/(m/s²) where the car does not pitch");
    assert!(hypot(d) < 0.7 * hypot(d_blind), "outage drift {d:?} vs {d_blind:?} with the constraint blind to it");
    assert!(p < p_blind, "pitch RMS {p:.3}° vs {p_blind:.3}° with the constraint blind to it");
    assert!(hypot(d) < 1.5 * hypot(d_stiff) + 0.5, "outage drift {d:?} vs {d_stiff:?} for a stiff car");
}
