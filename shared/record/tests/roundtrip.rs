//! A log made into a recording and read back: every message of every topic as it was (NaN
//! included), markers left out, the Foxglove channels beside the solution, metadata and the
//! run file kept.

use std::collections::BTreeMap;
use strapnav_msgs::{self as m, Message, flags};
use strapnav_node::log::LogWriter;
use strapnav_record::{Recorded, from_log};

/// A scratch folder, removed when the test ends however it ends.
struct Tmp(std::path::PathBuf);

impl Drop for Tmp {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn tmp(name: &str) -> Tmp {
    let d = std::env::temp_dir().join(format!("strapnav-record-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    Tmp(d)
}

fn same<M: Message>(a: &[M], b: &[M]) {
    // Debug prints NaN as NaN: equal text is equal bits here (no −0.0 is written)
    assert_eq!(format!("{a:?}"), format!("{b:?}"), "{}", M::TOPIC);
}

#[test]
fn every_topic_reads_back_as_written() {
    let scratch = tmp("all");
    let d = &scratch.0;
    let log = d.join("messages.log");
    let mut w = LogWriter::create(&log).unwrap();
    let imu: Vec<m::ImuSample> = (1..=50)
        .map(|k| m::ImuSample {
            t_ns: k * 10_000_000,
            seq: k as u64,
            gyro_rad_s: [1e-3 * k as f64, -0.5, 0.1],
            accel_m_s2: [0.01, 0.02, -9.81],
            ..Default::default()
        })
        .collect();
    let gps = vec![m::GpsFix {
        t_ns: 200_000_000,
        seq: 1,
        fix: 1,
        lat_rad: 0.78166,
        lon_rad: 0.35691,
        h_m: 120.5,
        vel_ned_m_s: [f64::NAN; 3],
        hacc_m: 2.5,
        vacc_m: f64::NAN,
        sacc_m_s: 0.1,
        ..Default::default()
    }];
    let sols: Vec<m::NavSolution> = (1..=50)
        .map(|k| m::NavSolution {
            t_ns: k * 10_000_000,
            seq: k as u64,
            phase: 3,
            lat_rad: if k < 3 { f64::NAN } else { 0.78166 },
            lon_rad: 0.35691,
            h_m: 120.0,
            q_bn: [1.0, 0.0, 0.0, 0.0],
            std_pos_ned_m: [1.0, 1.2, 2.0],
            ..Default::default()
        })
        .collect();
    let mode = vec![m::ModeChange { t_ns: 5, seq: 1, mode: 1, reason: 2, ..Default::default() }];
    let ekf = vec![m::EkfOutput { t_ns: 300_000_000, seq: 1, correction: [0.5; 18], ..Default::default() }];
    let health = vec![m::Health::about(7, 3, "gps", 4711)];
    for x in &imu {
        w.write(x).unwrap();
    }
    w.write(&m::ImuSample::marker(600_000_000, 51, flags::END)).unwrap();
    for x in &gps {
        w.write(x).unwrap();
    }
    for x in &sols {
        w.write(x).unwrap();
    }
    for x in &mode {
        w.write(x).unwrap();
    }
    for x in &ekf {
        w.write(x).unwrap();
    }
    for x in &health {
        w.write(x).unwrap();
    }
    w.flush().unwrap();
    drop(w);
    let mcap = d.join("run.mcap");
    let meta = BTreeMap::from([("name".to_string(), "test".to_string())]);
    let c = from_log(&log, &mcap, meta.clone(), &[("run.toml", "application/toml", b"[bus]\n".to_vec())]).unwrap();
    assert_eq!((c.frames, c.written.markers, c.written.unknown, c.corrupt, c.truncated), (105, 1, 0, 0, false));

    let r = Recorded::open(&mcap).unwrap();
    same(&imu, &r.messages::<m::ImuSample>().unwrap().0);
    same(&gps, &r.messages::<m::GpsFix>().unwrap().0);
    same(&sols, &r.messages::<m::NavSolution>().unwrap().0);
    same(&mode, &r.messages::<m::ModeChange>().unwrap().0);
    same(&ekf, &r.messages::<m::EkfOutput>().unwrap().0);
    same(&health, &r.messages::<m::Health>().unwrap().0);
    let channels = r.channels().unwrap();
    let count = |t: &str| channels.get(t).copied();
    assert_eq!(count(m::ImuSample::TOPIC), Some(50));
    // no location or pose without a position
    assert_eq!((count("/strapnav/location"), count("/strapnav/pose")), (Some(48), Some(48)));
    assert_eq!(r.run_metadata().unwrap(), meta);
    assert_eq!(r.attachment("run.toml").unwrap().as_deref(), Some(&b"[bus]\n"[..]));
}

#[test]
fn a_cut_log_gives_the_recording_of_what_it_holds_and_says_so() {
    let scratch = tmp("cut");
    let d = &scratch.0;
    let log = d.join("messages.log");
    let mut w = LogWriter::create(&log).unwrap();
    for k in 1..=10 {
        w.write(&m::ImuSample { t_ns: k, ..Default::default() }).unwrap();
    }
    w.flush().unwrap();
    drop(w);
    let len = std::fs::metadata(&log).unwrap().len();
    std::fs::OpenOptions::new().write(true).open(&log).unwrap().set_len(len - 3).unwrap();
    let c = from_log(&log, &d.join("run.mcap"), BTreeMap::new(), &[]).unwrap();
    assert_eq!((c.frames, c.truncated), (9, true));
    assert_eq!(Recorded::open(&d.join("run.mcap")).unwrap().messages::<m::ImuSample>().unwrap().0.len(), 9);
}
