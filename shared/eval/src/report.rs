//! The evaluation's result, its printed table (beside the paper's figures and our targets)
//! and its JSON form.

use serde::Serialize;
use std::fmt::Write as _;

/// A north/east/down triple (m or m/s).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Axes {
    pub n: f64,
    pub e: f64,
    pub d: f64,
}

impl Axes {
    pub fn horizontal(&self) -> f64 {
        self.n.hypot(self.e)
    }
}

/// One GPS outage: what the prediction did while GPS was away.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct OutageReport {
    /// Last fix before and first fix after (s).
    pub start_t: f64,
    pub end_t: f64,
    pub duration_s: f64,
    /// Largest horizontal drift from the error at `start_t` (m).
    pub max_drift_m: f64,
    /// Drift north/east at the end of the outage (m).
    pub end_drift_m: [f64; 2],
    /// Largest absolute horizontal error inside the outage (m).
    pub max_error_m: f64,
    /// Solution rows inside the outage that were marked `OUTAGE`.
    pub rows: usize,
    pub rows_marked_outage: usize,
}

/// Position error at a surveyed check point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckpointError {
    pub name: String,
    pub t: f64,
    pub error_m: Axes,
    pub horizontal_m: f64,
}

/// Share of errors inside the solution's ±2σ, per axis (fraction 0..1).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Consistency {
    pub position: Option<Axes>,
    pub velocity: Option<Axes>,
}

/// Everything the evaluator measured. All RMS values are over the navigation period unless
/// named otherwise.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Report {
    /// `truth` or `gps` (no truth.csv: compared with GPS fixes, no attitude or outage metrics).
    pub reference: String,
    pub rows: usize,
    pub rows_evaluated: usize,
    pub nav_start_t: f64,
    pub nav_end_t: f64,
    /// Rows per mode: ALIGN, NAV, OUTAGE, FAULT.
    pub mode_rows: [usize; 4],
    pub position_rms_m: Axes,
    pub horizontal_rms_m: f64,
    /// Height error minus the height error at the start of navigation (paper Fig. 3), RMS.
    pub height_rel_rms_m: f64,
    /// Absolute height error RMS (tied to GPS height, whose error is correlated).
    pub height_abs_rms_m: f64,
    /// Velocity RMS while GPS is present, and overall.
    pub velocity_rms_gps_m_s: Axes,
    pub velocity_rms_m_s: Axes,
    /// Roll, pitch, yaw (wrapped) RMS (deg).
    pub attitude_rms_deg: Option<[f64; 3]>,
    /// Outage metrics: drift from the outage's last fix (the paper's comparison), absolute.
    pub drift_rms_outage_m: Option<Axes>,
    pub position_rms_outage_m: Option<Axes>,
    pub outages: Vec<OutageReport>,
    pub checkpoints: Vec<CheckpointError>,
    pub consistency: Consistency,
}

/// The paper's figures (sec. 8 of the method description).
pub struct Paper {
    pub height_rms_m: f64,
    pub vd_rms_m_s: f64,
    pub vn_rms_m_s: f64,
    pub ve_rms_m_s: f64,
    pub outage_n_rms_m: f64,
    pub outage_e_rms_m: f64,
}

pub const PAPER: Paper = Paper {
    height_rms_m: 0.635,
    vd_rms_m_s: 0.023,
    vn_rms_m_s: 0.046,
    ve_rms_m_s: 0.042,
    outage_n_rms_m: 1.31,
    outage_e_rms_m: 1.66,
};

/// strapnav's targets: half the paper's figures; attitude and consistency bounds.
pub struct Targets {
    pub paper: Paper,
    pub roll_pitch_rms_deg: f64,
    pub yaw_rms_deg: f64,
    pub inside_2sigma: [f64; 2],
}

pub const TARGETS: Targets = Targets {
    paper: Paper {
        height_rms_m: 0.32,
        vd_rms_m_s: 0.012,
        vn_rms_m_s: 0.023,
        ve_rms_m_s: 0.021,
        outage_n_rms_m: 0.65,
        outage_e_rms_m: 0.83,
    },
    roll_pitch_rms_deg: 0.1,
    yaw_rms_deg: 0.3,
    inside_2sigma: [0.90, 0.995],
};

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map(|v| format!("{v:.digits$}")).unwrap_or_else(|| "—".into())
}

