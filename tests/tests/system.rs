//! The distributed service end to end: every test starts the real processes through
//! `strapnav run`, in its own iceoryx2 prefix, and checks that the run left nothing behind.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use strapnav_io::Mode;
use strapnav_system_tests::{
    Run, assert_clean, evaluate, follow, nav_listener, out_dir, processes_of, solution, strapnav_cmd,
};

const DRIVE: &str = "tests/profiles/drive.toml";
const DRIVE_SCENARIO: &str = "tests/scenarios/drive.toml";
/// The navigation configuration of tests/profiles/drive.toml, for `solve` and `replay.toml`.
const DRIVE_NAV: &str = "align.duration_s=60";

/// The drive simulated once (the same scenario and seed as the drive profile's sim sources).
fn drive_dataset() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = out_dir("drive-dataset").join("dataset");
        let done =
            strapnav_cmd(&["sim", "--scenario", DRIVE_SCENARIO, "--seed", "3", "--out", &dir.display().to_string()]);
        assert!(done.status.success(), "sim failed: {}", done.stderr);
        dir
    })
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn assert_same_file(a: &Path, b: &Path) {
    let (x, y) = (bytes(a), bytes(b));
    assert!(!x.is_empty(), "{} is empty", a.display());
    assert!(x == y, "{} and {} differ", a.display(), b.display());
}

#[test]
fn paper_scenario_end_to_end_reaches_the_core_accuracy() {
    let (out, prefix, done) = Run::complete("paper", "launch/paper.toml", &["--fast"]);
    assert!(done.status.success(), "run failed: {}", done.stderr);
    assert!(done.stdout.contains("vN / vE error with GPS"), "no accuracy table:\n{}", done.stdout);
    assert_clean(&out, &prefix);

    // the processes compute what the core computes in one process, bit for bit
    let reference = out.join("reference");
    let solved = out.join("solve");
    let s = strapnav_cmd(&["solve", &reference.display().to_string(), "--out", &solved.display().to_string()]);
    assert!(s.status.success(), "solve failed: {}", s.stderr);
    assert_same_file(&out.join("solution.csv"), &solved.join("solution.csv"));

    // and that is the core's accuracy on the paper's scenario (seed 1; the 20-seed figures
    // are in the README): loose bounds around it, so a regression shows
    let r = evaluate(&reference, &out.join("solution.csv"));
    let v = &r.velocity_rms_gps_m_s;
    assert!(v.n < 0.06 && v.e < 0.06 && v.d < 0.03, "velocity with GPS {v:?}");
    let drift = r.drift_rms_outage_m.expect("the scenario has outages"); // ok: test
    assert!(drift.n < 1.0 && drift.e < 1.0, "drift in outages {drift:?}");
    let att = r.attitude_rms_deg.expect("truth has attitude"); // ok: test
    assert!(att.roll < 0.15 && att.pitch < 0.15 && att.yaw < 0.5, "attitude {att:?}");
    assert!(r.height_rel_rms_m < 0.4, "height {}", r.height_rel_rms_m);
    assert_eq!(r.mode_rows.fault, 0, "FAULT rows");
}

/// Two busy threads for as long as the guard lives: both cores loaded by other work.
struct Load(std::sync::Arc<std::sync::atomic::AtomicBool>, Vec<std::thread::JoinHandle<()>>);

impl Load {
    fn start() -> Self {
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let threads = (0..2)
            .map(|_| {
                let stop = stop.clone();
                std::thread::spawn(move || {
                    let mut x = 0u64;
                    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                        x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                    }
                })
            })
            .collect();
        Self(stop, threads)
    }
}

impl Drop for Load {
    fn drop(&mut self) {
        self.0.store(true, std::sync::atomic::Ordering::Relaxed);
        for t in self.1.drain(..) {
            let _ = t.join();
        }
    }
}

