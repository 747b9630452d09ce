//! Other people's logs: a ROS 2 bag written by an independent tool (Python `rosbags`, rosbag2's
//! MCAP storage, CDR) from a simulated dataset, imported back into the dataset contract within
//! the formats' precision, its frames converted (ROS FLU/ENU → our FRD/NED), and solved.

use std::path::Path;
use std::process::Command;
use strapnav_io::{Dataset, GpsRow, ImuRow, MagRow};
use strapnav_system_tests::{out_dir, root, strapnav_cmd};

fn read<R: strapnav_io::Record>(ds: &Dataset) -> Vec<R> {
    ds.reader::<R>().and_then(|r| Ok(r.read_all()?.0)).unwrap_or_default()
}

#[test]
fn a_ros2_bag_written_by_rosbags_imports_as_the_dataset_it_came_from() {
    let probe = Command::new("python3").args(["-c", "import rosbags"]).output();
    assert!(
        probe.as_ref().is_ok_and(|o| o.status.success()),
        "python3 with rosbags is needed: pip install rosbags ({probe:?})"
    );
    let dir = out_dir("ros2-import");
    let (data, bag, imported) = (dir.join("data"), dir.join("bag"), dir.join("imported"));
    let sim = strapnav_cmd(&[
        "sim",
        "--scenario",
        "tests/scenarios/drive.toml",
        "--seed",
        "3",
        "--out",
        &data.display().to_string(),
    ]);
    assert!(sim.status.success(), "{}", sim.stderr);
    let w = Command::new("python3")
        .arg(root().join("tests/clients/write_ros2_bag.py"))
        .arg(&data)
        .arg(&bag)
        .output()
        .expect("python3 runs"); // ok: test
    assert!(w.status.success(), "{}", String::from_utf8_lossy(&w.stderr));

    // two Imu topics: the importer asks which
    let s = |p: &Path| p.display().to_string();
    let e = strapnav_cmd(&["import", "ros2-bag", &s(&bag), &s(&imported)]);
    assert!(
        !e.status.success() && e.stderr.contains("/imu/data, /imu/raw") && e.stderr.contains("--topic imu="),
        "{}",
        e.stderr
    );
    let e = strapnav_cmd(&["import", "ros2-bag", &s(&bag), &s(&imported), "--topic", "imu=/nope"]);
    assert!(!e.status.success() && e.stderr.contains("--topic imu=/nope: no such topic"), "{}", e.stderr);
    let _ = std::fs::remove_dir_all(&imported);
    let ok = strapnav_cmd(&["import", "ros2-bag", &s(&bag), &s(&imported), "--topic", "imu=/imu/data"]);
    assert!(ok.status.success(), "{}", ok.stderr);
    assert!(
        ok.stdout.contains("axes as body FRD: x,-y,-z") && ok.stdout.contains("carries no velocity"),
        "{}",
        ok.stdout
    );

    let (a, b) =
        (Dataset::open(&data).expect("the simulated dataset"), Dataset::open(&imported).expect("the imported dataset")); // ok: test
    assert_eq!(b.meta.date, a.meta.date, "the day of the stamps");
    let (ia, ib) = (read::<ImuRow>(&a), read::<ImuRow>(&b));
    assert_eq!(ia.len(), ib.len());
    let t0 = ia[0].t;
    for (x, y) in ia.iter().zip(&ib) {
        assert!((x.t - t0 - y.t).abs() < 1e-9, "t {} vs {}", x.t, y.t);
        assert_eq!((x.gyro_rad_s, x.accel_m_s2), (y.gyro_rad_s, y.accel_m_s2), "FRD → FLU → FRD is exact");
    }
    let (ga, gb) = (read::<GpsRow>(&a), read::<GpsRow>(&b));
    assert_eq!(ga.len(), gb.len());
    for (x, y) in ga.iter().zip(&gb) {
        let (Some(fx), Some(fy)) = (&x.fix, &y.fix) else {
            assert_eq!(x.fix.is_some(), y.fix.is_some());
            continue;
        };
        assert_eq!((fx.lat_deg, fx.lon_deg, fx.h_m), (fy.lat_deg, fy.lon_deg, fy.h_m));
        let close = |p: Option<f64>, q: Option<f64>| (p.unwrap_or(0.0) - q.unwrap_or(-1.0)).abs() < 1e-9;
        assert!(close(fx.hacc_m, fy.hacc_m) && close(fx.vacc_m, fy.vacc_m), "{fx:?} vs {fy:?}");
        assert_eq!(fy.vel_ned_m_s, None, "NavSatFix has no velocity");
    }
    let (ma, mb) = (read::<MagRow>(&a), read::<MagRow>(&b));
    assert_eq!(ma.len(), mb.len());
    for (x, y) in ma.iter().zip(&mb) {
        assert!(
            x.flux_ut.iter().zip(y.flux_ut).all(|(p, q)| (p - q).abs() < 1e-9),
            "{:?} vs {:?}",
            x.flux_ut,
            y.flux_ut
        );
    }
    assert_eq!(read::<strapnav_io::BaroRow>(&a).len(), read::<strapnav_io::BaroRow>(&b).len());

    // and it navigates
    let sol = dir.join("sol");
    let solved = strapnav_cmd(&["solve", &s(&imported), "--out", &s(&sol)]);
    assert!(solved.status.success(), "{}", solved.stderr);
    let rows = strapnav_system_tests::solution(&sol.join("solution.csv"));
    assert!(rows.iter().any(|r| r.mode == strapnav_io::Mode::Nav), "never navigated");
    let _ = std::fs::remove_dir_all(&dir);
}
