//! The table a person reads: each figure beside the paper's and the target, with its verdict.

use super::figures::Figure;
use super::{Bound, Report};
use std::fmt::Write as _;

/// One printed line of the main table: some axes of one figure.
struct Row {
    label: &'static str,
    key: &'static str,
    axes: &'static [&'static str],
    digits: usize,
    /// shown ×100 (a fraction as percent)
    percent: bool,
}

const ROWS: [Row; 6] = [
    Row {
        label: "height error wrt start of navigation, RMS (m)",
        key: "height_rel_rms_m",
        axes: &[""],
        digits: 3,
        percent: false,
    },
    Row { label: "vD error with GPS, RMS (m/s)", key: "velocity_rms_gps_m_s", axes: &["d"], digits: 4, percent: false },
    Row {
        label: "vN / vE error with GPS, RMS (m/s)",
        key: "velocity_rms_gps_m_s",
        axes: &["n", "e"],
        digits: 4,
        percent: false,
    },
    Row {
        label: "N / E drift in outages, RMS (m)",
        key: "drift_rms_outage_m",
        axes: &["n", "e"],
        digits: 3,
        percent: false,
    },
    Row {
        label: "roll / pitch / yaw, RMS (deg)",
        key: "attitude_rms_deg",
        axes: &["roll", "pitch", "yaw"],
        digits: 3,
        percent: false,
    },
    Row {
        label: "position errors inside 2σ, N / E / D (%)",
        key: "position_inside_2sigma",
        axes: &["n", "e", "d"],
        digits: 1,
        percent: true,
    },
];

