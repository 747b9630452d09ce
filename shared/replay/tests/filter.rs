//! The navigation core end to end in one process, on simulated drives: alignment, consistency,
//! outages, outliers, bad samples, determinism.

mod common;

use common::*;
use strapnav_earth::magnetic::magnetic_field;
use strapnav_earth::{Geodetic, geodesy::wrap_pi};
use strapnav_nav::ekf::state::SOFT;
use strapnav_nav::mag_aiding::heading;
use strapnav_nav::messages::Mode;
use strapnav_nav::pipeline::Input;
use strapnav_nav::{ImuSample, NavConfig};
use strapnav_sim::Scenario;

/// The paper's car, parked for `secs`.
fn parked(secs: f64) -> Scenario {
    let mut s = Scenario::paper();
    s.vehicle.segments.clear();
    s.vehicle.alignment_s = secs;
    s.vehicle.end_s = secs;
    s.checkpoints.clear();
    s.gps.outages.clear();
    s
}

#[test]
fn alignment_levels_to_five_hundredths_of_a_degree_finds_north_and_calibrates_the_gyros() {
    // constant biases (no random walk): "the drift" has one true value, and a parked vehicle
    // cannot see a horizontal accelerometer bias wander (it reads as tilt: 0.06° in 5 min here)
    let mut s = parked(400.0);
    s.imu.gyro_random_walk_deg_s_sqrt_s = [0.0; 3];
    s.imu.accel_random_walk_m_s2_sqrt_s = [0.0; 3];
    let run = simulate(&s, 21);
    let cfg = NavConfig::default();
    let mut p = strapnav_nav::Pipeline::new(&cfg, s.scenario.date).unwrap();
    let mut at_end = None;
    for i in &run.inputs {
        p.push(i);
        if let (Input::Imu(imu), Some(st)) = (i, p.last_state())
            && imu.t_ns == 359_000_000_000
        {
            at_end = Some(*st);
        }
    }
    let st = at_end.expect("state at 359 s");
    let tr = truth_at(&run, st.t_ns);
    let (r, pch, y) = st.q_bn.euler_angles();
    let roll_err = (r - tr.roll_deg.to_radians()).to_degrees();
    let pitch_err = (pch - tr.pitch_deg.to_radians()).to_degrees();
    let yaw_err = wrap_pi(y - tr.yaw_deg.to_radians()).to_degrees();
    // the magnetometer's own heading error here (its uncalibrated hard and soft iron)
    let pos = Geodetic::from_degrees(tr.lat_deg, tr.lon_deg, tr.h_m);
    let field = magnetic_field(&pos, s.scenario.date).unwrap();
    let q_true = strapnav_nav::attitude::from_euler(
        tr.roll_deg.to_radians(),
        tr.pitch_deg.to_radians(),
        tr.yaw_deg.to_radians(),
    );
    let b_body = q_true.inverse() * field.b_ned_ut;
    let soft = nalgebra::Matrix3::from_fn(|i, j| s.mag.soft_iron[i][j]);
    let m = soft * b_body + nalgebra::Vector3::from(s.mag.hard_iron_ut);
    let mag_err = wrap_pi(
        heading(&m, tr.roll_deg.to_radians(), tr.pitch_deg.to_radians()) + field.declination_rad
            - tr.yaw_deg.to_radians(),
    )
    .to_degrees();
    println!("roll {roll_err:.4}° pitch {pitch_err:.4}° yaw {yaw_err:.3}° (magnetometer error {mag_err:.3}°)");
    assert!(roll_err.abs() < 0.05 && pitch_err.abs() < 0.05, "levelled: {roll_err} {pitch_err}");
    assert!(yaw_err.abs() <= mag_err.abs() + 0.5, "yaw within the magnetometer's error: {yaw_err} vs {mag_err}");
    for k in 0..3 {
        let truth = s.imu.gyro_bias_rad_s[k];
        let est = st.gyro_bias[k];
        println!("gyro {k}: drift {est:.4e} rad/s, true {truth:.4e}");
        assert!((est / truth - 1.0).abs() < 0.10, "gyro {k} drift {est} vs {truth}");
    }
    assert_eq!(p.stats().mode_changes.iter().filter(|c| c.mode == Mode::Nav).count(), 1, "aligned once");
}

