//! A run that fails, or meets another run, stays honest and tidy: what was recorded is
//! exported and the failure named; the launcher's death ends its processes and the next run
//! cleans up; a run touches only what it owns (its prefix's files, the folders it made) and
//! refuses, changing nothing, a prefix or an output folder a live run holds.

use std::collections::BTreeMap;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use strapnav_system_tests::{
    Run, assert_clean, follow, out_dir, prefix, prefix_lock, process_named, processes_of, shm_files, signal, solution,
};

const DRIVE: &str = "tests/profiles/drive.toml";

/// Every file of a folder (name → size).
fn files(dir: &Path) -> BTreeMap<String, u64> {
    std::fs::read_dir(dir)
        .map(|d| {
            d.flatten()
                .map(|e| (e.file_name().to_string_lossy().into_owned(), e.metadata().map(|m| m.len()).unwrap_or(0)))
                .collect()
        })
        .unwrap_or_default()
}

fn world_writable(paths: impl IntoIterator<Item = PathBuf>) -> Vec<PathBuf> {
    paths.into_iter().filter(|p| std::fs::metadata(p).is_ok_and(|m| m.permissions().mode() & 0o002 != 0)).collect()
}

#[test]
fn a_failed_run_exports_what_was_recorded_and_names_what_failed() {
    // the stages have no restart policy in this profile: each one's death fails the run
    for name in ["ekf", "strapdown", "supervisor", "recorder"] {
        let run = Run::start(&format!("failed-{name}"), DRIVE, &["--speed", "10"]);
        let seen = follow(&run.prefix, 3000);
        assert!(seen > 25.0, "{name}: the consumer's last solution is at {seen} s");
        let pid = process_named(&run.out, name).expect("the process runs"); // ok: test
        signal(pid, libc::SIGKILL);
        let (out, prefix, done) = (run.out.clone(), run.prefix.clone(), run.wait());
        assert!(!done.status.success(), "a run whose {name} was killed succeeded:\n{}", done.stderr);
        let named = format!("process {name} was killed by signal 9");
        assert!(done.stderr.contains(&named), "the failure is not named:\n{}", done.stderr);
        assert!(done.stderr.contains("what was recorded is exported"), "{name}: {}", done.stderr);
        let rows = solution(&out.join("solution.csv"));
        // the recorder writes what it has at every wake-up: killed, it may have been a little
        // behind the consumer
        let behind = if name == "recorder" { 5.0 } else { 0.0 };
        assert!(
            rows.last().is_some_and(|r| r.t >= seen - behind),
            "{name}: the export ends at {:?} s, seen {seen} s",
            rows.last().map(|r| r.t)
        );
        assert_clean(&out, &prefix);
    }
}

#[test]
fn the_launchers_death_ends_its_processes_and_the_next_run_cleans_up() {
    let run = Run::start("launcher-death", DRIVE, &["--speed", "10"]);
    follow(&run.prefix, 1000);
    let (out, prefix) = (run.out.clone(), run.prefix.clone());
    assert_eq!(processes_of(&out).len(), 8, "the run's 8 processes");
    signal(run.pid().expect("launcher"), libc::SIGKILL); // ok: test
    let done = run.wait();
    assert_eq!(done.status.code(), None, "killed");
    // each process gets SIGTERM from the kernel when its parent dies, and ends its loop
    let start = std::time::Instant::now();
    while !processes_of(&out).is_empty() && start.elapsed() < std::time::Duration::from_secs(5) {
        std::thread::yield_now();
    }
    let waited = start.elapsed();
    assert!(processes_of(&out).is_empty(), "orphans after {waited:?}: {:?}", processes_of(&out));
    // how long they took is the machine's business (reported, not asserted)
    println!("the run's processes ended {waited:?} after the launcher's death");
    assert!(prefix_lock(&prefix).exists(), "a killed launcher cannot remove its lock (the kernel released it)");
    // the next run of the prefix takes over the stale lock and the crashed run's files
    let again = Run::start_in(&out, &prefix, DRIVE, &["--fast"], None);
    let done = again.wait();
    assert!(done.status.success(), "the next run failed:\n{}", done.stderr);
    assert_clean(&out, &prefix);
}

