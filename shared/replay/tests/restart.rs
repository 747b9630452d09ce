//! A restarted strapdown goes on from its checkpoint: same navigation as one that never
//! stopped, no second alignment.

mod common;

use common::*;
use strapnav_nav::NavConfig;
use strapnav_nav::messages::InsPhase;
use strapnav_nav::pipeline::Input;
use strapnav_nav::strapdown::Strapdown;
use strapnav_sim::Scenario;

fn feed(s: &mut Strapdown, i: &Input) -> Option<strapnav_nav::InsState> {
    match i {
        Input::Imu(x) => s.on_imu(x).ok(),
        Input::Gps(x) => s.on_gps(x).ok().and(None),
        Input::Baro(x) => s.on_baro(x).ok().and(None),
        Input::Mag(x) => s.on_mag(x).ok().and(None),
    }
}

#[test]
fn a_restarted_strapdown_goes_on_from_its_checkpoint_as_if_it_had_not_stopped() {
    let mut sc = Scenario::paper();
    sc.vehicle.alignment_s = 40.0;
    let end = 120.0;
    let mut t = sc.vehicle.alignment_s;
    sc.vehicle.segments.retain(|seg| {
        t += seg.duration_s;
        t <= end
    });
    sc.vehicle.end_s = end;
    sc.checkpoints.clear();
    sc.gps.outages.clear();
    let run = simulate(&sc, 5);
    let mut cfg = NavConfig::default();
    cfg.align.duration_s = 30.0;
    let date = run.scenario.scenario.date;
    let cut_ns = 80_000_000_000;
    let mut a = Strapdown::new(&cfg, date);
    let mut b = Strapdown::new(&cfg, date);
    let (mut last_a, mut last_b) = (None, None);
    let mut resumed_flags = Vec::new();
    for i in &run.inputs {
        let t = i.t_ns();
        if t <= cut_ns {
            feed(&mut a, i);
            if t == cut_ns && matches!(i, Input::Imu(_)) {
                let c = a.checkpoint().expect("navigating"); // ok: test
                b.resume(&c).expect("a checkpoint resumes"); // ok: test
                assert_eq!(b.checkpoint(), Some(c), "what it resumed from is what it is");
            }
            continue;
        }
        last_a = feed(&mut a, i).or(last_a);
        let sb = feed(&mut b, i);
        if let Some(s) = &sb
            && resumed_flags.len() < 3
        {
            resumed_flags.push(s.resumed);
        }
        last_b = sb.or(last_b);
    }
    assert_eq!(resumed_flags, [true, false, false], "the first state after the restart says so, and only it");
    let (sa, sb) = (last_a.expect("states"), last_b.expect("states")); // ok: test
    assert_eq!(sb.phase, InsPhase::Navigating);
    assert_eq!(sb.align_epoch, sa.align_epoch, "not aligned again");
    assert_eq!(b.stats.align_restarts, 0);
    assert_eq!(b.stats.resumes, 1);
    // 40 s of uncorrected navigation each (no filter here): what the restart lost (the coning
    // memory, the stationary window, the PI integrator) is small beside the drift itself
    let d = strapnav_earth::geodesy::ned_difference(&sa.pos, &sb.pos);
    let tr = truth_at(&run, sa.t_ns);
    let truth = strapnav_earth::Geodetic::from_degrees(tr.lat_deg, tr.lon_deg, tr.h_m);
    let drift = strapnav_earth::geodesy::ned_difference(&truth, &sa.pos);
    println!("after 40 s: restarted vs not {:.3} m apart, each {:.1} m from the truth", d.norm(), drift.norm());
    assert!(d.norm() < 0.05, "{:.3} m apart, drift {:.1} m", d.norm(), drift.norm());
    assert!((sa.q_bn.inverse() * sb.q_bn).angle() < 1e-3);
}
