//! Watching a live run from outside, as a `ros2 topic` user would: `strapnav echo` and
//! `strapnav topics` through the real binaries, against runs started by the launcher.

use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::process::{Command, Stdio};
use strapnav_system_tests::{Run, assert_clean, follow, out_dir, strapnav};

const DRIVE: &str = "tests/profiles/drive.toml";

fn echo(run: &Path, args: &[&str]) -> Command {
    let mut c = Command::new(strapnav());
    c.arg("echo").args(args).arg("--run").arg(run.join("run.toml"));
    c
}

#[test]
fn a_live_run_is_watched_like_a_ros2_topic() {
    let run = Run::start("watch", DRIVE, &["--speed", "10"]);
    // 15 s of event time in: aligning (the drive's alignment ends at 60 s)
    follow(&run.prefix, 1500);

    // a late subscriber to the mode learns the current one at once, not at the next change
    let got = echo(&run.out, &["mode", "--count", "1"]).output().expect("echo runs"); // ok: test
    let line = String::from_utf8_lossy(&got.stdout).to_string();
    assert!(got.status.success(), "{}", String::from_utf8_lossy(&got.stderr));
    assert!(line.contains("mode: ALIGN, reason: ALIGNMENT_STARTED"), "{line}");
    let t: f64 = line.trim_start_matches("t: ").split(' ').next().and_then(|t| t.parse().ok()).unwrap_or(-1.0);
    assert!((0.0..5.0).contains(&t), "the alignment started at {t} s: {line}");

    // fields with units, angles in degrees, no markers, the publisher's own count
    let got = echo(&run.out, &["gps", "--count", "3"]).output().expect("echo runs"); // ok: test
    let text = String::from_utf8_lossy(&got.stdout).to_string();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3, "{text}");
    for l in &lines {
        assert!(
            l.contains("fix: valid") && l.contains("lat: 44.78") && l.contains("°, lon: ") && l.contains(" m/s"),
            "{l}"
        );
        let seq: u64 =
            l.split("seq: ").nth(1).and_then(|r| r.split(',').next()).and_then(|s| s.parse().ok()).unwrap_or(0);
        assert!(seq > 0 && seq < 1000, "seq {seq}: the publisher's count");
    }

    // CSV: a header with units, then rows of as many cells
    let got = echo(&run.out, &["solution", "--csv", "--count", "5"]).output().expect("echo runs"); // ok: test
    let text = String::from_utf8_lossy(&got.stdout).to_string();
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(rows.len(), 6, "{text}");
    assert!(rows[0].starts_with("t_s,seq,phase,lat_deg,lon_deg,h_m,vn_m_s"), "{}", rows[0]);
    let n = rows[0].split(',').count();
    assert!(rows[1..].iter().all(|r| r.split(',').count() == n), "{text}");

    // under `| head -n 1`: one line, then a quiet exit when the pipe closes
    let mut child = echo(&run.out, &["imu"]).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("echo"); // ok: test
    let mut first = String::new();
    BufReader::new(child.stdout.take().expect("piped")).read_line(&mut first).expect("a line"); // ok: test
    // the reader is gone now: the next writes fail with EPIPE
    let status = child.wait().expect("echo is reaped"); // ok: test
    let mut err = String::new();
    child.stderr.take().map(|mut e| e.read_to_string(&mut err));
    assert!(first.starts_with("t: "), "{first}");
    assert!(status.success(), "echo under a closed pipe: {status:?}\n{err}");
    assert!(!err.contains("panicked") && !err.contains("Broken pipe"), "{err}");

    // every topic with its type, ports and a measured rate
    let got = Command::new(strapnav())
        .args(["topics", "--window", "1", "--run"])
        .arg(run.out.join("run.toml"))
        .output()
        .expect("topics runs"); // ok: test
    let table = String::from_utf8_lossy(&got.stdout).to_string();
    assert!(got.status.success(), "{}", String::from_utf8_lossy(&got.stderr));
    for (topic, ty) in [
        ("strapnav/imu/sample", "strapnav::ImuSample::v1"),
        ("strapnav/gps/fix", "strapnav::GpsFix::v1"),
        ("strapnav/baro/sample", "strapnav::BaroSample::v1"),
        ("strapnav/mag/sample", "strapnav::MagSample::v1"),
        ("strapnav/ins/state", "strapnav::InsState::v2"),
        ("strapnav/ekf/output", "strapnav::EkfOutput::v4"),
        ("strapnav/nav/solution", "strapnav::NavSolution::v3"),
        ("strapnav/nav/mode", "strapnav::ModeChange::v1"),
        ("strapnav/sys/health", "strapnav::Health::v1"),
        ("strapnav/sys/status", "strapnav::RunStatus::v1"),
        ("strapnav/sys/start", "strapnav::RunStart::v1"),
    ] {
        let row = table.lines().find(|l| l.starts_with(topic)).unwrap_or_else(|| panic!("{topic} missing:\n{table}"));
        let cells: Vec<&str> = row.split_whitespace().collect();
        assert_eq!(cells.get(1), Some(&ty), "{row}");
        let subs_of = |c: &str| c.split_once('/').and_then(|(n, max)| Some((n.parse().ok()?, max.parse().ok()?)));
        let (pubs, (subs, max)): (usize, (usize, usize)) =
            (cells[2].parse().unwrap_or(0), subs_of(cells[3]).unwrap_or((0, 0)));
        assert_eq!(max, 32, "the places each topic admits: {row}");
        assert_eq!(pubs, 1, "{row}");
        let rate: f64 = cells[5].parse().unwrap_or(-1.0);
        match topic {
            // 100 Hz at ten times real time, within a loaded machine's jitter
            "strapnav/imu/sample" | "strapnav/nav/solution" => {
                assert!(rate > 300.0 && rate < 1500.0, "{row}");
                assert!(subs >= 1, "{row}");
            }
            "strapnav/gps/fix" => assert!(rate > 3.0 && row.contains("heartbeats/s"), "{row}"),
            "strapnav/nav/mode" | "strapnav/sys/health" => assert!(rate >= 0.0, "{row}"),
            _ => assert!(rate > 0.0, "{row}"),
        }
    }

    // Ctrl-C ends an echo with 130 and takes its node off the bus
    let nodes = || {
        std::fs::read_dir(std::env::temp_dir().join("strapnav").join(&run.prefix).join("nodes"))
            .map(|d| d.count())
            .unwrap_or(0)
    };
    let before = nodes();
    let mut child = echo(&run.out, &["ins"]).stdout(Stdio::piped()).spawn().expect("echo"); // ok: test
    let mut first = String::new();
    // the reader lives until echo has exited: a closed pipe would end it first (quietly, 0)
    let mut reader = BufReader::new(child.stdout.take().expect("piped")); // ok: test
    reader.read_line(&mut first).expect("a line"); // ok: test
    assert!(nodes() > before, "echo's node is on the bus");
    // SAFETY: kill(2) with a valid signal on the echo this test started
    unsafe {
        libc::kill(child.id() as i32, libc::SIGINT);
    }
    // keep draining what it prints meanwhile, so it is never blocked on a full pipe
    let drained = std::thread::spawn(move || std::io::copy(&mut reader, &mut std::io::sink()));
    let status = child.wait().expect("echo is reaped"); // ok: test
    let _ = drained.join();
    assert_eq!(status.code(), Some(130), "{status:?}");
    assert_eq!(nodes(), before, "echo left its node behind");

    run.signal(libc::SIGINT);
    let (out, prefix, done) = (run.out.clone(), run.prefix.clone(), run.wait());
    assert_eq!(done.status.code(), Some(130), "{}", done.stderr);
    // a log redirected to a file or a pipe holds no terminal colour codes
    assert!(!done.stderr.contains('\u{1b}'), "ANSI codes in a redirected stderr:\n{}", done.stderr);
    assert_clean(&out, &prefix);

    // an echo of a run that has ended says so and fails, instead of waiting forever
    let got = echo(&out, &["solution"]).output().expect("echo runs"); // ok: test
    assert_eq!(got.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&got.stderr).contains("the run has ended"), "{got:?}");
    assert_clean(&out, &prefix);
}