#[test]
fn a_run_touches_only_what_it_owns_and_refuses_what_a_live_run_holds() {
    let pid = std::process::id();
    // A: a live run whose prefix begins with B's, with no umask protection at all
    let (out_a, prefix_a) = (out_dir("owner-a"), format!("snt_own{pid}AB_"));
    let a = Run::start_in(&out_a, &prefix_a, DRIVE, &["--speed", "10"], Some(0));
    follow(&prefix_a, 1000);
    let shm_a = shm_files(&prefix_a);
    let out_files = files(&out_a);
    assert!(!shm_a.is_empty() && out_files.contains_key("messages.log"), "A is running: {out_files:?}");
    let writable = world_writable(shm_a.iter().cloned().chain(out_files.keys().map(|f| out_a.join(f))));
    assert!(writable.is_empty(), "world-writable files of a run started with umask 0: {writable:?}");

    let refused = |tag: &str, prefix: &str, out: &Path, args: &[&str], why: &str| {
        let done = Run::start_in(out, prefix, DRIVE, args, None).wait();
        assert!(!done.status.success(), "{tag}: started beside the live run");
        assert!(done.stderr.contains(why), "{tag}: not refused for {why:?}:\n{}", done.stderr);
        let now = shm_files(&prefix_a);
        assert!(shm_a.iter().all(|f| now.contains(f)), "{tag}: the live run's shared memory was touched");
        let now = files(&out_a);
        // every file is still there, and the logs have not shrunk (a stage rewrites its
        // `.resume` checkpoint as it goes: only that it exists counts; the `.resume.tmp` it
        // writes first exists only for the instant before the rename)
        let kept = |(f, size): (&String, &u64)| {
            f.ends_with(".resume.tmp") || now.get(f).is_some_and(|n| n >= size || f.ends_with(".resume"))
        };
        assert!(out_files.iter().all(kept), "{tag}: the live run's output changed: {out_files:?} → {now:?}");
    };
    // B: a prefix that is the beginning of A's
    let b_out = out_dir("owner-b");
    refused("overlapping prefix", &format!("snt_own{pid}A"), &b_out, &["--fast"], "overlaps the live run's");
    // C: A's prefix with another root
    let root_c = out_dir("owner-c-root").display().to_string();
    let set_root = format!("run.root={root_c}");
    refused(
        "same prefix, other root",
        &prefix_a,
        &out_dir("owner-c"),
        &["--fast", "--set", &set_root],
        "in use by a live run",
    );
    // D: another prefix, but A's output folder
    refused("live output folder", &prefix("owner-d"), &out_a, &["--fast"], "the output folder of a live run");
    let done = a.wait();
    assert!(done.status.success(), "the live run was disturbed:\n{}", done.stderr);
    assert_clean(&out_a, &prefix_a);

    // a root that exists (a user's folder) keeps everything that was in it
    let user_root = out_dir("owner-user-root");
    std::fs::write(user_root.join("mine.txt"), "a user's file").expect("write"); // ok: test
    let (out_e, prefix_e) = (out_dir("owner-e"), prefix("owner-e"));
    let set_root = format!("run.root={}", user_root.display());
    let done = Run::start_in(&out_e, &prefix_e, DRIVE, &["--fast", "--set", &set_root], None).wait();
    assert!(done.status.success(), "{}", done.stderr);
    assert_eq!(files(&user_root).keys().collect::<Vec<_>>(), ["mine.txt"], "the user's root after the run");
    assert_clean(&out_e, &prefix_e);
}

