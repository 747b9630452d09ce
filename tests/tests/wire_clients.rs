//! The emulated devices' byte streams read by independent decoders: a u-blox receiver's UBX by
//! `pyubx2`, its NMEA by `pynmeagps` (Python packages written from the protocol specifications,
//! not from this code). What they decode must be the dataset the emulator played.

use std::io::BufRead;
use std::path::Path;
use std::process::{Command, Stdio};
use strapnav_system_tests::*;

/// Reads the receiver's port until it closes; one line per fix: `t lat lon h vn ve` (NaN where
/// the protocol has no such field).
const UBX_CLIENT: &str = r#"
import sys
from pyubx2 import UBXReader, UBX_PROTOCOL
port = open(sys.argv[1], "rb", buffering=0)
try:
    for raw, msg in UBXReader(port, protfilter=UBX_PROTOCOL, quitonerror=0):
        if msg is not None and msg.identity == "NAV-PVT" and msg.fixType == 3:
            print(msg.iTOW / 1000.0, msg.lat, msg.lon, msg.height / 1000.0, msg.velN / 1000.0, msg.velE / 1000.0, flush=True)
except OSError:
    pass
"#;

const NMEA_CLIENT: &str = r#"
import sys
from pynmeagps import NMEAReader
port = open(sys.argv[1], "rb", buffering=0)
try:
    for raw, msg in NMEAReader(port, quitonerror=0):
        if msg is not None and msg.msgID == "GGA" and msg.quality == 1:
            t = msg.time.hour * 3600 + msg.time.minute * 60 + msg.time.second + msg.time.microsecond / 1e6
            print(t, msg.lat, msg.lon, msg.alt + msg.sep, "nan", "nan", flush=True)
except OSError:
    pass
"#;

/// Play the golden dataset's GPS as `protocol` and decode it with `client`: the fixes it read.
fn decoded(tag: &str, protocol: &str, client: &str) -> Vec<[f64; 6]> {
    let out = out_dir(tag);
    let link = out.join("link");
    let data = root().join("shared/replay/tests/golden/dataset");
    let (data_arg, link_arg) = (data.display().to_string(), link.display().to_string());
    let mut emulator = Command::new(strapnav())
        .args(["emulate", &data_arg, "--link", &link_arg, "--speed", "20", "--gps", protocol, "--lead", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the emulator starts"); // ok: test
    // its first line says the devices are linked (the data then waits in the line for
    // whoever opens it)
    let mut lines = std::io::BufReader::new(emulator.stderr.take().expect("piped")).lines(); // ok: test
    let first = lines.next().and_then(Result::ok).unwrap_or_default();
    assert!(first.contains("as devices in"), "the emulator said: {first}");
    let reader = Command::new("python3")
        .args(["-c", client])
        .arg(link.join("gps"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python3 starts"); // ok: test
    let rest: Vec<String> = lines.map_while(Result::ok).collect();
    let status = emulator.wait().expect("the emulator ends"); // ok: test
    assert!(status.success(), "emulator: {}", rest.join("\n"));
    let got = reader.wait_with_output().expect("the client ends"); // ok: test
    let stderr = String::from_utf8_lossy(&got.stderr);
    assert!(got.status.success(), "the {protocol} client failed (pip install pyubx2 pynmeagps):\n{stderr}");
    String::from_utf8_lossy(&got.stdout)
        .lines()
        .filter_map(|l| {
            let v: Vec<f64> = l.split_whitespace().filter_map(|x| x.parse().ok()).collect();
            <[f64; 6]>::try_from(v).ok()
        })
        .collect()
}

fn dataset_fixes(data: &Path) -> Vec<strapnav_io::GpsRow> {
    let ds = strapnav_io::Dataset::open(data).expect("dataset"); // ok: test
    ds.gps().expect("gps.csv").read_all().expect("reads").0 // ok: test
}

fn check(fixes: &[[f64; 6]], protocol: &str, h_tol_m: f64) {
    let rows = dataset_fixes(&root().join("shared/replay/tests/golden/dataset"));
    let with_fix: Vec<_> = rows.iter().filter(|r| r.fix.is_some()).collect();
    assert!(fixes.len() + 1 >= with_fix.len(), "{protocol}: {} fixes decoded of {}", fixes.len(), with_fix.len());
    for f in fixes {
        let row = with_fix.iter().find(|r| (r.t - f[0]).abs() < 1e-3);
        let Some(fix) = row.and_then(|r| r.fix) else {
            panic!("{protocol}: a fix at t = {} the dataset has not", f[0])
        };
        assert!(
            (f[1] - fix.lat_deg).abs() < 2e-7 && (f[2] - fix.lon_deg).abs() < 2e-7,
            "{protocol} at {}: {f:?} vs {fix:?}",
            f[0]
        );
        assert!((f[3] - fix.h_m).abs() < h_tol_m, "{protocol} height at {}: {} vs {}", f[0], f[3], fix.h_m);
        if let (Some(v), true) = (fix.vel_ned_m_s, f[4].is_finite()) {
            assert!(
                (f[4] - v[0]).abs() < 1.5e-3 && (f[5] - v[1]).abs() < 1.5e-3,
                "{protocol} velocity at {}: {f:?} vs {v:?}",
                f[0]
            );
        }
    }
}

#[test]
fn pyubx2_reads_the_emulated_receivers_nav_pvt() {
    let fixes = decoded("wire-ubx", "ubx", UBX_CLIENT);
    check(&fixes, "UBX", 1.5e-3);
}

#[test]
fn pynmeagps_reads_the_emulated_receivers_nmea() {
    let fixes = decoded("wire-nmea", "nmea", NMEA_CLIENT);
    check(&fixes, "NMEA", 1.5e-3);
}
