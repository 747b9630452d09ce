//! Plots a person would rather look at than read (SVG), each answering one question:
//! * `route.svg`: where the drive went and where the solution erred (colour = horizontal error),
//!   on equal scales, with the outages and check points;
//! * `outages.svg`: each outage up close: the track, and the horizontal error drifting from the
//!   last fix, with the GPS fixes around it;
//! * `errors.svg`, `velocity_errors.svg`: position and velocity errors (N, E, D) inside the
//!   solution's ±2σ;
//! * `attitude.svg`: roll, pitch, yaw and their errors inside ±2σ;
//! * `height.svg`: the height error the table reports (relative to the start of navigation),
//!   the absolute one inside ±2σ, and the heights (the paper's Fig. 3).
//!
//! Only the navigation period is drawn; lines break at data gaps; outage windows are shaded
//! bands named in every legend; legends sit above the panels, outside the data.

pub mod allan;
mod attitude;
mod data;
mod draw;
mod errors;
mod height;
mod map;
mod outages;
mod panel;
mod route;

use crate::EvalError;
use crate::metrics::{EvalInput, Series};
use draw::err;
use plotters::prelude::*;
use std::ops::Range;
use std::path::{Path, PathBuf};
use strapnav_earth::Geodetic;
use strapnav_earth::geodesy::ned_difference;

/// What every figure needs: the inputs, the series and the navigation period.
struct Ctx<'a> {
    input: &'a EvalInput,
    series: &'a Series,
    /// First solution row that is not ALIGN.
    nav0: usize,
    /// The navigation period (s).
    x: Range<f64>,
    /// Compared with truth (else with GPS fixes).
    truth: bool,
    /// Where the route's metres are counted from.
    origin: Geodetic,
}

impl Ctx<'_> {
    /// East, north (m) of a point from the origin.
    fn en(&self, lat_deg: f64, lon_deg: f64) -> (f64, f64) {
        let d = ned_difference(&self.origin, &Geodetic::from_degrees(lat_deg, lon_deg, self.origin.h_m));
        (d.y, d.x)
    }

    /// What the errors are against, for titles.
    fn against(&self) -> &'static str {
        if self.truth { "truth" } else { "GPS fixes" }
    }
}

/// The files [`write_plots`] writes, in order.
pub const FILES: [&str; 6] =
    ["route.svg", "outages.svg", "errors.svg", "velocity_errors.svg", "attitude.svg", "height.svg"];

/// Write the plots into `dir` (route, outages, errors, velocity_errors, attitude, height);
/// returns the files written.
pub fn write_plots(input: &EvalInput, series: &Series, dir: &Path) -> Result<Vec<PathBuf>, EvalError> {
    std::fs::create_dir_all(dir).map_err(err(dir))?;
    let sol = &input.solution;
    let Some(nav0) = sol.iter().position(|r| r.mode != strapnav_io::Mode::Align) else {
        return Err(EvalError::NeverNavigates);
    };
    let (Some(&t0), Some(&t1)) = (series.t.first(), series.t.last()) else {
        return Err(EvalError::NoReference);
    };
    let origin = match input.truth.first() {
        Some(t) => Geodetic::from_degrees(t.lat_deg, t.lon_deg, t.h_m),
        None => Geodetic::from_degrees(sol[nav0].lat_deg, sol[nav0].lon_deg, sol[nav0].h_m),
    };
    let x = if t1 > t0 { t0..t1 } else { t0 - 1.0..t1 + 1.0 };
    let ctx = Ctx { input, series, nav0, x, truth: !input.truth.is_empty(), origin };
    type Figure = fn(&Ctx<'_>, &Path) -> Result<(), EvalError>;
    let figures: [Figure; 6] =
        [route::draw, outages::draw, errors::position, errors::velocity, attitude::draw, height::draw];
    let mut written = Vec::new();
    for (name, figure) in FILES.into_iter().zip(figures) {
        let path = dir.join(name);
        figure(&ctx, &path)?;
        written.push(path);
    }
    Ok(written)
}

/// A figure's SVG root of `size` px.
fn svg(path: &Path, size: (u32, u32)) -> draw::Area<'_> {
    SVGBackend::new(path, size).into_drawing_area()
}
