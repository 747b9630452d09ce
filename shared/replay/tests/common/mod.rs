//! Shared helpers: simulate a scenario into core inputs, run the pipeline, compare with truth.

#![allow(dead_code)]

use strapnav_earth::Geodetic;
use strapnav_earth::geodesy::{ned_difference, wrap_pi};
use strapnav_io::TruthRow;
use strapnav_nav::NavConfig;
use strapnav_nav::pipeline::{Input, Pipeline, PipelineStats, Solution};
use strapnav_replay::to_input;
use strapnav_sim::{Scenario, SensorSet, Simulation};

/// A simulated run: inputs in event-time order and the truth at every IMU epoch.
pub struct Run {
    pub inputs: Vec<Input>,
    pub truth: Vec<TruthRow>,
    pub scenario: Scenario,
}

pub fn simulate(s: &Scenario, seed: u64) -> Run {
    let mut sim = Simulation::new(s, seed, SensorSet::ALL).unwrap();
    let (mut inputs, mut truth) = (Vec::new(), Vec::new());
    while let Some(e) = sim.next_epoch().unwrap() {
        if let Some(r) = &e.imu {
            inputs.push(to_input(r).unwrap());
        }
        if let Some(r) = &e.gps {
            inputs.push(to_input(r).unwrap());
        }
        if let Some(r) = &e.baro {
            inputs.push(to_input(r).unwrap());
        }
        if let Some(r) = &e.mag {
            inputs.push(to_input(r).unwrap());
        }
        truth.push(e.truth);
    }
    Run { inputs, truth, scenario: s.clone() }
}

pub fn solve(run: &Run, cfg: &NavConfig) -> (Vec<Solution>, PipelineStats) {
    solve_inputs(&run.inputs, cfg, run.scenario.scenario.date)
}

pub fn solve_inputs(
    inputs: &[Input],
    cfg: &NavConfig,
    date: strapnav_earth::magnetic::CivilDate,
) -> (Vec<Solution>, PipelineStats) {
    let mut p = Pipeline::new(cfg, date).unwrap();
    let mut out = Vec::new();
    for i in inputs {
        p.push(i);
        out.extend(p.take_solutions());
    }
    out.extend(p.finish());
    (out, p.stats())
}

/// The truth row at the solution's time (every IMU epoch has one).
pub fn truth_at(run: &Run, t_ns: i64) -> &TruthRow {
    let t = t_ns as f64 / 1e9;
    let i = run.truth.partition_point(|r| r.t < t - 1e-9);
    &run.truth[i.min(run.truth.len() - 1)]
}

/// Errors of one solution: position NED (m), velocity NED (m/s), roll/pitch/yaw (rad).
pub fn errors(run: &Run, s: &Solution) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let tr = truth_at(run, s.t_ns);
    let d = ned_difference(&Geodetic::from_degrees(tr.lat_deg, tr.lon_deg, tr.h_m), &s.pos);
    let (r, p, y) = s.q_bn.euler_angles();
    (
        [d.x, d.y, d.z],
        std::array::from_fn(|k| s.vel_ned[k] - tr.vel_ned_m_s[k]),
        [wrap_pi(r - tr.roll_deg.to_radians()), p - tr.pitch_deg.to_radians(), wrap_pi(y - tr.yaw_deg.to_radians())],
    )
}

/// The paper's drive cut to `end` seconds.
pub fn drive_until(end: f64) -> Scenario {
    let mut s = Scenario::paper();
    let mut t = s.vehicle.alignment_s;
    s.vehicle.segments.retain(|seg| {
        t += seg.duration_s;
        t <= end
    });
    s.vehicle.end_s = end;
    s.checkpoints.retain(|c| c.t <= end);
    s.gps.outages.retain(|w| w[1] <= end);
    s
}

/// Solve `run` forward and through the smoother: (forward rows, smoothed rows, what the
/// smoother did).
pub fn solve_smoothed(
    run: &Run,
    cfg: &NavConfig,
) -> (Vec<Solution>, Vec<Solution>, strapnav_nav::smoother::SmootherStats) {
    let mut p = Pipeline::new(cfg, run.scenario.scenario.date).unwrap();
    p.record_for_smoothing();
    let mut forward = Vec::new();
    for i in &run.inputs {
        p.push(i);
        forward.extend(p.take_solutions());
    }
    forward.extend(p.finish());
    let track = strapnav_nav::smoother::SmoothedTrack::new(p.take_smoother_log().unwrap());
    let smoothed = forward.iter().map(|s| track.apply(s)).collect();
    (forward, smoothed, track.stats)
}

/// RMS over the outages of the horizontal drift (error minus the error at the outage's
/// start), N and E (m).
pub fn outage_drift(run: &Run, sol: &[Solution]) -> [f64; 2] {
    let (mut s2, mut n) = ([0.0f64; 2], 0.0f64);
    for w in &run.scenario.gps.outages {
        let (start, end) = ((w[0] * 1e9) as i64, (w[1] * 1e9) as i64);
        let inside: Vec<&Solution> = sol.iter().filter(|x| x.t_ns >= start && x.t_ns < end).collect();
        let Some(first) = inside.first() else { continue };
        let (p0, _, _) = errors(run, first);
        for x in &inside {
            let (p, _, _) = errors(run, x);
            for k in 0..2 {
                s2[k] += (p[k] - p0[k]).powi(2);
            }
            n += 1.0;
        }
    }
    s2.map(|v| (v / n.max(1.0)).sqrt())
}
