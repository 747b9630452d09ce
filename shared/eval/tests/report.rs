//! The report's verdicts, table and JSON: a solution that meets every target passes every
//! figure; an injected error beyond one target fails exactly that figure.

mod common;

use common::{good, input, shift};
use strapnav_eval::{Report, evaluate};

fn report(f: impl Fn(f64, &mut strapnav_io::SolutionRow)) -> Report {
    evaluate(&input(f)).unwrap().0
}

#[test]
fn a_solution_meeting_every_target_passes_every_figure() {
    let r = report(good);
    let v = r.verdict();
    assert_eq!(v.pass, Some(true), "{v:?}");
    assert!(v.failed.is_empty() && v.no_data.is_empty(), "{v:?}");
    let judged: Vec<_> = r.figures().into_iter().filter(|f| f.has_target()).collect();
    assert_eq!(judged.len(), 5);
    assert!(judged.iter().all(|f| f.pass() == Some(true)));
    let inside = r.consistency.position.unwrap();
    assert!((inside.n - 855.0 / 901.0).abs() < 1e-12, "19 rows of 20: {}", inside.n);
    let table = r.table();
    assert_eq!(table.matches("✓ pass").count(), 7, "six rows and the verdict:\n{table}");
    assert!(!table.contains("FAIL"), "{table}");
}

/// An error beyond one target, from the passing solution: only that figure's axis fails.
#[test]
fn an_error_beyond_one_target_fails_exactly_that_figure() {
    type Inject = fn(f64, &mut strapnav_io::SolutionRow);
    let cases: [(&str, Inject, &str); 6] = [
        // a ramp from 0 to 1 m over the navigation period: RMS 1/√3 = 0.58 m > 0.32 m
        ("height_rel_rms_m", |t, s| shift(s, [0.0, 0.0, -(t - 10.0) / 90.0]), "✗ FAIL"),
        ("velocity_rms_gps_m_s.d", |_, s| s.vel_ned_m_s[2] += 0.02, "✗ FAIL"),
        ("velocity_rms_gps_m_s.e", |_, s| s.vel_ned_m_s[1] += 0.03, "✗ FAIL vE"),
        // 0.2 m/s east from each outage's last fix: RMS 1.09 m > 0.83 m
        (
            "drift_rms_outage_m.e",
            |t, s| {
                let from = if t > 39.0 && t < 50.0 {
                    39.0
                } else if t > 69.0 && t < 75.0 {
                    69.0
                } else {
                    t
                };
                shift(s, [0.0, 0.2 * (t - from), 0.0]);
            },
            "✗ FAIL E",
        ),
        ("attitude_rms_deg.yaw", |_, s| s.yaw_deg = (s.yaw_deg + 0.5).rem_euclid(360.0), "✗ FAIL yaw"),
        // an over-confident north σ: the 1 cm error lies outside ±2 mm on every row
        ("position_inside_2sigma.n", |_, s| s.std_ned_m[0] = Some(0.001), "✗ FAIL N"),
    ];
    for (failing, inject, verdict) in cases {
        let r = report(|t, s| {
            good(t, s);
            inject(t, s);
        });
        let v = r.verdict();
        assert_eq!(v.failed, vec![failing.to_string()], "{failing}: {v:?}");
        assert_eq!(v.pass, Some(false));
        let table = r.table();
        let key = failing.split('.').next().unwrap();
        let f = r.figures().into_iter().find(|f| f.key == key).unwrap();
        assert_eq!(f.pass(), Some(false), "{failing}");
        assert_eq!(table.matches("✗ FAIL").count(), 2, "one row and the verdict:\n{table}");
        assert!(table.lines().any(|l| l.ends_with(verdict)), "{failing}: {verdict}\n{table}");
    }
}

#[test]
fn the_table_keeps_its_lines_and_explains_the_outage_columns() {
    let table = report(good).table();
    for line in [
        "height error wrt start of navigation",
        "vN / vE error with GPS",
        "verdict",
        "drift: the position error minus the error at the outage's last fix",
        "OUTAGE rows: rows marked OUTAGE / rows inside the window",
        "1.5 s of rows are still NAV by design",
    ] {
        assert!(table.contains(line), "{line}:\n{table}");
    }
}

