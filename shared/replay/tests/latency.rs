//! A recording whose time stamps come late: the configured latency is taken out before the
//! inputs merge, so the solution is the one of a recording stamped on time.

use std::path::{Path, PathBuf};
use strapnav_earth::Geodetic;
use strapnav_earth::geodesy::ned_difference;
use strapnav_io::{CsvReader, Dataset, Mode, SolutionRow};
use strapnav_nav::NavConfig;
use strapnav_sim::Scenario;

/// Horizontal position error RMS of the rows in `modes` (m).
fn rms_of(ds: &Dataset, solution: &Path, modes: &[Mode]) -> f64 {
    figures_of(ds, solution, modes).0
}

/// Of the rows in `modes`: the horizontal position error RMS (m), and the share of the north
/// and east errors inside the rows' ±2σ.
fn figures_of(ds: &Dataset, solution: &Path, modes: &[Mode]) -> (f64, f64) {
    let (truth, _) = ds.truth().unwrap().expect("a simulated dataset has its truth").read_all().unwrap();
    let (rows, _) = CsvReader::<SolutionRow>::open(solution).unwrap().read_all().unwrap();
    let (mut sum, mut inside) = (0.0, 0usize);
    let mut n = 0usize;
    for r in rows.iter().filter(|r| modes.contains(&r.mode)) {
        let i = truth.partition_point(|x| x.t < r.t - 1e-6).min(truth.len() - 1);
        let tr = &truth[i];
        let d = ned_difference(
            &Geodetic::from_degrees(tr.lat_deg, tr.lon_deg, tr.h_m),
            &Geodetic::from_degrees(r.lat_deg, r.lon_deg, r.h_m),
        );
        sum += d.x * d.x + d.y * d.y;
        let within = |e: f64, s: Option<f64>| s.is_some_and(|s| e.abs() <= 2.0 * s);
        inside += usize::from(within(d.x, r.std_ned_m[0])) + usize::from(within(d.y, r.std_ned_m[1]));
        n += 1;
    }
    ((sum / n.max(1) as f64).sqrt(), inside as f64 / (2 * n.max(1)) as f64)
}

/// A copy of the dataset `from` in `to` with the stamps of `files` `by` seconds late.
fn late_copy(from: &Path, to: &Path, files: &[&str], by: f64) {
    std::fs::create_dir_all(to).unwrap();
    for f in std::fs::read_dir(from).unwrap() {
        let p = f.unwrap().path();
        std::fs::copy(&p, to.join(p.file_name().unwrap())).unwrap();
    }
    for name in files {
        let text = std::fs::read_to_string(from.join(name)).unwrap();
        let shifted: Vec<String> = text
            .lines()
            .enumerate()
            .map(|(i, l)| match (i, l.split_once(',')) {
                (0, _) | (_, None) => l.to_string(),
                (_, Some((t, rest))) => format!("{:.6},{rest}", t.parse::<f64>().unwrap() + by),
            })
            .collect();
        std::fs::write(to.join(name), shifted.join("\n") + "\n").unwrap();
    }
}

/// The paper drive simulated with `seed`: on time in `on-time/`, and in `late/` with the stamps
/// of `files` 0.2 s late, in a folder of the test's own. Solves go into it beside them.
struct Late {
    dir: PathBuf,
    date: strapnav_earth::magnetic::CivilDate,
}