#[test]
fn with_the_magnetometer_calibrated_alignment_yaw_is_within_its_one_degree_accuracy() {
    let s = parked(380.0);
    let run = simulate(&s, 22);
    // Gebre-Egziabher calibration inverts the simulated iron: m_cal = S⁻¹ (m − h)
    let soft = nalgebra::Matrix3::from_fn(|i, j| s.mag.soft_iron[i][j]).try_inverse().unwrap();
    let mut cfg = NavConfig::default();
    cfg.mag.hard_iron_ut = s.mag.hard_iron_ut;
    cfg.mag.soft_iron = std::array::from_fn(|i| std::array::from_fn(|j| soft[(i, j)]));
    let (sol, _) = solve(&run, &cfg);
    let last = sol.iter().rev().find(|x| x.t_ns <= 359_000_000_000).unwrap();
    let (_, _, att) = errors(&run, last);
    println!("calibrated alignment yaw error {:.3}°", att[2].to_degrees());
    // TCM2-50: 1.0° RMS when level
    assert!(att[2].to_degrees().abs() < 1.0, "{}", att[2].to_degrees());
}

#[test]
fn the_filter_is_consistent_over_seeds() {
    // NEES of the position per axis (1 dof): mean 1 for a consistent filter
    let s = drive_until(560.0);
    let mut nees = [0.0f64; 3];
    let mut n = 0.0;
    let mut inside = [0.0f64; 3];
    for seed in 31..37 {
        let run = simulate(&s, seed);
        let (sol, _) = solve(&run, &NavConfig::default());
        for x in sol.iter().filter(|x| x.mode == Mode::Nav || x.mode == Mode::Outage).step_by(10) {
            let (p, _, _) = errors(&run, x);
            let sd = x.std_pos_ned.unwrap();
            for k in 0..3 {
                nees[k] += (p[k] / sd[k]).powi(2);
                inside[k] += f64::from(u8::from(p[k].abs() <= 2.0 * sd[k]));
            }
            n += 1.0;
        }
    }
    let nees = nees.map(|v| v / n);
    let inside = inside.map(|v| 100.0 * v / n);
    println!(
        "position NEES per axis N/E/D {:.2} {:.2} {:.2}; inside 2σ {:.1} {:.1} {:.1} %",
        nees[0], nees[1], nees[2], inside[0], inside[1], inside[2]
    );
    for k in 0..3 {
        assert!(nees[k] > 0.15 && nees[k] < 2.5, "axis {k}: NEES {}", nees[k]);
        assert!(inside[k] > 85.0, "axis {k}: {}% inside 2σ", inside[k]);
    }
}

#[test]
fn an_outage_switches_to_prediction_and_the_covariance_grows() {
    let mut s = drive_until(560.0);
    s.gps.outages = vec![[500.0, 530.0]];
    let run = simulate(&s, 41);
    let (sol, stats) = solve(&run, &NavConfig::default());
    let changes = &stats.mode_changes;
    let outage = changes.iter().find(|c| c.mode == Mode::Outage).expect("an outage");
    // last fix at 499 s: declared 1.5 s later in event time
    assert_eq!(outage.t_ns, 500_500_000_000, "{changes:?}");
    let back = changes.iter().find(|c| c.mode == Mode::Nav && c.t_ns > outage.t_ns).expect("back to NAV");
    assert_eq!(back.t_ns, 530_000_000_000, "at the first good fix");
    // inside the outage the position 1-σ only grows
    let sd: Vec<f64> = sol
        .iter()
        .filter(|x| x.t_ns > 500_600_000_000 && x.t_ns < 529_900_000_000)
        .step_by(50)
        .map(|x| x.std_pos_ned.unwrap().xy().norm())
        .collect();
    // (velocity constraints may trim it for a moment: position and velocity errors correlate)
    let quarter = sd.len() / 4;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!(mean(&sd[sd.len() - quarter..]) > 2.0 * mean(&sd[..quarter]), "{sd:?}");
    assert!(sd.windows(2).filter(|w| w[1] < w[0]).count() < sd.len() / 5, "{sd:?}");
    assert!(
        sol.iter().filter(|x| x.t_ns > 500_600_000_000 && x.t_ns < 530_000_000_000).all(|x| x.mode == Mode::Outage)
    );
}

