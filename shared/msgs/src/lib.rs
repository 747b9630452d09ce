//! strapnav's message contract on iceoryx2 shared memory.
//!
//! Every message is `#[repr(C)]`, fixed-size, free of pointers, and carries its sensor time
//! `t_ns` (signed nanoseconds on the run's shared clock: the dataset's clock in replay), a
//! per-publisher sequence number `seq` and `flags` ([`flags`]). Type names carry a version
//! (`strapnav::ImuSample::v1`): two processes connect only if name, size and alignment match,
//! so a changed layout gets a new version rather than a silent misreading.
//!
//! Frames and units: NED navigation frame, FRD body frame, radians, metres, seconds, SI.
//! Booleans are `u32` (0/1) and absent values NaN, so a C, C++ or Python client reads them
//! without Rust's layout rules. Every message's C layout, the codes and the services' settings
//! are in `docs/clients.md` (checked against these definitions by `tests/c_layout.rs`).

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Flag bits of every message.
pub mod flags {
    /// The publisher's last message: its stream ends here.
    pub const END: u32 = 1;
    /// Progress only ("nothing to say up to `t_ns`"): moves the stream's watermark, carries no data.
    pub const HEARTBEAT: u32 = 2;
    /// Connection probe of the start-up handshake: ignore.
    pub const HELLO: u32 = 4;
    /// On data (`ins/state`): the first state of a strapdown restarted from its checkpoint; the
    /// time since the previous state was the strapdown's absence, not the IMU's silence.
    pub const RESUMED: u32 = 8;
    /// On data (`mag/sample`): the sensor itself says the sample is unreliable (the TCM2's
    /// distortion or range error); consumers flag the sensor instead of using it.
    pub const DEVICE_FAULT: u32 = 16;
}

/// Bits of `faults` ([`NavSolution::faults`], [`EkfOutput::faults`], [`InsState::faults`]):
/// the inputs distrusted, as in `solution.csv`'s `faults` column.
pub mod faults {
    /// An IMU channel at its rail or stuck, or IMU samples missing (bridged).
    pub const IMU: u32 = 1;
    /// GPS positions rejected against the INS, or its velocity frozen.
    pub const GPS: u32 = 2;
    /// Barometer frozen or stepped (its heights rejected).
    pub const BARO: u32 = 4;
    /// Magnetic field disturbed (strength or dip off the World Magnetic Model), or rejected.
    pub const MAG: u32 = 8;
}

/// Topic names, all in one place. A run's prefix (iceoryx2 `global.prefix`) keeps runs apart.
pub mod topics {
    pub const IMU: &str = "strapnav/imu/sample";
    pub const GPS: &str = "strapnav/gps/fix";
    pub const BARO: &str = "strapnav/baro/sample";
    pub const MAG: &str = "strapnav/mag/sample";
    pub const INS: &str = "strapnav/ins/state";
    pub const EKF: &str = "strapnav/ekf/output";
    pub const SOLUTION: &str = "strapnav/nav/solution";
    pub const MODE: &str = "strapnav/nav/mode";
    pub const HEALTH: &str = "strapnav/sys/health";
    /// Every topic, in the recorder's topic-id order.
    pub const ALL: [&str; 9] = [IMU, GPS, BARO, MAG, INS, EKF, SOLUTION, MODE, HEALTH];
    /// Flow control of lossless replay: subscribers say how far they have read (not recorded).
    pub const ACK: &str = "strapnav/sys/ack";
    /// A live run's clock: when its first IMU sample is due (the launcher, once every driver
    /// is connected; not recorded).
    pub const START: &str = "strapnav/sys/start";
    /// The run's progress a few times a second: event time, mode, GPS state (the supervisor;
    /// not recorded).
    pub const STATUS: &str = "strapnav/sys/status";
    /// The run's own plumbing, beside [`ALL`].
    pub const CONTROL: [&str; 3] = [ACK, START, STATUS];
}

