//! A run's recording as the field's tools read it: `OUT/run.mcap` opened with the official
//! MCAP Python reader, every channel with its schema, messages validated with `jsonschema`
//! (Foxglove's LocationFix and PoseInFrame against Foxglove's own published schemas), the
//! same `solution.csv` from the recording as from the recorder's log, and the exports for maps.

use std::process::Command;
use strapnav_msgs::topics;
use strapnav_system_tests::{Run, root, strapnav_cmd};

const DRIVE: &str = "tests/profiles/drive.toml";

fn python_mcap() {
    let probe = Command::new("python3").args(["-c", "import mcap, jsonschema"]).output();
    assert!(
        probe.as_ref().is_ok_and(|o| o.status.success()),
        "python3 with the MCAP reader and jsonschema is needed: pip install mcap jsonschema ({probe:?})"
    );
}

#[test]
fn a_run_is_recorded_as_mcap_that_independent_tools_read_and_foxglove_s_schemas_accept() {
    python_mcap();
    let (out, _, done) = Run::complete("mcap", DRIVE, &["--fast"]);
    assert!(done.status.success(), "{}", done.stderr);
    assert!(
        done.stderr.contains("(recording: run.mcap)") || done.stdout.contains("(recording: run.mcap)"),
        "{}",
        done.stderr
    );
    let mcap = out.join("run.mcap");
    let got = Command::new("python3")
        .arg(root().join("tests/clients/check_mcap.py"))
        .arg(&mcap)
        .arg("--foxglove")
        .arg(root().join("tests/data/foxglove"))
        .output()
        .expect("python3 runs"); // ok: test
    let text = String::from_utf8_lossy(&got.stdout).to_string();
    assert!(got.status.success(), "{text}\n{}", String::from_utf8_lossy(&got.stderr));
    let report: serde_json::Value = serde_json::from_str(&text).expect("one JSON object"); // ok: test
    assert_eq!(report["invalid"], 0, "{}", report["first_invalid"]);
    let channels = &report["channels"];
    // every topic of the run with data, its type as the schema's name
    for (topic, schema) in [
        (topics::IMU, "strapnav::ImuSample::v1"),
        (topics::GPS, "strapnav::GpsFix::v1"),
        (topics::BARO, "strapnav::BaroSample::v1"),
        (topics::MAG, "strapnav::MagSample::v1"),
        (topics::INS, "strapnav::InsState::v2"),
        (topics::EKF, "strapnav::EkfOutput::v4"),
        (topics::SOLUTION, "strapnav::NavSolution::v3"),
        (topics::MODE, "strapnav::ModeChange::v1"),
        ("/strapnav/location", "foxglove.LocationFix"),
        ("/strapnav/pose", "foxglove.PoseInFrame"),
    ] {
        let c = &channels[topic];
        assert_eq!(c["schema"], schema, "{topic}: {c}");
        assert_eq!((c["schema_encoding"].as_str(), c["message_encoding"].as_str()), (Some("jsonschema"), Some("json")));
        assert!(c["count"].as_u64().unwrap_or(0) > 0 && c["validated"].as_u64().unwrap_or(0) > 0, "{topic}: {c}");
    }
    // one location and one pose per solution with a position; every Foxglove message validated
    let rows = strapnav_system_tests::solution(&out.join("solution.csv"));
    let positioned = rows.iter().filter(|r| r.lat_deg.is_finite()).count() as u64;
    for t in ["/strapnav/location", "/strapnav/pose"] {
        assert_eq!(channels[t]["count"].as_u64(), Some(positioned), "{t}");
        assert_eq!(channels[t]["validated"].as_u64(), Some(positioned), "{t}");
    }
    assert_eq!(channels[topics::SOLUTION]["count"].as_u64(), Some(rows.len() as u64));
    assert_eq!(report["metadata"]["strapnav.run"]["name"], "drive", "{}", report["metadata"]);
    assert_eq!(report["attachments"], serde_json::json!(["run.toml"]));

    // solution.csv from the recording is solution.csv from the recorder's log, byte for byte
    let from_log = out.join("from-log.csv");
    let e = strapnav_cmd(&[
        "export",
        &out.join("messages.log").display().to_string(),
        "--format",
        "csv",
        "--out",
        &from_log.display().to_string(),
    ]);
    assert!(e.status.success(), "{}", e.stderr);
    assert_eq!(std::fs::read(&from_log).ok(), std::fs::read(out.join("solution.csv")).ok());
}