/// The largest horizontal position change of the solution over [t0, t1] (m) and its speed at t1.
fn creep(sol: &[strapnav_nav::pipeline::Solution], t0: f64, t1: f64) -> (f64, f64) {
    let at = |t: f64| sol.iter().find(|x| x.t_ns as f64 / 1e9 >= t).expect("a solution");
    let p0 = at(t0).pos;
    let moved = sol
        .iter()
        .filter(|x| (t0..=t1).contains(&(x.t_ns as f64 / 1e9)))
        .map(|x| strapnav_earth::geodesy::ned_difference(&p0, &x.pos).xy().norm())
        .fold(0.0, f64::max);
    (moved, at(t1).vel_ned.xy().norm())
}

#[test]
fn a_stop_reached_during_an_outage_holds_the_car_still() {
    // the paper's drive to its stop (braking to 0 at 474 s), parked 40 s, GPS gone from 450 to 500 s
    let mut s = drive_until(474.0);
    s.vehicle.segments.push(strapnav_sim::scenario::Segment {
        duration_s: 40.0,
        speed_mps: 0.0,
        turn_deg: 0.0,
        grade_pct: None,
        bank_deg: None,
    });
    s.vehicle.end_s = 514.0;
    s.gps.outages = vec![[450.0, 500.0]];
    let run = simulate(&s, 71);
    let (sol, stats) = solve(&run, &NavConfig::default());
    assert!(stats.ekf.zupt_fused > 0, "{:?}", stats.ekf);
    // the INS velocity error at the stop is the outage's own; still, once the IMU is quiet the
    // stop is seen and the position holds (what moves it is the filter taking back part of
    // the drift before the stop: velocity and position errors are correlated)
    let (moved, speed) = creep(&sol, 480.0, 499.0);
    assert!(moved < 0.5 && speed < 0.05, "parked in the outage: moved {moved:.2} m, speed {speed:.3} m/s");
    // and the speed test's σ allowance is what makes it: with a stationary speed limit below
    // the INS's speed when the car stopped (its error after 24 s without GPS), the allowance
    // still sees the stop; trusting the INS speed as if it were exact, the stop goes unseen
    // and the solution drives away
    let at_stop = creep(&sol, 474.0, 474.5).1;
    assert!(at_stop > 0.05, "the INS speed when the car stopped: {at_stop:.3} m/s (a test that can tell)");
    let limit = at_stop / 2.0;
    let tight = |speed_sigmas: f64| {
        let mut c = NavConfig::default();
        c.align.speed_max_m_s = limit;
        c.align.speed_sigmas = speed_sigmas;
        creep(&solve(&run, &c).0, 480.0, 499.0).0
    };
    let (with, without) = (tight(NavConfig::default().align.speed_sigmas), tight(0.0));
    assert!(with < 0.5, "a {limit:.2} m/s limit with the σ allowance: moved {with:.2} m");
    assert!(without > 3.0, "a {limit:.2} m/s limit without the σ allowance: moved {without:.2} m");
}

#[test]
fn a_car_crawling_late_in_a_long_outage_is_not_taken_for_parked() {
    // the paper's drive to its stop, then 90 s crawling at 2.5 m/s, smooth and straight (as
    // quiet as an idling car), while GPS is gone for 130 s
    let mut s = drive_until(474.0);
    let seg = |duration_s, speed_mps| strapnav_sim::scenario::Segment {
        duration_s,
        speed_mps,
        turn_deg: 0.0,
        grade_pct: None,
        bank_deg: None,
    };
    s.vehicle.segments.extend([seg(5.0, 0.0), seg(10.0, 2.5), seg(90.0, 2.5)]);
    s.vehicle.end_s = 579.0;
    s.gps.outages = vec![[445.0, 575.0]];
    let run = simulate(&s, 81);
    let crawl_speed = |cfg: &NavConfig| {
        let (sol, _) = solve(&run, cfg);
        sol.iter()
            .filter(|x| (500.0..570.0).contains(&(x.t_ns as f64 / 1e9)))
            .map(|x| x.vel_ned.xy().norm())
            .fold(f64::INFINITY, f64::min)
    };
    let slowest = crawl_speed(&NavConfig::default());
    assert!(slowest > 1.0, "the crawl was clamped to a stop: {slowest:.2} m/s");
    // what the cap on the stop test's allowance prevents: the filter's velocity 1-σ alone
    // grows past the crawl's speed
    let mut uncapped = NavConfig::default();
    uncapped.align.speed_allowance_max_m_s = 100.0;
    let slowest_uncapped = crawl_speed(&uncapped);
    assert!(slowest_uncapped < 0.5, "uncapped: slowest {slowest_uncapped:.2} m/s");
}

