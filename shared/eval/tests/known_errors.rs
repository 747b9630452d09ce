//! The evaluator on solutions with known, injected errors: it must measure exactly them.

mod common;

use common::{input, north_shift};
use nalgebra::Vector3;
use strapnav_earth::{Geodetic, offset_geodetic};
use strapnav_eval::evaluate;
use strapnav_io::Mode;

#[test]
fn the_truth_as_solution_has_zero_error() {
    let (r, _) = evaluate(&input(|_, _| {})).unwrap();
    assert_eq!(r.reference, "truth");
    assert_eq!(r.nav_start_t, 10.0);
    assert_eq!(r.rows_evaluated, 901);
    for v in [
        r.position_rms_m.n,
        r.position_rms_m.e,
        r.position_rms_m.d,
        r.height_rel_rms_m,
        r.height_abs_rms_m,
        r.velocity_rms_m_s.n,
        r.velocity_rms_gps_m_s.d,
    ] {
        assert_eq!(v, 0.0);
    }
    assert_eq!(r.attitude_rms_deg, Some(strapnav_eval::Attitude { roll: 0.0, pitch: 0.0, yaw: 0.0 }));
    assert_eq!(r.drift_rms_outage_m.unwrap().n, 0.0);
    assert_eq!(r.outages.len(), 2);
    assert_eq!((r.outages[0].start_t, r.outages[0].end_t), (39.0, 50.0));
    assert_eq!((r.outages[1].start_t, r.outages[1].end_t), (69.0, 75.0));
    assert_eq!(r.checkpoints[0].horizontal_m, 0.0);
    assert_eq!(r.consistency.position.unwrap().n, 1.0);
}

#[test]
fn a_constant_offset_is_measured_as_itself_and_is_no_drift() {
    let (r, _) = evaluate(&input(|_, s| {
        north_shift(s, 1.5);
        s.h_m += 10.0;
        s.vel_ned_m_s[1] += 0.02;
        s.yaw_deg = (s.yaw_deg + 0.5).rem_euclid(360.0);
        s.roll_deg -= 0.25;
    }))
    .unwrap();
    assert!((r.position_rms_m.n - 1.5).abs() < 1e-6, "{}", r.position_rms_m.n);
    assert!(r.position_rms_m.e.abs() < 1e-6);
    assert!((r.height_abs_rms_m - 10.0).abs() < 1e-9);
    assert!(r.height_rel_rms_m.abs() < 1e-9, "relative to the start of navigation");
    assert!((r.velocity_rms_gps_m_s.e - 0.02).abs() < 1e-12 && r.velocity_rms_gps_m_s.n.abs() < 1e-12);
    let a = r.attitude_rms_deg.unwrap();
    assert!((a.yaw - 0.5).abs() < 1e-9, "yaw error wraps through north: {}", a.yaw);
    assert!((a.roll - 0.25).abs() < 1e-9 && a.pitch.abs() < 1e-12);
    let d = r.drift_rms_outage_m.unwrap();
    assert!(d.n.abs() < 1e-6 && d.e.abs() < 1e-6, "a constant error is no drift");
    assert!((r.position_rms_outage_m.unwrap().n - 1.5).abs() < 1e-6);
    assert!((r.checkpoints[0].error_m.n - 1.5).abs() < 1e-6);
    // 1.5 m inside ±2 m: all; 10 m height outside ±2 m: none
    let c = r.consistency.position.unwrap();
    assert_eq!((c.n, c.d), (1.0, 0.0));
}

#[test]
fn a_drift_growing_in_outages_is_measured_exactly() {
    // 0.1 m/s east drift from each outage's last fix, none elsewhere
    let drift = |t: f64| {
        if t > 39.0 && t < 50.0 {
            0.1 * (t - 39.0)
        } else if t > 69.0 && t < 75.0 {
            0.1 * (t - 69.0)
        } else {
            0.0
        }
    };
    let (r, _) = evaluate(&input(|t, s| {
        let p =
            offset_geodetic(&Geodetic::from_degrees(s.lat_deg, s.lon_deg, s.h_m), &Vector3::new(0.0, drift(t), 0.0));
        (s.lat_deg, s.lon_deg, s.h_m) = (p.lat_rad.to_degrees(), p.lon_rad.to_degrees(), p.h_m);
    }))
    .unwrap();
    // the rows strictly inside the windows: t = 39.1 … 49.9 and 69.1 … 74.9
    let inside: Vec<f64> = (0..=1000)
        .map(|i| i as f64 * 0.1)
        .filter(|&t| (t > 39.0 + 1e-9 && t < 50.0 - 1e-9) || (t > 69.0 + 1e-9 && t < 75.0 - 1e-9))
        .collect();
    let expect = (inside.iter().map(|&t| drift(t).powi(2)).sum::<f64>() / inside.len() as f64).sqrt();
    let d = r.drift_rms_outage_m.unwrap();
    assert!((d.e - expect).abs() < 1e-6, "{} vs {expect}", d.e);
    assert!(d.n.abs() < 1e-6);
    assert!((r.outages[0].max_drift_m - 0.1 * 10.9).abs() < 1e-6, "{}", r.outages[0].max_drift_m);
    assert!((r.outages[1].end_drift_m.e - 0.1 * 5.9).abs() < 1e-6);
    assert_eq!(r.outages[0].rows, 109);
    assert_eq!(r.outages[0].rows_marked_outage, 0, "the solution never said OUTAGE");
    // the velocity figure "with GPS" leaves the outage rows out
    assert_eq!(r.velocity_rms_gps_m_s.n, 0.0);
}

#[test]
fn share_inside_two_sigma_counts_rows() {
    // every other row outside 2σ on the down axis
    let (r, _) = evaluate(&input(|t, s| {
        s.h_m -= 0.5;
        if (t * 10.0).round() as i64 % 2 == 0 {
            s.std_ned_m[2] = Some(0.2);
        }
    }))
    .unwrap();
    let c = r.consistency.position.unwrap();
    assert!((c.d - 450.0 / 901.0).abs() < 1e-12, "{}", c.d);
}

#[test]
fn without_truth_the_solution_is_compared_with_gps() {
    let mut i = input(|_, s| north_shift(s, 2.0));
    i.truth.clear();
    let (r, _) = evaluate(&i).unwrap();
    assert_eq!(r.reference, "gps");
    assert!((r.position_rms_m.n - 2.0).abs() < 1e-6);
    assert!(r.attitude_rms_deg.is_none() && r.drift_rms_outage_m.is_none());
}

#[test]
fn a_solution_that_never_navigates_is_an_error() {
    let i = input(|_, s| s.mode = Mode::Align);
    assert!(evaluate(&i).is_err());
}