impl Report {
    /// The report as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }

    /// The table a person reads: each figure beside the paper's and the target.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let p = &PAPER;
        let t = &TARGETS;
        let _ = writeln!(
            s,
            "reference: {} | {} rows ({} evaluated), navigation {:.2}–{:.2} s | modes: ALIGN {} NAV {} OUTAGE {} FAULT {}",
            self.reference,
            self.rows,
            self.rows_evaluated,
            self.nav_start_t,
            self.nav_end_t,
            self.mode_rows[0],
            self.mode_rows[1],
            self.mode_rows[2],
            self.mode_rows[3]
        );
        let _ = writeln!(s, "{:<50} {:>15} {:>15} {:>15}", "metric", "strapnav", "paper", "target");
        let row = |s: &mut String, name: &str, ours: String, paper: String, target: String| {
            let _ = writeln!(s, "{name:<50} {ours:>15} {paper:>15} {target:>15}");
        };
        row(
            &mut s,
            "height error wrt start of navigation, RMS (m)",
            format!("{:.3}", self.height_rel_rms_m),
            format!("{}", p.height_rms_m),
            format!("≤ {}", t.paper.height_rms_m),
        );
        let v = &self.velocity_rms_gps_m_s;
        row(
            &mut s,
            "vD error with GPS, RMS (m/s)",
            format!("{:.4}", v.d),
            format!("{}", p.vd_rms_m_s),
            format!("≤ {}", t.paper.vd_rms_m_s),
        );
        row(
            &mut s,
            "vN / vE error with GPS, RMS (m/s)",
            format!("{:.4} / {:.4}", v.n, v.e),
            format!("{} / {}", p.vn_rms_m_s, p.ve_rms_m_s),
            format!("≤ {} / {}", t.paper.vn_rms_m_s, t.paper.ve_rms_m_s),
        );
        let d = self.drift_rms_outage_m;
        row(
            &mut s,
            "N / E drift in outages, RMS (m)",
            format!("{} / {}", opt(d.map(|a| a.n), 3), opt(d.map(|a| a.e), 3)),
            format!("{} / {}", p.outage_n_rms_m, p.outage_e_rms_m),
            format!("≤ {} / {}", t.paper.outage_n_rms_m, t.paper.outage_e_rms_m),
        );
        let a = self.attitude_rms_deg;
        row(
            &mut s,
            "roll / pitch / yaw, RMS (deg)",
            format!("{} / {} / {}", opt(a.map(|a| a[0]), 3), opt(a.map(|a| a[1]), 3), opt(a.map(|a| a[2]), 3)),
            "—".into(),
            format!("≤ {0} / {0} / {1}", t.roll_pitch_rms_deg, t.yaw_rms_deg),
        );
        let c = self.consistency.position;
        row(
            &mut s,
            "position errors inside 2σ, N / E / D (%)",
            format!(
                "{} / {} / {}",
                opt(c.map(|c| 100.0 * c.n), 1),
                opt(c.map(|c| 100.0 * c.e), 1),
                opt(c.map(|c| 100.0 * c.d), 1)
            ),
            "—".into(),
            format!("{:.0}–{:.1}", 100.0 * t.inside_2sigma[0], 100.0 * t.inside_2sigma[1]),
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
                "\n{:>9} {:>9} {:>7} {:>13} {:>17} {:>13} {:>10}",
                "outage", "to", "s", "max drift m", "end drift N,E m", "max error m", "OUTAGE"
            );
            for o in &self.outages {
                let _ = writeln!(
                    s,
                    "{:>9.2} {:>9.2} {:>7.1} {:>13.3} {:>8.3},{:>8.3} {:>13.3} {:>5}/{:<5}",
                    o.start_t,
                    o.end_t,
                    o.duration_s,
                    o.max_drift_m,
                    o.end_drift_m[0],
                    o.end_drift_m[1],
                    o.max_error_m,
                    o.rows_marked_outage,
                    o.rows
                );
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
        }
        s
    }
}
