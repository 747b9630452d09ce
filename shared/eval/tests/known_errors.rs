//! The evaluator on solutions with known, injected errors: it must measure exactly them.

use nalgebra::Vector3;
use strapnav_earth::{Geodetic, offset_geodetic, radii};
use strapnav_eval::{EvalInput, evaluate};
use strapnav_io::{CheckpointRow, GpsFixData, GpsRow, Mode, SolutionRow, TruthRow};

const LAT0: f64 = 44.8;
const LON0: f64 = 20.45;

/// 100 s at 10 Hz driving north-east, yaw sweeping through north (350° → 10°) to exercise the
/// wrap; the first 10 s are alignment.
fn truth() -> Vec<TruthRow> {
    (0..=1000)
        .map(|i| {
            let t = i as f64 * 0.1;
            let p =
                offset_geodetic(&Geodetic::from_degrees(LAT0, LON0, 100.0), &Vector3::new(5.0 * t, 5.0 * t, -0.1 * t));
            TruthRow {
                t,
                lat_deg: p.lat_rad.to_degrees(),
                lon_deg: p.lon_rad.to_degrees(),
                h_m: p.h_m,
                vel_ned_m_s: [5.0, 5.0, -0.1],
                roll_deg: 1.0,
                pitch_deg: -0.5,
                yaw_deg: (350.0 + 0.2 * t).rem_euclid(360.0),
            }
        })
        .collect()
}

/// GPS at 1 Hz with gaps [40, 50) and [70, 75): outages (39, 50) and (69, 75).
fn gps(truth: &[TruthRow]) -> Vec<GpsRow> {
    truth
        .iter()
        .filter(|r| {
            (r.t.fract() < 1e-9 || r.t.fract() > 1.0 - 1e-9)
                && !(40.0..50.0).contains(&r.t.round())
                && !(70.0..75.0).contains(&r.t.round())
        })
        .map(|r| GpsRow {
            t: r.t,
            fix: Some(GpsFixData {
                lat_deg: r.lat_deg,
                lon_deg: r.lon_deg,
                h_m: r.h_m,
                vel_ned_m_s: Some(r.vel_ned_m_s),
                hacc_m: Some(2.0),
                vacc_m: Some(3.0),
                sacc_m_s: Some(0.1),
            }),
        })
        .collect()
}

/// The truth as a solution, with `f(t, row)` applied, ALIGN before 10 s.
fn solution(truth: &[TruthRow], f: impl Fn(f64, &mut SolutionRow)) -> Vec<SolutionRow> {
    truth
        .iter()
        .map(|r| {
            let mut s = SolutionRow {
                t: r.t,
                lat_deg: r.lat_deg,
                lon_deg: r.lon_deg,
                h_m: r.h_m,
                vel_ned_m_s: r.vel_ned_m_s,
                roll_deg: r.roll_deg,
                pitch_deg: r.pitch_deg,
                yaw_deg: r.yaw_deg,
                mode: if r.t < 10.0 { Mode::Align } else { Mode::Nav },
                std_ned_m: [Some(1.0); 3],
                std_vel_ned_m_s: [Some(0.1); 3],
                std_att_deg: [Some(0.1); 3],
            };
            f(r.t, &mut s);
            s
        })
        .collect()
}

fn input(f: impl Fn(f64, &mut SolutionRow)) -> EvalInput {
    let truth = truth();
    let checkpoints = vec![CheckpointRow {
        t: 60.0,
        name: "CP1".into(),
        lat_deg: truth[600].lat_deg,
        lon_deg: truth[600].lon_deg,
        h_m: truth[600].h_m,
    }];
    EvalInput { solution: solution(&truth, f), gps: gps(&truth), checkpoints, truth }
}

fn north_shift(s: &mut SolutionRow, metres: f64) {
    let (r_m, _) = radii(s.lat_deg.to_radians());
    s.lat_deg += (metres / (r_m + s.h_m)).to_degrees();
}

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
    assert_eq!(r.attitude_rms_deg, Some([0.0; 3]));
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
    assert!((a[2] - 0.5).abs() < 1e-9, "yaw error wraps through north: {}", a[2]);
    assert!((a[0] - 0.25).abs() < 1e-9 && a[1].abs() < 1e-12);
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
    assert!((r.outages[1].end_drift_m[1] - 0.1 * 5.9).abs() < 1e-6);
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
