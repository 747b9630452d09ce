//! The plots: every file written, valid SVG, with the series it is meant to show; lines broken at
//! data gaps; an outlier reported in its panel, not drawn off the canvas.

mod common;

use common::{good, input, north_shift};
use std::path::PathBuf;
use strapnav_eval::plots::{FILES, write_plots};
use strapnav_eval::{EvalInput, evaluate};

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("strapnav-eval-plots-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Write the plots of `input` and read them back by name.
fn plots(name: &str, input: &EvalInput) -> Vec<(String, String)> {
    let (_, series) = evaluate(input).unwrap();
    let dir = temp(name);
    let written = write_plots(input, &series, &dir).unwrap();
    assert_eq!(written, FILES.iter().map(|f| dir.join(f)).collect::<Vec<_>>());
    let out = FILES.iter().map(|f| (f.to_string(), std::fs::read_to_string(dir.join(f)).unwrap())).collect();
    std::fs::remove_dir_all(&dir).unwrap();
    out
}

fn svg<'a>(all: &'a [(String, String)], name: &str) -> &'a str {
    &all.iter().find(|(n, _)| n == name).unwrap().1
}

#[test]
fn every_plot_is_an_svg_with_its_series() {
    let all = plots("all", &input(good));
    for (name, text) in &all {
        assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"), "{name}");
        assert!(text.contains("polyline"), "{name}: lines");
        assert!(text.contains("GPS outage") || name == "outages.svg", "{name}: outage bands in the legend");
    }
    let expect: [(&str, &[&str]); 6] = [
        (
            "route.svg",
            &["equal scales", "truth", "coloured by horizontal error", "GPS fixes", "check point", "CP1", "O1", "O2"],
        ),
        ("outages.svg", &["O1: 39.0–50.0 s", "O2: 69.0–75.0 s", "drift from the last fix", "error at the last fix"]),
        ("errors.svg", &["north error", "east error", "down error", "solution&apos;s ±2σ", "error (solution − truth)"]),
        ("velocity_errors.svg", &["vN error", "vE error", "vD error", "solution&apos;s ±2σ"]),
        ("attitude.svg", &["roll (deg)", "yaw error", "RMS 0.000 deg", "solution&apos;s ±2σ"]),
        ("height.svg", &["height error wrt start of navigation", "RMS 0.000 m", "absolute height error", "GPS fixes"]),
    ];
    // (the SVG escapes the apostrophe: &apos;)
    for (name, needles) in expect {
        for n in needles {
            assert!(svg(&all, name).contains(n), "{name}: {n}");
        }
    }
    for (name, text) in &all {
        assert!(!text.contains("beyond the axis"), "{name}: nothing is clipped, nothing is marked");
    }
}

#[test]
fn the_gps_height_breaks_at_each_outage() {
    let all = plots("gaps", &input(good));
    // GPS is drawn in grey, 1 px: one line per run of fixes (two gaps: three runs); the
    // legend's swatch is 2 px
    let runs = svg(&all, "height.svg").matches(r##"stroke="#828282" stroke-width="1""##).count();
    assert_eq!(runs, 3);
}

#[test]
fn an_outlier_is_reported_in_its_panel_and_stays_on_the_canvas() {
    // one 100 m north blunder at t = 30 s, within 1 cm elsewhere
    let all = plots(
        "outlier",
        &input(|t, s| {
            good(t, s);
            if (t - 30.0).abs() < 1e-9 {
                north_shift(s, 100.0);
            }
        }),
    );
    let errors = svg(&all, "errors.svg");
    assert!(errors.contains("1 sample beyond the axis, furthest 100.010 at 30.0 s"), "the blunder is named");
    assert!(errors.contains("beyond the axis (drawn at its edge)"), "and explained in the legend");
    // every coordinate stays inside the 1400 × 1050 canvas
    for pts in errors.split("points=\"").skip(1).map(|p| p.split('"').next().unwrap()) {
        for xy in pts.split_whitespace() {
            let (x, y) = xy.split_once(',').unwrap();
            let (x, y): (f64, f64) = (x.parse().unwrap(), y.parse().unwrap());
            assert!((0.0..=1400.0).contains(&x) && (0.0..=1050.0).contains(&y), "{xy}");
        }
    }
}

#[test]
fn without_truth_every_plot_is_still_written() {
    let mut i = input(good);
    i.truth.clear();
    let all = plots("no-truth", &i);
    assert!(svg(&all, "errors.svg").contains("error (solution − GPS fixes)"));
    assert!(svg(&all, "attitude.svg").contains("no truth.csv: no attitude error"));
    assert!(svg(&all, "outages.svg").contains("the track (no truth.csv: no error, no drift)"));
}