#[test]
fn a_run_exports_to_maps_and_a_log_converts_to_a_recording() {
    let (out, _, done) = Run::complete("exports", DRIVE, &["--fast"]);
    assert!(done.status.success(), "{}", done.stderr);
    let dir = out.display().to_string();
    for (format, file, marks) in [
        ("geojson", "track.geojson", &["\"FeatureCollection\"", "\"MultiLineString\"", "\"ALIGN\""][..]),
        ("kml", "track.kml", &["<LineString>", "<Placemark><name>NAV at "][..]),
        ("gpx", "track.gpx", &["<trkseg>", "<trkpt lat=\"44.78"][..]),
    ] {
        let e = strapnav_cmd(&["export", &dir, "--format", format]);
        assert!(e.status.success(), "{format}: {}", e.stderr);
        let text = std::fs::read_to_string(out.join(file)).unwrap_or_default();
        for m in marks {
            assert!(text.contains(m), "{format}: no {m} in {}", &text[..text.len().min(400)]);
        }
    }
    let g: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("track.geojson")).unwrap_or_default()).expect("GeoJSON"); // ok: test
    let first = &g["features"][0]["geometry"]["coordinates"][0][0];
    assert!(
        (first[0].as_f64().unwrap_or(0.0) - 20.45).abs() < 0.05
            && (first[1].as_f64().unwrap_or(0.0) - 44.79).abs() < 0.05,
        "lon, lat: {first}"
    );

    // a log (a crashed launcher's) converts to the same recording the run made
    let again = out.join("again.mcap");
    let e = strapnav_cmd(&[
        "export",
        &out.join("messages.log").display().to_string(),
        "--format",
        "mcap",
        "--out",
        &again.display().to_string(),
    ]);
    assert!(e.status.success(), "{}", e.stderr);
    let csv = out.join("again.csv");
    let e =
        strapnav_cmd(&["export", &again.display().to_string(), "--format", "csv", "--out", &csv.display().to_string()]);
    assert!(e.status.success(), "{}", e.stderr);
    assert_eq!(std::fs::read(&csv).ok(), std::fs::read(out.join("solution.csv")).ok());

    // mistakes are named
    let e = strapnav_cmd(&["export", &dir, "--format", "shp"]);
    assert!(!e.status.success() && e.stderr.contains("expected csv, kml, gpx, geojson or mcap"), "{}", e.stderr);
    let e = strapnav_cmd(&["export", "/nonexistent/run", "--format", "csv"]);
    assert!(!e.status.success() && e.stderr.contains("no such file or directory"), "{}", e.stderr);
    let e = strapnav_cmd(&["export", &out.join("run.mcap").display().to_string(), "--format", "mcap"]);
    assert!(!e.status.success() && e.stderr.contains("already a recording"), "{}", e.stderr);
}

#[test]
fn a_recording_played_through_a_new_run_navigates_as_the_recorded_one_did() {
    let (out, _, done) = Run::complete("play-src", DRIVE, &["--fast"]);
    assert!(done.status.success(), "{}", done.stderr);
    let again = strapnav_system_tests::out_dir("play-again");
    let played = strapnav_cmd(&[
        "play",
        &out.join("run.mcap").display().to_string(),
        "--fast",
        "--out",
        &again.display().to_string(),
    ]);
    assert!(played.status.success(), "{}\n{}", played.stdout, played.stderr);
    assert!(played.stdout.contains(": 16000 IMU, "), "{}", played.stdout);
    let (a, b) = (
        strapnav_system_tests::solution(&out.join("solution.csv")),
        strapnav_system_tests::solution(&again.join("solution.csv")),
    );
    assert_eq!(a.len(), b.len());
    // the same samples at the same times through the same configuration: the same navigation,
    // up to the GPS's degrees↔radians rounding (below a nanometre)
    let mut worst: f64 = 0.0;
    for (x, y) in a.iter().zip(&b) {
        assert_eq!((x.t, x.mode), (y.t, y.mode));
        let dn = (x.lat_deg - y.lat_deg).to_radians() * 6.4e6;
        let de = (x.lon_deg - y.lon_deg).to_radians() * 6.4e6 * x.lat_deg.to_radians().cos();
        if dn.is_finite() && de.is_finite() {
            worst = worst.max(dn.hypot(de)).max((x.h_m - y.h_m).abs());
        }
    }
    assert!(worst < 1e-3, "the played run is {worst} m off the recorded one");
    let _ = std::fs::remove_dir_all(&again);
}
