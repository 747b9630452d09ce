//! The forward–backward smoother (`solve --smooth`): every epoch informed by the data after
//! it too, so an outage is bridged from both ends, and its σ says so.

mod common;

use common::*;
use strapnav_nav::pipeline::Solution;
use strapnav_nav::{FilterKind, Mode, NavConfig};
use strapnav_sim::Scenario;

/// Over the navigating rows: RMS of the N, E, D velocity errors (m/s) and of roll, pitch, yaw
/// (deg).
fn motion_figures(run: &Run, sol: &[Solution]) -> ([f64; 3], [f64; 3]) {
    let (mut v2, mut a2, mut n) = ([0.0f64; 3], [0.0f64; 3], 0.0f64);
    for x in sol.iter().filter(|x| matches!(x.mode, Mode::Nav | Mode::Outage)) {
        let (_, v, a) = errors(run, x);
        for k in 0..3 {
            v2[k] += v[k] * v[k];
            a2[k] += a[k].to_degrees().powi(2);
        }
        n += 1.0;
    }
    (v2.map(|v| (v / n.max(1.0)).sqrt()), a2.map(|v| (v / n.max(1.0)).sqrt()))
}

/// Over the navigating rows: RMS of the N, E, D position errors (m) and the shares of rows
/// whose N, E, D errors are inside their 2σ.
fn position_figures(run: &Run, sol: &[Solution]) -> ([f64; 3], [f64; 3]) {
    let (mut s2, mut inside, mut n) = ([0.0f64; 3], [0.0f64; 3], 0.0f64);
    for x in sol.iter().filter(|x| matches!(x.mode, Mode::Nav | Mode::Outage)) {
        let Some(sd) = x.std_pos_ned else { continue };
        let (p, _, _) = errors(run, x);
        for k in 0..3 {
            s2[k] += p[k] * p[k];
            inside[k] += f64::from(u8::from(p[k].abs() <= 2.0 * sd[k]));
        }
        n += 1.0;
    }
    (s2.map(|v| (v / n.max(1.0)).sqrt()), inside.map(|v| v / n.max(1.0)))
}

fn check(cfg: &NavConfig, seed: u64) {
    let run = simulate(&Scenario::paper(), seed);
    let (forward, smoothed, stats) = solve_smoothed(&run, cfg);
    assert_eq!(forward.len(), smoothed.len());
    let (d_fwd, d_smooth) = (outage_drift(&run, &forward), outage_drift(&run, &smoothed));
    let (rms_fwd, share_fwd) = position_figures(&run, &forward);
    let (rms_smooth, share_smooth) = position_figures(&run, &smoothed);
    let ((v_fwd, a_fwd), (v_smooth, a_smooth)) = (motion_figures(&run, &forward), motion_figures(&run, &smoothed));
    eprintln!(
        "{:?} seed {seed}: outage drift N/E {d_fwd:.2?} → {d_smooth:.2?} m; position RMS N/E/D {rms_fwd:.2?} → \
         {rms_smooth:.2?} m, inside 2σ {share_fwd:.3?} → {share_smooth:.3?}; velocity RMS {v_fwd:.3?} → \
         {v_smooth:.3?} m/s; roll/pitch/yaw RMS {a_fwd:.3?} → {a_smooth:.3?}°; {stats:?}",
        cfg.filter
    );
    assert_eq!(stats.failures, 0);
    // the modes and the rows' times are the forward run's
    assert!(forward.iter().zip(&smoothed).all(|(f, s)| f.t_ns == s.t_ns && f.mode == s.mode));
    // every epoch informed by the data after it: velocity and attitude clearly better
    for k in 0..3 {
        assert!(v_smooth[k] < 0.9 * v_fwd[k], "velocity {v_smooth:?} vs forward {v_fwd:?}");
        assert!(a_smooth[k] < 0.9 * a_fwd[k], "attitude {a_smooth:?} vs forward {a_fwd:?}");
    }
    // outages bridged from both ends. The drift (the error minus the error at the outage's
    // last fix) of the forward filter is the INS's alone, while the smoothed solution follows
    // the GPS's correlated error (2 m, 60 s) from its value at one end to the other: its change
    // across a 26 s outage is as large as the INS's drift. So the bridging is measured on the
    // same drive with that error off
    let hypot = |d: [f64; 2]| d[0].hypot(d[1]);
    let mut exact = Scenario::paper();
    exact.gps.position_sigma_m = [0.0; 3];
    let run_exact = simulate(&exact, seed);
    let (fwd_exact, smooth_exact, _) = solve_smoothed(&run_exact, cfg);
    let (e_fwd, e_smooth) = (outage_drift(&run_exact, &fwd_exact), outage_drift(&run_exact, &smooth_exact));
    eprintln!("without the GPS's correlated error: outage drift N/E {e_fwd:.2?} → {e_smooth:.2?} m");
    assert!(hypot(e_smooth) < 0.7 * hypot(e_fwd), "outage drift {e_smooth:?} vs forward {e_fwd:?}");
    assert!(hypot(d_smooth) < 1.5 * hypot(d_fwd), "outage drift {d_smooth:?} vs forward {d_fwd:?}");
    // the position is the GPS's correlated error (2 m, 60 s) either way: not made worse (one
    // axis may trade against the other where the error's direction turns), and the horizontal
    // σ still covers it (the absolute height is the barometer's bias)
    let horizontal = |r: [f64; 3]| r[0].hypot(r[1]);
    assert!(horizontal(rms_smooth) < 1.25 * horizontal(rms_fwd), "RMS {rms_smooth:?} vs forward {rms_fwd:?}");
    assert!(rms_smooth[2] < 1.25 * rms_fwd[2], "RMS {rms_smooth:?} vs forward {rms_fwd:?}");
    assert!(share_smooth[0] >= 0.6 && share_smooth[1] >= 0.6, "2σ shares {share_smooth:?}");
}

#[test]
fn smoothing_the_closed_loop_filter_uses_the_data_after_each_epoch() {
    check(&NavConfig::default(), 3);
}

/// The paper's filter smooths only without the parts that steer the strapdown from outside
/// its model.
#[test]
fn the_paper_filter_is_smoothed_only_without_its_magnetometer_pi_aiding() {
    let mut cfg = NavConfig { filter: FilterKind::Paper, ..NavConfig::default() };
    let why = strapnav_nav::smoother::unsmoothable(&cfg, true).unwrap();
    assert!(why.contains("paper.kp"), "{why}");
    assert_eq!(strapnav_nav::smoother::unsmoothable(&cfg, false), None, "no magnetometer data: no aiding");
    cfg.paper.kp = [0.0; 3];
    cfg.paper.ki = [0.0; 3];
    assert_eq!(strapnav_nav::smoother::unsmoothable(&cfg, true), None);
    check(&cfg, 3);
}
