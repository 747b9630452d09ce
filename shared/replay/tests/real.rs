//! A real car (comma2k19's example segment: a phone-class IMU, a u-blox at 10 Hz, a
//! magnetometer whose axes are not the IMU's): imported, solved at the defaults, compared with
//! the recording's reference pose — with GPS as recorded, and with 15 s outages cut into it.

use std::path::{Path, PathBuf};
use strapnav_earth::Geodetic;
use strapnav_earth::geodesy::{ned_difference, wrap_pi};
use strapnav_io::import::{Format, import};
use strapnav_io::{CsvReader, Dataset, GpsRow, Mode, SolutionRow, TruthRow};
use strapnav_nav::NavConfig;

fn recording() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/comma2k19-example")
}

fn read<R: strapnav_io::Record>(path: &Path) -> Vec<R> {
    CsvReader::<R>::open(path).unwrap().read_all().unwrap().0
}

/// Horizontal error (m) and yaw error (deg) of a row against the truth nearest in time.
fn error(truth: &[TruthRow], r: &SolutionRow) -> ([f64; 2], f64) {
    let i = truth.partition_point(|x| x.t < r.t).min(truth.len() - 1);
    let tr = &truth[i];
    let d = ned_difference(
        &Geodetic::from_degrees(tr.lat_deg, tr.lon_deg, tr.h_m),
        &Geodetic::from_degrees(r.lat_deg, r.lon_deg, r.h_m),
    );
    ([d.x, d.y], wrap_pi((r.yaw_deg - tr.yaw_deg).to_radians()).to_degrees())
}

fn solve_with(ds_dir: &Path, out: &Path, cfg: &NavConfig) -> (Vec<SolutionRow>, strapnav_nav::PipelineStats) {
    let ds = Dataset::open(ds_dir).unwrap();
    let date = ds.meta.date.unwrap();
    let s = strapnav_replay::solve(&ds, cfg, date, out, Default::default(), |_| {}).unwrap();
    (read(&out.join("solution.csv")), s.stats)
}

/// The forward and the smoothed solution's rows.
fn solve_smoothed(ds_dir: &Path, out: &Path, cfg: &NavConfig) -> (Vec<SolutionRow>, Vec<SolutionRow>) {
    let ds = Dataset::open(ds_dir).unwrap();
    let date = ds.meta.date.unwrap();
    let options = strapnav_replay::SolveOptions { smooth: true };
    let s = strapnav_replay::solve(&ds, cfg, date, out, options, |_| {}).unwrap();
    assert_eq!(s.smoothed.map(|m| m.failures), Some(0));
    (read(&out.join("solution.csv")), read(&out.join(strapnav_replay::SMOOTHED_FILE)))
}

