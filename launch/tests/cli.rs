//! The command line contract: `strapnav sim` and `strapnav eval` through the real binary.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn strapnav(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_strapnav")).args(args).output().unwrap()
}

/// A test's own folder, removed when the test ends, failed or not.
struct Temp(PathBuf);

impl std::ops::Deref for Temp {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Temp {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Temp {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn temp(name: &str) -> Temp {
    let d = std::env::temp_dir().join(format!("strapnav-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    Temp(d)
}

/// A short drive: 20 s parked, a turn, a GPS outage.
const SHORT: &str = r#"
[scenario]
name = "short"
[vehicle]
alignment_s = 20.0
end_s = 60.0
segment = [
  { duration_s = 10.0, speed_mps = 10.0 },
  { duration_s = 10.0, speed_mps = 10.0, turn_deg = 60.0 },
  { duration_s = 10.0, speed_mps = 0.0 },
]
[[checkpoint]]
name = "A"
t = 35.0
[gps]
outages = [[40.0, 45.0]]
"#;

/// Write the dataset's truth as a solution (ALIGN while parked).
fn truth_as_solution(ds: &Path, out: &Path) {
    let truth = std::fs::read_to_string(ds.join("truth.csv")).unwrap();
    let mut s = String::from("t,lat,lon,h,vn,ve,vd,roll,pitch,yaw,mode,std_n,std_e,std_d,std_vn,std_ve,std_vd\n");
    for line in truth.lines().skip(1) {
        let t: f64 = line.split(',').next().unwrap().parse().unwrap();
        let mode = if t < 20.0 { "ALIGN" } else { "NAV" };
        s.push_str(&format!("{line},{mode},1,1,1,0.1,0.1,0.1\n"));
    }
    std::fs::write(out, s).unwrap();
}

#[test]
fn sim_then_eval_of_the_truth_reports_zero_error_json_and_plots() {
    let dir = temp("sim-eval");
    let scenario = dir.join("short.toml");
    std::fs::write(&scenario, SHORT).unwrap();
    let ds = dir.join("ds");
    let out =
        strapnav(&["sim", "--scenario", scenario.to_str().unwrap(), "--seed", "3", "--out", ds.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in
        ["dataset.toml", "imu.csv", "gps.csv", "baro.csv", "mag.csv", "truth.csv", "checkpoints.csv", "scenario.toml"]
    {
        assert!(ds.join(f).is_file(), "{f}");
    }
    // the outage is a gap in gps.csv
    let gps = std::fs::read_to_string(ds.join("gps.csv")).unwrap();
    let times: Vec<f64> = gps.lines().skip(1).map(|l| l.split(',').next().unwrap().parse().unwrap()).collect();
    assert!(times.contains(&39.0) && !times.contains(&42.0), "{times:?}");

    let sol = dir.join("solution.csv");
    truth_as_solution(&ds, &sol);
    let json = dir.join("report.json");
    let plots = dir.join("plots");
    let out = strapnav(&[
        "eval",
        ds.to_str().unwrap(),
        sol.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
        "--plots",
        plots.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("height error wrt start of navigation"), "{table}");
    let report = std::fs::read_to_string(&json).unwrap();
    let report: serde_json::Value = serde_json::from_str(&report).unwrap();
    assert_eq!(report["figures"]["horizontal_rms_m"]["value"], 0.0, "the truth against itself: {report:#}");
    for p in ["route.svg", "attitude.svg", "height.svg", "errors.svg"] {
        let svg = std::fs::read_to_string(plots.join(p)).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("polyline"), "{p}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_same_seed_writes_the_same_bytes() {
    let dir = temp("seed");
    let scenario = dir.join("short.toml");
    std::fs::write(&scenario, SHORT).unwrap();
    for name in ["a", "b"] {
        let out = strapnav(&[
            "sim",
            "--scenario",
            scenario.to_str().unwrap(),
            "--seed",
            "9",
            "--out",
            dir.join(name).to_str().unwrap(),
        ]);
        assert!(out.status.success());
    }
    for f in ["imu.csv", "gps.csv", "baro.csv", "mag.csv", "truth.csv"] {
        assert_eq!(std::fs::read(dir.join("a").join(f)).unwrap(), std::fs::read(dir.join("b").join(f)).unwrap(), "{f}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_is_one_clear_line_and_a_failure_exit() {
    let dir = temp("bad");
    let scenario = dir.join("bad.toml");
    std::fs::write(&scenario, "[gps]\nrate_hz = 3\n").unwrap();
    let out = strapnav(&["sim", "--scenario", scenario.to_str().unwrap(), "--out", dir.join("x").to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("bad.toml") && err.contains("rate_hz"), "{err}");

    let out = strapnav(&["sim", "--scenario", "nowhere", "--out", dir.join("x").to_str().unwrap()]);
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("unknown scenario"));

    let out = strapnav(&["eval", dir.join("missing").to_str().unwrap(), "x.csv"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("missing") && err.contains("not a dataset directory"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The workspace's declared `rust-version` is the oldest toolchain that builds it: no older
/// than any dependency's own (iceoryx2 0.10 and nalgebra 0.35 need 1.89; the code's let-chains
/// need 1.88).
#[test]
fn the_declared_rust_version_is_what_the_dependencies_need() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf();
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let out = Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--manifest-path"])
        .arg(root.join("Cargo.toml"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // "1.89" and "1.89.0" are the same version
    let version = |v: &str| -> Vec<u32> {
        let mut parts: Vec<u32> = v.split('.').map(|x| x.parse().unwrap_or(0)).collect();
        parts.resize(3, 0);
        parts
    };
    let members: Vec<&str> = meta["workspace_members"].as_array().unwrap().iter().filter_map(|m| m.as_str()).collect();
    let mut ours = None;
    let mut needed = (vec![0], String::new());
    for p in meta["packages"].as_array().unwrap() {
        let Some(rv) = p["rust_version"].as_str() else { continue };
        if members.contains(&p["id"].as_str().unwrap_or("")) {
            ours = Some(version(rv));
        } else if version(rv) > needed.0 {
            needed = (version(rv), format!("{} {}", p["name"], p["version"]));
        }
    }
    let ours = ours.expect("the workspace declares a rust-version");
    assert!(ours >= needed.0, "rust-version {ours:?} is older than {} needs ({:?})", needed.1, needed.0);
    assert!(ours >= vec![1, 88, 0], "let-chains need 1.88");
}

#[test]
fn allan_reads_the_simulated_imus_white_noise_off_its_parked_minutes() {
    let dir = temp("allan");
    let scenario = dir.join("parked.toml");
    // ten minutes parked: the paper's sensors, as the simulator models them
    std::fs::write(
        &scenario,
        "checkpoint = []\n[scenario]\nname = \"parked\"\n[vehicle]\nalignment_s = 600.0\nend_s = 600.0\nsegment = []\n[gps]\noutages = []\n",
    )
    .unwrap();
    let ds = dir.join("ds");
    let o = strapnav(&["sim", "--scenario", scenario.to_str().unwrap(), "--out", ds.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.join("allan");
    let o = strapnav(&["allan", ds.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{text}");
    assert!(text.contains("gx") && text.contains("°/√h"), "{text}");
    assert!(out.join("allan.svg").exists());
    // the snippet is a valid [nav.imu] table, and its white noise is the simulated one
    let snippet: toml::Table = std::fs::read_to_string(out.join("allan.toml")).unwrap().parse().unwrap();
    let imu = &snippet["nav"]["imu"];
    let cfg = strapnav_nav::NavConfig::default().imu;
    for (key, truth) in
        [("gyro_white_deg_sqrt_s", cfg.gyro_white_deg_sqrt_s), ("accel_white_m_s_sqrt_s", cfg.accel_white_m_s_sqrt_s)]
    {
        for k in 0..3 {
            let v = imu[key][k].as_float().unwrap();
            assert!((v / truth[k] - 1.0).abs() < 0.1, "{key}[{k}] = {v} against the simulated {}", truth[k]);
        }
    }
    // too short a span is refused by name
    let o = strapnav(&["allan", ds.to_str().unwrap(), "--to", "5", "--out", out.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("too few for an Allan deviation"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn import_reads_the_vendored_real_recording_and_refuses_what_it_cannot_do() {
    let d = temp("import");
    let recording = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/comma2k19-example");
    let out = d.join("ds");
    let o = strapnav(&["import", "comma2k19", recording.to_str().unwrap(), out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(said.contains("imu 6256 rows, gps 579, mag 592, baro 0, truth 1200"), "{said}");
    for f in ["dataset.toml", "imu.csv", "gps.csv", "mag.csv", "truth.csv"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    // the same output again: refused, nothing overwritten
    let again = strapnav(&["import", "comma2k19", recording.to_str().unwrap(), out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(!again.status.success() && err.contains("is not empty"), "{err}");
    // an unknown format names the ones there are; a bad axis map says what is expected
    let o = strapnav(&["import", "rosbag", recording.to_str().unwrap(), d.join("x").to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("comma2k19, rtklib-imu"), "{err}");
    let o = strapnav(&["import", "rtklib-imu", "--imu-axes=x,x,z", d.to_str().unwrap(), d.join("y").to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("each sensor axis once"), "{err}");
    // a directory without the format's files: one line naming what is missing
    let o = strapnav(&["import", "comma2k19", d.to_str().unwrap(), d.join("z").to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("the accelerometer is missing"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
}

#[test]
fn solve_smooth_adds_a_smoothed_solution_of_the_same_rows_and_refuses_the_paper_filter() {
    let d = temp("smooth");
    let recording = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/comma2k19-example");
    let ds = d.join("ds");
    assert!(strapnav(&["import", "comma2k19", recording.to_str().unwrap(), ds.to_str().unwrap()]).status.success());
    let out = d.join("out");
    let o = strapnav(&["solve", ds.to_str().unwrap(), "--out", out.to_str().unwrap(), "--smooth"]);
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(said.contains("smoothed.csv: smoothed over") && said.contains("1 stretch"), "{said}");
    let forward = std::fs::read_to_string(out.join("solution.csv")).unwrap();
    let smoothed = std::fs::read_to_string(out.join("smoothed.csv")).unwrap();
    // the same contract: header, rows, times and modes
    assert_eq!(forward.lines().next(), smoothed.lines().next());
    assert_eq!(forward.lines().count(), smoothed.lines().count());
    let key = |l: &str| {
        let f: Vec<&str> = l.split(',').collect();
        (f[0].to_string(), f[10].to_string())
    };
    assert!(forward.lines().zip(smoothed.lines()).all(|(a, b)| key(a) == key(b)));
    assert_ne!(forward, smoothed);
    // the paper filter's magnetometer aiding cannot be run backwards: one line saying why
    let o = strapnav(&[
        "solve",
        ds.to_str().unwrap(),
        "--out",
        d.join("p").to_str().unwrap(),
        "--smooth",
        "--filter",
        "paper",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("cannot be smoothed") && err.contains("paper.kp"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(!d.join("p").join("solution.csv").exists());
}