impl Late {
    fn new(tag: &str, seed: u64, files: &[&str]) -> Self {
        let dir = std::env::temp_dir().join(format!("strapnav-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let s = Scenario::paper();
        strapnav_sim::write_dataset(&s, seed, &dir.join("on-time"), |_, _| {}).unwrap();
        late_copy(&dir.join("on-time"), &dir.join("late"), files, 0.2);
        Self { dir, date: s.scenario.date }
    }

    /// Solve the dataset `ds` (`on-time` or `late`) with `cfg` into `name`: the horizontal RMS
    /// of the rows in `modes` and the GPS time offset the filter found.
    fn solve(&self, ds: &str, cfg: &NavConfig, name: &str, modes: &[Mode]) -> (f64, f64) {
        let ds = Dataset::open(&self.dir.join(ds)).unwrap();
        let out = self.dir.join(name);
        let summary = strapnav_replay::solve(&ds, cfg, self.date, &out, Default::default(), |_| {}).unwrap();
        (rms_of(&ds, &out.join("solution.csv"), modes), summary.stats.ekf.gps_time_offset_s)
    }

    /// Solve and smooth `ds` with `cfg` into `name`: [`figures_of`] the forward and the
    /// smoothed rows in `modes`.
    fn smoothed(&self, ds: &str, cfg: &NavConfig, name: &str, modes: &[Mode]) -> ((f64, f64), (f64, f64)) {
        let ds = Dataset::open(&self.dir.join(ds)).unwrap();
        let out = self.dir.join(name);
        let options = strapnav_replay::SolveOptions { smooth: true };
        strapnav_replay::solve(&ds, cfg, self.date, &out, options, |_| {}).unwrap();
        let smoothed = out.join(strapnav_replay::SMOOTHED_FILE);
        (figures_of(&ds, &out.join("solution.csv"), modes), figures_of(&ds, &smoothed, modes))
    }
}

impl Drop for Late {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

#[test]
fn a_gps_stamped_late_is_taken_back_by_its_configured_latency() {
    // every GPS stamp 0.2 s late (a receiver's transport delay)
    let run = Late::new("latency", 5, &["gps.csv"]);
    let nav = [Mode::Nav];
    let cfg = NavConfig::default();
    let (reference, offset_on_time) = run.solve("on-time", &cfg, "reference", &nav);
    // at the defaults the filter estimates the offset
    let (estimated, offset_late) = run.solve("late", &cfg, "estimated", &nav);
    let mut trusted = cfg.clone();
    trusted.gps.time_offset_sigma_s = 0.0;
    let (ignored, _) = run.solve("late", &trusted, "ignored", &nav);
    trusted.gps.latency_s = 0.2;
    let (taken_out, _) = run.solve("late", &trusted, "taken-out", &nav);
    println!(
        "NAV horizontal RMS: stamped on time {reference:.3} m, 0.2 s late {ignored:.3} m (stamps trusted), \
         {estimated:.3} m (offset estimated), latency configured {taken_out:.3} m"
    );
    assert!(ignored > 1.2 * reference, "a 0.2 s late GPS should hurt: {ignored:.3} vs {reference:.3} m");
    println!("offset estimated: {offset_on_time:.3} s stamped on time, {offset_late:.3} s stamped 0.2 s late");
    assert!(estimated < 1.1 * reference, "the offset estimated: {estimated:.3} vs {reference:.3} m");
    assert!((offset_late - 0.2).abs() < 0.1 && offset_on_time.abs() < 0.03);
    assert!(taken_out < 1.1 * reference, "{taken_out:.3} vs {reference:.3} m");
}

/// A logger that stamps what it reads from the IMU (and the barometer and magnetometer on the
/// same bus) late, beside a GPS stamped at its measurement: the filter finds the IMU's clock
/// behind, and the solution is put on the GPS's (the earlier clock: a latency is never
/// negative), so it matches a truth on the GPS's time as the on-time recording does.
#[test]
fn an_imu_logged_late_puts_the_solution_on_the_gps_clock() {
    let run = Late::new("imu-latency", 6, &["imu.csv", "baro.csv", "mag.csv"]);
    let navigating = [Mode::Nav, Mode::Outage];
    let cfg = NavConfig::default();
    let (reference, _) = run.solve("on-time", &cfg, "reference", &navigating);
    let (estimated, offset) = run.solve("late", &cfg, "estimated", &navigating);
    let mut trusted = cfg.clone();
    trusted.gps.time_offset_sigma_s = 0.0;
    let (ignored, _) = run.solve("late", &trusted, "ignored", &navigating);
    println!(
        "horizontal RMS, NAV and OUTAGE: on time {reference:.3} m, IMU 0.2 s late {ignored:.3} m (stamps \
         trusted), {estimated:.3} m (offset estimated: {offset:.3} s)"
    );
    assert!(ignored > 1.15 * reference, "a 0.2 s late IMU should hurt: {ignored:.3} vs {reference:.3} m");
    // the estimate is short of the truth (regressed on one sample's acceleration, which
    // vibration shakes), but the solution is put on the GPS's clock by the estimate the
    // filter fused the positions with, so its positions follow
    assert!(offset < -0.1 && offset > -0.3, "the IMU's clock 0.2 s behind the GPS's, found {offset:.3} s");
    assert!(estimated < 1.1 * reference, "the offset estimated: {estimated:.3} vs {reference:.3} m");

    // smoothed, the rows are led by the smoothed offset: as close and as honest
    let ((fwd, fwd_share), (smo, smo_share)) = run.smoothed("late", &cfg, "smoothed", &navigating);
    println!(
        "smoothed: horizontal RMS {fwd:.3} → {smo:.3} m, N/E inside 2σ {:.1} → {:.1} %",
        100.0 * fwd_share,
        100.0 * smo_share
    );
    assert!(smo < 1.05 * fwd, "smoothed {smo:.3} m against forward {fwd:.3} m");
    assert!(smo_share >= 0.9, "smoothed inside 2σ {smo_share:.3}: its σ too small");
}