#[test]
fn replay_is_deterministic_under_load_and_equals_solve() {
    let data = drive_dataset().display().to_string();
    let nav = format!("nav.{DRIVE_NAV}");
    let args = ["--dataset", data.as_str(), "--fast", "--set", nav.as_str()];
    let (a, pa, done) = Run::complete("replay-a", "launch/replay.toml", &args);
    assert!(done.status.success(), "run failed: {}", done.stderr);
    assert_clean(&a, &pa);
    let (b, pb, done) = {
        let _load = Load::start();
        Run::complete("replay-b", "launch/replay.toml", &args)
    };
    assert!(done.status.success(), "run under load failed: {}", done.stderr);
    assert_clean(&b, &pb);
    assert_same_file(&a.join("solution.csv"), &b.join("solution.csv"));

    let solved = out_dir("replay-solve");
    let s = strapnav_cmd(&["solve", &data, "--out", &solved.display().to_string(), "--set", DRIVE_NAV]);
    assert!(s.status.success(), "solve failed: {}", s.stderr);
    assert_same_file(&a.join("solution.csv"), &solved.join("solution.csv"));

    // with a 3 s IMU gap while driving, bridged to the measurements inside it: the processes,
    // each on its own schedule, still compute what `solve` does
    let gapped = out_dir("replay-gap-data");
    for f in std::fs::read_dir(drive_dataset()).expect("dataset") {
        let p = f.expect("entry").path();
        std::fs::copy(&p, gapped.join(p.file_name().expect("name"))).expect("copy");
    }
    let imu = std::fs::read_to_string(drive_dataset().join("imu.csv")).expect("imu.csv");
    let t = |l: &str| l.split(',').next().and_then(|v| v.parse::<f64>().ok());
    let t0 = imu.lines().find_map(t).expect("an IMU row");
    let (kept, dropped): (Vec<&str>, Vec<&str>) =
        imu.lines().partition(|l| !t(l).is_some_and(|t| (t0 + 120.0..t0 + 123.0).contains(&t)));
    assert!(dropped.len() > 200, "{} IMU rows dropped", dropped.len());
    std::fs::write(gapped.join("imu.csv"), kept.join("\n") + "\n").expect("write imu.csv");
    let (said, solution) = assert_run_equals_solve("replay-gap", "launch/replay.toml", &gapped);
    let rows = std::fs::read_to_string(solution).expect("solution.csv");
    let in_gap = rows.lines().filter(|l| t(l).is_some_and(|t| (t0 + 120.5..t0 + 123.0).contains(&t))).count();
    assert!(in_gap >= 2, "{in_gap} rows inside the gap: {said}");
}

/// `profile` over the dataset `data` with `--fast` and the drive's navigation configuration,
/// beside `solve` over it: the processes compute what `solve` does, bit for bit. Returns what
/// `solve` said (stdout and stderr) and its solution file.
fn assert_run_equals_solve(tag: &str, profile: &str, data: &Path) -> (String, PathBuf) {
    let data_s = data.display().to_string();
    let nav = format!("nav.{DRIVE_NAV}");
    let args = ["--dataset", data_s.as_str(), "--fast", "--set", nav.as_str()];
    let (run, prefix, done) = Run::complete(tag, profile, &args);
    assert!(done.status.success(), "run failed: {}", done.stderr);
    assert_clean(&run, &prefix);
    let solved = out_dir(&format!("{tag}-solve"));
    let s = strapnav_cmd(&["solve", &data_s, "--out", &solved.display().to_string(), "--set", DRIVE_NAV]);
    assert!(s.status.success(), "solve failed: {}", s.stderr);
    let solution = solved.join("solution.csv");
    assert_same_file(&run.join("solution.csv"), &solution);
    (format!("{}{}", s.stdout, s.stderr), solution)
}

