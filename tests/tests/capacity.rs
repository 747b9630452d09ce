//! A run among a vehicle's other processes: every topic admits `run.max_subscribers` (default
//! 32) subscribers, the run's own included; outside consumers written with the official
//! iceoryx2 Python binding take the rest, and the one beyond is refused with an error naming
//! the key.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use strapnav_system_tests::{Run, assert_clean, follow, root, strapnav};

const DRIVE: &str = "tests/profiles/drive.toml";
const SOLUTION: &str = "strapnav/nav/solution";

fn python_binding() {
    let probe = Command::new("python3").args(["-c", "import iceoryx2"]).output();
    assert!(
        probe.as_ref().is_ok_and(|o| o.status.success()),
        "python3 with the iceoryx2 binding is needed: pip install iceoryx2==0.10.0 ({probe:?})"
    );
}

fn echo_one_solution(run: &Run) -> std::process::Output {
    Command::new(strapnav())
        .args(["echo", "solution", "--count", "1", "--run"])
        .arg(run.out.join("run.toml"))
        .output()
        .expect("echo runs") // ok: test
}

#[test]
fn every_free_place_of_a_topic_is_an_outside_consumers_and_the_next_is_refused_naming_the_key() {
    python_binding();
    let run = Run::start("crowd", DRIVE, &["--speed", "2"]);
    follow(&run.prefix, 100);
    let spec = strapnav_node::RunSpec::load(&run.out.join("run.toml")).expect("the run file"); // ok: test
    assert_eq!(spec.bus.max_subscribers, 32, "the default");
    let own = spec.expected(SOLUTION);
    assert!((1..=4).contains(&own), "the run's own subscribers of the solution: {own}");
    let free = spec.bus.max_subscribers - own;

    let mut crowd = Command::new("python3")
        .arg(root().join("tests/clients/crowd.py"))
        .args([run.prefix.as_str(), "--subscribers", &free.to_string(), "--count", "200"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("python3 starts"); // ok: test
    let mut lines = BufReader::new(crowd.stdout.take().expect("piped")).lines(); // ok: test
    let first = lines.next().and_then(Result::ok).unwrap_or_default();
    assert_eq!(first, "ready", "{free} outside subscribers beside the run's {own}");

    // every place taken: one more is refused, and the error says which key gives more
    let got = echo_one_solution(&run);
    let err = String::from_utf8_lossy(&got.stderr).to_string();
    assert!(!got.status.success(), "a subscriber beyond the limit was admitted");
    assert!(
        err.contains(&format!("topic {SOLUTION}: all its 32 subscriber places are taken"))
            && err.contains("run.max_subscribers"),
        "{err}"
    );

    // the crowd read every solution, none lost, while the run went on
    drop(crowd.stdin.take());
    let report: Vec<String> = lines.map_while(Result::ok).collect();
    assert!(crowd.wait().is_ok_and(|s| s.success()), "{report:?}");
    assert_eq!(report.len(), free, "{report:?}");
    for r in &report {
        let n: usize = r.split("n ").nth(1).and_then(|x| x.split(',').next()).and_then(|x| x.parse().ok()).unwrap_or(0);
        assert!(n >= 200 && r.ends_with("gaps 0"), "{r}");
    }

    // its places are free again once it is gone
    let got = echo_one_solution(&run);
    assert!(got.status.success(), "{}", String::from_utf8_lossy(&got.stderr));

    run.signal(libc::SIGINT);
    let (out, prefix, done) = (run.out.clone(), run.prefix.clone(), run.wait());
    assert_eq!(done.status.code(), Some(130), "{}", done.stderr);
    assert_clean(&out, &prefix);
}

#[test]
fn a_profile_asks_for_fewer_or_more_places_within_bounds() {
    let run = Run::start("places", DRIVE, &["--speed", "2", "--set", "run.max_subscribers=64"]);
    follow(&run.prefix, 50);
    let spec = strapnav_node::RunSpec::load(&run.out.join("run.toml")).expect("the run file"); // ok: test
    assert_eq!(spec.bus.max_subscribers, 64);
    let got = Command::new(strapnav())
        .args(["topics", "--window", "0.2", "--run"])
        .arg(run.out.join("run.toml"))
        .output()
        .expect("topics runs"); // ok: test
    let table = String::from_utf8_lossy(&got.stdout).to_string();
    let row = table.lines().find(|l| l.starts_with(SOLUTION)).unwrap_or_default();
    assert!(got.status.success() && row.split_whitespace().nth(3).is_some_and(|c| c.ends_with("/64")), "{table}");
    run.signal(libc::SIGTERM);
    let (out, prefix, done) = (run.out.clone(), run.prefix.clone(), run.wait());
    assert_eq!(done.status.code(), Some(143), "{}", done.stderr);
    assert_clean(&out, &prefix);

    let refused = strapnav_system_tests::strapnav_cmd(&[
        "run",
        DRIVE,
        "--fast",
        "--set",
        "run.max_subscribers=4",
        "--out",
        "/nonexistent/never-made",
    ]);
    assert_eq!(refused.status.code(), Some(1), "{}", refused.stderr);
    assert!(refused.stderr.contains("run.max_subscribers = 4: expected 8 to 512"), "{}", refused.stderr);
}
