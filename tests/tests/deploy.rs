//! Deployment: one command installs every binary a run needs, and the installed launcher runs
//! a profile from where it was installed.

use std::process::Command;
use strapnav_system_tests::{out_dir, root, strapnav};

#[test]
fn an_installed_strapnav_finds_every_process_binary_beside_it_and_runs() {
    let dir = out_dir("install");
    let bin = dir.join("bin");
    let got = Command::new(strapnav()).arg("install").arg(&bin).current_dir(root()).output().expect("strapnav runs"); // ok: test
    let text = String::from_utf8_lossy(&got.stdout).to_string();
    assert!(got.status.success(), "{text}{}", String::from_utf8_lossy(&got.stderr));
    for b in [
        "strapnav",
        "strapnav-imu",
        "strapnav-gps",
        "strapnav-baro",
        "strapnav-mag",
        "strapnav-strapdown",
        "strapnav-ekf",
        "strapnav-supervisor",
        "strapnav-recorder",
    ] {
        assert!(bin.join(b).is_file(), "{b} not installed: {text}");
    }
    assert!(
        dir.join("share/strapnav/paper.toml").is_file() && dir.join("share/strapnav/devices.toml").is_file(),
        "{text}"
    );
    let out = dir.join("run");
    let run = Command::new(bin.join("strapnav"))
        .args(["run", "tests/profiles/drive.toml", "--fast", "--out"])
        .arg(&out)
        .current_dir(root())
        .output()
        .expect("the installed strapnav runs"); // ok: test
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    assert!(out.join("run.mcap").is_file() && out.join("solution.csv").is_file());

    // installing again over itself (binaries in use elsewhere are replaced, not written into)
    let again = Command::new(bin.join("strapnav")).arg("install").arg(&bin).current_dir(root()).output().expect("runs"); // ok: test
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}
