//! A time panel: lines over the navigation period broken at their gaps and thinned to the
//! pixels, the ±2σ envelope, the outage bands, and a y axis that keeps outliers on the canvas.

use super::data::{YRange, clamp, decimate, outer_edge, robust_range, span, split_at_gaps};
use super::draw::{Area, CLIP, GRID, OUTAGE, OUTAGE_ALPHA, SIGMA, SIGMA_ALPHA, digits, err, font, tick};
use crate::EvalError;
use plotters::prelude::*;
use std::ops::Range;
use std::path::Path;

/// One line of a time panel, broken where its samples have gaps.
pub struct Trace {
    pub color: RGBColor,
    pub width: u32,
    /// (t s, value), in time order; NaN values are not drawn.
    pub points: Vec<(f64, f64)>,
}

/// ±half about zero (the solution's ±2σ), broken where it is absent.
pub struct Envelope {
    pub t: Vec<f64>,
    pub half: Vec<f64>,
}

/// How a time panel's y axis is chosen.
pub enum YAxis {
    /// Robust to outliers ([`robust_range`]): for errors.
    Errors,
    /// The span of all values.
    Span,
    Fixed(Range<f64>),
}

pub struct TimePanel {
    pub title: String,
    pub x_desc: String,
    pub y_desc: String,
    pub traces: Vec<Trace>,
    pub envelope: Option<Envelope>,
    pub y: YAxis,
    /// A thin line at y = 0 (errors).
    pub zero: bool,
}

/// The panel's y axis, and what falls outside it.
pub fn y_range(p: &TimePanel) -> YRange {
    let all: Vec<(f64, f64)> = p.traces.iter().flat_map(|t| t.points.iter().copied()).collect();
    let half: Vec<f64> = p.envelope.as_ref().map(|e| e.half.clone()).unwrap_or_default();
    match &p.y {
        YAxis::Errors => robust_range(&all, &half),
        YAxis::Span => YRange { range: span(all.iter().map(|q| q.1)), clipped: 0, extreme: None },
        YAxis::Fixed(r) => {
            let clipped = all.iter().filter(|q| q.1.is_finite() && !r.contains(&q.1)).count();
            YRange { range: r.clone(), clipped, extreme: None }
        }
    }
}

/// Whether any of the panels has values beyond its axis (then the legend explains the marks).
pub fn clips(panels: &[TimePanel]) -> bool {
    panels.iter().any(|p| y_range(p).clipped > 0)
}

/// Draw a panel over `x` (s) with the outage windows shaded; values outside the y axis are
/// drawn at its edge, marked, and counted in the title.
pub fn time_panel(
    area: &Area<'_>,
    p: &TimePanel,
    x: Range<f64>,
    outages: &[(f64, f64)],
    path: &Path,
) -> Result<(), EvalError> {
    let yr = y_range(p);
    let y = yr.range.clone();
    let mut title = p.title.clone();
    if yr.clipped > 0 {
        let n = yr.clipped;
        title.push_str(&format!("  [{n} sample{} beyond the axis", if n == 1 { "" } else { "s" }));
        if let Some((t, v)) = yr.extreme {
            title.push_str(&format!(", furthest {v:.3} at {t:.1} s"));
        }
        title.push(']');
    }
    let mut chart = ChartBuilder::on(area)
        .caption(title, font(15))
        .margin_left(8)
        .margin_right(16)
        .margin_top(4)
        .margin_bottom(4)
        .x_label_area_size(34)
        .y_label_area_size(70)
        .build_cartesian_2d(x.clone(), y.clone())
        .map_err(err(path))?;
    chart
        .configure_mesh()
        .x_desc(p.x_desc.as_str())
        .y_desc(p.y_desc.as_str())
        .x_label_formatter(&|v| tick(*v, digits(x.end - x.start)))
        .y_label_formatter(&|v| tick(*v, digits(y.end - y.start)))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(GRID)
        .label_style(font(12))
        .axis_desc_style(font(13))
        .draw()
        .map_err(err(path))?;
    let columns = chart.plotting_area().dim_in_pixel().0.max(1) as usize;
    chart
        .draw_series(outages.iter().filter(|w| w.1 > x.start && w.0 < x.end).map(|&(a, b)| {
            Rectangle::new([(a.max(x.start), y.start), (b.min(x.end), y.end)], OUTAGE.mix(OUTAGE_ALPHA).filled())
        }))
        .map_err(err(path))?;
    if let Some(e) = &p.envelope {
        for run in split_at_gaps(&e.t, &e.half) {
            let up: Vec<(f64, f64)> =
                outer_edge(&run.clone().map(|i| (e.t[i], e.half[i].abs())).collect::<Vec<_>>(), &x, columns)
                    .into_iter()
                    .map(|(t, h)| (t, clamp(h, &y)))
                    .collect();
            let down: Vec<(f64, f64)> = up.iter().rev().map(|&(t, h)| (t, clamp(-h, &y))).collect();
            let ring: Vec<(f64, f64)> = up.iter().copied().chain(down.iter().copied()).collect();
            chart
                .draw_series(std::iter::once(Polygon::new(ring, SIGMA.mix(SIGMA_ALPHA).filled())))
                .map_err(err(path))?;
            let edge = SIGMA.mix(0.45).stroke_width(1);
            chart.draw_series(std::iter::once(PathElement::new(up.clone(), edge))).map_err(err(path))?;
            chart.draw_series(std::iter::once(PathElement::new(down, edge))).map_err(err(path))?;
        }
    }
    if p.zero && y.contains(&0.0) {
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(x.start, 0.0), (x.end, 0.0)], RGBColor(90, 90, 90))))
            .map_err(err(path))?;
    }
    let mut marks: Vec<(i32, bool)> = Vec::new();
    for tr in &p.traces {
        let (t, v): (Vec<f64>, Vec<f64>) = tr.points.iter().copied().unzip();
        for run in split_at_gaps(&t, &v) {
            let pts = decimate(&tr.points[run], &x, columns);
            for &(pt, pv) in &pts {
                if !y.contains(&pv) {
                    let (px, _) = chart.backend_coord(&(pt, clamp(pv, &y)));
                    if marks.last().is_none_or(|m| (m.0 - px).abs() > 4 || m.1 != (pv > y.end)) {
                        marks.push((px, pv > y.end));
                        let at = (pt, if pv > y.end { y.end } else { y.start });
                        let tip = if pv > y.end { -7 } else { 7 };
                        chart
                            .plotting_area()
                            .draw(
                                &(EmptyElement::at(at) + Polygon::new(vec![(-4, 0), (4, 0), (0, tip)], CLIP.filled())),
                            )
                            .map_err(err(path))?;
                    }
                }
            }
            let line: Vec<(f64, f64)> = pts.into_iter().map(|(a, b)| (a, clamp(b, &y))).collect();
            if line.len() == 1 {
                chart.draw_series(std::iter::once(Circle::new(line[0], 1, tr.color.filled()))).map_err(err(path))?;
            } else {
                chart
                    .draw_series(std::iter::once(PathElement::new(line, tr.color.stroke_width(tr.width))))
                    .map_err(err(path))?;
            }
        }
    }
    Ok(())
}
