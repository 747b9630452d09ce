//! Plots a person would rather look at than read (SVG): the route with check points and
//! outages, the attitude, height and vertical velocity (the paper's Fig. 1–3), and the position
//! errors inside the solution's ±2σ.

use crate::EvalError;
use crate::metrics::{EvalInput, Series};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::ops::Range;
use std::path::Path;
use strapnav_earth::Geodetic;
use strapnav_earth::geodesy::ned_difference;

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// At most this many points per line: a 90 000-row run stays a light SVG.
const MAX_POINTS: usize = 4000;

fn err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> EvalError + '_ {
    move |e| EvalError::Write { path: path.to_path_buf(), message: e.to_string() }
}

fn stride(n: usize) -> usize {
    n.div_ceil(MAX_POINTS).max(1)
}

fn range(values: impl Iterator<Item = f64>) -> Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return -1.0..1.0;
    }
    let pad = ((hi - lo) * 0.05).max(1e-3);
    (lo - pad)..(hi + pad)
}

/// Unwrap an angle sequence (deg) so a plot does not jump at ±180°.
fn unwrap_deg(v: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for x in v {
        let y = match out.last() {
            Some(&p) => p + strapnav_earth::geodesy::wrap_pi((x - p).to_radians()).to_degrees(),
            None => x,
        };
        out.push(y);
    }
    out
}

struct Line<'a> {
    label: &'a str,
    color: RGBColor,
    points: Vec<(f64, f64)>,
}

