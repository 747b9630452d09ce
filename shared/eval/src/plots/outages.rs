//! `outages.svg`: each GPS outage up close. Above, the track around the window (equal scales,
//! m from the truth at the last fix); below, the horizontal error (solution − truth, equal
//! scales) drifting away from its value at the last fix, beside the GPS fixes' own errors and
//! the solution's ±2σ at the window's end: where the drift is visible at all.

use super::Ctx;
use super::data::thin_path;
use super::draw::{self, Area, GPS, OUTAGE, SIGMA, SOLUTION, Swatch, TRUTH, err, fmt_m, font};
use super::map::{ellipse, equal_chart, metres_per_px};
use super::panel::{TimePanel, Trace, YAxis, time_panel};
use crate::EvalError;
use crate::reference::Reference;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// At most this many outages (the longest) are drawn.
const MAX_CELLS: usize = 10;
/// Seconds of context drawn before and after each window.
const CONTEXT_S: f64 = 8.0;

const CONTEXT: RGBColor = RGBColor(150, 190, 225);
const DRIFT_N: RGBColor = RGBColor(31, 119, 180);
const DRIFT_E: RGBColor = RGBColor(148, 103, 189);

pub fn draw(ctx: &Ctx<'_>, path: &Path) -> Result<(), EvalError> {
    let mut chosen: Vec<(usize, (f64, f64))> = ctx.series.outages.iter().copied().enumerate().collect();
    chosen.sort_by(|a, b| (b.1.1 - b.1.0).total_cmp(&(a.1.1 - a.1.0)));
    chosen.truncate(MAX_CELLS);
    chosen.sort_by_key(|c| c.0);
    let n = chosen.len().max(1);
    let cols = n.min(5);
    let rows = n.div_ceil(cols);
    let cell = (1400 / cols as u32).min(460);
    // with truth: the map, the error plane and the drift; without: the map alone
    let column_h = if ctx.truth { 2 * cell + 3 * cell / 4 } else { cell };
    let root = super::svg(path, (cell * cols as u32, 106 + rows as u32 * column_h));
    let mut legend = vec![
        (Swatch::Line(SOLUTION), "solution".to_string()),
        (Swatch::Dot(GPS), "GPS fixes".into()),
        (Swatch::Band(OUTAGE, 0.6), "track while GPS is away".into()),
    ];
    let mut title = "GPS outages up close".to_string();
    if ctx.truth {
        legend = vec![
            (Swatch::Line(TRUTH), "truth".to_string()),
            (Swatch::Line(SOLUTION), "solution; below: its horizontal error in the window".into()),
            (Swatch::Line(CONTEXT), "… before and after".into()),
            (Swatch::Dot(GPS), "GPS fixes; below: their error".into()),
            (Swatch::Band(OUTAGE, 0.6), "track while GPS is away".into()),
            (Swatch::Ring(SOLUTION), "error at the last fix".into()),
            (Swatch::Dot(SOLUTION), "… at the window's end".into()),
            (Swatch::Cross(TRUTH), "zero error".into()),
            (Swatch::Line(SIGMA), "solution's 2σ at the window's end".into()),
            (Swatch::Line(DRIFT_N), "drift N".into()),
            (Swatch::Line(DRIFT_E), "drift E".into()),
            (Swatch::Line(TRUTH), "horizontal drift (the table's)".into()),
        ];
        title.push_str(": the track; the horizontal error leaving its value at the last fix; the drift");
    } else {
        title.push_str(": the track (no truth.csv: no error, no drift)");
    }
    if ctx.series.outages.len() > chosen.len() {
        title.push_str(&format!(", the {} longest of {}", chosen.len(), ctx.series.outages.len()));
    }
    let body = draw::frame(&root, &title, &legend, path)?;
    if chosen.is_empty() {
        let (w, h) = body.dim_in_pixel();
        let centre = font(18).pos(Pos::new(HPos::Center, VPos::Center));
        body.draw(&Text::new("no GPS outage in the navigation period", (w as i32 / 2, h as i32 / 2), centre))
            .map_err(err(path))?;
        return root.present().map_err(err(path));
    }
    let cells = body.split_evenly((rows, cols));
    for (&(number, window), cell_area) in chosen.iter().zip(cells.iter()) {
        let (map, rest) = cell_area.split_vertically(cell);
        cell_map(ctx, &map, number, window, path)?;
        if ctx.truth {
            let (error, drift) = rest.split_vertically(cell);
            cell_error(ctx, &error, window, path)?;
            cell_drift(ctx, &drift, window, path)?;
        }
    }
    root.present().map_err(err(path))
}