/// Navigation modes on the wire ([`ModeChange::mode`], [`RunStatus::mode`]).
pub mod mode {
    pub const STARTUP: u32 = 0;
    pub const ALIGN: u32 = 1;
    pub const NAV: u32 = 2;
    pub const OUTAGE: u32 = 3;
    pub const FAULT: u32 = 4;
    /// Each code's name, indexed by the code (as `solution.csv` spells them).
    pub const NAMES: [&str; 5] = ["STARTUP", "ALIGN", "NAV", "OUTAGE", "FAULT"];
}

/// Why the mode changed ([`ModeChange::reason`]); the codes are part of the contract: new
/// reasons get new numbers, none is ever reused.
pub mod reason {
    pub const ALIGNMENT_STARTED: u32 = 0;
    pub const ALIGNMENT_RESTARTED: u32 = 1;
    pub const ALIGNED: u32 = 2;
    pub const ALIGNED_WITHOUT_GPS: u32 = 3;
    pub const GPS_TIMEOUT: u32 = 4;
    pub const GPS_INVALID: u32 = 5;
    pub const GPS_POOR_ACCURACY: u32 = 6;
    pub const GPS_REJECTED: u32 = 7;
    pub const GPS_RECOVERED: u32 = 8;
    pub const IMU_STALE: u32 = 9;
    pub const IMU_RECOVERED: u32 = 10;
    pub const FILTER_DIVERGED: u32 = 11;
    pub const FILTER_STALLED: u32 = 12;
    pub const FILTER_RESUMED: u32 = 13;
    pub const STRAPDOWN_STALLED: u32 = 14;
    pub const STRAPDOWN_RESUMED: u32 = 15;
    pub const FILTER_CORRECTED: u32 = 16;
    /// Each code's name, indexed by the code.
    pub const NAMES: [&str; 17] = [
        "ALIGNMENT_STARTED",
        "ALIGNMENT_RESTARTED",
        "ALIGNED",
        "ALIGNED_WITHOUT_GPS",
        "GPS_TIMEOUT",
        "GPS_INVALID",
        "GPS_POOR_ACCURACY",
        "GPS_REJECTED",
        "GPS_RECOVERED",
        "IMU_STALE",
        "IMU_RECOVERED",
        "FILTER_DIVERGED",
        "FILTER_STALLED",
        "FILTER_RESUMED",
        "STRAPDOWN_STALLED",
        "STRAPDOWN_RESUMED",
        "FILTER_CORRECTED",
    ];
}

/// The strapdown's phase on the wire ([`InsState::phase`], [`NavSolution::phase`]).
pub mod phase {
    /// Waiting for a stationary vehicle (and a GPS position) to start aligning.
    pub const WAITING: u32 = 0;
    /// Averaging for the coarse alignment.
    pub const COARSE: u32 = 1;
    /// Aligned coarsely, mechanizing; the filter refines.
    pub const FINE: u32 = 2;
    pub const NAVIGATING: u32 = 3;
    pub const NAMES: [&str; 4] = ["WAITING", "COARSE", "FINE", "NAVIGATING"];
}

/// Bits of `seq` that count a publisher's messages (from 1); the bits above identify the
/// publisher instance (a restarted process numbers afresh under another instance).
pub const SEQ_COUNTER_BITS: u32 = 40;

/// A message's own number within its publisher's stream.
pub fn seq_counter(seq: u64) -> u64 {
    seq & ((1 << SEQ_COUNTER_BITS) - 1)
}

/// The GPS stream's state on the wire ([`RunStatus::gps`]).
pub mod gps_state {
    /// The run has no GPS stream.
    pub const NONE: u32 = 0;
    pub const WAITING: u32 = 1;
    pub const VALID: u32 = 2;
    pub const LOST: u32 = 3;
    pub const REJECTED: u32 = 4;
    pub const NAMES: [&str; 5] = ["NONE", "WAITING", "VALID", "LOST", "REJECTED"];
}

