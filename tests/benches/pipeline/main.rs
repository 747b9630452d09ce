//! strapnav's pipeline benchmarks, each beside a baseline measured in the same run (absolute
//! times on shared machines are noise; the ratios are the result):
//! - latency from an IMU sample published to its corrected solution published (one monotonic
//!   clock), p50/p99/max, live at 100 Hz and 1 kHz, beside a bare iceoryx2 chain with the same
//!   processes, topics, hops and rates ([`bare`]);
//! - CPU of each process over the same live window at 100 Hz, from /proc, beside the bare chain;
//! - `--fast` replay throughput (IMU samples/s) beside `strapnav solve` on the same dataset;
//! - latency from an IMU sample published to its solution received by an outside consumer,
//!   alone and with 20 other consumers attached, and the CPU each consumer costs
//!   ([`consumers`]).
//!
//! `cargo bench -p strapnav-system-tests [-- latency|throughput|consumers]` (all by default); the
//! report is printed as Markdown tables. Nothing here asserts: figures go in the README.

mod bare;
mod consumers;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Stdio};
use std::time::{Duration, Instant};
use strapnav_system_tests::{Run, out_dir, processes_of, root, shm_files, strapnav};

/// Live runs replay a simulated one-minute dataset (`tests/scenarios/bench_<rate>hz.toml`)
/// at 1× real time: the drivers then cost what a device driver costs (a record read and
/// published), not a simulation of the vehicle.
const PROFILE: &str = "launch/replay.toml";
/// Event time of the bench scenario (s) and the live window the CPU is measured over (s from
/// the start), away from start-up and shutdown.
const DURATION_S: f64 = 60.0;
const CPU_WINDOW_S: (f64, f64) = (10.0, 50.0);
/// Latencies of the first seconds (start-up, handshakes) are left out.
const SKIP_S: f64 = 2.0;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().is_some_and(|a| a == "--role") {
        return match bare::RoleArgs::parse(&args[1..]).map_err(Into::into).and_then(|a| bare::role(&a)) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("bare role: {e}");
                ExitCode::FAILURE
            }
        };
    }
    if args.first().is_some_and(|a| a == "--consumer") {
        return match consumers::ConsumerArgs::parse(&args[1..])
            .map_err(Into::into)
            .and_then(|a| consumers::consumer(&a))
        {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("consumer: {e}");
                ExitCode::FAILURE
            }
        };
    }
    let picked: Vec<&String> = args.iter().filter(|a| !a.starts_with("--")).collect();
    let want = |k: &str| picked.is_empty() || picked.iter().any(|p| p.as_str() == k);
    let _ = strapnav_system_tests::bins();
    if want("latency") {
        latency_and_cpu();
    }
    if want("throughput") {
        throughput();
    }
    if want("consumers") {
        crowd();
    }
    ExitCode::SUCCESS
}

// ---------------------------------------------------------------------------------------------
// live: latency and CPU

struct Live {
    /// latencies (µs)
    lat: Vec<f64>,
    /// CPU % per process name over the window
    cpu: Vec<(String, f64)>,
}

/// Rounds per IMU rate: the pipeline and the bare chain alternate, so a change in the
/// machine's load touches both; latencies are pooled over the rounds, CPU averaged.
const ROUNDS: usize = 2;