fn solve(ds_dir: &Path, out: &Path) -> (Vec<SolutionRow>, strapnav_nav::PipelineStats) {
    solve_with(ds_dir, out, &NavConfig::default())
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// Drift RMS N, E and the worst drift (m) over the outage windows: the error minus the error
/// at the window's first row.
fn drift(truth: &[TruthRow], rows: &[SolutionRow], windows: &[(f64, f64)]) -> (f64, f64, f64) {
    let (mut dn, mut de, mut worst) = (Vec::new(), Vec::new(), 0.0f64);
    for (a, b) in windows {
        let inside: Vec<&SolutionRow> = rows.iter().filter(|r| r.t > *a && r.t < *b).collect();
        let [n0, e0] = error(truth, inside[0]).0;
        for r in &inside {
            let [n, e] = error(truth, r).0;
            dn.push(n - n0);
            de.push(e - e0);
            worst = worst.max((n - n0).hypot(e - e0));
        }
    }
    (rms(&dn), rms(&de), worst)
}

#[test]
fn a_real_car_navigates_at_the_defaults_and_bridges_15_s_outages() {
    let dir = std::env::temp_dir().join(format!("strapnav-real-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let ds = dir.join("dataset");
    let summary = import(Format::Comma2k19, &recording(), &ds, None).unwrap();
    assert_eq!((summary.imu_rows, summary.gps_rows, summary.truth_rows), (6256, 579, 1200));
    let truth: Vec<TruthRow> = read(&ds.join("truth.csv"));
    let first_t = read::<strapnav_io::ImuRow>(&ds.join("imu.csv"))[0].t;

    // as recorded: the car is moving from the first sample (no stop to align at)
    let (rows, stats) = solve(&ds, &dir.join("as-recorded"));
    let nav: Vec<&SolutionRow> = rows.iter().filter(|r| r.mode == Mode::Nav).collect();
    let nav_after = nav.first().map(|r| r.t - first_t).unwrap();
    let horizontal: Vec<f64> = nav.iter().map(|r| error(&truth, r).0).map(|[n, e]| n.hypot(e)).collect();
    let yaw: Vec<f64> = nav.iter().map(|r| error(&truth, r).1).collect();
    println!(
        "as recorded: NAV {nav_after:.1} s after the first sample, horizontal RMS {:.2} m, yaw RMS {:.2}° (the \
         reference is the camera's); magnetometer rows flagged {}",
        rms(&horizontal),
        rms(&yaw),
        stats.flagged[3]
    );
    assert!(nav_after <= 40.0);
    assert!(rms(&horizontal) < 2.5 && rms(&yaw) < 2.0);
    // its magnetometer does not read in the IMU's axes (dip −34° where the WMM says +61°):
    // flagged, not fused
    assert!(stats.flagged[3] * 2 > rows.len() as u64 && stats.ekf.mag_fused == 0);

    // two 15 s outages cut into it
    let windows = [(first_t + 15.0, first_t + 30.0), (first_t + 38.0, first_t + 53.0)];
    let cut = dir.join("outages");
    std::fs::create_dir_all(&cut).unwrap();
    for f in std::fs::read_dir(&ds).unwrap() {
        let p = f.unwrap().path();
        std::fs::copy(&p, cut.join(p.file_name().unwrap())).unwrap();
    }
    let gps: Vec<GpsRow> = read(&ds.join("gps.csv"));
    let ds_cut = Dataset::open(&cut).unwrap();
    let mut w = ds_cut.writer::<GpsRow>().unwrap();
    for g in gps.iter().filter(|g| !windows.iter().any(|(a, b)| g.t > *a && g.t < *b)) {
        w.write(g).unwrap();
    }
    w.finish().unwrap();
    let (rows, smoothed) = solve_smoothed(&cut, &dir.join("with-outages"), &NavConfig::default());
    let (dn, de, worst) = drift(&truth, &rows, &windows);
    let (sn, se, sworst) = drift(&truth, &smoothed, &windows);
    println!(
        "15 s outages: drift RMS N/E {dn:.2}/{de:.2} m, worst {worst:.2} m; smoothed {sn:.2}/{se:.2} m, worst \
         {sworst:.2} m"
    );
    assert!(worst < 10.0 && dn.hypot(de) < 4.0);
    // bridged from both ends
    assert!(sn.hypot(se) < 0.5 * dn.hypot(de) && sworst < worst);

    // the paper's filter on the same: no divergence (its PI magnetometer aiding must not steer
    // the attitude with the magnetometer that lies)
    let paper = NavConfig { filter: strapnav_nav::FilterKind::Paper, ..NavConfig::default() };
    let (rows, stats) = solve_with(&ds, &dir.join("paper"), &paper);
    let nav: Vec<&SolutionRow> = rows.iter().filter(|r| r.mode == Mode::Nav).collect();
    let horizontal: Vec<f64> = nav.iter().map(|r| error(&truth, r).0).map(|[n, e]| n.hypot(e)).collect();
    let yaw: Vec<f64> = nav.iter().map(|r| error(&truth, r).1).collect();
    let (rows_cut, _) = solve_with(&cut, &dir.join("paper-outages"), &paper);
    let (pn, pe, pworst) = drift(&truth, &rows_cut, &windows);
    println!(
        "paper filter: horizontal RMS {:.2} m, yaw RMS {:.2}°, GPS rejected {}; 15 s outages: drift RMS N/E \
         {pn:.2}/{pe:.2} m, worst {pworst:.2} m",
        rms(&horizontal),
        rms(&yaw),
        stats.ekf.gps_rejected
    );
    assert!(rms(&horizontal) < 2.5 && rms(&yaw) < 2.0 && stats.ekf.gps_rejected < 10);
    assert!(pworst < 15.0);
    let _ = std::fs::remove_dir_all(&dir);
}
