//! A solution's track for maps and GIS: GeoJSON (RFC 7946), KML 2.2, GPX 1.1. The track is
//! broken where the solution has a gap (no row for over a second) and marked where the mode
//! changes; rows are thinned to one per `every_s` seconds of event time (0: every row).
//!
//! Heights are WGS-84 ellipsoidal, as in `solution.csv`; GPX and KML readers may take them as
//! above sea level (off by the geoid height), so KML clamps the track to the ground.

use crate::RecordError;
use std::fmt::Write as _;
use std::path::Path;
use strapnav_io::{Mode, SolutionRow};

/// Export formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    GeoJson,
    Kml,
    Gpx,
}

impl Format {
    pub fn extension(self) -> &'static str {
        match self {
            Format::GeoJson => "geojson",
            Format::Kml => "kml",
            Format::Gpx => "gpx",
        }
    }
}

/// Rows farther apart than this (s) break the track.
const GAP_S: f64 = 1.0;

/// The track: segments of (t, lat°, lon°, h m), and the mode changes (t, lat°, lon°, mode).
struct Track {
    segments: Vec<Vec<(f64, f64, f64, f64)>>,
    changes: Vec<(f64, f64, f64, Mode)>,
}

fn track(rows: &[SolutionRow], every_s: f64) -> Track {
    let mut t = Track { segments: Vec::new(), changes: Vec::new() };
    let mut last_t = f64::NEG_INFINITY;
    let mut last_kept = f64::NEG_INFINITY;
    let mut mode: Option<Mode> = None;
    for r in rows {
        if !(r.lat_deg.is_finite() && r.lon_deg.is_finite() && r.h_m.is_finite()) {
            continue;
        }
        if mode != Some(r.mode) {
            t.changes.push((r.t, r.lat_deg, r.lon_deg, r.mode));
            mode = Some(r.mode);
        }
        let gap = r.t - last_t > GAP_S;
        last_t = r.t;
        if gap || t.segments.is_empty() {
            t.segments.push(Vec::new());
        } else if r.t - last_kept < every_s {
            continue;
        }
        last_kept = r.t;
        if let Some(seg) = t.segments.last_mut() {
            seg.push((r.t, r.lat_deg, r.lon_deg, r.h_m));
        }
    }
    t.segments.retain(|s| !s.is_empty());
    t
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The track of `rows` in `format`, named `name`.
pub fn render(rows: &[SolutionRow], format: Format, name: &str, every_s: f64) -> String {
    let t = track(rows, every_s);
    let mut s = String::new();
    match format {
        Format::GeoJson => {
            let mut features = Vec::new();
            let lines: Vec<serde_json::Value> =
                t.segments.iter().map(|seg| seg.iter().map(|p| serde_json::json!([p.2, p.1, p.3])).collect()).collect();
            let (t0, t1) = (
                t.segments.first().and_then(|s| s.first()).map_or(0.0, |p| p.0),
                t.segments.last().and_then(|s| s.last()).map_or(0.0, |p| p.0),
            );
            features.push(serde_json::json!({
                "type": "Feature",
                "geometry": { "type": "MultiLineString", "coordinates": lines },
                "properties": { "name": name, "t_start_s": t0, "t_end_s": t1, "height": "WGS-84 ellipsoidal (m)" },
            }));
            for (tc, lat, lon, mode) in &t.changes {
                features.push(serde_json::json!({
                    "type": "Feature",
                    "geometry": { "type": "Point", "coordinates": [lon, lat] },
                    "properties": { "mode": mode.as_str(), "t_s": tc },
                }));
            }
            let fc = serde_json::json!({ "type": "FeatureCollection", "features": features });
            s = serde_json::to_string_pretty(&fc).unwrap_or_default();
        }
        Format::Kml => {
            let _ = writeln!(s, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
            let _ = writeln!(s, r#"<kml xmlns="http://www.opengis.net/kml/2.2">"#);
            let _ = writeln!(s, "<Document><name>{}</name>", escape(name));
            let _ = writeln!(s, "<Placemark><name>track</name><MultiGeometry>");
            for seg in &t.segments {
                let _ = write!(s, "<LineString><altitudeMode>clampToGround</altitudeMode><coordinates>");
                for p in seg {
                    let _ = write!(s, "{:.8},{:.8},{:.3} ", p.2, p.1, p.3);
                }
                let _ = writeln!(s, "</coordinates></LineString>");
            }
            let _ = writeln!(s, "</MultiGeometry></Placemark>");
            for (tc, lat, lon, mode) in &t.changes {
                let _ = writeln!(
                    s,
                    "<Placemark><name>{} at {tc:.2} s</name><Point><coordinates>{lon:.8},{lat:.8}</coordinates></Point></Placemark>",
                    mode.as_str()
                );
            }
            let _ = writeln!(s, "</Document></kml>");
        }
        Format::Gpx => {
            let _ = writeln!(s, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
            let _ = writeln!(s, r#"<gpx version="1.1" creator="strapnav" xmlns="http://www.topografix.com/GPX/1/1">"#);
            for (tc, lat, lon, mode) in &t.changes {
                let _ = writeln!(
                    s,
                    r#"<wpt lat="{lat:.8}" lon="{lon:.8}"><name>{} at {tc:.2} s</name></wpt>"#,
                    mode.as_str()
                );
            }
            let _ = writeln!(s, "<trk><name>{}</name><desc>ele: WGS-84 ellipsoidal height (m)</desc>", escape(name));
            for seg in &t.segments {
                let _ = writeln!(s, "<trkseg>");
                for p in seg {
                    let _ = writeln!(s, r#"<trkpt lat="{:.8}" lon="{:.8}"><ele>{:.3}</ele></trkpt>"#, p.1, p.2, p.3);
                }
                let _ = writeln!(s, "</trkseg>");
            }
            let _ = writeln!(s, "</trk></gpx>");
        }
    }
    s
}

/// Write the track of `rows` to `path`.
pub fn write(rows: &[SolutionRow], format: Format, name: &str, every_s: f64, path: &Path) -> Result<(), RecordError> {
    std::fs::write(path, render(rows, format, name, every_s))
        .map_err(|source| RecordError::Io { path: path.into(), error: source })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t: f64, mode: Mode) -> SolutionRow {
        SolutionRow {
            t,
            lat_deg: 44.0 + t * 1e-5,
            lon_deg: 20.0,
            h_m: 100.0,
            vel_ned_m_s: [0.0; 3],
            roll_deg: 0.0,
            pitch_deg: 0.0,
            yaw_deg: 0.0,
            mode,
            std_ned_m: [None; 3],
            std_vel_ned_m_s: [None; 3],
            std_att_deg: [None; 3],
            faults: 0,
        }
    }

    #[test]
    fn the_track_is_thinned_broken_at_gaps_and_marked_at_mode_changes() {
        let mut rows: Vec<SolutionRow> = (0..300).map(|k| row(k as f64 * 0.01, Mode::Align)).collect();
        rows.extend((300..500).map(|k| row(k as f64 * 0.01, Mode::Nav)));
        // 5 s without a row, then on
        rows.extend((1000..1100).map(|k| row(k as f64 * 0.01, Mode::Outage)));
        let t = track(&rows, 1.0);
        assert_eq!(t.segments.len(), 2);
        assert_eq!(t.segments[0].iter().map(|p| p.0.round() as i64).collect::<Vec<_>>(), vec![0, 1, 2, 3, 4]);
        assert_eq!(t.changes.iter().map(|c| c.3).collect::<Vec<_>>(), vec![Mode::Align, Mode::Nav, Mode::Outage]);
        let all = track(&rows, 0.0);
        assert_eq!(all.segments.iter().map(Vec::len).sum::<usize>(), rows.len());
    }

    #[test]
    fn each_format_names_its_points_lon_lat_as_its_standard_says() {
        let rows: Vec<SolutionRow> = (0..3).map(|k| row(k as f64, Mode::Nav)).collect();
        let g: serde_json::Value = serde_json::from_str(&render(&rows, Format::GeoJson, "a & b", 0.0)).unwrap();
        assert_eq!(g["features"][0]["geometry"]["coordinates"][0][0], serde_json::json!([20.0, 44.0, 100.0]));
        let k = render(&rows, Format::Kml, "a & b", 0.0);
        assert!(k.contains("<name>a &amp; b</name>") && k.contains("20.00000000,44.00000000,100.000 "), "{k}");
        let x = render(&rows, Format::Gpx, "a", 0.0);
        assert!(x.contains(r#"<trkpt lat="44.00000000" lon="20.00000000"><ele>100.000</ele></trkpt>"#), "{x}");
    }
}
