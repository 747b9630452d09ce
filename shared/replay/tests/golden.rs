//! Golden replay (as PX4's `change_indication`): a short committed dataset through the whole
//! in-process pipeline must give the committed solution. Any numerical change fails here and
//! shows in review; when a change is intended, regenerate with
//! `STRAPNAV_BLESS=1 cargo test -p strapnav-replay --test golden` and commit the new
//! `tests/golden/solution.csv` with the reason.

use std::path::{Path, PathBuf};
use strapnav_io::{CsvReader, Dataset, SolutionRow};
use strapnav_nav::NavConfig;

fn golden() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

fn read(path: &Path) -> Vec<SolutionRow> {
    let (rows, bad) = CsvReader::<SolutionRow>::open(path).unwrap().read_all().unwrap();
    assert_eq!(bad.bad, 0, "{path:?}");
    rows
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

#[test]
fn golden_replay_reproduces_the_committed_solution() {
    let dir = golden();
    let ds = Dataset::open(&dir.join("dataset")).unwrap();
    let cfg = NavConfig::from_toml(&std::fs::read_to_string(dir.join("nav.toml")).unwrap(), "nav.toml").unwrap();
    let out = std::env::temp_dir().join(format!("strapnav-golden-{}", std::process::id()));
    let date = ds.meta.date.unwrap();
    strapnav_replay::solve(&ds, &cfg, date, &out, Default::default(), |_| {}).unwrap();
    let produced = out.join("solution.csv");
    let committed = dir.join("solution.csv");
    if std::env::var_os("STRAPNAV_BLESS").is_some() {
        std::fs::copy(&produced, &committed).unwrap();
    }
    let (a, b) = (read(&produced), read(&committed));
    std::fs::remove_dir_all(&out).unwrap();
    assert_eq!(a.len(), b.len(), "row count");
    for (x, y) in a.iter().zip(&b) {
        let fields = |r: &SolutionRow| {
            let mut v = vec![r.t, r.lat_deg, r.lon_deg, r.h_m, r.roll_deg, r.pitch_deg, r.yaw_deg];
            v.extend(r.vel_ned_m_s);
            v.extend(r.std_ned_m.iter().chain(&r.std_vel_ned_m_s).map(|s| s.unwrap_or(-1.0)));
            v
        };
        assert_eq!(x.mode, y.mode, "mode at t = {}", x.t);
        for (k, (p, q)) in fields(x).iter().zip(fields(y)).enumerate() {
            assert!(close(*p, q), "t = {}: field {k} is {p}, committed {q}", x.t);
        }
    }
    // and the run is what it claims to be: aligned, navigating, through the outage
    assert!(a.iter().any(|r| r.mode == strapnav_io::Mode::Outage));
    assert_eq!(a.last().map(|r| r.mode), Some(strapnav_io::Mode::Nav));
}