#[test]
fn a_stalled_filter_makes_the_solution_fault_not_nav_and_navigation_recovers() {
    let (out, log, _) = stall("stall-ekf", "ekf", "10");
    assert!(log.contains("filter stalled"), "the stall was not declared:\n{log}");
    assert!(log.contains("filter corrections flow again"), "the recovery was not declared:\n{log}");
    let rows = solution(&out.join("solution.csv"));
    let fault: Vec<&strapnav_io::SolutionRow> = rows.iter().filter(|r| r.mode == strapnav_io::Mode::Fault).collect();
    let (from, to) = (fault.first().map_or(0.0, |r| r.t), fault.last().map_or(0.0, |r| r.t));
    assert!(fault.len() > 100 && from > 85.0, "FAULT rows {} from {from} to {to} s", fault.len());
    // uncorrected, the σ it publishes keeps growing, and bounds the error it had
    let sigma = |r: &strapnav_io::SolutionRow| r.std_ned_m[0].unwrap_or(f64::NAN);
    let first = fault.first().map_or(f64::NAN, |r| sigma(r));
    let most = fault.iter().map(|r| sigma(r)).fold(f64::NAN, f64::max);
    assert!(most > 2.0 * first, "the north σ went from {first} to at most {most} m over {from}–{to} s of FAULT");
    for (t, err, s) in horizontal_errors(&out, strapnav_io::Mode::Fault) {
        assert!(err <= 3.0 * s, "a FAULT row {err:.1} m off with σ {s:.1} m at t = {t:.2} s");
    }
    // no NAV row is far off: what the stall left wrong was FAULT
    let (worst, at) = worst_nav_error(&out);
    assert!(worst < 10.0, "a NAV row {worst:.1} m off at t = {at:.2} s (FAULT {from}–{to} s)");
    assert_eq!(rows.last().map(|r| r.mode), Some(strapnav_io::Mode::Nav), "NAV again at the end");
}

/// Each process's peak memory as it logged it (MiB), the launcher's from its own line.
fn peaks(out: &Path, launcher_stderr: &str) -> BTreeMap<String, f64> {
    let mut m = BTreeMap::new();
    let parse = |text: &str| {
        text.lines()
            .find_map(|l| l.split("peak memory ").nth(1))
            .and_then(|r| r.split_whitespace().next())
            .and_then(|v| v.parse::<f64>().ok())
    };
    for p in ["imu", "gps", "baro", "mag", "strapdown", "ekf", "supervisor", "recorder"] {
        let log = std::fs::read_to_string(out.join(format!("{p}.log"))).unwrap_or_default();
        if let Some(v) = parse(&log) {
            m.insert(p.to_string(), v);
        }
    }
    if let Some(v) = parse(launcher_stderr) {
        m.insert("launcher".to_string(), v);
    }
    m
}

#[test]
fn a_long_fast_replay_holds_no_more_memory_than_a_short_one() {
    let run = |tag: &str, scenario: &str| {
        let sets: Vec<String> =
            ["imu", "gps", "baro", "mag"].iter().map(|s| format!("sources.{s}.scenario={scenario}")).collect();
        let mut args = vec!["--fast"];
        for s in &sets {
            args.extend(["--set", s.as_str()]);
        }
        let (out, prefix) = (out_dir(tag), prefix(tag));
        let done = Run::start_with(&out, &prefix, DRIVE, &args, |cmd| {
            cmd.env("RUST_LOG", "info,strapnav=debug");
        })
        .wait();
        assert!(done.status.success(), "{tag}: {}", done.stderr);
        assert_clean(&out, &prefix);
        peaks(&out, &done.stderr)
    };
    // 160 s against 960 s of event time (6×)
    let short = run("memory-short", "tests/scenarios/drive.toml");
    let long = run("memory-long", "tests/scenarios/route_sydney.toml");
    assert_eq!(short.len(), 9, "every process and the launcher said its peak: {short:?}");
    for (p, s) in &short {
        let l = long.get(p).copied().unwrap_or(f64::NAN);
        assert!(
            l <= s * 1.25 + 4.0,
            "{p}: {l:.1} MiB for 960 s, {s:.1} MiB for 160 s (short {short:?}, long {long:?})"
        );
    }
}