#[test]
fn without_truth_the_figures_that_need_it_say_so() {
    let mut i = input(good);
    i.truth.clear();
    let r = evaluate(&i).unwrap().0;
    let v = r.verdict();
    assert_eq!(v.no_data, ["drift_rms_outage_m", "attitude_rms_deg", "position_inside_2sigma"]);
    assert_eq!(v.pass, Some(true), "the rest is judged: {v:?}");
    let table = r.table();
    assert_eq!(table.matches("n/a (no truth.csv").count(), 3, "{table}");
    let json: serde_json::Value = serde_json::from_str(&r.to_json()).unwrap();
    let att = &json["figures"]["attitude_rms_deg"];
    assert!(att["value"].is_null() && att["pass"].is_null(), "{att:#}");
    assert!(att["no_data"].as_str().unwrap().contains("no truth.csv"));
    assert!(att["target"]["yaw"]["max"].is_number(), "the target stands without data");
}

/// The JSON alone says what each number is: value, paper, target, unit, pass for every figure.
#[test]
fn the_json_is_self_describing() {
    let r = report(|t, s| {
        good(t, s);
        s.vel_ned_m_s[1] += 0.03;
    });
    let json: serde_json::Value = serde_json::from_str(&r.to_json()).unwrap();
    let figures = json["figures"].as_object().unwrap();
    assert_eq!(figures.len(), r.figures().len());
    for (key, f) in figures {
        for field in ["description", "unit", "value", "paper", "target", "pass", "no_data"] {
            assert!(f.get(field).is_some(), "{key}.{field}");
        }
        assert!(f["description"].as_str().is_some_and(|d| d.len() > 20), "{key}");
        if f["target"].is_null() {
            assert!(f["pass"].is_null(), "{key}: no target, no verdict");
            continue;
        }
        // per-axis figures: value, target and pass are keyed by the same axes
        match &f["value"] {
            serde_json::Value::Object(v) => {
                let axes = |x: &serde_json::Value| x.as_object().unwrap().keys().cloned().collect::<Vec<_>>();
                assert_eq!(axes(&f["target"]), axes(&f["value"]), "{key}");
                assert_eq!(axes(&f["pass"]), axes(&f["value"]), "{key}");
                assert!(v.values().all(|x| x.is_number()), "{key}");
                assert!(f["pass"].as_object().unwrap().values().all(|p| p.is_boolean()), "{key}");
            }
            v => {
                assert!(v.is_number() && f["pass"].is_boolean(), "{key}");
                assert!(f["target"]["max"].is_number(), "{key}");
            }
        }
    }
    let vel = &figures["velocity_rms_gps_m_s"];
    assert_eq!(vel["value"]["e"], r.velocity_rms_gps_m_s.e);
    assert_eq!(vel["paper"]["e"], 0.042);
    assert_eq!(vel["target"]["e"]["max"], 0.021);
    assert_eq!(vel["pass"], serde_json::json!({"n": true, "e": false, "d": true}));
    assert_eq!(json["verdict"]["failed"], serde_json::json!(["velocity_rms_gps_m_s.e"]));
    assert_eq!(figures["position_inside_2sigma"]["target"]["n"], serde_json::json!({"min": 0.9, "max": 0.995}));
    let att = figures["attitude_rms_deg"]["value"].as_object().unwrap();
    assert_eq!(att.keys().collect::<Vec<_>>(), ["pitch", "roll", "yaw"], "(serde_json::Value sorts keys)");
    let m = &r.mode_rows;
    assert_eq!(
        json["mode_rows"],
        serde_json::json!({"ALIGN": m.align, "NAV": m.nav, "OUTAGE": m.outage, "FAULT": m.fault})
    );
    assert_eq!((m.align, m.nav), (100, 901), "10 s of ALIGN at 10 Hz, then NAV");
    let end = &json["outages"][1]["end_drift_m"];
    assert!(end["n"].is_number() && end["e"].is_number() && end["d"].is_number(), "{end}");
    assert_eq!(json["checkpoints"][0]["error_m"]["n"], r.checkpoints[0].error_m.n);
    let defs = json["definitions"].as_object().unwrap();
    for k in ["reference", "navigation", "figures", "verdict", "mode_rows", "drift", "outages", "checkpoints"] {
        assert!(defs.contains_key(k), "definition of {k}");
    }
}