#[test]
fn the_magnetometer_soft_iron_is_learned_while_driving() {
    // the simulated TCM2-50 is uncalibrated: soft iron [[1.02, 0.015], [0.015, 0.985]] in the
    // body's horizontal plane, i.e. d = (1.02 − 0.985)/2 and e = 0.015 once its trace is out
    let s = Scenario::paper();
    let soft = s.mag.soft_iron;
    let scale = (soft[0][0] + soft[1][1]) / 2.0;
    let truth = [(soft[0][0] - soft[1][1]) / 2.0 / scale, soft[0][1] / scale];
    let run = simulate(&s, 91);
    let mut p = strapnav_nav::pipeline::Pipeline::new(&NavConfig::default(), s.scenario.date).unwrap();
    let sigma = |p: &strapnav_nav::pipeline::Pipeline| -> [f64; 2] {
        let c = p.ekf().covariance();
        std::array::from_fn(|k| c[(SOFT.at(k), SOFT.at(k))].sqrt())
    };
    let mut parked = None;
    for i in &run.inputs {
        p.push(i);
        p.take_solutions();
        // at the end of the alignment nothing is known: parked, one heading shows no soft iron
        if parked.is_none() && i.t_ns() >= 359_000_000_000 {
            parked = Some((p.ekf().soft_iron_estimate(), sigma(&p)));
        }
    }
    let (parked, parked_sigma) = parked.unwrap();
    let (learned, learned_sigma) = (p.ekf().soft_iron_estimate(), sigma(&p));
    let prior = NavConfig::default().mag.soft_iron_sigma;
    for k in 0..2 {
        // parked: its σ is still the prior's, the estimate well inside it (what moved it is
        // its correlation with the heading, not a second heading)
        assert!(parked_sigma[k] > 0.8 * prior, "parked σ {parked_sigma:?}, prior {prior}");
        assert!(parked[k].abs() < 0.3 * prior, "parked {parked:?}, prior σ {prior}, truth {truth:?}");
        // driven: learned within 30 %, its σ a fraction of the prior's
        assert!((learned[k] - truth[k]).abs() < 0.3 * truth[k].abs(), "learned {learned:?}, truth {truth:?}");
        assert!(learned_sigma[k] < 0.3 * prior, "learned σ {learned_sigma:?}, prior {prior}");
    }
}

/// Move the GPS fixes stamped in `window` (ns) `north_m` to the north.
fn move_fixes_north(run: &mut Run, window: std::ops::Range<i64>, north_m: f64) {
    for i in &mut run.inputs {
        if let Input::Gps(f) = i
            && window.contains(&f.t_ns)
        {
            f.pos = strapnav_earth::offset_geodetic(&f.pos, &nalgebra::Vector3::new(north_m, 0.0, 0.0));
        }
    }
}

/// The largest horizontal error of the rows strictly inside `window` (ns), m.
fn worst_horizontal(run: &Run, sol: &[strapnav_nav::pipeline::Solution], window: std::ops::Range<i64>) -> f64 {
    sol.iter()
        .filter(|x| x.t_ns > window.start && x.t_ns < window.end)
        .map(|x| {
            let (p, _, _) = errors(run, x);
            p[0].hypot(p[1])
        })
        .fold(0.0, f64::max)
}

#[test]
fn a_100_m_gps_jump_is_rejected() {
    let s = drive_until(560.0);
    let mut run = simulate(&s, 51);
    move_fixes_north(&mut run, 500_000_000_000..500_000_000_001, 100.0);
    let (sol, stats) = solve(&run, &NavConfig::default());
    assert_eq!(stats.ekf.gps_rejected, 1, "{:?}", stats.ekf);
    assert_eq!(stats.ekf.gps_resets, 0);
    let worst = worst_horizontal(&run, &sol, 495_000_000_000..510_000_000_000);
    assert!(worst < 6.0, "the jump did not pull the solution: {worst} m");
}