/// What every message starts with.
pub trait Message:
    Copy + Default + core::fmt::Debug + ZeroCopySend + Serialize + for<'de> Deserialize<'de> + 'static
{
    /// Topic the message travels on.
    const TOPIC: &'static str;
    /// Messages the topic keeps for a subscriber that joins late (iceoryx2 history): the last
    /// mode, health event, start and status reach a late joiner at once, like a latched topic.
    const HISTORY: usize = 0;
    /// The topic never holds its publisher back, in `--fast` runs too (a reader that is slow
    /// misses intermediate messages): the run's start and status.
    const NEVER_BLOCKS: bool = false;
    /// Publishers the topic admits: a stream's driver and its restarted self, by default;
    /// `sys/health` also hears every driver about its device.
    const MAX_PUBLISHERS: usize = 2;
    /// The type's name on the wire and in recordings (`strapnav::ImuSample::v1`).
    fn wire_type_name() -> &'static str {
        // SAFETY: iceoryx2's type name is the `#[type_name]` string; nothing else is touched
        unsafe { <Self as ZeroCopySend>::type_name() }
    }
    fn t_ns(&self) -> i64;
    fn seq(&self) -> u64;
    fn flags(&self) -> u32;
    /// Replace the sequence number (the publisher numbers what it sends).
    fn set_seq(&mut self, seq: u64);
    /// A data-free message (END, HEARTBEAT, HELLO) at `t_ns`.
    fn marker(t_ns: i64, seq: u64, flags: u32) -> Self;
    /// True for END.
    fn is_end(&self) -> bool {
        self.flags() & flags::END != 0
    }
    /// True for a message without data (HEARTBEAT or HELLO).
    fn is_marker(&self) -> bool {
        self.flags() & (flags::HEARTBEAT | flags::HELLO) != 0
    }
}

macro_rules! message {
    ($t:ident, $topic:expr) => {
        message!($t, $topic, history = 0, never_blocks = false);
    };
    ($t:ident, $topic:expr, history = $h:expr, never_blocks = $nb:expr) => {
        message!($t, $topic, history = $h, never_blocks = $nb, publishers = 2);
    };
    ($t:ident, $topic:expr, history = $h:expr, never_blocks = $nb:expr, publishers = $p:expr) => {
        impl Message for $t {
            const TOPIC: &'static str = $topic;
            const HISTORY: usize = $h;
            const NEVER_BLOCKS: bool = $nb;
            const MAX_PUBLISHERS: usize = $p;
            fn t_ns(&self) -> i64 {
                self.t_ns
            }
            fn seq(&self) -> u64 {
                self.seq
            }
            fn flags(&self) -> u32 {
                self.flags
            }
            fn set_seq(&mut self, seq: u64) {
                self.seq = seq;
            }
            fn marker(t_ns: i64, seq: u64, flags: u32) -> Self {
                Self { t_ns, seq, flags, ..Default::default() }
            }
        }
    };
}

/// One IMU interval ending at `t_ns`: mean rate and mean specific force, body FRD, as measured.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("strapnav::ImuSample::v1")]
#[repr(C)]
pub struct ImuSample {
    pub t_ns: i64,
    pub seq: u64,
    pub flags: u32,
    pub _reserved: u32,
    /// rad/s
    pub gyro_rad_s: [f64; 3],
    /// m/s²
    pub accel_m_s2: [f64; 3],
}
message!(ImuSample, topics::IMU);

/// A GPS receiver epoch (antenna position). `fix` 0: no fix (other fields meaningless).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("strapnav::GpsFix::v1")]
#[repr(C)]
pub struct GpsFix {
    pub t_ns: i64,
    pub seq: u64,
    pub flags: u32,
    /// 1: valid fix, 0: no fix.
    pub fix: u32,
    /// WGS-84 latitude, longitude (rad), ellipsoidal height (m).
    pub lat_rad: f64,
    pub lon_rad: f64,
    pub h_m: f64,
    /// NED velocity (m/s); NaN when the receiver gives none.
    pub vel_ned_m_s: [f64; 3],
    /// 1-σ accuracies: horizontal per axis (m), vertical (m), speed per axis (m/s); NaN: absent.
    pub hacc_m: f64,
    pub vacc_m: f64,
    pub sacc_m_s: f64,
}
message!(GpsFix, topics::GPS);

