//! The metrics: per-row errors against the reference, then the figures of the report.

use crate::EvalError;
use crate::reference::Reference;
use crate::report::{Attitude, Axes, CheckpointError, Consistency, OutageReport, Report};
use std::path::Path;
use strapnav_earth::Geodetic;
use strapnav_earth::geodesy::{ned_difference, wrap_pi};
use strapnav_io::{CheckpointRow, Dataset, GpsRow, Mode, SolutionRow, TruthRow};

/// What an evaluation reads.
#[derive(Debug, Clone, Default)]
pub struct EvalInput {
    pub truth: Vec<TruthRow>,
    pub gps: Vec<GpsRow>,
    pub checkpoints: Vec<CheckpointRow>,
    pub solution: Vec<SolutionRow>,
}

impl EvalInput {
    /// Read a dataset's truth, GPS and check points, and a solution file.
    pub fn load(dataset: &Path, solution: &Path) -> Result<Self, EvalError> {
        let ds = Dataset::open(dataset)?;
        let truth = match ds.truth()? {
            Some(r) => r.read_all()?.0,
            None => Vec::new(),
        };
        let checkpoints = match ds.checkpoints()? {
            Some(r) => r.read_all()?.0,
            None => Vec::new(),
        };
        let gps = ds.gps()?.read_all()?.0;
        let rows = strapnav_io::CsvReader::<SolutionRow>::open(solution)?.read_all()?.0;
        if rows.is_empty() {
            return Err(EvalError::EmptySolution(solution.to_path_buf()));
        }
        Ok(Self { truth, gps, checkpoints, solution: rows })
    }
}

/// Per-row series (navigation period: every evaluated row, at the solution's rows against
/// truth, at the GPS fixes against GPS), for plots. NaN where a value is absent.
#[derive(Debug, Clone, Default)]
pub struct Series {
    pub t: Vec<f64>,
    /// The solution row each sample belongs to (index into `EvalInput::solution`).
    pub row: Vec<usize>,
    /// solution − reference, NED (m)
    pub err_ned: Vec<[f64; 3]>,
    /// solution's 1-σ, NED (m)
    pub std_ned: Vec<[f64; 3]>,
    /// solution − reference velocity, NED (m/s); NaN when the reference has none
    pub err_vel_ned: Vec<[f64; 3]>,
    /// solution's velocity 1-σ, NED (m/s)
    pub std_vel_ned: Vec<[f64; 3]>,
    /// solution − truth roll, pitch, yaw (deg; roll and yaw wrapped to ±180°); NaN without truth
    pub err_att_deg: Vec<[f64; 3]>,
    /// solution's attitude 1-σ, roll, pitch, yaw (deg)
    pub std_att_deg: Vec<[f64; 3]>,
    pub in_outage: Vec<bool>,
    /// outage windows (s)
    pub outages: Vec<(f64, f64)>,
}

impl Series {
    /// Height error (m, up) minus its value at the first sample: the table's "height error wrt
    /// start of navigation".
    pub fn height_rel_err_m(&self) -> Vec<f64> {
        let d0 = self.err_ned.first().map_or(0.0, |e| e[2]);
        self.err_ned.iter().map(|e| -(e[2] - d0)).collect()
    }
}

/// Gaps in the valid fixes longer than 1.5 nominal periods: (last fix, next fix).
pub fn outage_windows(gps: &[GpsRow]) -> Vec<(f64, f64)> {
    let fixes: Vec<f64> = gps.iter().filter(|g| g.fix.is_some()).map(|g| g.t).collect();
    if fixes.len() < 3 {
        return Vec::new();
    }
    let mut dts: Vec<f64> = fixes.windows(2).map(|w| w[1] - w[0]).collect();
    dts.sort_by(f64::total_cmp);
    let period = dts[dts.len() / 2];
    fixes.windows(2).filter(|w| w[1] - w[0] > 1.5 * period).map(|w| (w[0], w[1])).collect()
}

#[derive(Default)]
struct Rms {
    n: usize,
    s: [f64; 3],
}

impl Rms {
    fn push(&mut self, e: [f64; 3]) {
        self.n += 1;
        for (s, e) in self.s.iter_mut().zip(e) {
            *s += e * e;
        }
    }
    fn axes(&self) -> Axes {
        let f = |k: usize| if self.n == 0 { f64::NAN } else { (self.s[k] / self.n as f64).sqrt() };
        Axes { n: f(0), e: f(1), d: f(2) }
    }
    fn get(&self) -> Option<Axes> {
        (self.n > 0).then(|| self.axes())
    }
}

