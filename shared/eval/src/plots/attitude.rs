//! `attitude.svg`: roll, pitch and yaw beside their errors inside the solution's ±2σ, over the
//! navigation period (the alignment's placeholder zeros are not drawn).

use super::Ctx;
use super::draw::{self, SOLUTION, Swatch, TRUTH, err};
use super::errors::titled;
use super::panel::{self, Envelope, TimePanel, Trace, YAxis, time_panel};
use crate::EvalError;
use std::path::Path;

/// The points of an angle (deg) in 0..360 for yaw, with a break (NaN) where it wraps, so no
/// line is drawn across the whole axis.
fn wrapped(points: impl Iterator<Item = (f64, f64)>, yaw: bool) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    for (t, a) in points {
        let a = if yaw { a.rem_euclid(360.0) } else { a };
        if let Some(&(pt, pa)) = out.last()
            && (a - pa).abs() > 180.0
        {
            out.push(((pt + t) / 2.0, f64::NAN));
        }
        out.push((t, a));
    }
    out
}

pub fn draw(ctx: &Ctx<'_>, path: &Path) -> Result<(), EvalError> {
    let (sol, truth, s) = (&ctx.input.solution[ctx.nav0..], &ctx.input.truth, ctx.series);
    let in_nav = |t: f64| t >= ctx.x.start && t <= ctx.x.end;
    // row by row: the angle, then (with truth) its error
    let mut panels: Vec<TimePanel> = Vec::new();
    for (k, name) in ["roll", "pitch", "yaw"].iter().enumerate() {
        let yaw = k == 2;
        let tv =
            wrapped(truth.iter().filter(|r| in_nav(r.t)).map(|r| (r.t, [r.roll_deg, r.pitch_deg, r.yaw_deg][k])), yaw);
        let sv = wrapped(sol.iter().map(|r| (r.t, [r.roll_deg, r.pitch_deg, r.yaw_deg][k])), yaw);
        panels.push(TimePanel {
            title: format!("{name} (deg){}", if yaw { ", 0–360" } else { "" }),
            x_desc: "t (s)".into(),
            y_desc: format!("{name} (deg)"),
            traces: vec![Trace { color: TRUTH, width: 1, points: tv }, Trace { color: SOLUTION, width: 1, points: sv }],
            envelope: None,
            y: if yaw { YAxis::Fixed(0.0..360.0) } else { YAxis::Span },
            zero: false,
        });
        if ctx.truth {
            let e: Vec<f64> = s.err_att_deg.iter().map(|v| v[k]).collect();
            let sd: Vec<f64> = s.std_att_deg.iter().map(|v| v[k]).collect();
            panels.push(TimePanel {
                title: titled(&format!("{name} error"), "deg", 3, &e, &sd),
                x_desc: "t (s)".into(),
                y_desc: format!("{name} error (deg)"),
                traces: vec![Trace { color: SOLUTION, width: 1, points: s.t.iter().copied().zip(e).collect() }],
                envelope: Some(Envelope { t: s.t.clone(), half: sd.iter().map(|v| 2.0 * v).collect() }),
                y: YAxis::Errors,
                zero: true,
            });
        }
    }
    let mut legend = vec![(Swatch::Line(SOLUTION), "solution".to_string())];
    if ctx.truth {
        legend = vec![
            (Swatch::Line(TRUTH), "truth".to_string()),
            (Swatch::Line(SOLUTION), "solution (left), its error (right)".into()),
            draw::sigma_entry(),
        ];
    }
    legend.push(draw::outage_entry());
    if panel::clips(&panels) {
        legend.push(draw::clip_entry());
    }
    let title = if ctx.truth {
        "Attitude (left) and its error against truth with the solution's ±2σ (right), navigation period"
    } else {
        "Attitude, navigation period (no truth.csv: no attitude error)"
    };
    let root = super::svg(path, (1400, 1050));
    let body = draw::frame(&root, title, &legend, path)?;
    let cols = if ctx.truth { 2 } else { 1 };
    for (panel, area) in panels.iter().zip(body.split_evenly((3, cols)).iter()) {
        time_panel(area, panel, ctx.x.clone(), &s.outages, path)?;
    }
    root.present().map_err(err(path))
}
