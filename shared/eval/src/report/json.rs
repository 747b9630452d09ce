//! The JSON report: self-describing, built from [`Report::figures`] so it says what the table
//! says. Keys keep their order (serialised by hand, not through a sorted map).

use super::figures::{AxisFigure, Figure, Verdict};
use super::{Bound, Report};
use serde::ser::{Serialize, SerializeMap, Serializer};

/// Identifies the shape below; bump it when it changes.
pub const FORMAT: &str = "strapnav-eval report 2";

/// What a reader of the JSON alone needs to know.
const DEFINITIONS: [(&str, &str); 10] = [
    (
        "reference",
        "what the solution is compared with: truth (truth.csv, interpolated at each solution row) or gps \
         (the valid fixes, when there is no truth.csv: no attitude, outage or 2σ figures)",
    ),
    (
        "navigation",
        "the navigation period, from the first solution row that is not ALIGN to the last row (t in s); every \
         figure is over it unless its description says otherwise",
    ),
    ("error", "solution − reference; position and velocity on north, east, down axes (n, e, d), attitude in deg"),
    (
        "figures",
        "each: description, unit, value (strapnav's), paper (the paper's figure, null where it gives none), \
         target ({max} or {min, max}, null where none), pass (value within target: a boolean, or one per axis \
         for per-axis figures; null without a target or without data), no_data (why there is no value, else null)",
    ),
    (
        "verdict",
        "pass: every figure with a target and data meets it (null if none could be judged); failed: key.axis \
         of each miss; no_data: keys of the figures with a target that could not be measured",
    ),
    ("mode_rows", "solution rows per mode"),
    (
        "outage window",
        "a gap in gps.csv's valid fixes longer than 1.5 nominal periods, from the last fix before to the first fix \
         after",
    ),
    (
        "drift",
        "the position error minus the error at the outage's last fix: what the prediction adds while GPS is away",
    ),
    (
        "outages",
        "per window: start_t, end_t, duration_s (s); max_drift_m (largest horizontal drift), end_drift_m (drift at \
         the window's last row, n/e/d), max_error_m (largest absolute horizontal error), all m; rows inside the \
         window and rows_marked_outage: the supervisor declares OUTAGE only when the GPS timeout (1.5 s by \
         default) has passed since the last fix, so a window's first 1.5 s of rows are NAV by design",
    ),
    (
        "checkpoints",
        "per surveyed point: name, t (s), error_m (the solution interpolated at t minus the point, n/e/d, m) and \
         its horizontal_m",
    ),
];

struct Pairs<'a>(&'a [(&'a str, &'a str)]);

impl Serialize for Pairs<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

impl Serialize for Bound {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(None)?;
        match *self {
            Bound::AtMost(max) => m.serialize_entry("max", &max)?,
            Bound::Within(min, max) => {
                m.serialize_entry("min", &min)?;
                m.serialize_entry("max", &max)?;
            }
        }
        m.end()
    }
}

/// One field of a figure: a scalar, or an object keyed by axis; null when every axis has none.
struct PerAxis<'a, T, F: Fn(&AxisFigure) -> Option<T>>(&'a Figure, F);

impl<T: Serialize, F: Fn(&AxisFigure) -> Option<T>> Serialize for PerAxis<'_, T, F> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let values: Vec<Option<T>> = self.0.axes.iter().map(&self.1).collect();
        if self.0.is_scalar() || values.iter().all(Option::is_none) {
            return values.into_iter().next().flatten().serialize(s);
        }
        let mut m = s.serialize_map(Some(values.len()))?;
        for (a, v) in self.0.axes.iter().zip(values) {
            m.serialize_entry(a.axis, &v)?;
        }
        m.end()
    }
}

struct FigureJson<'a>(&'a Figure);

impl Serialize for FigureJson<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let f = self.0;
        let judged = f.has_target() && f.missing.is_none();
        let mut m = s.serialize_map(Some(7))?;
        m.serialize_entry("description", f.description)?;
        m.serialize_entry("unit", f.unit)?;
        m.serialize_entry("value", &PerAxis(f, |a| a.value))?;
        m.serialize_entry("paper", &PerAxis(f, |a| a.paper))?;
        m.serialize_entry("target", &PerAxis(f, |a| a.target))?;
        m.serialize_entry("pass", &PerAxis(f, |a| if judged { a.pass() } else { None }))?;
        m.serialize_entry("no_data", &f.missing)?;
        m.end()
    }
}

struct Figures<'a>(&'a [Figure]);

impl Serialize for Figures<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for f in self.0 {
            m.serialize_entry(f.key, &FigureJson(f))?;
        }
        m.end()
    }
}

impl Serialize for Verdict {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(3))?;
        m.serialize_entry("pass", &self.pass)?;
        m.serialize_entry("failed", &self.failed)?;
        m.serialize_entry("no_data", &self.no_data)?;
        m.end()
    }
}

struct Navigation(f64, f64);

impl Serialize for Navigation {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(2))?;
        m.serialize_entry("start_t", &self.0)?;
        m.serialize_entry("end_t", &self.1)?;
        m.end()
    }
}

impl Serialize for Report {
    /// The self-describing JSON form (see [`FORMAT`] and its `definitions`).
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let figures = self.figures();
        let mut m = s.serialize_map(Some(11))?;
        m.serialize_entry("format", FORMAT)?;
        m.serialize_entry("reference", &self.reference)?;
        m.serialize_entry("rows", &self.rows)?;
        m.serialize_entry("rows_evaluated", &self.rows_evaluated)?;
        m.serialize_entry("navigation", &Navigation(self.nav_start_t, self.nav_end_t))?;
        m.serialize_entry("mode_rows", &self.mode_rows)?;
        m.serialize_entry("verdict", &self.verdict())?;
        m.serialize_entry("figures", &Figures(&figures))?;
        m.serialize_entry("outages", &self.outages)?;
        m.serialize_entry("checkpoints", &self.checkpoints)?;
        m.serialize_entry("definitions", &Pairs(&DEFINITIONS))?;
        m.end()
    }
}

impl Report {
    /// The report as pretty, self-describing JSON.
    pub fn to_json(&self) -> String {
        // a map of numbers, strings and booleans: serialising it cannot fail
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }
}