#[derive(Default)]
struct Inside {
    n: [usize; 3],
    inside: [usize; 3],
}

impl Inside {
    fn push(&mut self, e: [f64; 3], std: [Option<f64>; 3]) {
        for k in 0..3 {
            if let Some(s) = std[k] {
                self.n[k] += 1;
                self.inside[k] += usize::from(e[k].abs() <= 2.0 * s);
            }
        }
    }
    fn get(&self) -> Option<Axes> {
        if self.n.contains(&0) {
            return None;
        }
        let f = |k: usize| self.inside[k] as f64 / self.n[k] as f64;
        Some(Axes { n: f(0), e: f(1), d: f(2) })
    }
}

fn geodetic(lat_deg: f64, lon_deg: f64, h_m: f64) -> Geodetic {
    Geodetic::from_degrees(lat_deg, lon_deg, h_m)
}

/// Linear interpolation of the solution's position at `t` (`None` outside its span).
fn solution_position_at(sol: &[SolutionRow], t: f64) -> Option<Geodetic> {
    let i = sol.partition_point(|r| r.t < t);
    if i < sol.len() && (sol[i].t - t).abs() <= 1e-9 {
        let r = &sol[i];
        return Some(geodetic(r.lat_deg, r.lon_deg, r.h_m));
    }
    if i == 0 || i >= sol.len() {
        return None;
    }
    let (a, b) = (&sol[i - 1], &sol[i]);
    let w = (t - a.t) / (b.t - a.t);
    let l = |x: f64, y: f64| x + (y - x) * w;
    Some(geodetic(l(a.lat_deg, b.lat_deg), l(a.lon_deg, b.lon_deg), l(a.h_m, b.h_m)))
}