/// A car recording's shape: an IMU and a GPS only, the IMU logged 0.2 s late. Through
/// launch/replay-imu-gps.toml the processes compute what `solve` does, the lead onto the GPS's
/// clock (carried on the bus in `EkfOutput`) included.
#[test]
fn an_imu_and_gps_dataset_logged_late_replays_as_solve_computes_it() {
    let data = out_dir("imu-gps-data");
    for name in ["dataset.toml", "gps.csv", "truth.csv"] {
        std::fs::copy(drive_dataset().join(name), data.join(name)).expect("copy");
    }
    let imu = std::fs::read_to_string(drive_dataset().join("imu.csv")).expect("imu.csv");
    let late: Vec<String> = imu
        .lines()
        .enumerate()
        .map(|(i, l)| match (i, l.split_once(',')) {
            (0, _) | (_, None) => l.to_string(),
            (_, Some((t, rest))) => format!("{:.6},{rest}", t.parse::<f64>().expect("a time") + 0.2),
        })
        .collect();
    std::fs::write(data.join("imu.csv"), late.join("\n") + "\n").expect("write imu.csv");
    let (said, _) = assert_run_equals_solve("imu-gps", "launch/replay-imu-gps.toml", &data);
    assert!(said.contains("carried") && said.contains("onto the GPS's clock"), "no lead:\n{said}");
}

#[test]
fn a_gps_driver_swapped_from_sim_to_dataset_changes_nothing_else() {
    let data = drive_dataset().display().to_string();
    let (sim, ps, done) = Run::complete("swap-sim", DRIVE, &["--fast"]);
    assert!(done.status.success(), "run failed: {}", done.stderr);
    assert_clean(&sim, &ps);
    let dir = format!("sources.gps.dir={data}");
    let swapped_args = ["--fast", "--set", "sources.gps.kind=dataset", "--set", dir.as_str()];
    let (swapped, pw, done) = Run::complete("swap-dataset", DRIVE, &swapped_args);
    assert!(done.status.success(), "run failed: {}", done.stderr);
    assert_clean(&swapped, &pw);
    let spec = std::fs::read_to_string(swapped.join("run.toml")).unwrap_or_default();
    assert!(spec.contains(&data), "the run file does not name the dataset:\n{spec}");
    // the simulator's GPS and its recording are the same samples: the same solution
    assert_same_file(&sim.join("solution.csv"), &swapped.join("solution.csv"));
}