/// Stop `name` for 2 s of wall time (SIGSTOP, SIGCONT) 90 s into a live drive at `speed`;
/// the run's output folder, its supervisor's log and the launcher's end.
fn stall(tag: &str, name: &str, speed: &str) -> (PathBuf, String, strapnav_system_tests::Finished) {
    let run = Run::start(tag, DRIVE, &["--speed", speed]);
    let seen = follow(&run.prefix, 9000);
    assert!(seen > 85.0, "{name}: the consumer's last solution is at {seen} s");
    let pid = process_named(&run.out, name).expect("the process runs"); // ok: test
    signal(pid, libc::SIGSTOP);
    // the probe: the process frozen for 2 s of wall time
    std::thread::sleep(std::time::Duration::from_secs(2));
    signal(pid, libc::SIGCONT);
    let (out, prefix, done) = (run.out.clone(), run.prefix.clone(), run.wait());
    assert!(done.status.success(), "{name}: a stopped and continued process failed the run:\n{}", done.stderr);
    assert_clean(&out, &prefix);
    let log = std::fs::read_to_string(out.join("supervisor.log")).unwrap_or_default();
    (out, log, done)
}

/// Each row of `mode`: its time, horizontal error (m) and horizontal 1-σ (m, the root sum of
/// the north and east σ).
fn horizontal_errors(out: &Path, mode: strapnav_io::Mode) -> Vec<(f64, f64, f64)> {
    let input = strapnav_eval::EvalInput::load(&out.join("reference"), &out.join("solution.csv")).expect("input"); // ok: test
    let (_, series) = strapnav_eval::evaluate(&input).expect("evaluation"); // ok: test
    let mut v = Vec::new();
    for (k, e) in series.err_ned.iter().enumerate() {
        let r = &input.solution[series.row[k]];
        if r.mode == mode {
            let s = r.std_ned_m[0].unwrap_or(0.0).hypot(r.std_ned_m[1].unwrap_or(0.0));
            v.push((r.t, e[0].hypot(e[1]), s));
        }
    }
    v
}

/// The largest horizontal error of a NAV row (m) and its time.
fn worst_nav_error(out: &Path) -> (f64, f64) {
    let input = strapnav_eval::EvalInput::load(&out.join("reference"), &out.join("solution.csv")).expect("input"); // ok: test
    let (_, series) = strapnav_eval::evaluate(&input).expect("evaluation"); // ok: test
    let mut worst = (0.0f64, 0.0f64);
    for (k, e) in series.err_ned.iter().enumerate() {
        let r = &input.solution[series.row[k]];
        if r.mode == strapnav_io::Mode::Nav && e[0].hypot(e[1]) > worst.0 {
            worst = (e[0].hypot(e[1]), r.t);
        }
    }
    worst
}

#[test]
fn a_stalled_strapdown_or_supervisor_is_said_and_the_run_recovers() {
    for name in ["strapdown", "supervisor"] {
        // ×4: what piles up meanwhile fits the subscribers' queues (800 IMU samples)
        let (out, log, done) = stall(&format!("stall-{name}"), name, "4");
        if name == "strapdown" {
            assert!(log.contains("strapdown stalled"), "the strapdown's stall was not declared:\n{log}");
        } else {
            // nobody decides modes in its place: the launcher says it has gone quiet
            assert!(done.stderr.contains("the supervisor has said nothing for"), "{}", done.stderr);
            assert!(done.stderr.contains("the supervisor is back"), "{}", done.stderr);
        }
        let rows = solution(&out.join("solution.csv"));
        assert_eq!(rows.last().map(|r| r.mode), Some(strapnav_io::Mode::Nav), "{name}: NAV again at the end");
        assert!(rows.windows(2).all(|w| w[1].t - w[0].t < 0.0105), "{name}: a gap in the solution");
        let (worst, at) = worst_nav_error(&out);
        assert!(worst < 10.0, "{name}: a NAV row {worst:.1} m off at t = {at:.2} s");
    }
}