/// The track around one window, m from the truth (else the solution) at its last fix.
fn cell_map(ctx: &Ctx<'_>, area: &Area<'_>, number: usize, (a, b): (f64, f64), path: &Path) -> Result<(), EvalError> {
    let input = ctx.input;
    let near = |t: f64| t >= a - CONTEXT_S && t <= b + CONTEXT_S;
    let inside = |t: f64| t >= a && t <= b;
    let truth: Vec<(f64, (f64, f64))> =
        input.truth.iter().filter(|r| near(r.t)).map(|r| (r.t, ctx.en(r.lat_deg, r.lon_deg))).collect();
    let sol: Vec<(f64, (f64, f64))> =
        input.solution[ctx.nav0..].iter().filter(|r| near(r.t)).map(|r| (r.t, ctx.en(r.lat_deg, r.lon_deg))).collect();
    let gps: Vec<(f64, f64)> =
        input.gps.iter().filter(|g| near(g.t)).filter_map(|g| g.fix.map(|f| ctx.en(f.lat_deg, f.lon_deg))).collect();
    let o = truth.iter().chain(&sol).find(|p| p.0 >= a).map_or((0.0, 0.0), |p| p.1);
    let rel = |p: (f64, f64)| (p.0 - o.0, p.1 - o.1);
    let area =
        area.titled(&format!("O{}: {a:.1}–{b:.1} s ({:.1} s)", number + 1, b - a), font(14)).map_err(err(path))?;
    let pts = truth.iter().map(|p| rel(p.1)).chain(sol.iter().map(|p| rel(p.1))).chain(gps.iter().map(|&p| rel(p)));
    let mut chart = equal_chart(&area, pts, 10.0, (30, 52), path)?;
    let step = 0.5 * metres_per_px(&chart);
    let line = |pts: &[(f64, (f64, f64))], keep: &dyn Fn(f64) -> bool| {
        thin_path(&pts.iter().filter(|p| keep(p.0)).map(|p| rel(p.1)).collect::<Vec<_>>(), step)
    };
    let under = line(&truth, &inside);
    chart.draw_series(std::iter::once(PathElement::new(under, OUTAGE.mix(0.6).stroke_width(8)))).map_err(err(path))?;
    chart.draw_series(gps.iter().map(|&p| Circle::new(rel(p), 3, GPS.filled()))).map_err(err(path))?;
    chart.draw_series(std::iter::once(PathElement::new(line(&truth, &|_| true), TRUTH))).map_err(err(path))?;
    chart
        .draw_series(std::iter::once(PathElement::new(line(&sol, &|_| true), SOLUTION.stroke_width(1))))
        .map_err(err(path))?;
    Ok(())
}