/// A barometer reading.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("strapnav::BaroSample::v1")]
#[repr(C)]
pub struct BaroSample {
    pub t_ns: i64,
    pub seq: u64,
    pub flags: u32,
    pub _reserved: u32,
    /// Static pressure (Pa).
    pub pressure_pa: f64,
    /// Sensor temperature (°C); NaN: absent.
    pub temperature_c: f64,
}
message!(BaroSample, topics::BARO);

/// A magnetometer reading, uncalibrated, body FRD.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("strapnav::MagSample::v1")]
#[repr(C)]
pub struct MagSample {
    pub t_ns: i64,
    pub seq: u64,
    pub flags: u32,
    pub _reserved: u32,
    /// µT
    pub flux_ut: [f64; 3],
}
message!(MagSample, topics::MAG);

/// The strapdown's state at one IMU epoch (strapdown → filter, supervisor).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("strapnav::InsState::v2")]
#[repr(C)]
pub struct InsState {
    pub t_ns: i64,
    pub seq: u64,
    pub flags: u32,
    /// [`phase`] code: 0 waiting, 1 coarse alignment, 2 fine alignment, 3 navigating.
    pub phase: u32,
    pub align_epoch: u32,
    /// 1 when judged stationary.
    pub stationary: u32,
    pub lat_rad: f64,
    pub lon_rad: f64,
    pub h_m: f64,
    /// NED (m/s)
    pub vel_ned_m_s: [f64; 3],
    /// Body-to-NED quaternion [w, x, y, z].
    pub q_bn: [f64; 4],
    /// Corrected mean specific force (m/s²) and rate (rad/s) of the last interval, body.
    pub f_b: [f64; 3],
    pub w_b: [f64; 3],
    pub dt_s: f64,
    pub gyro_bias_rad_s: [f64; 3],
    pub accel_bias_m_s2: [f64; 3],
    pub gyro_scale: [f64; 3],
    /// Mean barometric height of the coarse alignment (m AMSL); NaN: none.
    pub baro_reference_m: f64,
    /// Sequence number of the last filter output applied.
    pub applied_through: u64,
    /// Of the last interval, the time (s) mechanized on held values (a gap bridged, a railed
    /// IMU channel held). (v2 added it and the fields after it.)
    pub held_s: f64,
    /// Stationary time the alignment averaged (s); 0: started in motion.
    pub align_s: f64,
    /// [`faults`] bits the strapdown sees (IMU).
    pub faults: u32,
    /// Where the initial heading came from: 0 nothing (a configured guess), 1 magnetometer,
    /// 2 GPS course.
    pub heading_source: u32,
}
message!(InsState, topics::INS);

/// The filter's output (filter → strapdown, supervisor): a correction applied at the first
/// epoch ≥ t + D, the solution's 1-σ, and the filter's progress.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("strapnav::EkfOutput::v4")]
#[repr(C)]
pub struct EkfOutput {
    pub t_ns: i64,
    pub seq: u64,
    pub flags: u32,
    pub gps_rejected: u32,
    pub gps_fused: u32,
    pub diverged: u32,
    /// The filter has handled every input up to this time (ns): all its outputs up to it are out.
    pub progress_ns: i64,
    /// The filter's own output number (0 for progress-only messages): the strapdown reports the
    /// last one applied in [`InsState::applied_through`].
    pub output_seq: u64,
    /// Correction [δp NED m, δv NED m/s, δψ rad, δb_g rad/s, δb_a m/s², δs_g] (true = nominal + δ).
    pub correction: [f64; 18],
    /// Estimate subtracted from the published solution only (`paper` filter).
    pub output_offset: [f64; 18],
    pub std_pos_ned_m: [f64; 3],
    pub std_vel_ned_m_s: [f64; 3],
    pub std_att_rad: [f64; 3],
    /// 1-σ of the gyro and accelerometer bias estimates (rad/s, m/s²): how fast the solution's
    /// errors grow while the filter's outputs are late. (v2 added them.)
    pub std_gyro_bias_rad_s: [f64; 3],
    pub std_accel_bias_m_s2: [f64; 3],
    /// [`faults`] bits: the inputs the filter distrusts. (v3 added it.)
    pub faults: u32,
    pub _reserved: u32,
    /// How far the published solution is carried ahead of the IMU's stamps (s, ≥ 0: the IMU's
    /// clock found behind the GPS's), and the velocity (NED m/s) and attitude (NED rotation
    /// vector, rad) changes over that time. (v4 added them.)
    pub lead_s: f64,
    pub lead_d_vel_ned_m_s: [f64; 3],
    pub lead_d_att_ned_rad: [f64; 3],
}
message!(EkfOutput, topics::EKF);

