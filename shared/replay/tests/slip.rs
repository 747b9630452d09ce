//! A real car's tyres slip in a turn: its velocity leaves the body's axis by a slip angle
//! proportional to the lateral acceleration (a passenger car's rear axle: ~0.3° per m/s²), for
//! as long as the turn lasts. The non-holonomic constraint that takes the lateral velocity as
//! zero must widen by it, or the filter believes it past what is true.

mod common;

use common::*;
use strapnav_nav::pipeline::Solution;
use strapnav_nav::{Mode, NavConfig};
use strapnav_sim::Scenario;

/// Over the navigating rows: the shares of rows whose N, E position and yaw errors are inside
/// their 2σ, and the RMS of the yaw error (deg).
fn consistency(run: &Run, sol: &[Solution]) -> ([f64; 3], f64) {
    let (mut inside, mut y2, mut n) = ([0.0f64; 3], 0.0f64, 0.0f64);
    for x in sol.iter().filter(|x| matches!(x.mode, Mode::Nav | Mode::Outage)) {
        let (Some(sp), Some(sa)) = (x.std_pos_ned, x.std_roll_pitch_yaw()) else { continue };
        let (p, _, a) = errors(run, x);
        inside[0] += f64::from(u8::from(p[0].abs() <= 2.0 * sp[0]));
        inside[1] += f64::from(u8::from(p[1].abs() <= 2.0 * sp[1]));
        inside[2] += f64::from(u8::from(a[2].abs() <= 2.0 * sa[2]));
        y2 += a[2].to_degrees().powi(2);
        n += 1.0;
    }
    (inside.map(|v| v / n.max(1.0)), (y2 / n.max(1.0)).sqrt())
}

#[test]
fn the_lateral_constraint_widens_with_the_tyres_slip() {
    let mut s = Scenario::paper();
    s.vehicle.slip_per_lateral_accel_deg = 0.3;
    let run = simulate(&s, 41);
    let cfg = NavConfig::default();
    let rigid = {
        let mut c = cfg.clone();
        c.nhc.slip_per_lateral_accel_deg_s2 = 0.0;
        c
    };
    let (sol, _) = solve(&run, &cfg);
    let (sol_rigid, _) = solve(&run, &rigid);
    let (shares, yaw) = consistency(&run, &sol);
    let (shares_rigid, yaw_rigid) = consistency(&run, &sol_rigid);
    eprintln!(
        "slipping car: inside 2σ N/E/yaw {shares:.3?}, yaw RMS {yaw:.3}° (a rigid constraint: {shares_rigid:.3?}, \
         {yaw_rigid:.3}°)"
    );
    // widened, the yaw stays inside its σ as a Gaussian would
    assert!(shares[2] >= 0.85, "{shares:?}");
    assert!(shares[2] > shares_rigid[2], "{shares:?} vs {shares_rigid:?}");
    assert!(yaw <= yaw_rigid * 1.05, "{yaw} vs {yaw_rigid}");
}
