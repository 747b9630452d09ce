//! An IMU that does not sit square in the car (a roof or dashboard mount: degrees of pitch and
//! yaw from the vehicle's axes): the non-holonomic constraint holds for the vehicle, not for
//! the IMU, and the filter estimates the mounting instead of bending the attitude to it.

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