#[test]
fn an_outside_consumer_receives_the_solution() {
    // the consumer starts first and waits for the run's topic to appear
    let prefix = strapnav_system_tests::prefix("consumer");
    let consumer = Command::new(nav_listener())
        .args(["--prefix", &prefix, "--count", "300"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the consumer starts"); // ok: test
    let run = Run::start("consumer", DRIVE, &["--speed", "20"]);
    assert_eq!(run.prefix, prefix);
    let got = consumer.wait_with_output().expect("the consumer is reaped"); // ok: test
    assert!(got.status.success(), "consumer failed: {}", String::from_utf8_lossy(&got.stderr));
    let lines: Vec<Vec<f64>> = String::from_utf8_lossy(&got.stdout)
        .lines()
        .map(|l| l.split(',').map(|x| x.parse::<f64>().unwrap_or(f64::NAN)).collect())
        .collect();
    assert_eq!(lines.len(), 300, "solutions received");
    for w in lines.windows(2) {
        assert!(w[1][0] > w[0][0], "time goes forward: {} then {}", w[0][0], w[1][0]);
    }
    for l in &lines {
        assert_eq!(l.len(), 11, "columns");
        assert!(l.iter().all(|x| x.is_finite()), "finite values: {l:?}");
        // parked at the scenario's start during alignment
        assert!((l[1] - 44.7866).abs() < 0.01 && (l[2] - 20.4489).abs() < 0.01, "position {l:?}");
    }
    let (out, done) = (run.out.clone(), run.wait());
    assert!(done.status.success(), "run failed: {}", done.stderr);
    assert_clean(&out, &prefix);
}

/// The first row at or after `t0` with `mode`.
fn first_with(rows: &[strapnav_io::SolutionRow], t0: f64, mode: Mode) -> Option<f64> {
    rows.iter().find(|r| r.t >= t0 && r.mode == mode).map(|r| r.t)
}

#[test]
fn an_injected_gps_outage_is_declared_within_the_timeout_and_ends_at_the_first_fix() {
    let (from, to) = (100.0, 115.0);
    let blackout = format!("faults.gps.blackout_s=[[{from}, {to}]]");
    let (out, prefix, done) = Run::complete("outage", DRIVE, &["--fast", "--set", blackout.as_str()]);
    assert!(done.status.success(), "run failed: {}", done.stderr);
    assert_clean(&out, &prefix);
    let rows = solution(&out.join("solution.csv"));
    // GPS reports once a second: the last fix before the blackout is at from − 1
    let last_fix = from - 1.0;
    let outage = first_with(&rows, 0.0, Mode::Outage).expect("an OUTAGE is declared"); // ok: test
    assert!(outage > last_fix && outage <= last_fix + 1.5, "OUTAGE at {outage} s, last fix at {last_fix} s");
    let back = first_with(&rows, outage, Mode::Nav).expect("NAV again"); // ok: test
    assert!((back - to).abs() < 0.011, "NAV again at {back} s, first fix at {to} s");
    assert!(first_with(&rows, back, Mode::Outage).is_none(), "no other outage");
    assert!(rows.iter().all(|r| r.mode != Mode::Fault), "no FAULT");
}

#[test]
fn a_driver_killed_mid_run_is_restarted_reported_and_the_run_completes() {
    let run = Run::start("kill", DRIVE, &["--speed", "10"]);
    // wait until the run is 80 s (event time) in: the consumer returns after 8000 solutions
    let last = follow(&run.prefix, 8000);
    assert!(last > 60.0, "the consumer's last solution is at {last} s");
    let gps: Vec<i32> = processes_of(&run.out)
        .into_iter()
        .filter(|pid| {
            std::fs::read(format!("/proc/{pid}/cmdline"))
                .map(|c| String::from_utf8_lossy(&c).contains("--name\0gps\0"))
                .unwrap_or(false)
        })
        .collect();
    assert_eq!(gps.len(), 1, "one GPS driver: {gps:?}");
    // SAFETY: kill(2) with a valid signal on a process this test's run started
    unsafe {
        libc::kill(gps[0], libc::SIGKILL);
    }
    let (out, prefix, done) = (run.out.clone(), run.prefix.clone(), run.wait());
    assert!(done.status.success(), "run failed: {}", done.stderr);
    assert!(done.stderr.contains("restarted gps"), "no restart reported:\n{}", done.stderr);
    let supervisor = std::fs::read_to_string(out.join("supervisor.log")).unwrap_or_default();
    assert!(
        supervisor.contains("process gps") && supervisor.contains("died"),
        "supervisor did not report it:\n{supervisor}"
    );
    assert_clean(&out, &prefix);
    // the run went on to the end of the drive, navigating with GPS again
    let rows = solution(&out.join("solution.csv"));
    let end = rows.last().expect("rows"); // ok: test
    assert!(end.t > 159.9, "the solution ends at {} s", end.t);
    assert_eq!(end.mode, Mode::Nav, "GPS is back after the restart");
}

#[test]
fn bad_configuration_is_one_clear_line_naming_the_key_its_type_and_the_nearest_known_one() {
    let out = out_dir("bad-config").display().to_string();
    // a profile with a mistake in it, to be named with its line
    let profile = out_dir("bad-config-profile").join("bad.toml");
    let text = std::fs::read_to_string(strapnav_system_tests::root().join(DRIVE)).unwrap_or_default();
    let text = text.replacen("seed = 3", "seed = \"three\"", 1);
    let line = text.lines().position(|l| l.contains("\"three\"")).map(|i| i + 1).unwrap_or(0);
    std::fs::write(&profile, &text).unwrap_or_else(|e| panic!("{}: {e}", profile.display()));
    let profile = profile.display().to_string();
    let at_line = format!("{profile}:{line}: sources.imu.seed: expected an unsigned integer");
    let run = |set: &'static str| -> Vec<String> {
        ["run", "launch/paper.toml", "--out", out.as_str(), "--set", set].iter().map(|s| s.to_string()).collect()
    };
    let cases: Vec<(Vec<String>, Vec<&str>)> = vec![
        (run("nav.ekf.no_such_key=1"), vec!["--set nav.ekf.no_such_key=1", "unknown key ekf.no_such_key"]),
        (
            run("ekf.correction_delay_s=abc"),
            vec!["--set ekf.correction_delay_s=abc", "expected a number in s (default 0.05)", "\"abc\""],
        ),
        (run("gps.lever_arm_m=1"), vec!["--set gps.lever_arm_m=1", "expected an array of 3 numbers in m"]),
        (run("sources.imu.seed=abc"), vec!["--set sources.imu.seed=abc", "expected an unsigned integer"]),
        (run("run.nmae=x"), vec!["--set run.nmae=x", "unknown key run.nmae", "did you mean run.name?"]),
        (
            run("ekf.corection_delay_s=0.1"),
            vec!["unknown key ekf.corection_delay_s", "did you mean ekf.correction_delay_s?"],
        ),
        (run("sources.imu.kind=simm"), vec!["unknown value simm", "did you mean sim?"]),
        (vec!["run".into(), profile.clone(), "--out".into(), out.clone()], vec![at_line.as_str()]),
        (
            vec!["run".into(), "launch/no_such_profile.toml".into(), "--out".into(), out.clone()],
            vec!["no_such_profile.toml"],
        ),
        (
            vec![
                "run".into(),
                "launch/replay.toml".into(),
                "--out".into(),
                out.clone(),
                "--dataset".into(),
                "/no/such/dataset".into(),
            ],
            vec!["/no/such/dataset"],
        ),
    ];
    for (args, named) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let done = strapnav_cmd(&args);
        assert_eq!(done.status.code(), Some(1), "{args:?}: {}", done.stderr);
        let lines: Vec<&str> = done.stderr.trim().lines().collect();
        assert_eq!(lines.len(), 1, "{args:?}: not one line:\n{}", done.stderr);
        for n in named {
            assert!(lines[0].contains(n), "{args:?}: {:?} does not say {n:?}", lines[0]);
        }
    }
}