#[test]
fn gps_positions_off_for_seconds_while_its_velocity_agrees_are_not_believed() {
    // eight fixes 100 m off (a jump, multipath), their velocity right: the INS is sound
    let s = drive_until(560.0);
    let mut run = simulate(&s, 53);
    move_fixes_north(&mut run, 500_000_000_000..508_000_000_000, 100.0);
    let (sol, stats) = solve(&run, &NavConfig::default());
    assert_eq!(stats.ekf.gps_rejected, 8, "{:?}", stats.ekf);
    assert_eq!(stats.ekf.gps_resets, 0, "re-anchored onto the jump");
    let worst = worst_horizontal(&run, &sol, 495_000_000_000..530_000_000_000);
    assert!(worst < 6.0, "the jump pulled the solution: {worst:.1} m");
}

#[test]
fn bad_samples_are_refused_without_corrupting_state() {
    let s = drive_until(400.0);
    let run = simulate(&s, 61);
    let cfg = NavConfig::default();
    let (clean, _) = solve(&run, &cfg);
    // the same stream with garbage spliced in
    let mut dirty = Vec::new();
    let mut injected = [0u64; 4];
    // a bad fix 1 ns after a good one goes in after every input at the good one's time
    let mut bad_fix: Option<Input> = None;
    for (k, i) in run.inputs.iter().enumerate() {
        if bad_fix.is_some_and(|b| i.t_ns() > b.t_ns()) {
            dirty.extend(bad_fix.take());
        }
        dirty.push(*i);
        if k % 5000 == 100
            && let Input::Imu(s) = i
        {
            dirty.push(Input::Imu(ImuSample { gyro_rad_s: nalgebra::Vector3::new(f64::NAN, 0.0, 0.0), ..*s }));
            dirty.push(Input::Imu(ImuSample { t_ns: s.t_ns - 5_000_000, ..*s }));
            dirty.push(Input::Imu(*s));
            injected[0] += 3;
        }
        if let Input::Gps(f) = i
            && f.t_ns % 50_000_000_000 == 0
            && f.valid
        {
            let mut bad = *f;
            bad.t_ns += 1;
            bad.pos.lat_rad = f64::NAN;
            bad_fix = Some(Input::Gps(bad));
            injected[1] += 1;
        }
    }
    dirty.extend(bad_fix);
    let (out, stats) = solve_inputs(&dirty, &cfg, s.scenario.date);
    assert_eq!(stats.refused, injected, "every bad sample counted: {:?}", stats.refusals.first());
    assert_eq!(out.len(), clean.len());
    if let Some((a, b)) = out.iter().zip(&clean).find(|(a, b)| a != b) {
        panic!("the solution is untouched: {a:?} vs {b:?}");
    }
}

#[test]
fn stale_repeated_imu_samples_are_counted_and_said_and_cost_little() {
    let s = drive_until(420.0);
    let run = simulate(&s, 67);
    let cfg = NavConfig::default();
    let (clean, clean_stats) = solve(&run, &cfg);
    assert_eq!(clean_stats.strapdown.repeated, 0, "simulated noise never repeats six channels");
    assert!(clean_stats.strapdown.repeated_note().is_none());
    // every 50th IMU sample a stale read: the previous sample's values at its own time (2 %)
    let mut stale = run.inputs.clone();
    let (mut previous, mut k, mut injected) = (None, 0u64, 0u64);
    for i in &mut stale {
        if let Input::Imu(x) = i {
            k += 1;
            if k.is_multiple_of(50)
                && let Some(p) = previous
            {
                *x = ImuSample { t_ns: x.t_ns, ..p };
                injected += 1;
            }
            previous = Some(*x);
        }
    }
    let (out, stats) = solve_inputs(&stale, &cfg, s.scenario.date);
    assert_eq!(stats.strapdown.repeated, injected);
    let note = stats.strapdown.repeated_note().expect("said");
    assert!(note.contains("stale"), "{note}");
    assert_eq!(out.len(), clean.len(), "held, not dropped");
    let worst = out
        .iter()
        .zip(&clean)
        .map(|(a, b)| strapnav_earth::geodesy::ned_difference(&b.pos, &a.pos).xy().norm())
        .fold(0.0, f64::max);
    assert!(worst < 0.5, "2 % stale samples moved the solution {worst:.2} m");
}

