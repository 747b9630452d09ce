//! What every figure shares: colours, fonts, tick labels, and the frame (title, and the legend
//! above the panels, outside the data).

use super::map::colormap;
use crate::EvalError;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

pub type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

pub const TRUTH: RGBColor = RGBColor(0, 0, 0);
pub const SOLUTION: RGBColor = RGBColor(31, 119, 180);
pub const GPS: RGBColor = RGBColor(130, 130, 130);
pub const SIGMA: RGBColor = RGBColor(214, 39, 40);
pub const OUTAGE: RGBColor = RGBColor(255, 140, 0);
pub const CHECK: RGBColor = RGBColor(44, 160, 44);
pub const CLIP: RGBColor = RGBColor(200, 0, 160);
pub const GRID: RGBColor = RGBColor(225, 225, 225);
/// Opacity of the shaded outage bands and of the ±2σ envelope.
pub const OUTAGE_ALPHA: f64 = 0.18;
pub const SIGMA_ALPHA: f64 = 0.12;

/// A write error on `path`, from any plotters error.
pub fn err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> EvalError + '_ {
    move |e| EvalError::Write { path: path.to_path_buf(), message: e.to_string() }
}

/// How a legend entry is drawn.
#[derive(Debug, Clone, Copy)]
pub enum Swatch {
    Line(RGBColor),
    /// A filled band of this colour and opacity.
    Band(RGBColor, f64),
    Dot(RGBColor),
    /// An open circle.
    Ring(RGBColor),
    Cross(RGBColor),
    Triangle(RGBColor),
    /// The error colour scale.
    Gradient,
}

pub fn font(size: u32) -> TextStyle<'static> {
    TextStyle::from(("sans-serif", size).into_font()).color(&BLACK)
}

/// Draw one swatch with its left edge at `(x, y)` (the vertical middle), 24 px wide.
pub fn swatch(area: &Area<'_>, s: Swatch, x: i32, y: i32, path: &Path) -> Result<(), EvalError> {
    match s {
        Swatch::Line(c) => area.draw(&PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(2))),
        Swatch::Band(c, a) => area.draw(&Rectangle::new([(x, y - 6), (x + 24, y + 6)], c.mix(a.max(0.25)).filled())),
        Swatch::Dot(c) => area.draw(&Circle::new((x + 12, y), 3, c.filled())),
        Swatch::Ring(c) => area.draw(&Circle::new((x + 12, y), 4, c.stroke_width(2))),
        Swatch::Cross(c) => area.draw(&Cross::new((x + 12, y), 5, c.stroke_width(1))),
        Swatch::Triangle(c) => area.draw(&TriangleMarker::new((x + 12, y), 6, c.filled())),
        Swatch::Gradient => {
            for k in 0..24 {
                let c = colormap(k as f64 / 23.0);
                area.draw(&Rectangle::new([(x + k, y - 5), (x + k + 1, y + 5)], c.filled())).map_err(err(path))?;
            }
            Ok(())
        }
    }
    .map_err(err(path))
}

/// Fill the figure white, write its title and a legend across the top (outside every plot, so
/// it hides no data; wrapped onto more lines when long); returns the area below for the panels.
pub fn frame<'a>(
    root: &Area<'a>,
    title: &str,
    legend: &[(Swatch, String)],
    path: &Path,
) -> Result<Area<'a>, EvalError> {
    root.fill(&WHITE).map_err(err(path))?;
    let (w, _) = root.dim_in_pixel();
    let label = font(14).pos(Pos::new(HPos::Left, VPos::Center));
    let widths: Vec<i32> = legend
        .iter()
        .map(|(_, l)| root.estimate_text_size(l, &label).map(|(tw, _)| 24 + 6 + tw as i32 + 22).unwrap_or(160))
        .collect();
    let mut lines: Vec<Vec<usize>> = vec![Vec::new()];
    let mut used = 0;
    for (k, wd) in widths.iter().enumerate() {
        if used + wd > w as i32 - 40 && lines.last().is_some_and(|l| !l.is_empty()) {
            lines.push(Vec::new());
            used = 0;
        }
        used += wd;
        if let Some(l) = lines.last_mut() {
            l.push(k);
        }
    }
    let (top, body) = root.split_vertically(40 + 22 * lines.len() as u32);
    let centre = Pos::new(HPos::Center, VPos::Center);
    top.draw(&Text::new(title.to_string(), (w as i32 / 2, 16), font(20).pos(centre))).map_err(err(path))?;
    for (n, line) in lines.iter().enumerate() {
        let y = 45 + 22 * n as i32;
        let mut x = (w as i32 - line.iter().map(|&k| widths[k]).sum::<i32>()).max(0) / 2;
        for &k in line {
            let (s, l) = &legend[k];
            swatch(&top, *s, x, y, path)?;
            top.draw(&Text::new(l.clone(), (x + 30, y), label.clone())).map_err(err(path))?;
            x += widths[k];
        }
    }
    Ok(body)
}

/// The legend entries every time figure with outage bands carries.
pub fn outage_entry() -> (Swatch, String) {
    (Swatch::Band(OUTAGE, OUTAGE_ALPHA), "GPS outage (last fix to next fix)".into())
}

pub fn clip_entry() -> (Swatch, String) {
    (Swatch::Triangle(CLIP), "beyond the axis (drawn at its edge)".into())
}

pub fn sigma_entry() -> (Swatch, String) {
    (Swatch::Band(SIGMA, SIGMA_ALPHA), "solution's ±2σ".into())
}

/// Digits after the point for tick labels over a span: enough for a step of a twentieth of it.
pub fn digits(span: f64) -> usize {
    let step = span.abs() / 20.0;
    if !(step > 0.0 && step.is_finite()) {
        return 1;
    }
    (-step.log10()).ceil().clamp(0.0, 5.0) as usize
}

/// A tick label: `digits` decimals, and never "-0".
pub fn tick(v: f64, digits: usize) -> String {
    let s = format!("{v:.digits$}");
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') { s.trim_start_matches('-').into() } else { s }
}

/// Metres with a sign and a sensible number of digits for a caption.
pub fn fmt_m(v: f64) -> String {
    if v.abs() >= 100.0 {
        format!("{v:.0}")
    } else if v.abs() >= 1.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}