#[test]
fn a_sensor_driver_lost_for_good_ends_its_stream_and_the_run_goes_on_without_it() {
    // the profile restarts the magnetometer's driver 3 times: the 4th death is for good
    let run = Run::start("lost-driver", DRIVE, &["--speed", "10"]);
    let seen = follow(&run.prefix, 3000);
    assert!(seen > 25.0, "the consumer's last solution is at {seen} s");
    let mut killed = Vec::new();
    for _ in 0..4 {
        // the driver now running (a restart is a new process): wait for it to appear
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
        let pid = loop {
            match process_named(&run.out, "mag") {
                Some(p) if !killed.contains(&p) => break p,
                _ if std::time::Instant::now() > deadline => panic!("no mag driver after {killed:?}"),
                _ => std::thread::sleep(std::time::Duration::from_millis(20)),
            }
        };
        signal(pid, libc::SIGKILL);
        killed.push(pid);
    }
    let (out, prefix, done) = (run.out.clone(), run.prefix.clone(), run.wait());
    assert!(done.status.success(), "a lost magnetometer failed the run:\n{}", done.stderr);
    assert!(
        done.stderr.contains("process mag was killed by signal 9")
            && done.stderr.contains("the run goes on without it"),
        "the loss is not said:\n{}",
        done.stderr
    );
    assert_clean(&out, &prefix);
    let rows = solution(&out.join("solution.csv"));
    let end = rows.last().expect("rows"); // ok: test
    assert!(end.t > 159.9, "the solution ends at {} s: the stages waited for the lost stream", end.t);
    assert_eq!(end.mode, strapnav_io::Mode::Nav, "GPS and the IMU still navigate");
    let (worst, at) = worst_nav_error(&out);
    assert!(worst < 10.0, "a NAV row {worst:.1} m off at t = {at:.2} s");
}

#[test]
fn a_restarted_filter_resumes_from_its_checkpoint_and_a_restarted_recorder_appends_to_its_log() {
    let run = Run::start("restart-ekf", "tests/profiles/drive-restart.toml", &["--speed", "10"]);
    let seen = follow(&run.prefix, 9000);
    assert!(seen > 85.0, "the consumer's last solution is at {seen} s");
    let ekf = process_named(&run.out, "ekf").expect("the ekf runs"); // ok: test
    signal(ekf, libc::SIGKILL);
    // later, the recorder
    let later = follow(&run.prefix, 2000);
    assert!(later > 10.0, "the consumer's last solution is at {later} s after the first");
    let recorder = process_named(&run.out, "recorder").expect("the recorder runs"); // ok: test
    signal(recorder, libc::SIGKILL);
    // later still, the supervisor
    let last = follow(&run.prefix, 1000);
    assert!(last > 5.0, "the consumer's last solution is at {last} s after the second");
    let supervisor = process_named(&run.out, "supervisor").expect("the supervisor runs"); // ok: test
    signal(supervisor, libc::SIGKILL);
    let (out, prefix, done) = (run.out.clone(), run.prefix.clone(), run.wait());
    assert!(
        done.status.success(),
        "a run whose filter, recorder and supervisor were restarted failed:\n{}",
        done.stderr
    );
    for name in ["ekf", "recorder", "supervisor"] {
        assert!(done.stderr.contains(&format!("restarted {name}")), "no restart of {name} said:\n{}", done.stderr);
    }
    let log = std::fs::read_to_string(out.join("ekf.log")).unwrap_or_default();
    assert!(log.contains("resuming from the checkpoint"), "the filter started afresh:\n{log}");
    // the supervisor goes on from the mode it had: no STARTUP, no second ALIGN
    let log = std::fs::read_to_string(out.join("supervisor.log")).unwrap_or_default();
    assert!(log.contains("resuming from the checkpoint"), "the supervisor started afresh:\n{log}");
    let after = log.split("resuming from the checkpoint").nth(1).unwrap_or_default();
    assert!(!after.contains("Align at") && !after.contains("Startup at"), "the mode machine started again:\n{log}");
    let log = std::fs::read_to_string(out.join("recorder.log")).unwrap_or_default();
    assert!(log.contains("appending to"), "the recorder started a new log:\n{log}");
    // the log holds the run from its start to its end (what came while the recorder was
    // down, a live run's messages, is not there)
    let rows = solution(&out.join("solution.csv"));
    let (first, last) = (rows.first().map_or(f64::NAN, |r| r.t), rows.last().map_or(f64::NAN, |r| r.t));
    assert!(first < 0.1 && last > 159.9, "solution.csv from {first} to {last} s");
    assert!(rows.len() > 12_000, "{} rows of 16 000", rows.len());
    assert_clean(&out, &prefix);
    let rows = solution(&out.join("solution.csv"));
    assert_eq!(rows.last().map(|r| r.mode), Some(strapnav_io::Mode::Nav), "NAV again at the end");
    // not re-initialised: no alignment again, and what the filter knew it still knows
    assert!(rows.iter().filter(|r| r.t > seen).all(|r| r.mode != strapnav_io::Mode::Align), "aligned again");
    let (worst, at) = worst_nav_error(&out);
    assert!(worst < 10.0, "a NAV row {worst:.1} m off at t = {at:.2} s");
    for (t, err, s) in horizontal_errors(&out, strapnav_io::Mode::Fault) {
        assert!(err <= 3.0 * s, "a FAULT row {err:.1} m off with σ {s:.1} m at t = {t:.2} s");
    }
}