fn latency_and_cpu() {
    let mut rows = Vec::new();
    let mut cpu100 = None;
    for rate in [100u32, 1000] {
        let data = dataset(rate);
        let (mut ours, mut bare) = (Vec::new(), Vec::new());
        for _ in 0..ROUNDS {
            ours.push(live_strapnav(rate, &data));
            bare.push(live_bare(rate));
        }
        let (ours, bare) = (pool(ours), pool(bare));
        if rate == 100 {
            cpu100 = Some((ours.cpu.clone(), bare.cpu.clone()));
        }
        rows.push((rate, ours, bare));
    }
    println!(
        "\n### Latency, IMU sample published → corrected solution published (µs, live, 1× real time, {ROUNDS} rounds)\n"
    );
    println!("| IMU rate | pipeline p50 / p99 / max | bare chain p50 / p99 / max | ratio p50 / p99 | samples |");
    println!("|---|---|---|---|---|");
    for (rate, o, b) in &rows {
        let (o, b) = (stats(&o.lat), stats(&b.lat));
        println!(
            "| {rate} Hz | {:.0} / {:.0} / {:.0} | {:.0} / {:.0} / {:.0} | {:.2} / {:.2} | {} / {} |",
            o.0,
            o.1,
            o.2,
            b.0,
            b.1,
            b.2,
            o.0 / b.0,
            o.1 / b.1,
            o.3,
            b.3
        );
    }
    if let Some((ours, bare)) = cpu100 {
        println!(
            "\n### CPU per process at 100 Hz (% of one core, {:.0}–{:.0} s of each run, mean of {ROUNDS})\n",
            CPU_WINDOW_S.0, CPU_WINDOW_S.1
        );
        println!("| process | pipeline | bare chain | ratio |");
        println!("|---|---|---|---|");
        let (mut so, mut sb) = (0.0, 0.0);
        for name in bare::ROLES {
            let o = ours.iter().filter(|(n, _)| n == name).map(|(_, c)| c).sum::<f64>() / ROUNDS as f64;
            let b = bare.iter().filter(|(n, _)| n == name).map(|(_, c)| c).sum::<f64>() / ROUNDS as f64;
            so += o;
            sb += b;
            println!("| {name} | {o:.2} | {b:.2} | {:.2} |", o / b);
        }
        println!("| **all** | {so:.2} | {sb:.2} | {:.2} |", so / sb);
    }
}

/// The rounds' latencies pooled and their CPU readings collected.
fn pool(runs: Vec<Live>) -> Live {
    let mut all = Live { lat: Vec::new(), cpu: Vec::new() };
    for r in runs {
        all.lat.extend(r.lat);
        all.cpu.extend(r.cpu);
    }
    all
}

/// p50, p99, max (µs) and the count.
fn stats(lat: &[f64]) -> (f64, f64, f64, usize) {
    let mut v = lat.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN, 0);
    }
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    (q(0.5), q(0.99), v[v.len() - 1], v.len())
}

/// The bench dataset of `rate`, simulated once.
fn dataset(rate: u32) -> PathBuf {
    let dir = out_dir(&format!("bench-data-{rate}"));
    let scenario = format!("tests/scenarios/bench_{rate}hz.toml");
    let sim = Command::new(strapnav())
        .args(["sim", "--scenario", scenario.as_str(), "--seed", "3", "--out"])
        .arg(&dir)
        .current_dir(root())
        .output();
    if !sim.is_ok_and(|o| o.status.success()) {
        eprintln!("strapnav sim --scenario {scenario} failed");
    }
    dir
}

/// A live replay of `data` at 1× real time with latency traces and a 20 s alignment.
fn live_args(data: &Path, rate: u32) -> Vec<String> {
    [
        "--dataset",
        &data.display().to_string(),
        "--speed",
        "1",
        "--set",
        "run.trace=true",
        "--set",
        "nav.align.duration_s=20",
        "--set",
        &format!("nav.imu.rate_hz={rate}"),
    ]
    .map(String::from)
    .to_vec()
}

fn live_strapnav(rate: u32, data: &Path) -> Live {
    let args = live_args(data, rate);
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let started = Instant::now();
    let run = Run::start(&format!("bench-live-{rate}"), PROFILE, &argv);
    let out = run.out.clone();
    let cpu = cpu_window(started, || named(&out));
    let done = run.wait();
    if !done.status.success() {
        eprintln!("strapnav run failed:\n{}", done.stderr);
    }
    Live { lat: latency(&out), cpu }
}

fn named(out: &Path) -> Vec<(String, i32)> {
    processes_of(out)
        .into_iter()
        .filter_map(|pid| {
            let cmd = std::fs::read(format!("/proc/{pid}/cmdline")).ok()?;
            let parts: Vec<String> = cmd.split(|b| *b == 0).map(|p| String::from_utf8_lossy(p).into_owned()).collect();
            let i = parts.iter().position(|p| p == "--name")?;
            Some((parts.get(i + 1)?.clone(), pid))
        })
        .collect()
}

