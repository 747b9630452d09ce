//! `errors.svg` and `velocity_errors.svg`: the errors on each NED axis inside the solution's
//! own ±2σ, over the navigation period.

use super::Ctx;
use super::draw::{self, SOLUTION, Swatch, err};
use super::panel::{self, Envelope, TimePanel, Trace, YAxis, time_panel};
use crate::EvalError;
use std::path::Path;

/// RMS of the finite errors, and the share (%) of those with a σ that lie inside ±2σ.
pub fn stats(e: &[f64], s: &[f64]) -> (Option<f64>, Option<f64>) {
    let fin: Vec<f64> = e.iter().copied().filter(|v| v.is_finite()).collect();
    let rms = (!fin.is_empty()).then(|| (fin.iter().map(|v| v * v).sum::<f64>() / fin.len() as f64).sqrt());
    let judged: Vec<bool> =
        e.iter().zip(s).filter(|(e, s)| e.is_finite() && s.is_finite()).map(|(e, s)| e.abs() <= 2.0 * s).collect();
    let inside =
        (!judged.is_empty()).then(|| 100.0 * judged.iter().filter(|b| **b).count() as f64 / judged.len() as f64);
    (rms, inside)
}

/// A panel's title: the name, the RMS and the share inside ±2σ.
pub fn titled(name: &str, unit: &str, digits: usize, e: &[f64], s: &[f64]) -> String {
    let (rms, inside) = stats(e, s);
    let mut t = format!("{name} ({unit})");
    if let Some(r) = rms {
        t.push_str(&format!(": RMS {r:.digits$} {unit}"));
    }
    if let Some(i) = inside {
        t.push_str(&format!(", {i:.1} % inside ±2σ"));
    }
    t
}

/// One error figure: three axes of one quantity.
struct Quantity<'a> {
    title: String,
    names: [&'static str; 3],
    unit: &'static str,
    /// decimals of the RMS in the titles
    digits: usize,
    err: &'a [[f64; 3]],
    std: &'a [[f64; 3]],
}

/// Three stacked error panels with their ±2σ.
fn axes_figure(ctx: &Ctx<'_>, path: &Path, q: &Quantity<'_>) -> Result<(), EvalError> {
    let t = &ctx.series.t;
    let panels: Vec<TimePanel> = (0..3)
        .map(|k| {
            let ek: Vec<f64> = q.err.iter().map(|v| v[k]).collect();
            let sk: Vec<f64> = q.std.iter().map(|v| v[k]).collect();
            TimePanel {
                title: titled(q.names[k], q.unit, q.digits, &ek, &sk),
                x_desc: "t (s)".into(),
                y_desc: format!("{} ({})", q.names[k], q.unit),
                traces: vec![Trace { color: SOLUTION, width: 1, points: t.iter().copied().zip(ek).collect() }],
                envelope: Some(Envelope { t: t.clone(), half: sk.iter().map(|s| 2.0 * s).collect() }),
                y: YAxis::Errors,
                zero: true,
            }
        })
        .collect();
    let mut legend = vec![
        (Swatch::Line(SOLUTION), format!("error (solution − {})", ctx.against())),
        draw::sigma_entry(),
        draw::outage_entry(),
    ];
    if panel::clips(&panels) {
        legend.push(draw::clip_entry());
    }
    let root = super::svg(path, (1400, 1050));
    let body = draw::frame(&root, &q.title, &legend, path)?;
    for (panel, area) in panels.iter().zip(body.split_evenly((3, 1)).iter()) {
        time_panel(area, panel, ctx.x.clone(), &ctx.series.outages, path)?;
    }
    root.present().map_err(err(path))
}

/// `errors.svg`: position errors N, E, D.
pub fn position(ctx: &Ctx<'_>, path: &Path) -> Result<(), EvalError> {
    let q = Quantity {
        title: format!("Position error against {}, NED, with the solution's ±2σ (std_n/e/d)", ctx.against()),
        names: ["north error", "east error", "down error"],
        unit: "m",
        digits: 3,
        err: &ctx.series.err_ned,
        std: &ctx.series.std_ned,
    };
    axes_figure(ctx, path, &q)
}

/// `velocity_errors.svg`: velocity errors vN, vE, vD.
pub fn velocity(ctx: &Ctx<'_>, path: &Path) -> Result<(), EvalError> {
    let q = Quantity {
        title: format!("Velocity error against {}, NED, with the solution's ±2σ (std_vn/ve/vd)", ctx.against()),
        names: ["vN error", "vE error", "vD error"],
        unit: "m/s",
        digits: 4,
        err: &ctx.series.err_vel_ned,
        std: &ctx.series.std_vel_ned,
    };
    axes_figure(ctx, path, &q)
}
