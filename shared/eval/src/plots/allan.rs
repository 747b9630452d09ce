//! The Allan deviation figure: gyro and accelerometer side by side, log–log, one curve per
//! axis, with the white-noise (−½) line each fit found.

use super::draw::{Area, Swatch, err, font, frame};
use crate::EvalError;
use crate::allan::{AllanCurve, NoiseFit};
use plotters::prelude::*;
use std::path::Path;

const AXES: [RGBColor; 3] = [RGBColor(31, 119, 180), RGBColor(44, 160, 44), RGBColor(214, 39, 40)];

/// One panel's curves: (axis name, curve, fit), and its unit.
pub struct Panel<'a> {
    pub title: &'a str,
    pub unit: &'a str,
    pub curves: Vec<(&'a str, &'a AllanCurve, Option<NoiseFit>)>,
}

fn draw_panel(area: &Area<'_>, p: &Panel<'_>, path: &Path) -> Result<(), EvalError> {
    let pts = p.curves.iter().flat_map(|(_, c, _)| c.tau_s.iter().zip(&c.adev)).filter(|(_, a)| **a > 0.0);
    let (mut t0, mut t1, mut a0, mut a1) = (f64::INFINITY, 0.0f64, f64::INFINITY, 0.0f64);
    for (t, a) in pts {
        (t0, t1, a0, a1) = (t0.min(*t), t1.max(*t), a0.min(*a), a1.max(*a));
    }
    if !(t0.is_finite() && a0.is_finite() && t1 > t0 && a1 > a0) {
        return Ok(());
    }
    let mut chart = ChartBuilder::on(area)
        .caption(p.title, font(16))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d((t0 / 1.5..t1 * 1.5).log_scale(), (a0 / 2.0..a1 * 2.0).log_scale())
        .map_err(err(path))?;
    chart
        .configure_mesh()
        .x_desc("τ (s)")
        .y_desc(format!("Allan deviation ({})", p.unit))
        .label_style(font(12))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .draw()
        .map_err(err(path))?;
    for (k, (_, c, f)) in p.curves.iter().enumerate() {
        let colour = AXES[k % 3];
        let line: Vec<(f64, f64)> = c.tau_s.iter().copied().zip(c.adev.iter().copied()).filter(|p| p.1 > 0.0).collect();
        chart.draw_series(LineSeries::new(line, colour.stroke_width(2))).map_err(err(path))?;
        if let Some(f) = f {
            // the −½ line of the white noise found: σ = N / √τ
            let white = [t0, t1].map(|t| (t, f.white / t.sqrt()));
            chart.draw_series(LineSeries::new(white, colour.mix(0.5).stroke_width(1))).map_err(err(path))?;
        }
    }
    Ok(())
}

/// Write the figure to `path` (SVG).
pub fn draw(gyro: &Panel<'_>, accel: &Panel<'_>, path: &Path) -> Result<(), EvalError> {
    let root = SVGBackend::new(path, (1200, 560)).into_drawing_area();
    let legend: Vec<(Swatch, String)> = ["x", "y", "z"]
        .iter()
        .enumerate()
        .map(|(k, a)| (Swatch::Line(AXES[k]), format!("{a} axis")))
        .chain([(Swatch::Line(RGBColor(150, 150, 150)), "its white noise (−½ slope) as fitted".to_string())])
        .collect();
    let body = frame(&root, "Allan deviation of the IMU (stationary)", &legend, path)?;
    let (left, right) = body.split_horizontally(600);
    draw_panel(&left, gyro, path)?;
    draw_panel(&right, accel, path)?;
    root.present().map_err(err(path))?;
    Ok(())
}