/// Evaluate; returns the report and the per-row series for plots.
pub fn evaluate(input: &EvalInput) -> Result<(Report, Series), EvalError> {
    let sol = &input.solution;
    let nav0 = sol.iter().position(|r| r.mode != Mode::Align).ok_or(EvalError::NeverNavigates)?;
    let mut report =
        Report { rows: sol.len(), nav_start_t: sol[nav0].t, nav_end_t: sol[sol.len() - 1].t, ..Default::default() };
    for r in sol {
        report.mode_rows.count(r.mode);
    }
    let outages: Vec<(f64, f64)> =
        outage_windows(&input.gps).into_iter().filter(|w| w.1 > report.nav_start_t).collect();
    let in_outage = |t: f64| outages.iter().any(|w| t > w.0 && t < w.1);

    // (t, error pos, error vel, error att (deg), solution row index) of every evaluated row
    struct RowErr {
        t: f64,
        pos: [f64; 3],
        vel: [f64; 3],
        att: Option<[f64; 3]>,
        i: usize,
    }
    let mut errs: Vec<RowErr> = Vec::new();
    if !input.truth.is_empty() {
        report.reference = "truth".into();
        let reference = Reference::new(&input.truth);
        for (i, r) in sol.iter().enumerate().skip(nav0) {
            let Some(tr) = reference.at(r.t) else { continue };
            let d = ned_difference(&geodetic(tr.lat_deg, tr.lon_deg, tr.h_m), &geodetic(r.lat_deg, r.lon_deg, r.h_m));
            let wrap = |a: f64, b: f64| wrap_pi((a - b).to_radians()).to_degrees();
            errs.push(RowErr {
                t: r.t,
                pos: [d.x, d.y, d.z],
                vel: std::array::from_fn(|k| r.vel_ned_m_s[k] - tr.vel_ned_m_s[k]),
                att: Some([wrap(r.roll_deg, tr.roll_deg), r.pitch_deg - tr.pitch_deg, wrap(r.yaw_deg, tr.yaw_deg)]),
                i,
            });
        }
    } else {
        report.reference = "gps".into();
        for g in &input.gps {
            let Some(f) = g.fix else { continue };
            if g.t < report.nav_start_t {
                continue;
            }
            let Some(p) = solution_position_at(sol, g.t) else { continue };
            let i = sol.partition_point(|r| r.t < g.t).min(sol.len() - 1);
            let d = ned_difference(&geodetic(f.lat_deg, f.lon_deg, f.h_m), &p);
            let vel =
                f.vel_ned_m_s.map(|v| std::array::from_fn(|k| sol[i].vel_ned_m_s[k] - v[k])).unwrap_or([f64::NAN; 3]);
            errs.push(RowErr { t: g.t, pos: [d.x, d.y, d.z], vel, att: None, i });
        }
    }
    if errs.is_empty() {
        return Err(EvalError::NoReference);
    }
    report.rows_evaluated = errs.len();

    let (mut pos, mut vel_all, mut vel_gps, mut att) = (Rms::default(), Rms::default(), Rms::default(), Rms::default());
    let (mut pos_out, mut drift_out) = (Rms::default(), Rms::default());
    let (mut h_rel, mut h_abs) = (Rms::default(), Rms::default());
    let (mut in_pos, mut in_vel) = (Inside::default(), Inside::default());
    let d0 = errs[0].pos[2];
    let mut series = Series { outages: outages.clone(), ..Default::default() };
    for e in &errs {
        let r = &sol[e.i];
        pos.push(e.pos);
        h_abs.push([e.pos[2], 0.0, 0.0]);
        h_rel.push([e.pos[2] - d0, 0.0, 0.0]);
        let out = in_outage(e.t);
        if e.vel.iter().all(|v| v.is_finite()) {
            vel_all.push(e.vel);
            if !out {
                vel_gps.push(e.vel);
            }
        }
        if let Some(a) = e.att {
            att.push(a);
        }
        if out {
            pos_out.push(e.pos);
        }
        if report.reference == "truth" {
            in_pos.push(e.pos, r.std_ned_m);
            in_vel.push(e.vel, r.std_vel_ned_m_s);
        }
        let nan = |s: [Option<f64>; 3]| s.map(|s| s.unwrap_or(f64::NAN));
        series.t.push(e.t);
        series.row.push(e.i);
        series.err_ned.push(e.pos);
        series.std_ned.push(nan(r.std_ned_m));
        series.err_vel_ned.push(e.vel);
        series.std_vel_ned.push(nan(r.std_vel_ned_m_s));
        series.err_att_deg.push(e.att.unwrap_or([f64::NAN; 3]));
        series.std_att_deg.push(nan(r.std_att_deg));
        series.in_outage.push(out);
    }
    report.position_rms_m = pos.axes();
    report.horizontal_rms_m = report.position_rms_m.horizontal();
    report.height_abs_rms_m = h_abs.axes().n;
    report.height_rel_rms_m = h_rel.axes().n;
    report.velocity_rms_m_s = vel_all.axes();
    report.velocity_rms_gps_m_s = vel_gps.axes();
    report.attitude_rms_deg = att.get().map(|a| Attitude { roll: a.n, pitch: a.e, yaw: a.d });
    if report.reference == "truth" {
        report.consistency = Consistency { position: in_pos.get(), velocity: in_vel.get() };
        for &(a, b) in &outages {
            // the error at the last fix: the last evaluated row at or before it
            let k = errs.partition_point(|e| e.t <= a + 1e-9);
            if k == 0 {
                continue;
            }
            let e0 = errs[k - 1].pos;
            let mut o = OutageReport { start_t: a, end_t: b, duration_s: b - a, ..Default::default() };
            for e in errs[k..].iter().take_while(|e| e.t < b) {
                let dr = [e.pos[0] - e0[0], e.pos[1] - e0[1], e.pos[2] - e0[2]];
                drift_out.push(dr);
                let h = dr[0].hypot(dr[1]);
                o.max_drift_m = o.max_drift_m.max(h);
                o.end_drift_m = Axes { n: dr[0], e: dr[1], d: dr[2] };
                o.max_error_m = o.max_error_m.max(e.pos[0].hypot(e.pos[1]));
                o.rows += 1;
                o.rows_marked_outage += usize::from(sol[e.i].mode == Mode::Outage);
            }
            report.outages.push(o);
        }
        report.drift_rms_outage_m = drift_out.get();
        report.position_rms_outage_m = pos_out.get();
    }
    for c in &input.checkpoints {
        if let Some(p) = solution_position_at(sol, c.t) {
            let d = ned_difference(&geodetic(c.lat_deg, c.lon_deg, c.h_m), &p);
            let error_m = Axes { n: d.x, e: d.y, d: d.z };
            report.checkpoints.push(CheckpointError {
                name: c.name.clone(),
                t: c.t,
                horizontal_m: error_m.horizontal(),
                error_m,
            });
        }
    }
    Ok((report, series))
}
