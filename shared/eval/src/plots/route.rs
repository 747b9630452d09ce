//! `route.svg`: the drive on equal scales (m from the start), the solution coloured by its
//! horizontal error so that the error shows at the scale of the whole route; the outages
//! (numbered as in `outages.svg`) and the check points.

use super::Ctx;
use super::data::{percentile, thin_path};
use super::draw::{self, CHECK, GPS, Swatch, TRUTH, err, font};
use super::map::{colormap, equal_chart, metres_per_px};
use crate::EvalError;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// The outages' halo on the map: not a colour of the error scale.
const HALO: RGBColor = RGBColor(120, 60, 200);

/// A round number at or above `x` (1, 1.5, 2, 2.5, 3, 4, 5, 6 or 8 × 10ⁿ), for the colour scale's top.
fn nice_ceil(x: f64) -> f64 {
    if !(x > 0.0 && x.is_finite()) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    [1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|v| *v >= x * (1.0 - 1e-12))
        .unwrap_or(10.0 * p)
}

pub fn draw(ctx: &Ctx<'_>, path: &Path) -> Result<(), EvalError> {
    let (input, s) = (ctx.input, ctx.series);
    let sol = &input.solution;
    let root = super::svg(path, (1400, 1200));
    let against = ctx.against();
    let legend = [
        (Swatch::Line(TRUTH), "truth".to_string()),
        (Swatch::Gradient, format!("solution, coloured by horizontal error against {against}")),
        (Swatch::Dot(GPS), "GPS fixes".into()),
        (Swatch::Band(HALO, 0.35), "GPS outage O1, O2… (track while GPS is away; see outages.svg)".into()),
        (Swatch::Triangle(CHECK), "check point".into()),
    ];
    let body = draw::frame(&root, "Route (equal scales, m from the start)", &legend, path)?;
    let (map, bar) = body.split_horizontally(body.dim_in_pixel().0 - 130);

    // every point of the drive, east/north (m)
    let truth: Vec<(f64, (f64, f64))> = input.truth.iter().map(|r| (r.t, ctx.en(r.lat_deg, r.lon_deg))).collect();
    let gps: Vec<(f64, (f64, f64))> =
        input.gps.iter().filter_map(|g| g.fix.map(|f| (g.t, ctx.en(f.lat_deg, f.lon_deg)))).collect();
    let track: Vec<((f64, f64), f64)> = s
        .row
        .iter()
        .zip(&s.err_ned)
        .map(|(&i, e)| (ctx.en(sol[i].lat_deg, sol[i].lon_deg), e[0].hypot(e[1])))
        .collect();
    let top = nice_ceil(percentile(track.iter().map(|p| p.1), 0.99).unwrap_or(1.0));
    let all = truth.iter().map(|p| p.1).chain(gps.iter().map(|p| p.1)).chain(track.iter().map(|p| p.0));
    let mut chart = equal_chart(&map, all, 50.0, (40, 70), path)?;
    let m_px = metres_per_px(&chart);

    chart.draw_series(gps.iter().map(|&(_, p)| Circle::new(p, 2, GPS.mix(0.8).filled()))).map_err(err(path))?;
    let in_window = |t: f64, w: &(f64, f64)| t >= w.0 && t <= w.1;
    for w in &s.outages {
        let under: Vec<(f64, f64)> = truth.iter().filter(|p| in_window(p.0, w)).map(|p| p.1).collect();
        chart
            .draw_series(std::iter::once(PathElement::new(under, HALO.mix(0.35).stroke_width(16))))
            .map_err(err(path))?;
    }
    // the solution in pieces of about 2 px, each coloured by its largest error
    let mut i = 0;
    while i + 1 < track.len() {
        let mut j = i + 1;
        let mut worst = track[i].1.max(track[j].1);
        while j + 1 < track.len() && (track[j].0.0 - track[i].0.0).hypot(track[j].0.1 - track[i].0.1) < 2.0 * m_px {
            j += 1;
            worst = worst.max(track[j].1);
        }
        let piece = vec![track[i].0, track[j].0];
        chart
            .draw_series(std::iter::once(PathElement::new(piece, colormap(worst / top).stroke_width(6))))
            .map_err(err(path))?;
        i = j;
    }
    let thin = thin_path(&truth.iter().map(|p| p.1).collect::<Vec<_>>(), 0.5 * m_px);
    chart.draw_series(std::iter::once(PathElement::new(thin, TRUTH.stroke_width(1)))).map_err(err(path))?;
    let label = font(15).pos(Pos::new(HPos::Left, VPos::Bottom));
    for c in &input.checkpoints {
        let p = ctx.en(c.lat_deg, c.lon_deg);
        chart
            .plotting_area()
            .draw(
                &(EmptyElement::at(p)
                    + TriangleMarker::new((0, 0), 8, CHECK.filled())
                    + Text::new(c.name.clone(), (8, -6), label.clone())),
            )
            .map_err(err(path))?;
    }
    let tag = font(15).color(&HALO).pos(Pos::new(HPos::Right, VPos::Top));
    for (n, w) in s.outages.iter().enumerate() {
        // at the window's middle: its start is often where a check point or another label is
        if let Some(&(_, p)) = truth.iter().find(|p| p.0 >= 0.5 * (w.0 + w.1)) {
            chart
                .plotting_area()
                .draw(&(EmptyElement::at(p) + Text::new(format!("O{}", n + 1), (-8, 6), tag.clone())))
                .map_err(err(path))?;
        }
    }

    // the colour scale
    let (_, bh) = bar.dim_in_pixel();
    let (y0, y1) = (60, bh as i32 - 120);
    let x0 = 30;
    bar.draw(&Text::new("horizontal", (x0 - 8, y0 - 38), font(13))).map_err(err(path))?;
    bar.draw(&Text::new("error (m)", (x0 - 8, y0 - 22), font(13))).map_err(err(path))?;
    for y in y0..y1 {
        let u = f64::from(y1 - y) / f64::from(y1 - y0);
        bar.draw(&Rectangle::new([(x0, y), (x0 + 22, y + 1)], colormap(u).filled())).map_err(err(path))?;
    }
    let tick = font(12).pos(Pos::new(HPos::Left, VPos::Center));
    for k in 0..=4 {
        let u = f64::from(k) / 4.0;
        let y = y1 - (u * f64::from(y1 - y0)).round() as i32;
        let text = if k == 4 { format!("≥ {}", top) } else { format!("{}", (u * top * 1000.0).round() / 1000.0) };
        bar.draw(&PathElement::new(vec![(x0 + 22, y), (x0 + 27, y)], BLACK)).map_err(err(path))?;
        bar.draw(&Text::new(text, (x0 + 30, y), tick.clone())).map_err(err(path))?;
    }
    root.present().map_err(err(path))
}