/// The horizontal error (east, north m) through one window, with the GPS fixes' errors.
fn cell_error(ctx: &Ctx<'_>, area: &Area<'_>, (a, b): (f64, f64), path: &Path) -> Result<(), EvalError> {
    let s = ctx.series;
    let at = |t: f64| s.t.partition_point(|x| *x < t);
    let (i0, ia, ib, i1) = (at(a - CONTEXT_S), at(a), at(b), at(b + CONTEXT_S).min(s.t.len()));
    let en = |i: usize| (s.err_ned[i][1], s.err_ned[i][0]);
    let before: Vec<(f64, f64)> = (i0..(ia + 1).min(i1)).map(en).collect();
    let during: Vec<(f64, f64)> = (ia.saturating_sub(1).max(i0)..ib.min(i1)).map(en).collect();
    let after: Vec<(f64, f64)> = (ib.saturating_sub(1).max(i0)..i1).map(en).collect();
    let reference = Reference::new(&ctx.input.truth);
    let gps: Vec<(f64, f64)> = ctx
        .input
        .gps
        .iter()
        .filter(|g| g.t >= a - CONTEXT_S && g.t <= b + CONTEXT_S)
        .filter_map(|g| {
            let f = g.fix?;
            let tr = reference.at(g.t)?;
            let (fe, fn_) = ctx.en(f.lat_deg, f.lon_deg);
            let (te, tn) = ctx.en(tr.lat_deg, tr.lon_deg);
            Some((fe - te, fn_ - tn))
        })
        .collect();
    let sigma = ib.checked_sub(1).filter(|&i| i >= ia).map(|i| (2.0 * s.std_ned[i][1], 2.0 * s.std_ned[i][0]));
    let ring = sigma.filter(|q| q.0.is_finite() && q.1.is_finite()).map(|(se, sn)| ellipse(0.0, 0.0, se, sn));
    let drift = during.first().zip(during.last()).map(|(p, q)| (q.0 - p.0, q.1 - p.1));
    let max_drift = during
        .first()
        .map(|p| during.iter().map(|q| (q.0 - p.0).hypot(q.1 - p.1)).fold(0.0, f64::max))
        .unwrap_or(f64::NAN);
    let title = match drift {
        Some((de, dn)) => format!("drift: max {} m, end N {} E {} m", fmt_m(max_drift), fmt_m(dn), fmt_m(de)),
        None => "no evaluated rows in the window".into(),
    };
    let area = area.titled(&title, font(13)).map_err(err(path))?;
    let pts = before
        .iter()
        .chain(&during)
        .chain(&after)
        .chain(&gps)
        .copied()
        .chain(ring.iter().flatten().copied())
        .chain(std::iter::once((0.0, 0.0)));
    let mut chart = equal_chart(&area, pts, 0.5, (30, 52), path)?;
    let step = 0.5 * metres_per_px(&chart);
    let (before, during, after) = (thin_path(&before, step), thin_path(&during, step), thin_path(&after, step));
    let cross = RGBColor(60, 60, 60);
    chart
        .plotting_area()
        .draw(&(EmptyElement::at((0.0, 0.0)) + Cross::new((0, 0), 6, cross.stroke_width(1))))
        .map_err(err(path))?;
    if let Some(r) = ring {
        chart.draw_series(std::iter::once(PathElement::new(r, SIGMA.stroke_width(1)))).map_err(err(path))?;
    }
    chart.draw_series(gps.iter().map(|&p| Circle::new(p, 3, GPS.filled()))).map_err(err(path))?;
    for part in [before, after] {
        chart.draw_series(std::iter::once(PathElement::new(part, CONTEXT.stroke_width(1)))).map_err(err(path))?;
    }
    if let (Some(&p), Some(&q)) = (during.first(), during.last()) {
        chart.draw_series(std::iter::once(PathElement::new(during, SOLUTION.stroke_width(2)))).map_err(err(path))?;
        chart
            .draw_series([Circle::new(p, 4, SOLUTION.stroke_width(2)), Circle::new(q, 4, SOLUTION.filled())])
            .map_err(err(path))?;
    }
    Ok(())
}

/// The drift through one window (the table's): the error minus the error at the last
/// evaluated row at or before the last fix, N, E and horizontal, against time since that fix.
fn cell_drift(ctx: &Ctx<'_>, area: &Area<'_>, (a, b): (f64, f64), path: &Path) -> Result<(), EvalError> {
    let s = ctx.series;
    let k = s.t.partition_point(|t| *t <= a + 1e-9);
    let Some(e0) = k.checked_sub(1).map(|i| s.err_ned[i]) else { return Ok(()) };
    let rows: Vec<usize> = (k..s.t.len()).take_while(|&i| s.t[i] < b).collect();
    let trace = |color: RGBColor, f: &dyn Fn([f64; 3]) -> f64| Trace {
        color,
        width: if color == TRUTH { 2 } else { 1 },
        points: rows
            .iter()
            .map(|&i| (s.t[i] - a, f([s.err_ned[i][0] - e0[0], s.err_ned[i][1] - e0[1], 0.0])))
            .collect(),
    };
    let panel = TimePanel {
        title: "drift from the last fix (m)".into(),
        x_desc: "s since the last fix".into(),
        y_desc: "drift (m)".into(),
        traces: vec![trace(DRIFT_N, &|d| d[0]), trace(DRIFT_E, &|d| d[1]), trace(TRUTH, &|d| d[0].hypot(d[1]))],
        envelope: None,
        y: YAxis::Span,
        zero: true,
    };
    time_panel(area, &panel, 0.0..(b - a), &[], path)
}