/// One panel: lines over time (or any x), outage windows shaded.
fn panel(
    area: &Area<'_>,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    lines: &[Line<'_>],
    shade: &[(f64, f64)],
    path: &Path,
) -> Result<(), EvalError> {
    let xr = range(lines.iter().flat_map(|l| l.points.iter().map(|p| p.0)));
    let yr = range(lines.iter().flat_map(|l| l.points.iter().map(|p| p.1)));
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(60)
        .build_cartesian_2d(xr.clone(), yr.clone())
        .map_err(err(path))?;
    chart.configure_mesh().x_desc(x_desc).y_desc(y_desc).light_line_style(WHITE.mix(0.0)).draw().map_err(err(path))?;
    chart
        .draw_series(
            shade
                .iter()
                .map(|&(a, b)| Rectangle::new([(a, yr.start), (b, yr.end)], RGBColor(255, 140, 0).mix(0.15).filled())),
        )
        .map_err(err(path))?;
    for l in lines {
        let c = l.color;
        chart
            .draw_series(LineSeries::new(l.points.iter().copied(), c.stroke_width(1)))
            .map_err(err(path))?
            .label(l.label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err(path))?;
    Ok(())
}

const TRUTH: RGBColor = RGBColor(0, 0, 0);
const SOLUTION: RGBColor = RGBColor(31, 119, 180);
const GPS: RGBColor = RGBColor(150, 150, 150);
const SIGMA: RGBColor = RGBColor(214, 39, 40);

/// Write route.svg, attitude.svg, height.svg and errors.svg into `dir`.
pub fn write_plots(input: &EvalInput, series: &Series, dir: &Path) -> Result<Vec<std::path::PathBuf>, EvalError> {
    std::fs::create_dir_all(dir).map_err(err(dir))?;
    let sol = &input.solution;
    let nav0 = sol.iter().position(|r| r.mode != strapnav_io::Mode::Align).unwrap_or(0);
    let origin = match (input.truth.first(), sol.first()) {
        (Some(t), _) => Geodetic::from_degrees(t.lat_deg, t.lon_deg, t.h_m),
        (None, Some(s)) => Geodetic::from_degrees(s.lat_deg, s.lon_deg, s.h_m),
        _ => return Ok(Vec::new()),
    };
    let en = |lat: f64, lon: f64| {
        let d = ned_difference(&origin, &Geodetic::from_degrees(lat, lon, origin.h_m));
        (d.y, d.x)
    };
    let mut written = Vec::new();

    // route
    let path = dir.join("route.svg");
    {
        let root = SVGBackend::new(&path, (1000, 900)).into_drawing_area();
        root.fill(&WHITE).map_err(err(&path))?;
        let truth: Vec<(f64, f64)> =
            input.truth.iter().step_by(stride(input.truth.len())).map(|t| en(t.lat_deg, t.lon_deg)).collect();
        let nav: Vec<(f64, f64)> =
            sol[nav0..].iter().step_by(stride(sol.len())).map(|r| en(r.lat_deg, r.lon_deg)).collect();
        let gps: Vec<(f64, f64)> = input.gps.iter().filter_map(|g| g.fix).map(|f| en(f.lat_deg, f.lon_deg)).collect();
        let outage: Vec<(f64, f64)> = sol[nav0..]
            .iter()
            .filter(|r| series.outages.iter().any(|w| r.t > w.0 && r.t < w.1))
            .map(|r| en(r.lat_deg, r.lon_deg))
            .collect();
        // equal scales on both axes
        let xr = range(truth.iter().chain(&nav).chain(&gps).map(|p| p.0));
        let yr = range(truth.iter().chain(&nav).chain(&gps).map(|p| p.1));
        let half = ((xr.end - xr.start).max(yr.end - yr.start)) / 2.0;
        let (cx, cy) = ((xr.start + xr.end) / 2.0, (yr.start + yr.end) / 2.0);
        let mut chart = ChartBuilder::on(&root)
            .caption("Route: truth, solution, GPS fixes; outages (orange), check points (green)", ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(60)
            .build_cartesian_2d((cx - half)..(cx + half), (cy - half)..(cy + half))
            .map_err(err(&path))?;
        chart
            .configure_mesh()
            .x_desc("east (m)")
            .y_desc("north (m)")
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(err(&path))?;
        chart
            .draw_series(gps.iter().map(|&p| Circle::new(p, 2, GPS.filled())))
            .map_err(err(&path))?
            .label("GPS")
            .legend(|(x, y)| Circle::new((x + 9, y), 3, GPS.filled()));
        chart
            .draw_series(LineSeries::new(truth, TRUTH.stroke_width(2)))
            .map_err(err(&path))?
            .label("truth")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], TRUTH.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(nav, SOLUTION.stroke_width(1)))
            .map_err(err(&path))?
            .label("solution")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], SOLUTION.stroke_width(2)));
        let orange = RGBColor(255, 127, 14);
        chart
            .draw_series(outage.iter().step_by(5).map(|&p| Circle::new(p, 2, orange.filled())))
            .map_err(err(&path))?
            .label("solution in outage")
            .legend(move |(x, y)| Circle::new((x + 9, y), 3, orange.filled()));
        let green = RGBColor(44, 160, 44);
        for c in &input.checkpoints {
            let p = en(c.lat_deg, c.lon_deg);
            chart.draw_series(std::iter::once(TriangleMarker::new(p, 8, green.filled()))).map_err(err(&path))?;
            chart
                .draw_series(std::iter::once(Text::new(c.name.clone(), (p.0, p.1), ("sans-serif", 14))))
                .map_err(err(&path))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(err(&path))?;
        root.present().map_err(err(&path))?;
    }
    written.push(path);

    // attitude
    let path = dir.join("attitude.svg");
    {
        let root = SVGBackend::new(&path, (1200, 900)).into_drawing_area();
        root.fill(&WHITE).map_err(err(&path))?;
        let areas = root.split_evenly((3, 1));
        let ts = stride(input.truth.len());
        let ss = stride(sol.len());
        let truth_t: Vec<f64> = input.truth.iter().step_by(ts).map(|t| t.t).collect();
        let sol_t: Vec<f64> = sol.iter().step_by(ss).map(|r| r.t).collect();
        let names = ["roll (deg)", "pitch (deg)", "yaw (deg)"];
        for (k, area) in areas.iter().enumerate() {
            let pick_t = |t: &strapnav_io::TruthRow| [t.roll_deg, t.pitch_deg, t.yaw_deg][k];
            let pick_s = |r: &strapnav_io::SolutionRow| [r.roll_deg, r.pitch_deg, r.yaw_deg][k];
            let tv = unwrap_deg(input.truth.iter().step_by(ts).map(pick_t));
            let sv = unwrap_deg(sol.iter().step_by(ss).map(pick_s));
            let lines = [
                Line { label: "truth", color: TRUTH, points: truth_t.iter().copied().zip(tv).collect() },
                Line { label: "solution", color: SOLUTION, points: sol_t.iter().copied().zip(sv).collect() },
            ];
            panel(area, names[k], "t (s)", names[k], &lines, &series.outages, &path)?;
        }
        root.present().map_err(err(&path))?;
    }
    written.push(path);

    // height and vD (paper Fig. 3)
    let path = dir.join("height.svg");
    {
        let root = SVGBackend::new(&path, (1200, 700)).into_drawing_area();
        root.fill(&WHITE).map_err(err(&path))?;
        let areas = root.split_evenly((2, 1));
        let h0 = input.truth.first().map(|t| t.h_m).unwrap_or(sol[nav0].h_m);
        let ts = stride(input.truth.len());
        let ss = stride(sol.len());
        let h_lines = [
            Line {
                label: "truth",
                color: TRUTH,
                points: input.truth.iter().step_by(ts).map(|t| (t.t, t.h_m - h0)).collect(),
            },
            Line {
                label: "solution",
                color: SOLUTION,
                points: sol[nav0..].iter().step_by(ss).map(|r| (r.t, r.h_m - h0)).collect(),
            },
            Line {
                label: "GPS",
                color: GPS,
                points: input.gps.iter().filter_map(|g| g.fix.map(|f| (g.t, f.h_m - h0))).collect(),
            },
        ];
        panel(&areas[0], "Height relative to the start", "t (s)", "height (m)", &h_lines, &series.outages, &path)?;
        let v_lines = [
            Line {
                label: "truth",
                color: TRUTH,
                points: input.truth.iter().step_by(ts).map(|t| (t.t, t.vel_ned_m_s[2])).collect(),
            },
            Line {
                label: "solution",
                color: SOLUTION,
                points: sol[nav0..].iter().step_by(ss).map(|r| (r.t, r.vel_ned_m_s[2])).collect(),
            },
            Line {
                label: "GPS",
                color: GPS,
                points: input
                    .gps
                    .iter()
                    .filter_map(|g| g.fix.and_then(|f| f.vel_ned_m_s).map(|v| (g.t, v[2])))
                    .collect(),
            },
        ];
        panel(&areas[1], "Velocity down", "t (s)", "vD (m/s)", &v_lines, &series.outages, &path)?;
        root.present().map_err(err(&path))?;
    }
    written.push(path);

    // errors with ±2σ
    let path = dir.join("errors.svg");
    {
        let root = SVGBackend::new(&path, (1200, 900)).into_drawing_area();
        root.fill(&WHITE).map_err(err(&path))?;
        let areas = root.split_evenly((3, 1));
        let st = stride(series.t.len());
        let names = ["north error (m)", "east error (m)", "down error (m)"];
        for (k, area) in areas.iter().enumerate() {
            let idx = (0..series.t.len()).step_by(st);
            let e: Vec<(f64, f64)> = idx.clone().map(|i| (series.t[i], series.err_ned[i][k])).collect();
            let up: Vec<(f64, f64)> = idx
                .clone()
                .filter(|&i| series.std_ned[i][k].is_finite())
                .map(|i| (series.t[i], 2.0 * series.std_ned[i][k]))
                .collect();
            let down: Vec<(f64, f64)> = up.iter().map(|&(t, s)| (t, -s)).collect();
            let lines = [
                Line { label: "error", color: SOLUTION, points: e },
                Line { label: "+2σ", color: SIGMA, points: up },
                Line { label: "−2σ", color: SIGMA, points: down },
            ];
            panel(area, names[k], "t (s)", names[k], &lines, &series.outages, &path)?;
        }
        root.present().map_err(err(&path))?;
    }
    written.push(path);
    Ok(written)
}
