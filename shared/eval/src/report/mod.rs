//! The evaluation's result (the numbers, for Rust callers), its figures judged against the
//! paper's and our targets, the printed table and the self-describing JSON.

mod figures;
mod json;
mod table;
mod targets;

pub use figures::{AxisFigure, Figure, Verdict};
pub use targets::{Bound, PAPER, Paper, TARGETS, Targets};

use serde::Serialize;
use strapnav_io::Mode;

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

/// Roll, pitch, yaw (deg).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Attitude {
    pub roll: f64,
    pub pitch: f64,
    pub yaw: f64,
}

/// Solution rows per mode, labelled as the solution file spells the modes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct ModeCounts {
    #[serde(rename = "ALIGN")]
    pub align: usize,
    #[serde(rename = "NAV")]
    pub nav: usize,
    #[serde(rename = "OUTAGE")]
    pub outage: usize,
    #[serde(rename = "FAULT")]
    pub fault: usize,
}

impl ModeCounts {
    pub fn count(&mut self, mode: Mode) {
        *match mode {
            Mode::Align => &mut self.align,
            Mode::Nav => &mut self.nav,
            Mode::Outage => &mut self.outage,
            Mode::Fault => &mut self.fault,
        } += 1;
    }

    pub fn get(&self, mode: Mode) -> usize {
        match mode {
            Mode::Align => self.align,
            Mode::Nav => self.nav,
            Mode::Outage => self.outage,
            Mode::Fault => self.fault,
        }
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
    /// Drift north/east/down at the last evaluated row before `end_t` (m).
    pub end_drift_m: Axes,
    /// Largest absolute horizontal error inside the outage (m).
    pub max_error_m: f64,
    /// Solution rows strictly inside the window, and those of them marked `OUTAGE`.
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
/// named otherwise. [`Report::figures`] judges them; the table and the JSON are built from it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Report {
    /// `truth` or `gps` (no truth.csv: compared with GPS fixes, no attitude or outage metrics).
    pub reference: String,
    pub rows: usize,
    pub rows_evaluated: usize,
    pub nav_start_t: f64,
    pub nav_end_t: f64,
    pub mode_rows: ModeCounts,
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
    pub attitude_rms_deg: Option<Attitude>,
    /// Outage metrics: drift from the outage's last fix (the paper's comparison), absolute.
    pub drift_rms_outage_m: Option<Axes>,
    pub position_rms_outage_m: Option<Axes>,
    pub outages: Vec<OutageReport>,
    pub checkpoints: Vec<CheckpointError>,
    pub consistency: Consistency,
}
