//! Maps: charts with equal metres per pixel on both axes, and the error colour scale.

use super::draw::{Area, GRID, digits, err, font, tick};
use crate::EvalError;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::path::Path;

/// The error colour scale for `u` in 0..1: blue (small) through green, gold, orange to red
/// (large), each readable on white and beside a black line.
pub fn colormap(u: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] =
        [(43.0, 131.0, 186.0), (0.0, 160.0, 130.0), (215.0, 175.0, 0.0), (240.0, 110.0, 30.0), (190.0, 0.0, 40.0)];
    let u = if u.is_finite() { u.clamp(0.0, 1.0) } else { 0.0 };
    let s = u * (STOPS.len() - 1) as f64;
    let k = (s.floor() as usize).min(STOPS.len() - 2);
    let w = s - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let l = |x: f64, y: f64| (x + (y - x) * w).round() as u8;
    RGBColor(l(a.0, b.0), l(a.1, b.1), l(a.2, b.2))
}

pub type Chart<'a> = ChartContext<'a, SVGBackend<'a>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A map chart on `area` with equal metres per pixel on both axes, holding `points` (east,
/// north m) and at least `min_half` m either side of their centre; mesh and labels drawn.
pub fn equal_chart<'a>(
    area: &Area<'a>,
    points: impl Iterator<Item = (f64, f64)>,
    min_half: f64,
    label_px: (u32, u32),
    path: &Path,
) -> Result<Chart<'a>, EvalError> {
    let pts: Vec<(f64, f64)> = points.filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in &pts {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 0.0, 0.0, 0.0);
    }
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let (margin, right) = (6, 16);
    let (w, h) = area.dim_in_pixel();
    let pw = (w.saturating_sub(label_px.1 + margin + right)).max(10) as f64;
    let ph = (h.saturating_sub(label_px.0 + 2 * margin)).max(10) as f64;
    // metres per pixel: the larger need of the two axes, with a margin
    let m_px = ((x1 - x0) / pw).max((y1 - y0) / ph).max(2.0 * min_half / pw.min(ph)) * 1.08;
    let (hx, hy) = (m_px * pw / 2.0, m_px * ph / 2.0);
    let mut chart = ChartBuilder::on(area)
        .margin(margin)
        .margin_right(right)
        .x_label_area_size(label_px.0)
        .y_label_area_size(label_px.1)
        .build_cartesian_2d((cx - hx)..(cx + hx), (cy - hy)..(cy + hy))
        .map_err(err(path))?;
    chart
        .configure_mesh()
        .x_desc("east (m)")
        .y_desc("north (m)")
        .x_labels(if pw < 400.0 { 5 } else { 10 })
        .y_labels(if ph < 400.0 { 6 } else { 10 })
        .x_label_formatter(&|v| tick(*v, digits(2.0 * hx)))
        .y_label_formatter(&|v| tick(*v, digits(2.0 * hy)))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(GRID)
        .label_style(font(11))
        .axis_desc_style(font(12))
        .draw()
        .map_err(err(path))?;
    Ok(chart)
}

/// The ellipse with semi-axes `a` (east) and `b` (north) about `(cx, cy)`, as a closed line.
pub fn ellipse(cx: f64, cy: f64, a: f64, b: f64) -> Vec<(f64, f64)> {
    (0..=72).map(|i| i as f64 * std::f64::consts::TAU / 72.0).map(|u| (cx + a * u.cos(), cy + b * u.sin())).collect()
}

/// Metres (data units) per pixel along x of a map chart.
pub fn metres_per_px(chart: &Chart<'_>) -> f64 {
    let (a, b) = (chart.backend_coord(&(0.0, 0.0)), chart.backend_coord(&(100.0, 0.0)));
    100.0 / f64::from((b.0 - a.0).max(1))
}
