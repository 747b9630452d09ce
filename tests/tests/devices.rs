//! The device drivers through the launcher, without hardware: `strapnav emulate` plays the
//! paper scenario as the devices' byte streams (UBX on a pseudo-terminal, TCM2 on another, an
//! IIO capture, a BMP180 chip model on an I²C socket), with garbage on the lines and the GPS
//! unplugged for 10 s; `launch/devices.toml` navigates from them. (Its own test binary: a live
//! run at 10× real time wants the machine to itself.)

use std::path::Path;
use std::process::{Command, Stdio};
use strapnav_io::Mode;
use strapnav_system_tests::*;

/// Play at this many times real time (the run's clock goes as fast).
const SPEED: &str = "10";
const UNPLUG_AT: f64 = 500.0;
const UNPLUG_S: f64 = 10.0;
/// The compass raises its distortion flag here.
const DISTORT_AT: f64 = 700.0;
const DISTORT_S: f64 = 20.0;

fn offset_s(link: &Path) -> f64 {
    let text = std::fs::read_to_string(link.join("clock.toml")).unwrap_or_default();
    let v: toml::Table = toml::from_str(&text).unwrap_or_default();
    v.get("time_offset_s").and_then(toml::Value::as_float).unwrap_or(f64::NAN)
}

/// The evaluator's report of a device run's solution, its times put on the dataset's clock.
fn report(dataset: &Path, solution: &Path, offset_s: f64) -> strapnav_eval::Report {
    let mut input = strapnav_eval::EvalInput::load(dataset, solution).expect("evaluation input loads"); // ok: test
    for r in &mut input.solution {
        r.t -= offset_s;
    }
    strapnav_eval::evaluate(&input).expect("evaluation runs").0 // ok: test
}

