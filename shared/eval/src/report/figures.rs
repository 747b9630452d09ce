//! The report's figures, each with its paper's value, its target and its verdict: the one
//! model that both the printed table and the JSON are rendered from.

use super::targets::{Bound, PAPER, TARGETS};
use super::{Attitude, Axes, Report};

/// One axis of a figure (or the whole of a scalar figure).
#[derive(Debug, Clone, PartialEq)]
pub struct AxisFigure {
    /// JSON key: `n`, `e`, `d`, `roll`, `pitch`, `yaw`; empty for a scalar figure.
    pub axis: &'static str,
    /// For people: `vN`, `N`, `roll`…
    pub label: &'static str,
    /// `None` when there is nothing to measure it against (or it is not finite).
    pub value: Option<f64>,
    pub paper: Option<f64>,
    pub target: Option<Bound>,
}

impl AxisFigure {
    /// `None` without a target or without a value.
    pub fn pass(&self) -> Option<bool> {
        Some(self.target?.admits(self.value?))
    }
}

/// A figure of the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// The JSON key, named after the [`Report`] field it comes from.
    pub key: &'static str,
    pub description: &'static str,
    /// `m`, `m/s`, `deg` or `fraction` (0..1).
    pub unit: &'static str,
    pub axes: Vec<AxisFigure>,
    /// Why there is no value (e.g. no truth, no outage).
    pub missing: Option<&'static str>,
}

impl Figure {
    pub fn is_scalar(&self) -> bool {
        self.axes.len() == 1 && self.axes[0].axis.is_empty()
    }

    pub fn has_target(&self) -> bool {
        self.axes.iter().any(|a| a.target.is_some())
    }

    /// Every axis with a target admitted: `Some(true)`; any not: `Some(false)`; `None` without
    /// a target or without data.
    pub fn pass(&self) -> Option<bool> {
        if !self.has_target() || self.missing.is_some() {
            return None;
        }
        self.axes.iter().filter(|a| a.target.is_some()).map(AxisFigure::pass).try_fold(true, |all, p| Some(all && p?))
    }

    /// The axes that miss their target.
    pub fn failing(&self) -> Vec<&AxisFigure> {
        self.axes.iter().filter(|a| a.pass() == Some(false)).collect()
    }

    pub fn axis(&self, axis: &str) -> Option<&AxisFigure> {
        self.axes.iter().find(|a| a.axis == axis)
    }
}

/// The report's verdict over all figures that have a target.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// `Some(true)` when every figure with data meets its target; `None` when none could be judged.
    pub pass: Option<bool>,
    /// `key.axis` (or `key` for a scalar) of each failing figure.
    pub failed: Vec<String>,
    /// Keys of the figures with a target but no data.
    pub no_data: Vec<&'static str>,
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

fn scalar(value: Option<f64>, paper: Option<f64>, target: Option<Bound>) -> Vec<AxisFigure> {
    vec![AxisFigure { axis: "", label: "", value: value.and_then(finite), paper, target }]
}

/// Per-axis figure: `(axis, label, paper, target)` for each axis, values from `values`.
fn axes<const N: usize>(
    values: Option<[f64; N]>,
    spec: [(&'static str, &'static str, Option<f64>, Option<Bound>); N],
) -> Vec<AxisFigure> {
    spec.iter()
        .enumerate()
        .map(|(k, &(axis, label, paper, target))| AxisFigure {
            axis,
            label,
            value: values.and_then(|v| finite(v[k])),
            paper,
            target,
        })
        .collect()
}

fn ned(a: Axes) -> [f64; 3] {
    [a.n, a.e, a.d]
}

fn rpy(a: Attitude) -> [f64; 3] {
    [a.roll, a.pitch, a.yaw]
}

const NO_TRUTH: &str = "no truth.csv: compared with GPS fixes";
const NO_OUTAGE: &str = "no GPS outage in the navigation period";
const NO_SIGMA: &str = "the solution has no σ columns";
const NO_VELOCITY: &str = "the reference has no velocity";