#[test]
fn a_receivers_velocity_latency_configured_is_taken_out() {
    // the paper's drive with every fix's velocity 0.13 s late (as a recorded u-blox's was)
    let s = Scenario::paper();
    let run = simulate(&s, 23);
    let lag_s = 0.13;
    let late: Vec<Input> = run
        .inputs
        .iter()
        .map(|i| match i {
            Input::Gps(f) if f.vel_ned_m_s.is_some() => {
                let t = f.t_ns as f64 / 1e9;
                let (now, before) = (truth_at(&run, f.t_ns), truth_at(&run, ((t - lag_s) * 1e9) as i64));
                let v = f.vel_ned_m_s.map(|v| {
                    nalgebra::Vector3::from(std::array::from_fn(|k| v[k] + before.vel_ned_m_s[k] - now.vel_ned_m_s[k]))
                });
                Input::Gps(strapnav_nav::GpsFix { vel_ned_m_s: v, ..*f })
            }
            other => *other,
        })
        .collect();
    let vel_rms_and_lag = |cfg: &NavConfig| {
        let (out, stats) = solve_inputs(&late, cfg, s.scenario.date);
        let e: Vec<f64> = out
            .iter()
            .filter(|r| r.mode == Mode::Nav)
            .map(|r| {
                let (_, v, _) = errors(&run, r);
                v[0].hypot(v[1])
            })
            .collect();
        ((e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt(), stats.ekf.gps_velocity_latency_s)
    };
    let vel_rms = |cfg: &NavConfig| vel_rms_and_lag(cfg).0;
    // with the stamps trusted and the lag not estimated, then configured
    let mut cfg = NavConfig::default();
    cfg.gps.time_offset_sigma_s = 0.0;
    cfg.gps.velocity_latency_sigma_s = 0.0;
    let ignored = vel_rms(&cfg);
    cfg.gps.velocity_latency_s = lag_s;
    let taken_out = vel_rms(&cfg);
    // at the defaults the lag is estimated (a filter state)
    let (defaults, estimated) = vel_rms_and_lag(&NavConfig::default());
    println!(
        "horizontal velocity RMS with GPS: latency ignored {ignored:.4} m/s, configured {taken_out:.4} m/s, \
         at the defaults {defaults:.4} m/s (lag estimated {estimated:.3} s)"
    );
    assert!(taken_out < 0.9 * ignored, "{taken_out:.4} vs {ignored:.4} m/s");
    assert!(defaults < 0.9 * ignored, "{defaults:.4} vs {ignored:.4} m/s");
    assert!((estimated - lag_s).abs() < 0.04, "lag estimated {estimated:.3} s, simulated {lag_s} s");
}

#[test]
fn the_same_inputs_give_the_same_solution_bit_for_bit() {
    let run = simulate(&drive_until(420.0), 71);
    let cfg = NavConfig::default();
    let (a, _) = solve(&run, &cfg);
    let (b, _) = solve(&run, &cfg);
    assert_eq!(a, b);
}

#[test]
fn it_navigates_without_barometer_and_magnetometer() {
    let s = drive_until(560.0);
    let run = simulate(&s, 81);
    let inputs: Vec<Input> =
        run.inputs.iter().copied().filter(|i| matches!(i, Input::Imu(_) | Input::Gps(_))).collect();
    let (sol, stats) = solve_inputs(&inputs, &NavConfig::default(), s.scenario.date);
    assert!(stats.mode_changes.iter().any(|c| c.mode == Mode::Nav), "{:?}", stats.mode_changes);
    let nav: Vec<_> = sol.iter().filter(|x| x.mode == Mode::Nav && x.t_ns > 420_000_000_000).collect();
    let rms = (nav
        .iter()
        .map(|x| {
            let (p, _, _) = errors(&run, x);
            p[0] * p[0] + p[1] * p[1]
        })
        .sum::<f64>()
        / nav.len() as f64)
        .sqrt();
    println!("horizontal RMS without baro and mag: {rms:.2} m");
    assert!(rms < 6.0, "{rms}");
}