#[test]
fn echo_waits_for_a_topic_that_appears_later_and_says_so() {
    // the run file of a run about to start, in the prefix the run will have
    let tag = "late-topic";
    let prefix = strapnav_system_tests::prefix(tag);
    let dir = out_dir("late-topic-file");
    let spec = strapnav_node::RunSpec {
        launcher_pid: 0,
        bus: strapnav_node::run::BusConfig::new(
            prefix.clone(),
            std::env::temp_dir().join("strapnav").join(&prefix),
            false,
        ),
        timing: strapnav_node::run::Timing {
            fast: false,
            speed: 1.0,
            watermark_budget_ms: strapnav_node::run::WATERMARK_BUDGET_MS,
            heartbeat_s: strapnav_node::run::HEARTBEAT_S,
            epoch_mono_ns: 0,
            origin_ns: 0,
            trace: false,
        },
        date: strapnav_earth::magnetic::CivilDate { year: 2026, month: 1, day: 1 },
        sources: Default::default(),
        faults: Default::default(),
        subscribers: Default::default(),
        out: strapnav_node::run::OutSection { dir: dir.clone(), log: dir.join("messages.log") },
        nav: strapnav_nav::NavConfig::default(),
    };
    spec.save(&dir.join("run.toml")).expect("the run file is written"); // ok: test
    let mut watcher = echo(&dir, &["solution", "--count", "5"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("echo starts"); // ok: test
    let mut said = String::new();
    let mut stderr = BufReader::new(watcher.stderr.take().expect("piped"));
    stderr.read_line(&mut said).expect("echo says it waits"); // ok: test
    assert!(said.contains("waiting for strapnav/nav/solution"), "{said}");
    // only now does the run start, in that prefix
    let run = Run::start(tag, DRIVE, &["--speed", "10"]);
    assert_eq!(run.prefix, prefix);
    let got = watcher.wait_with_output().expect("echo is reaped"); // ok: test
    let text = String::from_utf8_lossy(&got.stdout).to_string();
    assert!(got.status.success(), "echo failed:\n{text}");
    assert_eq!(text.lines().filter(|l| l.starts_with("t: ")).count(), 5, "{text}");
    run.signal(libc::SIGINT);
    let (out, done) = (run.out.clone(), run.wait());
    assert_eq!(done.status.code(), Some(130), "{}", done.stderr);
    assert_clean(&out, &prefix);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_python_client_written_from_the_docs_follows_a_live_run() {
    // the official binding, as docs/clients.md tells an outside developer to use it
    let script = strapnav_system_tests::root().join("docs/examples/follow.py");
    let probe = Command::new("python3").args(["-c", "import iceoryx2"]).output();
    assert!(
        probe.as_ref().is_ok_and(|o| o.status.success()),
        "python3 with the iceoryx2 binding is needed: pip install iceoryx2==0.10.0 ({probe:?})"
    );
    let run = Run::start("python", DRIVE, &["--speed", "10"]);
    // joining 8 s of event time in: the mode (ALIGN since 1.5 s) comes from the topic's history
    follow(&run.prefix, 800);
    let got = Command::new("python3")
        .arg(&script)
        .args([run.prefix.as_str(), "--count", "50"])
        .output()
        .expect("python3 runs"); // ok: test
    let text = String::from_utf8_lossy(&got.stdout).to_string();
    assert!(got.status.success(), "the Python client failed:\n{text}\n{}", String::from_utf8_lossy(&got.stderr));
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines.first().is_some_and(|l| l.starts_with("mode ALIGN at ")), "no current mode first:\n{text}");
    let rows: Vec<Vec<&str>> =
        lines.iter().filter(|l| !l.starts_with("mode ")).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 50, "{text}");
    for r in &rows {
        let t: f64 = r[0].parse().unwrap_or(f64::NAN);
        let lat: f64 = r[1].parse().unwrap_or(f64::NAN);
        assert!(t > 7.0 && (lat - 44.7866).abs() < 0.01 && r[4] == "ALIGN", "{r:?}");
    }
    run.signal(libc::SIGTERM);
    let (out, prefix, done) = (run.out.clone(), run.prefix.clone(), run.wait());
    assert_eq!(done.status.code(), Some(143), "{}", done.stderr);
    assert_clean(&out, &prefix);
}