/// The navigation solution at one IMU epoch (strapdown → consumers, recorder).
///
/// C layout (all little-endian, 8-byte aligned, 208 bytes):
/// `int64 t_ns; uint64 seq; uint32 flags; uint32 phase; double lat_rad, lon_rad, h_m;
/// double vel_ned_m_s[3]; double q_bn[4]; double roll_rad, pitch_rad, yaw_rad;
/// double std_pos_ned_m[3]; double std_vel_ned_m_s[3]; double std_att_ned_rad[3];
/// uint32 faults; uint32 _reserved;` — attitude ZYX from body FRD to NED, yaw from true
/// north; std NaN before the filter runs. (v2 added `std_att_ned_rad`, v3 `faults`.)
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("strapnav::NavSolution::v3")]
#[repr(C)]
pub struct NavSolution {
    pub t_ns: i64,
    pub seq: u64,
    pub flags: u32,
    /// The strapdown's phase (as [`InsState::phase`]); the navigation mode is on `nav/mode`.
    pub phase: u32,
    pub lat_rad: f64,
    pub lon_rad: f64,
    pub h_m: f64,
    pub vel_ned_m_s: [f64; 3],
    pub q_bn: [f64; 4],
    pub roll_rad: f64,
    pub pitch_rad: f64,
    pub yaw_rad: f64,
    pub std_pos_ned_m: [f64; 3],
    pub std_vel_ned_m_s: [f64; 3],
    /// 1-σ of the attitude error as a NED rotation vector (rad): tilt about north and east,
    /// heading about down.
    pub std_att_ned_rad: [f64; 3],
    /// [`faults`] bits: the inputs the solution distrusts (the `faults` column).
    pub faults: u32,
    pub _reserved: u32,
}
message!(NavSolution, topics::SOLUTION);

/// A navigation mode transition (supervisor → everyone).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("strapnav::ModeChange::v1")]
#[repr(C)]
pub struct ModeChange {
    pub t_ns: i64,
    pub seq: u64,
    pub flags: u32,
    /// [`mode`] code: 0 STARTUP, 1 ALIGN, 2 NAV, 3 OUTAGE, 4 FAULT.
    pub mode: u32,
    /// [`reason`] code.
    pub reason: u32,
    pub _reserved: u32,
}
message!(ModeChange, topics::MODE, history = 1, never_blocks = false);

/// [`Health::event`] codes.
pub mod health_event {
    /// A process died (the supervisor).
    pub const DIED: u32 = 1;
    /// A process (re)appeared (the supervisor).
    pub const APPEARED: u32 = 2;
    /// A driver's device is gone: unplugged, failing, silent (the driver).
    pub const DEVICE_LOST: u32 = 3;
    /// A driver's device is back (the driver).
    pub const DEVICE_BACK: u32 = 4;
    pub const NAMES: [&str; 5] = ["", "died", "appeared", "device lost", "device back"];
}