#[test]
fn a_restarted_strapdown_resumes_from_its_checkpoint_without_aligning_again() {
    // ×2: the restart (about half a second of wall time) is a gap the strapdown bridges
    let run = Run::start("restart-strapdown", "tests/profiles/drive-restart.toml", &["--speed", "2"]);
    let seen = follow(&run.prefix, 9000);
    assert!(seen > 85.0, "the consumer's last solution is at {seen} s");
    let pid = process_named(&run.out, "strapdown").expect("the strapdown runs"); // ok: test
    signal(pid, libc::SIGKILL);
    let (out, prefix, done) = (run.out.clone(), run.prefix.clone(), run.wait());
    assert!(done.status.success(), "a run whose strapdown was restarted failed:\n{}", done.stderr);
    assert!(done.stderr.contains("restarted strapdown"), "no restart said:\n{}", done.stderr);
    let log = std::fs::read_to_string(out.join("strapdown.log")).unwrap_or_default();
    assert!(log.contains("resuming from the checkpoint"), "the strapdown started afresh:\n{log}");
    // its absence is said to be its own, not the IMU's (which went on)
    let log = std::fs::read_to_string(out.join("supervisor.log")).unwrap_or_default();
    assert!(!log.contains("IMU back"), "the restart was taken for the IMU's silence:\n{log}");
    assert!(!log.contains("IMU silent") || log.contains("strapdown stalled"), "not said to be the strapdown's:\n{log}");
    assert_clean(&out, &prefix);
    let rows = solution(&out.join("solution.csv"));
    assert!(rows.iter().filter(|r| r.t > seen).all(|r| r.mode != strapnav_io::Mode::Align), "aligned again");
    assert_eq!(rows.last().map(|r| r.mode), Some(strapnav_io::Mode::Nav), "NAV again at the end");
    assert!(rows.last().is_some_and(|r| r.t > 159.9), "the solution ends at {:?}", rows.last().map(|r| r.t));
    let (worst, at) = worst_nav_error(&out);
    assert!(worst < 10.0, "a NAV row {worst:.1} m off at t = {at:.2} s");
}