impl Report {
    /// The figures, in the table's order: those with a target first.
    pub fn figures(&self) -> Vec<Figure> {
        let (p, t) = (&PAPER, &TARGETS);
        let truth = self.reference == "truth";
        let at_most = |x: f64| Some(Bound::AtMost(x));
        let inside = Some(Bound::Within(t.inside_2sigma[0], t.inside_2sigma[1]));
        let missing_if = |cond: bool, why: &'static str| cond.then_some(why);
        let vel_missing = |v: Axes| missing_if(ned(v).iter().all(|x| !x.is_finite()), NO_VELOCITY);
        let sigma_missing = |c: Option<Axes>| {
            if !truth { Some(NO_TRUTH) } else { missing_if(c.is_none(), NO_SIGMA) }
        };
        let ned_labels = |prefix: [&'static str; 3]| -> [(&'static str, &'static str, Option<f64>, Option<Bound>); 3] {
            [("n", prefix[0], None, None), ("e", prefix[1], None, None), ("d", prefix[2], None, None)]
        };
        let drift_missing =
            if !truth { Some(NO_TRUTH) } else { missing_if(self.drift_rms_outage_m.is_none(), NO_OUTAGE) };
        vec![
            Figure {
                key: "height_rel_rms_m",
                description: "height error minus its value at the start of navigation (paper Fig. 3, height wrt a \
                              start position), RMS over the navigation period",
                unit: "m",
                axes: scalar(Some(self.height_rel_rms_m), Some(p.height_rms_m), at_most(t.paper.height_rms_m)),
                missing: None,
            },
            Figure {
                key: "velocity_rms_gps_m_s",
                description: "velocity error (NED) while GPS is present, i.e. outside the outage windows, RMS",
                unit: "m/s",
                axes: axes(
                    Some(ned(self.velocity_rms_gps_m_s)),
                    [
                        ("n", "vN", Some(p.vn_rms_m_s), at_most(t.paper.vn_rms_m_s)),
                        ("e", "vE", Some(p.ve_rms_m_s), at_most(t.paper.ve_rms_m_s)),
                        ("d", "vD", Some(p.vd_rms_m_s), at_most(t.paper.vd_rms_m_s)),
                    ],
                ),
                missing: vel_missing(self.velocity_rms_gps_m_s),
            },
            Figure {
                key: "drift_rms_outage_m",
                description: "position drift in the GPS outages: the error minus the error at the outage's last \
                              fix (what the prediction adds while GPS is away), RMS over the rows inside all windows",
                unit: "m",
                axes: axes(
                    self.drift_rms_outage_m.map(|d| [d.n, d.e]),
                    [
                        ("n", "N", Some(p.outage_n_rms_m), at_most(t.paper.outage_n_rms_m)),
                        ("e", "E", Some(p.outage_e_rms_m), at_most(t.paper.outage_e_rms_m)),
                    ],
                ),
                missing: drift_missing,
            },
            Figure {
                key: "attitude_rms_deg",
                description: "attitude error (solution − truth; roll and yaw wrapped to ±180°), RMS over the \
                              navigation period",
                unit: "deg",
                axes: axes(
                    self.attitude_rms_deg.map(rpy),
                    [
                        ("roll", "roll", None, at_most(t.roll_pitch_rms_deg)),
                        ("pitch", "pitch", None, at_most(t.roll_pitch_rms_deg)),
                        ("yaw", "yaw", None, at_most(t.yaw_rms_deg)),
                    ],
                ),
                missing: missing_if(self.attitude_rms_deg.is_none(), NO_TRUTH),
            },
            Figure {
                key: "position_inside_2sigma",
                description: "share of rows whose position error lies inside the solution's own ±2σ (std_n/e/d), \
                              per axis; a Gaussian error does 95.4 % of the time: below the target the σ is too \
                              small (over-confident), above it too large",
                unit: "fraction",
                axes: axes(
                    self.consistency.position.map(ned),
                    [("n", "N", None, inside), ("e", "E", None, inside), ("d", "D", None, inside)],
                ),
                missing: sigma_missing(self.consistency.position),
            },
            Figure {
                key: "position_rms_m",
                description: "position error (solution − reference, NED), RMS over the navigation period",
                unit: "m",
                axes: axes(Some(ned(self.position_rms_m)), ned_labels(["N", "E", "D"])),
                missing: None,
            },
            Figure {
                key: "horizontal_rms_m",
                description: "horizontal position error RMS: the root of the N and E mean squares",
                unit: "m",
                axes: scalar(Some(self.horizontal_rms_m), None, None),
                missing: None,
            },
            Figure {
                key: "height_abs_rms_m",
                description: "absolute height error RMS (holds the GPS height error the filter is tied to)",
                unit: "m",
                axes: scalar(Some(self.height_abs_rms_m), None, None),
                missing: None,
            },
            Figure {
                key: "velocity_rms_m_s",
                description: "velocity error (NED) RMS over the whole navigation period, outages included",
                unit: "m/s",
                axes: axes(Some(ned(self.velocity_rms_m_s)), ned_labels(["vN", "vE", "vD"])),
                missing: vel_missing(self.velocity_rms_m_s),
            },
            Figure {
                key: "position_rms_outage_m",
                description: "absolute position error (NED) RMS over the rows inside the outage windows",
                unit: "m",
                axes: axes(self.position_rms_outage_m.map(ned), ned_labels(["N", "E", "D"])),
                missing: drift_missing,
            },
            Figure {
                key: "velocity_inside_2sigma",
                description: "share of rows whose velocity error lies inside the solution's own ±2σ \
                              (std_vn/ve/vd), per axis",
                unit: "fraction",
                axes: axes(self.consistency.velocity.map(ned), ned_labels(["vN", "vE", "vD"])),
                missing: sigma_missing(self.consistency.velocity),
            },
        ]
    }

    /// The verdict over every figure with a target.
    pub fn verdict(&self) -> Verdict {
        let figures = self.figures();
        let mut v = Verdict { pass: None, failed: Vec::new(), no_data: Vec::new() };
        for f in figures.iter().filter(|f| f.has_target()) {
            match f.pass() {
                None => v.no_data.push(f.key),
                Some(p) => {
                    v.pass = Some(v.pass.unwrap_or(true) && p);
                    for a in f.failing() {
                        v.failed.push(if a.axis.is_empty() {
                            f.key.to_string()
                        } else {
                            format!("{}.{}", f.key, a.axis)
                        });
                    }
                }
            }
        }
        v
    }
}