/// A number as short as it can be said (targets and the paper's figures are given, not measured).
fn short(x: f64) -> String {
    let s = format!("{x:.6}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map(|v| format!("{v:.digits$}")).unwrap_or_else(|| "—".into())
}

/// The cells of one row: measured, paper, target, verdict.
fn cells(row: &Row, figure: &Figure) -> [String; 4] {
    let k = if row.percent { 100.0 } else { 1.0 };
    let axes: Vec<_> = row.axes.iter().filter_map(|a| figure.axis(a)).collect();
    let ours = axes.iter().map(|a| opt(a.value.map(|v| v * k), row.digits)).collect::<Vec<_>>().join(" / ");
    let paper = if axes.iter().all(|a| a.paper.is_none()) {
        "—".to_string()
    } else {
        axes.iter().map(|a| a.paper.map(short).unwrap_or_else(|| "—".into())).collect::<Vec<_>>().join(" / ")
    };
    let targets: Vec<Bound> = axes.iter().filter_map(|a| a.target.map(|b| b.scaled(k))).collect();
    let at_most: Option<Vec<String>> =
        targets.iter().map(|b| if let Bound::AtMost(m) = b { Some(short(*m)) } else { None }).collect();
    let target = if targets.is_empty() {
        "—".to_string()
    } else if let Some(maxes) = at_most {
        format!("≤ {}", maxes.join(" / "))
    } else if targets.iter().all(|b| *b == targets[0]) {
        bound(&targets[0])
    } else {
        targets.iter().map(bound).collect::<Vec<_>>().join(" / ")
    };
    let verdict = match figure.missing {
        Some(why) => format!("n/a ({why})"),
        None => {
            let passes: Vec<Option<bool>> = axes.iter().map(|a| a.pass()).collect();
            if passes.iter().any(Option::is_none) {
                "n/a".into()
            } else if passes.iter().all(|p| *p == Some(true)) {
                "✓ pass".into()
            } else if axes.len() == 1 {
                "✗ FAIL".into()
            } else {
                let failing: Vec<&str> = axes.iter().filter(|a| a.pass() == Some(false)).map(|a| a.label).collect();
                format!("✗ FAIL {}", failing.join(", "))
            }
        }
    };
    [ours, paper, target, verdict]
}

fn bound(b: &Bound) -> String {
    match *b {
        Bound::AtMost(m) => format!("≤ {}", short(m)),
        Bound::Within(lo, hi) => format!("{}–{}", short(lo), short(hi)),
    }
}

impl Report {
    /// The table a person reads: each figure beside the paper's and the target, with its verdict,
    /// then the other figures, the outages and the check points, each with a legend.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let m = &self.mode_rows;
        let _ = writeln!(
            s,
            "reference: {} | {} rows ({} evaluated), navigation {:.2}–{:.2} s | modes: ALIGN {} NAV {} OUTAGE {} FAULT {}",
            self.reference,
            self.rows,
            self.rows_evaluated,
            self.nav_start_t,
            self.nav_end_t,
            m.align,
            m.nav,
            m.outage,
            m.fault
        );
        let _ = writeln!(s, "{:<46} {:>22} {:>15} {:>19}  verdict", "metric", "strapnav", "paper", "target");
        let figures = self.figures();
        let (mut passed, mut failed, mut no_data) = (0, 0, 0);
        for row in &ROWS {
            let Some(figure) = figures.iter().find(|f| f.key == row.key) else { continue };
            let [ours, paper, target, verdict] = cells(row, figure);
            if verdict.starts_with('✓') {
                passed += 1;
            } else if verdict.starts_with('✗') {
                failed += 1;
            } else {
                no_data += 1;
            }
            let _ = writeln!(s, "{:<46} {ours:>22} {paper:>15} {target:>19}  {verdict}", row.label);
        }
        let word = match (failed, passed) {
            (0, 0) => "— nothing to judge",
            (0, _) => "✓ pass",
            _ => "✗ FAIL",
        };
        let _ = writeln!(
            s,
            "verdict: {word}: {passed} of {} rows meet their target, {failed} miss it, {no_data} without data",
            ROWS.len()
        );
        let _ = writeln!(
            s,
            "  (targets: half the paper's figures; inside 2σ: a Gaussian error lies inside ±2σ 95.4 % of the time, \
             below the range the σ is too small, above it too large)"
        );
        let _ = writeln!(s);
        let pr = &self.position_rms_m;
        let _ = writeln!(
            s,
            "position error RMS N / E / D (m): {:.3} / {:.3} / {:.3} (horizontal {:.3}); absolute height RMS {:.3} m",
            pr.n, pr.e, pr.d, self.horizontal_rms_m, self.height_abs_rms_m
        );
        let vo = &self.velocity_rms_m_s;
        let _ = writeln!(s, "velocity error RMS overall N / E / D (m/s): {:.4} / {:.4} / {:.4}", vo.n, vo.e, vo.d);
        if let Some(o) = self.position_rms_outage_m {
            let _ = writeln!(
                s,
                "absolute position error in outages RMS N / E / D (m): {:.3} / {:.3} / {:.3}",
                o.n, o.e, o.d
            );
        }
        if let Some(cv) = self.consistency.velocity {
            let _ = writeln!(
                s,
                "velocity errors inside 2σ N / E / D (%): {:.1} / {:.1} / {:.1}",
                100.0 * cv.n,
                100.0 * cv.e,
                100.0 * cv.d
            );
        }
        if !self.outages.is_empty() {
            let _ = writeln!(
                s,
                "\n{:>9} {:>9} {:>7} {:>13} {:>17} {:>13} {:>11}",
                "outage", "to", "s", "max drift m", "end drift N,E m", "max error m", "OUTAGE rows"
            );
            for o in &self.outages {
                let _ = writeln!(
                    s,
                    "{:>9.2} {:>9.2} {:>7.1} {:>13.3} {:>8.3},{:>8.3} {:>13.3} {:>5}/{:<5}",
                    o.start_t,
                    o.end_t,
                    o.duration_s,
                    o.max_drift_m,
                    o.end_drift_m.n,
                    o.end_drift_m.e,
                    o.max_error_m,
                    o.rows_marked_outage,
                    o.rows
                );
            }
            for line in OUTAGE_LEGEND {
                let _ = writeln!(s, "  {line}");
            }
        }
        if !self.checkpoints.is_empty() {
            let _ = writeln!(
                s,
                "\n{:>6} {:>9} {:>9} {:>9} {:>9} {:>13}",
                "check", "t", "N m", "E m", "D m", "horizontal m"
            );
            for c in &self.checkpoints {
                let _ = writeln!(
                    s,
                    "{:>6} {:>9.2} {:>9.3} {:>9.3} {:>9.3} {:>13.3}",
                    c.name, c.t, c.error_m.n, c.error_m.e, c.error_m.d, c.horizontal_m
                );
            }
            let _ = writeln!(
                s,
                "  check: the solution (interpolated at t) minus the surveyed point, NED (m), with GPS or without"
            );
        }
        s
    }
}

/// What each column of the outage table means.
const OUTAGE_LEGEND: [&str; 8] = [
    "outage, to: the last GPS fix before the gap and the first fix after (s); s: the window's length",
    "drift: the position error minus the error at the outage's last fix, i.e. what the prediction adds while",
    "  GPS is away (the error GPS itself left at the last fix is common to both and cancels)",
    "max drift: the largest horizontal drift inside the window; end drift: N, E drift at its last row (m)",
    "max error: the largest absolute horizontal error inside the window (m)",
    "OUTAGE rows: rows marked OUTAGE / rows inside the window; the supervisor declares an outage only when",
    "  the GPS timeout (gps.timeout_s, 1.5 s by default) has passed since the last fix, so a window's first",
    "  1.5 s of rows are still NAV by design",
];
