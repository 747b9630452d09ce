//! A recording whose time stamps come late: the configured latency is taken out before the
//! inputs merge, so the solution is the one of a recording stamped on time.

use std::path::Path;
use strapnav_earth::Geodetic;
use strapnav_earth::geodesy::ned_difference;
use strapnav_io::{CsvReader, Dataset, Mode, SolutionRow};
use strapnav_nav::NavConfig;
use strapnav_sim::Scenario;

/// Horizontal position error RMS of the NAV rows (m).
fn nav_rms(ds: &Dataset, solution: &Path) -> f64 {
    let (truth, _) = ds.truth().unwrap().expect("a simulated dataset has its truth").read_all().unwrap();
    let (rows, _) = CsvReader::<SolutionRow>::open(solution).unwrap().read_all().unwrap();
    let mut sum = 0.0;
    let mut n = 0usize;
    for r in rows.iter().filter(|r| r.mode == Mode::Nav) {
        let i = truth.partition_point(|x| x.t < r.t - 1e-6).min(truth.len() - 1);
        let tr = &truth[i];
        let d = ned_difference(
            &Geodetic::from_degrees(tr.lat_deg, tr.lon_deg, tr.h_m),
            &Geodetic::from_degrees(r.lat_deg, r.lon_deg, r.h_m),
        );
        sum += d.x * d.x + d.y * d.y;
        n += 1;
    }
    (sum / n.max(1) as f64).sqrt()
}

#[test]
fn a_gps_stamped_late_is_taken_back_by_its_configured_latency() {
    let dir = std::env::temp_dir().join(format!("strapnav-latency-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let s = Scenario::paper();
    let on_time = dir.join("on-time");
    strapnav_sim::write_dataset(&s, 5, &on_time, |_, _| {}).unwrap();
    // the same recording with every GPS stamp 0.2 s late (a receiver's transport delay)
    let late = dir.join("late");
    std::fs::create_dir_all(&late).unwrap();
    for f in std::fs::read_dir(&on_time).unwrap() {
        let p = f.unwrap().path();
        std::fs::copy(&p, late.join(p.file_name().unwrap())).unwrap();
    }
    let gps = std::fs::read_to_string(on_time.join("gps.csv")).unwrap();
    let shifted: Vec<String> = gps
        .lines()
        .enumerate()
        .map(|(i, l)| match (i, l.split_once(',')) {
            (0, _) | (_, None) => l.to_string(),
            (_, Some((t, rest))) => format!("{},{rest}", t.parse::<f64>().unwrap() + 0.2),
        })
        .collect();
    std::fs::write(late.join("gps.csv"), shifted.join("\n") + "\n").unwrap();

    let solve_offset = |ds_dir: &Path, cfg: &NavConfig, name: &str| {
        let ds = Dataset::open(ds_dir).unwrap();
        let out = dir.join(name);
        let summary = strapnav_replay::solve(&ds, cfg, s.scenario.date, &out, Default::default(), |_| {}).unwrap();
        (nav_rms(&ds, &out.join("solution.csv")), summary.stats.ekf.gps_time_offset_s)
    };
    let solve = |ds_dir: &Path, cfg: &NavConfig, name: &str| solve_offset(ds_dir, cfg, name).0;
    let cfg = NavConfig::default();
    let (reference, offset_on_time) = solve_offset(&on_time, &cfg, "reference");
    // at the defaults the filter estimates the offset
    let (estimated, offset_late) = solve_offset(&late, &cfg, "estimated");
    let mut trusted = cfg.clone();
    trusted.gps.time_offset_sigma_s = 0.0;
    let ignored = solve(&late, &trusted, "ignored");
    trusted.gps.latency_s = 0.2;
    let taken_out = solve(&late, &trusted, "taken-out");
    println!(
        "NAV horizontal RMS: stamped on time {reference:.3} m, 0.2 s late {ignored:.3} m (stamps trusted), \
         {estimated:.3} m (offset estimated), latency configured {taken_out:.3} m"
    );
    assert!(ignored > 1.3 * reference, "a 0.2 s late GPS should hurt: {ignored:.3} vs {reference:.3} m");
    println!("offset estimated: {offset_on_time:.3} s stamped on time, {offset_late:.3} s stamped 0.2 s late");
    assert!(estimated < 1.1 * reference, "the offset estimated: {estimated:.3} vs {reference:.3} m");
    assert!((offset_late - 0.2).abs() < 0.1 && offset_on_time.abs() < 0.03);
    assert!(taken_out < 1.1 * reference, "{taken_out:.3} vs {reference:.3} m");
    let _ = std::fs::remove_dir_all(&dir);
}