#[test]
fn an_interrupted_run_exits_128_plus_the_signal_and_exports_what_was_recorded() {
    use std::os::unix::process::ExitStatusExt;
    for (signal, code, name) in [(libc::SIGINT, 130, "SIGINT"), (libc::SIGTERM, 143, "SIGTERM")] {
        let run = Run::start(&format!("interrupt-{code}"), DRIVE, &["--speed", "10"]);
        // 20 s of event time in (2 s of wall time), far from the drive's end at 160 s
        let seen = follow(&run.prefix, 2000);
        assert!(seen > 15.0, "{name}: the consumer's last solution is at {seen} s");
        run.signal(signal);
        let (out, prefix, done) = (run.out.clone(), run.prefix.clone(), run.wait());
        assert_eq!(done.status.code(), Some(code), "{name}: {:?}\n{}", done.status.signal(), done.stderr);
        assert!(done.stdout.contains(&format!("run interrupted by {name} at event time t = ")), "{}", done.stdout);
        assert_clean(&out, &prefix);
        // what was recorded up to the interrupt is exported, from the first sample on, in order
        let rows = solution(&out.join("solution.csv"));
        let (first, last) = (rows.first().map(|r| r.t), rows.last().map(|r| r.t));
        // a live run records from its first IMU sample (t = 0.01 s)
        assert!(first.is_some_and(|t| (t - 0.01).abs() < 1e-6), "{name}: the solution starts at {first:?} s");
        assert!(last.is_some_and(|t| t >= seen && t < 150.0), "{name}: the solution ends at {last:?} s, seen {seen} s");
        assert!(rows.windows(2).all(|w| w[1].t > w[0].t), "{name}: rows in time order");
        // stopping did not wait for work the interrupted run does not need
        assert!(!out.join("reference").exists(), "{name}: the reference dataset was simulated anyway");
    }
}