fn live_bare(rate: u32) -> Live {
    let out = out_dir(&format!("bench-bare-{rate}"));
    let prefix = format!("snb_{rate}_{}_", std::process::id());
    let root_dir = std::env::temp_dir().join("strapnav").join(&prefix);
    let exe = std::env::current_exe().unwrap_or_default();
    let started = Instant::now();
    // the sources start 1.5 s after the roles are spawned (a schedule, as strapnav's epoch)
    let epoch_ns = bare::mono_ns() + 1_500_000_000;
    let mut children: Vec<(String, Child)> = Vec::new();
    for role in bare::ROLES {
        let a = bare::RoleArgs {
            role: role.into(),
            prefix: prefix.clone(),
            root: root_dir.display().to_string(),
            imu_rate_hz: rate,
            epoch_ns,
            duration_s: DURATION_S,
            out: out.display().to_string(),
        };
        match Command::new(&exe).args(a.to_args()).stdout(Stdio::null()).spawn() {
            Ok(c) => children.push((role.to_string(), c)),
            Err(e) => eprintln!("bare role {role}: {e}"),
        }
    }
    let pids: Vec<(String, i32)> = children.iter().map(|(n, c)| (n.clone(), c.id() as i32)).collect();
    let cpu = cpu_window(started, || pids.clone());
    for (name, mut c) in children {
        match c.wait() {
            Ok(s) if s.success() => {}
            other => eprintln!("bare role {name} ended: {other:?}"),
        }
    }
    for f in shm_files(&prefix) {
        let _ = std::fs::remove_file(f);
    }
    let _ = std::fs::remove_dir_all(&root_dir);
    Live { lat: latency(&out), cpu }
}

/// CPU % per process between two instants of the run (from /proc/<pid>/stat).
fn cpu_window(started: Instant, pids: impl Fn() -> Vec<(String, i32)>) -> Vec<(String, f64)> {
    let at = |s: f64| started + Duration::from_secs_f64(s);
    std::thread::sleep(at(CPU_WINDOW_S.0).saturating_duration_since(Instant::now()));
    let first: Vec<(String, i32, u64, Instant)> =
        pids().into_iter().filter_map(|(n, p)| Some((n, p, ticks(p)?, Instant::now()))).collect();
    std::thread::sleep(at(CPU_WINDOW_S.1).saturating_duration_since(Instant::now()));
    // SAFETY: sysconf has no preconditions
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) }.max(1) as f64;
    first
        .into_iter()
        .filter_map(|(n, p, t0, i0)| {
            let t1 = ticks(p)?;
            Some((n, (t1 - t0) as f64 / hz / i0.elapsed().as_secs_f64() * 100.0))
        })
        .collect()
}

/// utime + stime of a process (clock ticks).
fn ticks(pid: i32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let rest = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    Some(f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?)
}

fn read_trace(path: &Path) -> Vec<(i64, i64)> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let (a, b) = l.split_once(',')?;
            Some((a.parse().ok()?, b.parse().ok()?))
        })
        .collect()
}

/// Solution stamp − IMU stamp (µs), matched by event time, the first seconds left out.
fn latency(out: &Path) -> Vec<f64> {
    latency_to(out, "strapdown.trace.csv")
}

/// Stamp of `trace` − IMU stamp (µs), matched by event time, the first seconds left out.
fn latency_to(out: &Path, trace: &str) -> Vec<f64> {
    let imu: HashMap<i64, i64> = read_trace(&out.join("imu.trace.csv")).into_iter().collect();
    let sol = read_trace(&out.join(trace));
    let t0 = sol.first().map_or(0, |s| s.0);
    let lat: Vec<f64> = sol
        .iter()
        .filter(|(t, _)| (*t - t0) as f64 / 1e9 >= SKIP_S)
        .filter_map(|(t, m)| imu.get(t).map(|i| (m - i) as f64 / 1e3))
        .collect();
    if lat.is_empty() {
        eprintln!("no latency samples in {}", out.display());
    }
    lat
}

// ---------------------------------------------------------------------------------------------
// live: consumers

/// Other consumers attached beside the measured one.
const CROWD: usize = 20;

struct Crowd {
    /// IMU published → solution received by the measured consumer (µs)
    lat: Vec<f64>,
    /// IMU published → solution published by the strapdown (µs): what the pipeline itself takes
    published: Vec<f64>,
    /// CPU % of the run's processes together, and of each consumer
    pipeline_cpu: f64,
    consumer_cpu: Vec<f64>,
}

