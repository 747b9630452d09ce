//! Watching a run from outside it, as `ros2 topic` does: `strapnav echo` prints a topic,
//! `strapnav topics` lists them all with their types, ports and measured rates.

pub mod echo;
pub mod fields;
pub mod topics;

use anyhow::{Result, bail};
use std::path::Path;
use strapnav_msgs::topics as t;

/// The topics a person can watch, by the short names `echo` takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, strum::IntoStaticStr, strum::VariantArray)]
#[strum(serialize_all = "lowercase")]
pub enum Topic {
    Imu,
    Gps,
    Baro,
    Mag,
    Ins,
    Ekf,
    Solution,
    Mode,
    Health,
    Status,
    Start,
}

impl Topic {
    pub const ALL: &'static [Topic] = <Topic as strum::VariantArray>::VARIANTS;

    pub fn name(self) -> &'static str {
        match self {
            Topic::Imu => t::IMU,
            Topic::Gps => t::GPS,
            Topic::Baro => t::BARO,
            Topic::Mag => t::MAG,
            Topic::Ins => t::INS,
            Topic::Ekf => t::EKF,
            Topic::Solution => t::SOLUTION,
            Topic::Mode => t::MODE,
            Topic::Health => t::HEALTH,
            Topic::Status => t::STATUS,
            Topic::Start => t::START,
        }
    }

    /// The short name `echo` takes (`solution`).
    pub fn short(self) -> &'static str {
        self.into()
    }

    /// `solution`, `nav/solution` or `strapnav/nav/solution`.
    pub fn parse(s: &str) -> Result<Self> {
        let s = s.trim();
        let found = Topic::ALL
            .iter()
            .copied()
            .find(|x| x.short() == s || x.name() == s || x.name().strip_prefix("strapnav/") == Some(s));
        match found {
            Some(x) => Ok(x),
            None => {
                let names: Vec<&str> = Topic::ALL.iter().map(|x| x.short()).collect();
                let near = strapnav_nav::config::keys::nearest(s, names.iter().copied());
                bail!(
                    "unknown topic {s:?}{}: one of {}",
                    strapnav_nav::config::keys::did_you_mean(near),
                    names.join(", ")
                )
            }
        }
    }
}

/// Call `$f::<M>($args)` with `M` the message type of `$topic`.
macro_rules! with_message_type {
    ($topic:expr, $f:ident ( $($arg:expr),* )) => {
        match $topic {
            $crate::watch::Topic::Imu => $f::<strapnav_msgs::ImuSample>($($arg),*),
            $crate::watch::Topic::Gps => $f::<strapnav_msgs::GpsFix>($($arg),*),
            $crate::watch::Topic::Baro => $f::<strapnav_msgs::BaroSample>($($arg),*),
            $crate::watch::Topic::Mag => $f::<strapnav_msgs::MagSample>($($arg),*),
            $crate::watch::Topic::Ins => $f::<strapnav_msgs::InsState>($($arg),*),
            $crate::watch::Topic::Ekf => $f::<strapnav_msgs::EkfOutput>($($arg),*),
            $crate::watch::Topic::Solution => $f::<strapnav_msgs::NavSolution>($($arg),*),
            $crate::watch::Topic::Mode => $f::<strapnav_msgs::ModeChange>($($arg),*),
            $crate::watch::Topic::Health => $f::<strapnav_msgs::Health>($($arg),*),
            $crate::watch::Topic::Status => $f::<strapnav_msgs::RunStatus>($($arg),*),
            $crate::watch::Topic::Start => $f::<strapnav_msgs::RunStart>($($arg),*),
        }
    };
}
pub(crate) use with_message_type;

/// Whether the run a run file describes is still going: its launcher is alive.
pub fn launcher_alive(spec: &strapnav_node::RunSpec) -> bool {
    if spec.launcher_pid == 0 {
        // a run file from before launchers wrote their pid: assume it runs
        return true;
    }
    // the pid could be another program's by now: it must still be a strapnav launcher
    std::fs::read(format!("/proc/{}/cmdline", spec.launcher_pid))
        .map(|c| String::from_utf8_lossy(&c).contains("strapnav"))
        .unwrap_or(false)
}

/// The run file of a run that is going; a clear error for one that ended.
pub fn live_run(run: &Path) -> Result<strapnav_node::RunSpec> {
    let spec = strapnav_node::RunSpec::load(run)?;
    if !launcher_alive(&spec) {
        bail!(
            "{}: the run has ended (its launcher, pid {}, is gone): nothing to watch; its solution is in {}",
            run.display(),
            spec.launcher_pid,
            spec.out.dir.join("solution.csv").display()
        );
    }
    Ok(spec)
}

/// The name of this watcher's node: one per process.
pub fn node_name(what: &str) -> String {
    format!("{what}_{}", std::process::id())
}