/// Process liveness as the supervisor sees it, and device losses as the drivers see them.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("strapnav::Health::v1")]
#[repr(C)]
pub struct Health {
    /// The supervisor's latest event time when it noticed (a driver's: its stream's).
    pub t_ns: i64,
    pub seq: u64,
    pub flags: u32,
    /// [`health_event`] code: 1 a process died, 2 a process (re)appeared, 3 a driver's device
    /// is lost, 4 it is back.
    pub event: u32,
    /// Process id of the node concerned.
    pub pid: u32,
    pub _reserved: u32,
    /// Node name, NUL-padded UTF-8.
    pub node: [u8; 32],
}
// the supervisor and up to four drivers, each possibly restarted (×2), and spares
message!(Health, topics::HEALTH, history = 1, never_blocks = false, publishers = 16);

/// Flow control (`--fast` replay): a subscriber has received every message of `topic` up to
/// the publisher's sequence number `received`.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("strapnav::Ack::v1")]
#[repr(C)]
pub struct Ack {
    pub t_ns: i64,
    pub seq: u64,
    pub flags: u32,
    /// Index of the topic in [`topics::ALL`].
    pub topic: u32,
    /// Identity of the subscribing node (a hash of its name and process id).
    pub node: u64,
    pub received: u64,
}
message!(Ack, topics::ACK);

/// A live run's clock (launcher → drivers): event time `t_ns` is due at `epoch_mono_ns` on
/// the host's monotonic clock (CLOCK_MONOTONIC, ns), every later time at `speed` × real time.
/// Sent once every driver is connected, and repeated, so a restarted driver rejoins the same
/// timeline.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("strapnav::RunStart::v1")]
#[repr(C)]
pub struct RunStart {
    pub t_ns: i64,
    pub seq: u64,
    pub flags: u32,
    pub _reserved: u32,
    pub epoch_mono_ns: i64,
    pub speed: f64,
}
message!(RunStart, topics::START, history = 1, never_blocks = true);

/// The run's progress (supervisor → launcher, dashboards), a few times a second of wall time.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("strapnav::RunStatus::v1")]
#[repr(C)]
pub struct RunStatus {
    /// The supervisor's event time: every input up to it is handled.
    pub t_ns: i64,
    pub seq: u64,
    pub flags: u32,
    /// As [`ModeChange::mode`].
    pub mode: u32,
    /// [`gps_state`] code: 0 no GPS stream in the run, 1 no good fix yet, 2 valid, 3 lost
    /// (timeout, no fix or poor accuracy), 4 rejected by the filter.
    pub gps: u32,
    pub _reserved: u32,
    /// Event time of the last good fix (ns); `i64::MIN`: none yet.
    pub last_fix_ns: i64,
}
message!(RunStatus, topics::STATUS, history = 1, never_blocks = true);

impl Health {
    /// The event about `node` (its name cut to 31 bytes).
    pub fn about(t_ns: i64, event: u32, node: &str, pid: u32) -> Self {
        let mut name = [0u8; 32];
        let b = node.as_bytes();
        let n = b.len().min(31);
        name[..n].copy_from_slice(&b[..n]);
        Self { t_ns, event, pid, node: name, ..Default::default() }
    }

    pub fn node_name(&self) -> String {
        let end = self.node.iter().position(|b| *b == 0).unwrap_or(self.node.len());
        String::from_utf8_lossy(&self.node[..end]).into_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_solution_has_the_documented_c_layout() {
        assert_eq!(core::mem::size_of::<NavSolution>(), 208);
        assert_eq!(core::mem::align_of::<NavSolution>(), 8);
        assert_eq!(core::mem::offset_of!(NavSolution, lat_rad), 24);
        assert_eq!(core::mem::offset_of!(NavSolution, std_vel_ned_m_s), 152);
        assert_eq!(core::mem::offset_of!(NavSolution, std_att_ned_rad), 176);
        assert_eq!(core::mem::offset_of!(NavSolution, faults), 200);
    }

    #[test]
    fn markers_carry_their_flags() {
        let m = ImuSample::marker(5, 1, flags::END);
        assert!(m.is_end() && !m.is_marker());
        assert!(GpsFix::marker(5, 2, flags::HEARTBEAT).is_marker());
    }
}