/// The replay profile with the IMU driver, the strapdown and the filter at niceness −10, as
/// `launch/devices.toml` deploys them on a vehicle (ahead of its other processes).
fn prioritised_profile() -> PathBuf {
    let text = std::fs::read_to_string(root().join(PROFILE)).unwrap_or_default();
    let mut out = String::new();
    for line in text.lines() {
        out.push_str(line);
        out.push('\n');
        if ["strapnav-imu", "strapnav-strapdown", "strapnav-ekf"].iter().any(|b| line == format!("binary = \"{b}\"")) {
            out.push_str("nice = -10\n");
        }
    }
    let path = out_dir("bench-profile").join("replay-prioritised.toml");
    if let Err(e) = std::fs::write(&path, out) {
        eprintln!("{}: {e}", path.display());
    }
    path
}

fn crowd() {
    let data = dataset(100);
    let prioritised = prioritised_profile();
    let configurations = [
        ("every process at its profile's niceness (launch/replay.toml)", PathBuf::from(PROFILE)),
        ("the IMU driver, strapdown and filter at nice −10 (as launch/devices.toml)", prioritised),
    ];
    for (what, profile) in &configurations {
        let (mut alone, mut with) = (Vec::new(), Vec::new());
        for _ in 0..ROUNDS {
            alone.push(live_with_consumers(&data, profile, 0));
            with.push(live_with_consumers(&data, profile, CROWD));
        }
        report_crowd(what, alone, with);
    }
}

fn report_crowd(what: &str, alone: Vec<Crowd>, with: Vec<Crowd>) {
    let pool = |runs: Vec<Crowd>| {
        let n = runs.len().max(1) as f64;
        let mut all = Crowd { lat: Vec::new(), published: Vec::new(), pipeline_cpu: 0.0, consumer_cpu: Vec::new() };
        for r in runs {
            all.lat.extend(r.lat);
            all.published.extend(r.published);
            all.pipeline_cpu += r.pipeline_cpu / n;
            all.consumer_cpu.extend(r.consumer_cpu);
        }
        all
    };
    let (alone, with) = (pool(alone), pool(with));
    let (a, w) = (stats(&alone.lat), stats(&with.lat));
    let (pa, pw) = (stats(&alone.published), stats(&with.published));
    println!(
        "\n### Latency with outside consumers of the solution (µs, live, 100 Hz, 1× real time, {ROUNDS} rounds): {what}\n"
    );
    println!(
        "| other consumers attached | IMU → solution published, p50 / p99 / max | ratio p50 / p99 | IMU → received by one consumer, p50 / p99 / max | ratio p50 / p99 | samples |"
    );
    println!("|---|---|---|---|---|---|");
    println!(
        "| 0 | {:.0} / {:.0} / {:.0} | 1.00 / 1.00 | {:.0} / {:.0} / {:.0} | 1.00 / 1.00 | {} |",
        pa.0, pa.1, pa.2, a.0, a.1, a.2, a.3
    );
    println!(
        "| {CROWD} | {:.0} / {:.0} / {:.0} | {:.2} / {:.2} | {:.0} / {:.0} / {:.0} | {:.2} / {:.2} | {} |",
        pw.0,
        pw.1,
        pw.2,
        pw.0 / pa.0,
        pw.1 / pa.1,
        w.0,
        w.1,
        w.2,
        w.0 / a.0,
        w.1 / a.1,
        w.3
    );
    let each = |c: &[f64]| c.iter().sum::<f64>() / c.len().max(1) as f64;
    println!(
        "\n### CPU per consumer (% of one core, {:.0}–{:.0} s of each run, mean of {ROUNDS}): {what}\n",
        CPU_WINDOW_S.0, CPU_WINDOW_S.1
    );
    println!("| | 0 others | {CROWD} others | per added consumer |");
    println!("|---|---|---|---|");
    println!(
        "| strapnav's processes, together | {:.2} | {:.2} | {:+.3} |",
        alone.pipeline_cpu,
        with.pipeline_cpu,
        (with.pipeline_cpu - alone.pipeline_cpu) / CROWD as f64
    );
    println!("| a consumer itself | {:.2} | {:.2} | – |", each(&alone.consumer_cpu), each(&with.consumer_cpu));
}