#[test]
fn the_device_drivers_navigate_the_paper_scenario_from_emulated_devices() {
    let out = out_dir("devices");
    let data = out.join("paper");
    let done = strapnav_cmd(&["sim", "--scenario", "paper", "--seed", "1", "--out", &data.display().to_string()]);
    assert!(done.status.success(), "sim failed: {}", done.stderr);
    // the replay of the same data, in one process: the figures to match
    let solve = out.join("solve");
    let done = strapnav_cmd(&["solve", &data.display().to_string(), "--out", &solve.display().to_string()]);
    assert!(done.status.success(), "solve failed: {}", done.stderr);
    let replay = evaluate(&data, &solve.join("solution.csv"));

    let link = out.join("link");
    let unplug = format!("gps:{UNPLUG_AT}:{UNPLUG_S}");
    let distort = format!("{DISTORT_AT}:{DISTORT_S}");
    let data_arg = data.display().to_string();
    let link_arg = link.display().to_string();
    let emu_args = [
        "emulate",
        &data_arg,
        "--link",
        &link_arg,
        "--speed",
        SPEED,
        "--garbage",
        "0.02",
        "--unplug",
        &unplug,
        "--distort",
        &distort,
        "--lead",
        "3",
    ];
    let emulator = Command::new(strapnav())
        .args(emu_args)
        .current_dir(root())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the emulator starts"); // ok: test
    // the devices exist once the emulator has linked them; the run's drivers open them (and
    // would keep trying if they were not there yet)
    let path = |p: &str| link.join(p).display().to_string();
    let sets = [
        format!("sources.gps.path={}", path("gps")),
        format!("sources.mag.path={}", path("mag")),
        format!("sources.imu.sysfs={}", path("imu")),
        format!("sources.imu.dev={}", path("imu/iio:device0")),
        format!("sources.baro.bus=emulator:{}", path("baro.i2c")),
    ];
    let mut args = vec!["--speed", SPEED];
    for s in &sets {
        args.extend(["--set", s.as_str()]);
    }
    let run = Run::start_in(&out.join("run"), &prefix("devices"), "launch/devices.toml", &args, None);
    // devices never end: the run is stopped (as a vehicle's is) when the emulator has played
    // the whole drive
    let emu = emulator.wait_with_output().expect("the emulator ends"); // ok: test
    let emu_log = String::from_utf8_lossy(&emu.stderr).into_owned();
    run.signal(libc::SIGINT);
    let (run_out, run_prefix) = (run.out.clone(), run.prefix.clone());
    let finished = run.wait();
    assert!(emu.status.success(), "the emulator failed:\n{emu_log}");
    assert_eq!(finished.status.code(), Some(130), "the run after SIGINT:\n{}", finished.stderr);
    assert_clean(&run_out, &run_prefix);
    assert!(emu_log.contains("garbage bytes") && !emu_log.contains(" 0 garbage bytes"), "{emu_log}");

    // the GPS driver read through the garbage and the unplugging, and was never restarted
    let gps_log = std::fs::read_to_string(run_out.join("gps.log")).unwrap_or_default();
    assert!(gps_log.contains("is back after"), "the receiver's return:\n{gps_log}");
    assert!(gps_log.contains("garbage bytes") && gps_log.contains("bad checksums"), "defects counted:\n{gps_log}");
    assert!(!finished.stderr.contains("restarted gps"), "the GPS driver was restarted:\n{}", finished.stderr);
    // and said so on sys/health, as the recorder kept it: lost, then back
    let log = strapnav_node::log::LogReader::open(&run_out.join("messages.log")).expect("messages.log"); // ok: test
    let gps_events: Vec<u32> = log
        .filter_map(|f| f.decode::<strapnav_msgs::Health>())
        .filter(|h| h.node_name() == "gps")
        .map(|h| h.event)
        .collect();
    use strapnav_msgs::health_event::{DEVICE_BACK, DEVICE_LOST};
    assert!(gps_events.windows(2).any(|w| w == [DEVICE_LOST, DEVICE_BACK]), "GPS health events: {gps_events:?}");

    // on the dataset's clock
    let offset = offset_s(&link);
    assert!(offset.is_finite(), "no clock.toml in {}", link.display());
    let mut rows = solution(&run_out.join("solution.csv"));
    for r in &mut rows {
        r.t -= offset;
    }
    // OUTAGE within 2 s of the receiver's unplugging, NAV again after it is back
    let out_at = rows.iter().find(|r| r.t > UNPLUG_AT - 1.0 && r.mode == Mode::Outage).map(|r| r.t);
    let Some(out_at) = out_at else { panic!("no OUTAGE after the GPS was unplugged") };
    assert!(out_at < UNPLUG_AT + 2.0, "OUTAGE at {out_at:.2} s, unplugged at {UNPLUG_AT} s");
    let back = rows.iter().find(|r| r.t > UNPLUG_AT + UNPLUG_S && r.mode == Mode::Nav).map(|r| r.t);
    assert!(back.is_some_and(|t| t < UNPLUG_AT + UNPLUG_S + 20.0), "NAV again at {back:?}");
    assert!(rows.iter().all(|r| r.mode != Mode::Fault), "no FAULT");
    // the compass's distortion flag is the magnetometer's fault flag, and only then
    let mag = |r: &&strapnav_io::SolutionRow| r.faults & strapnav_msgs::faults::MAG != 0;
    let flagged = rows.iter().find(|r| r.t >= DISTORT_AT && mag(r)).map(|r| r.t);
    assert!(flagged.is_some_and(|t| t < DISTORT_AT + 1.0), "mag flagged at {flagged:?}, distorted from {DISTORT_AT} s");
    let outside = rows
        .iter()
        .filter(|r| r.mode == Mode::Nav && (r.t < DISTORT_AT || r.t > DISTORT_AT + DISTORT_S + 5.0))
        .filter(mag)
        .count();
    assert!(outside < 500, "{outside} rows flag the magnetometer outside the distortion");

    let live = report(&data, &run_out.join("solution.csv"), offset);
    eprintln!("replay: {}\nlive from emulated devices: {}", replay.table(), live.table());
    let near = |what: &str, a: f64, b: f64, ratio: f64, plus: f64| {
        assert!(a <= ratio * b + plus, "{what}: {a:.3} from the devices against {b:.3} replayed");
    };
    // within the live run's noise, and the GPS's absence: 10 s unplugged, the time to find it
    // again, fixes lost to the corrupted frames
    near("horizontal RMS", live.horizontal_rms_m, replay.horizontal_rms_m, 1.3, 0.3);
    let (Some(ld), Some(rd)) = (live.drift_rms_outage_m, replay.drift_rms_outage_m) else { panic!("no outage drift") };
    near("N drift in outages", ld.n, rd.n, 1.5, 0.2);
    near("E drift in outages", ld.e, rd.e, 1.5, 0.2);
    let (Some(la), Some(ra)) = (live.attitude_rms_deg, replay.attitude_rms_deg) else { panic!("no attitude") };
    for (a, b) in [(la.roll, ra.roll), (la.pitch, ra.pitch), (la.yaw, ra.yaw)] {
        near("attitude", a, b, 1.3, 0.03);
    }
    near("height wrt start", live.height_rel_rms_m, replay.height_rel_rms_m, 1.3, 0.15);
    assert!(live.rows_evaluated > 50_000, "{} rows evaluated", live.rows_evaluated);
}
