//! `height.svg`: what the table measures, the height error relative to its value at the start
//! of navigation; the absolute height error inside the solution's ±2σ; and the heights
//! themselves, GPS broken at its gaps (the paper's Fig. 3).

use super::Ctx;
use super::draw::{self, GPS, SOLUTION, Swatch, TRUTH, err};
use super::errors::titled;
use super::panel::{self, Envelope, TimePanel, Trace, YAxis, time_panel};
use crate::EvalError;
use std::path::Path;

pub fn draw(ctx: &Ctx<'_>, path: &Path) -> Result<(), EvalError> {
    let against = ctx.against();
    let s = ctx.series;
    let rel = s.height_rel_err_m();
    let rms = (rel.iter().map(|v| v * v).sum::<f64>() / rel.len().max(1) as f64).sqrt();
    let target = crate::TARGETS.paper.height_rms_m;
    let relative = TimePanel {
        title: format!(
            "height error wrt start of navigation (m), the table's figure: RMS {rms:.3} m (target ≤ {target} m)"
        ),
        x_desc: "t (s)".into(),
        y_desc: "height error − its start value (m)".into(),
        traces: vec![Trace { color: SOLUTION, width: 1, points: s.t.iter().copied().zip(rel).collect() }],
        envelope: None,
        y: YAxis::Errors,
        zero: true,
    };
    let up: Vec<f64> = s.err_ned.iter().map(|e| -e[2]).collect();
    let sd: Vec<f64> = s.std_ned.iter().map(|e| e[2]).collect();
    let absolute = TimePanel {
        title: titled(&format!("absolute height error, solution − {against}"), "m", 3, &up, &sd),
        x_desc: "t (s)".into(),
        y_desc: "height error (m)".into(),
        traces: vec![Trace { color: SOLUTION, width: 1, points: s.t.iter().copied().zip(up).collect() }],
        envelope: Some(Envelope { t: s.t.clone(), half: sd.iter().map(|v| 2.0 * v).collect() }),
        y: YAxis::Errors,
        zero: true,
    };
    let sol = &ctx.input.solution[ctx.nav0..];
    let h0 = ctx.input.truth.iter().find(|r| r.t >= ctx.x.start).map_or(sol[0].h_m, |r| r.h_m);
    let in_nav = |t: f64| t >= ctx.x.start && t <= ctx.x.end;
    let heights = TimePanel {
        title: format!(
            "height relative to the {} at the start of navigation ({h0:.1} m), m",
            if ctx.truth { "truth" } else { "solution" }
        ),
        x_desc: "t (s)".into(),
        y_desc: "height (m)".into(),
        traces: vec![
            Trace {
                color: GPS,
                width: 1,
                points: ctx
                    .input
                    .gps
                    .iter()
                    .filter(|g| in_nav(g.t))
                    .filter_map(|g| g.fix.map(|f| (g.t, f.h_m - h0)))
                    .collect(),
            },
            Trace {
                color: TRUTH,
                width: 1,
                points: ctx.input.truth.iter().filter(|r| in_nav(r.t)).map(|r| (r.t, r.h_m - h0)).collect(),
            },
            Trace { color: SOLUTION, width: 1, points: sol.iter().map(|r| (r.t, r.h_m - h0)).collect() },
        ],
        envelope: None,
        y: YAxis::Span,
        zero: false,
    };
    let panels = [relative, absolute, heights];
    let mut legend = vec![
        (Swatch::Line(SOLUTION), "solution (bottom), its error (top, middle)".to_string()),
        (Swatch::Line(GPS), "GPS fixes".into()),
        draw::sigma_entry(),
        draw::outage_entry(),
    ];
    if ctx.truth {
        legend.insert(1, (Swatch::Line(TRUTH), "truth".into()));
    }
    if panel::clips(&panels) {
        legend.push(draw::clip_entry());
    }
    let root = super::svg(path, (1400, 1050));
    let body = draw::frame(&root, &format!("Height (up) against {against}, navigation period"), &legend, path)?;
    for (panel, area) in panels.iter().zip(body.split_evenly((3, 1)).iter()) {
        time_panel(area, panel, ctx.x.clone(), &s.outages, path)?;
    }
    root.present().map_err(err(path))
}