fn live_with_consumers(data: &Path, profile: &Path, others: usize) -> Crowd {
    let args = live_args(data, 100);
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let started = Instant::now();
    let run = Run::start(&format!("bench-crowd-{others}"), &profile.display().to_string(), &argv);
    let out = run.out.clone();
    let root_dir = std::env::temp_dir().join("strapnav").join(&run.prefix);
    let exe = std::env::current_exe().unwrap_or_default();
    let mut children: Vec<Child> = Vec::new();
    for k in 0..=others {
        let a = consumers::ConsumerArgs {
            prefix: run.prefix.clone(),
            root: root_dir.display().to_string(),
            out: if k == 0 { out.join("consumer.trace.csv").display().to_string() } else { "-".into() },
            limit_s: DURATION_S + 60.0,
        };
        match Command::new(&exe).args(a.to_args()).stdout(Stdio::null()).spawn() {
            Ok(c) => children.push(c),
            Err(e) => eprintln!("consumer {k}: {e}"),
        }
    }
    let pids: Vec<i32> = children.iter().map(|c| c.id() as i32).collect();
    let cpu = cpu_window(started, || {
        let mut v = named(&out);
        v.extend(pids.iter().map(|&p| ("consumer".to_string(), p)));
        v
    });
    let done = run.wait();
    if !done.status.success() {
        eprintln!("strapnav run failed:\n{}", done.stderr);
    }
    for mut c in children {
        match c.wait() {
            Ok(s) if s.success() => {}
            other => eprintln!("a consumer ended: {other:?}"),
        }
    }
    let (cons, ours): (Vec<_>, Vec<_>) = cpu.into_iter().partition(|(n, _)| n == "consumer");
    Crowd {
        lat: latency_to(&out, "consumer.trace.csv"),
        published: latency(&out),
        pipeline_cpu: ours.iter().map(|(_, c)| c).sum(),
        consumer_cpu: cons.into_iter().map(|(_, c)| c).collect(),
    }
}

// ---------------------------------------------------------------------------------------------
// --fast throughput

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

fn throughput() {
    let data = out_dir("bench-dataset");
    let sim = Command::new(strapnav())
        .args(["sim", "--scenario", "paper", "--seed", "1", "--out"])
        .arg(&data)
        .current_dir(root())
        .output();
    if !sim.is_ok_and(|o| o.status.success()) {
        eprintln!("strapnav sim failed");
        return;
    }
    let samples = std::fs::read_to_string(data.join("imu.csv"))
        .map(|t| t.lines().filter(|l| !l.starts_with('#') && !l.starts_with("t_s")).count())
        .unwrap_or(0) as f64;
    const REPEATS: usize = 3;
    let solve_out = out_dir("bench-solve");
    let solve: Vec<f64> = (0..REPEATS)
        .map(|_| {
            let t = Instant::now();
            let _ = Command::new(strapnav()).arg("solve").arg(&data).arg("--out").arg(&solve_out).output();
            t.elapsed().as_secs_f64()
        })
        .collect();
    let solve_rate = samples / median(solve);
    println!("\n### `--fast` replay throughput (paper dataset, {samples} IMU samples, median of {REPEATS})\n");
    println!("| configuration | whole command, samples/s | pipeline only, samples/s | × solve |");
    println!("|---|---|---|---|");
    println!("| `strapnav solve` (in-process core) | {solve_rate:.0} | – | 1.00 |");
    for delay in ["0.05", "0.2", "1.0"] {
        let (mut whole, mut pipe) = (Vec::new(), Vec::new());
        for _ in 0..REPEATS {
            let set_delay = format!("nav.ekf.correction_delay_s={delay}");
            let dataset = data.display().to_string();
            let args =
                ["--fast", "--dataset", dataset.as_str(), "--set", "run.trace=true", "--set", set_delay.as_str()];
            let t = Instant::now();
            let (out, _, done) = Run::complete("bench-fast", "launch/replay.toml", &args);
            whole.push(t.elapsed().as_secs_f64());
            if !done.status.success() {
                eprintln!("run --fast failed:\n{}", done.stderr);
            }
            pipe.push(pipeline_s(&out));
        }
        let (w, p) = (samples / median(whole), samples / median(pipe));
        let what = if delay == "0.05" { "default".to_string() } else { "set".to_string() };
        println!(
            "| `strapnav run --fast`, correction delay D = {delay} s ({what}) | {w:.0} | {p:.0} | {:.2} / {:.2} |",
            w / solve_rate,
            p / solve_rate
        );
    }
}

/// First IMU sample published to last solution published (s).
fn pipeline_s(out: &Path) -> f64 {
    let imu = read_trace(&out.join("imu.trace.csv"));
    let sol = read_trace(&out.join("strapdown.trace.csv"));
    match (imu.first(), sol.last()) {
        (Some(a), Some(b)) => (b.1 - a.1) as f64 / 1e9,
        _ => f64::NAN,
    }
}
