//! Launch profiles: which processes run, where each sensor stream comes from, the navigation
//! configuration, and each process's restart policy.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use strapnav_nav::NavConfig;
use strapnav_nav::config::keys;
use strapnav_nav::config::{Origin, Override};
use strapnav_node::run::Faults;
use strapnav_node::{Sensor, SourceSpec};

/// When a process that exits is started again.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Restart {
    Never,
    OnFailure,
}

/// `[[process]]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Process {
    /// Node name on the bus (unique in the profile).
    pub name: String,
    /// Executable, found next to `strapnav` (e.g. `strapnav-imu`).
    pub binary: String,
    #[serde(default = "never")]
    pub restart: Restart,
    #[serde(default)]
    pub max_restarts: u32,
    #[serde(default = "default_delay")]
    pub restart_delay_s: f64,
    /// Scheduling niceness (−20 highest … 0 normal … 19 lowest): where the cores are
    /// contended, a process with a higher value yields to the navigation (the profiles give the
    /// recorder and the supervisor 10, so in `--fast` the strapdown–filter loop gets the cores
    /// first). Below 0 needs CAP_SYS_NICE (or RLIMIT_NICE); without it the process runs at 0
    /// and the launcher says so. `launch/devices.toml` puts the IMU driver, the strapdown and
    /// the filter at −10, ahead of a vehicle's other processes.
    #[serde(default)]
    pub nice: i32,
}

fn never() -> Restart {
    Restart::Never
}

fn default_delay() -> f64 {
    0.5
}

/// `[run]`
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSection {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// The day of the data (magnetic model); default: the dataset's date, or a simulated
    /// scenario's, or today.
    #[serde(default)]
    pub date: Option<strapnav_earth::magnetic::CivilDate>,
    /// Default output directory.
    #[serde(default)]
    pub out: Option<PathBuf>,
    /// iceoryx2 service prefix of the run: set it to let other vehicle processes find the
    /// topics by a fixed name (the launcher refuses a prefix a live run already holds);
    /// default: unique per run.
    #[serde(default)]
    pub prefix: Option<String>,
    /// iceoryx2 root folder; default: `strapnav/<prefix>` in the temporary directory.
    #[serde(default)]
    pub root: Option<PathBuf>,
    /// Write latency traces: the IMU driver and the strapdown stamp what they publish on the
    /// host's monotonic clock (`OUT/imu.trace.csv`, `OUT/strapdown.trace.csv`; benchmarks).
    #[serde(default)]
    pub trace: bool,
    /// Subscribers each topic of the run admits, the run's own 1–4 included (outside
    /// consumers: echo, a vehicle's other processes); default 32. Each place costs each
    /// publisher of the topic its queue (1024 messages) of shared memory.
    #[serde(default)]
    pub max_subscribers: Option<usize>,
}

/// A whole profile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    pub run: RunSection,
    /// One source per sensor stream present.
    pub sources: BTreeMap<Sensor, SourceSpec>,
    /// Faults the drivers inject, per stream (e.g. `[faults.gps] blackout_s = [[600, 630]]`).
    #[serde(default)]
    pub faults: BTreeMap<Sensor, Faults>,
    /// Overrides of the navigation configuration (keys as in `strapnav solve --set`).
    #[serde(default)]
    pub nav: toml::Table,
    #[serde(rename = "process")]
    pub processes: Vec<Process>,
}

#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    #[error("{path}: cannot read: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    /// The message says where: `file:line: key …` or `--set key=value …`.
    #[error("{0}")]
    Invalid(String),
    #[error(transparent)]
    Nav(#[from] strapnav_nav::ConfigError),
}

impl Profile {
    /// Read `path`, apply the `--set` overrides (dotted keys into the profile; navigation keys,
    /// with or without a `nav.` in front, go to the navigation configuration; `sources.S.kind`
    /// set to another kind replaces the source's table), and check it. Returns the profile and
    /// the navigation overrides: its `[nav]` table's, then the command line's, each with
    /// where it came from. Every error names the key and where it was given (file and line,
    /// or the `--set`), with the nearest known key for an unknown one.
    pub fn load(path: &Path, sets: &[String]) -> Result<(Self, Vec<Override>), ProfileError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ProfileError::Read { path: path.into(), source })?;
        let mut root: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            let line = e.span().map(|r| keys::line_of(&text, r.start)).unwrap_or(0);
            ProfileError::Invalid(format!("{file}:{line}: {}", e.message()))
        })?;
        let lines = keys::key_lines(&text);
        let in_file = |key: &str| Origin::File { path: file.clone(), line: keys::line_in(&lines, key) };
        // the file alone first, so its own mistakes are reported at their lines
        keys::locate::<Profile>(toml::Value::Table(root.clone()))
            .map_err(|e| ProfileError::Invalid(format!("{}: {}", in_file(&e.key).about_key(&e.key), e.message)))?;
        let mut nav_sets = Vec::new();
        let mut profile_sets: Vec<Override> = Vec::new();
        for a in sets {
            let o = Override::parse(a)?;
            let first = o.key.split('.').next().unwrap_or("");
            if let Some(k) = o.key.strip_prefix("nav.") {
                nav_sets.push(Override { key: k.to_string(), ..o });
                continue;
            }
            if !PROFILE_SECTIONS.contains(&first) && NavConfig::is_section(first) {
                nav_sets.push(o);
                continue;
            }
            let at = o.at();
            let v = keys::parse_literal(&o.value).map_err(|m| ProfileError::Invalid(format!("{at}: {m}")))?;
            let parts: Vec<&str> = o.key.split('.').collect();
            let (node, leaf) =
                keys::parent_of(&mut root, &o.key).map_err(|m| ProfileError::Invalid(format!("{at}: {m}")))?;
            // a source of another kind starts afresh: `sources.gps.kind=dataset` drops the
            // simulator's keys (scenario, seed), then `sources.gps.dir=…` fills the new kind
            if parts.len() == 3 && parts[0] == "sources" && leaf == "kind" && node.get("kind") != Some(&v) {
                node.clear();
            }
            node.insert(leaf.to_string(), v);
            profile_sets.push(o);
        }
        let profile: Profile = keys::locate(toml::Value::Table(root)).map_err(|e| {
            // a --set that wrote the key (or a table holding it, or a key inside it) is to blame
            let set = profile_sets.iter().rev().find(|o| {
                o.key == e.key || e.key.starts_with(&format!("{}.", o.key)) || o.key.starts_with(&format!("{}.", e.key))
            });
            match set {
                Some(o) => ProfileError::Invalid(format!("{}: {}", o.at(), e.message)),
                None => ProfileError::Invalid(format!("{}: {}", in_file(&e.key).about_key(&e.key), e.message)),
            }
        })?;
        profile.check().map_err(|m| ProfileError::Invalid(format!("{file}: {m}")))?;
        // the profile's [nav] table first, then the command line's
        let mut all: Vec<Override> = keys::flatten(&profile.nav)
            .into_iter()
            .map(|(k, v)| Override {
                origin: in_file(&format!("nav.{k}")),
                written: format!("nav.{k}"),
                key: k,
                value: v.to_string(),
            })
            .collect();
        all.extend(nav_sets);
        Ok((profile, all))
    }

    fn check(&self) -> Result<(), String> {
        if self.processes.is_empty() {
            return Err("no [[process]]".into());
        }
        let mut names: Vec<&str> = self.processes.iter().map(|p| p.name.as_str()).collect();
        names.sort();
        if names.windows(2).any(|w| w[0] == w[1]) {
            return Err("two processes share a name".into());
        }
        if let Some(p) = self.processes.iter().find(|p| !(-20..=19).contains(&p.nice)) {
            return Err(format!("process {}: nice = {} must be in -20..=19", p.name, p.nice));
        }
        if !self.sources.contains_key(&Sensor::Imu) {
            return Err("[sources.imu] is required".into());
        }
        for (s, f) in &self.faults {
            if !self.sources.contains_key(s) {
                return Err(format!("[faults.{}]: the run has no {} source", s.name(), s.name()));
            }
            f.check(s.name())?;
        }
        if let Some(p) = &self.run.prefix
            && (p.is_empty() || !p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-'))
        {
            return Err(format!("run.prefix {p:?}: use letters, digits, '_' and '-'"));
        }
        if let Some(n) = self.run.max_subscribers
            && !strapnav_bus::MAX_SUBSCRIBERS_RANGE.contains(&n)
        {
            let r = strapnav_bus::MAX_SUBSCRIBERS_RANGE;
            return Err(format!(
                "run.max_subscribers = {n}: expected {} to {} (subscribers per topic, the run's own included)",
                r.start(),
                r.end()
            ));
        }
        Ok(())
    }

    pub fn has(&self, binary: &str) -> bool {
        self.processes.iter().any(|p| p.binary == binary)
    }
}

/// The top-level tables of a profile: a `--set` key starting with one of these is the
/// profile's, any other the navigation configuration's.
const PROFILE_SECTIONS: [&str; 5] = ["run", "sources", "faults", "nav", "process"];

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join(name)
    }

    #[test]
    fn the_shipped_profiles_load() {
        for name in ["paper.toml", "replay.toml"] {
            let (p, _) = Profile::load(&shipped(name), &[]).unwrap();
            assert_eq!(p.sources.len(), 4, "{name}");
            assert!(p.has("strapnav-ekf"), "{name}");
        }
    }

    #[test]
    fn a_source_swapped_to_another_kind_keeps_nothing_of_the_old_one() {
        let sets = ["sources.gps.kind=dataset".to_string(), "sources.gps.dir=/data/drive".to_string()];
        let (p, _) = Profile::load(&shipped("paper.toml"), &sets).unwrap();
        assert_eq!(p.sources.get(&Sensor::Gps), Some(&SourceSpec::Dataset { dir: "/data/drive".into() }));
        assert!(matches!(p.sources.get(&Sensor::Imu), Some(SourceSpec::Sim { .. })), "the rest unchanged");
    }

    #[test]
    fn an_unknown_key_is_named_with_the_nearest_known_one() {
        let e = Profile::load(&shipped("paper.toml"), &["run.colour=1".to_string()]).unwrap_err().to_string();
        assert!(e.starts_with("--set run.colour=1: unknown key run.colour"), "{e}");
        let e = Profile::load(&shipped("paper.toml"), &["run.nmae=x".to_string()]).unwrap_err().to_string();
        assert!(e.starts_with("--set run.nmae=x: unknown key run.nmae; did you mean run.name?"), "{e}");
    }

    #[test]
    fn a_bad_value_names_the_key_and_its_type_wherever_it_was_given() {
        let e = Profile::load(&shipped("paper.toml"), &["sources.imu.seed=abc".to_string()]).unwrap_err().to_string();
        assert_eq!(e, "--set sources.imu.seed=abc: expected an unsigned integer (0, 1, 2, …), got the string \"abc\"");
        let e = Profile::load(&shipped("paper.toml"), &["sources.imu.kind=simm".to_string()]).unwrap_err().to_string();
        assert!(e.starts_with("--set sources.imu.kind=simm: unknown value simm; did you mean sim?"), "{e}");
        // navigation keys need no `nav.` in front
        let (_, nav) = Profile::load(&shipped("paper.toml"), &["ekf.correction_delay_s=0.1".to_string()]).unwrap();
        assert_eq!(nav.last().map(|o| (o.key.as_str(), o.value.as_str())), Some(("ekf.correction_delay_s", "0.1")));
        // in the file: its line
        let dir = std::env::temp_dir().join(format!("strapnav-profile-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let bad = dir.join("bad.toml");
        let text = std::fs::read_to_string(shipped("paper.toml")).unwrap().replacen("seed = 1", "seed = \"one\"", 1);
        std::fs::write(&bad, &text).unwrap();
        let line = text.lines().position(|l| l.contains("\"one\"")).unwrap() + 1;
        let e = Profile::load(&bad, &[]).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("{}:{line}: sources.imu.seed: expected an unsigned integer", bad.display())),
            "{e}"
        );
        let text =
            text.replace("seed = \"one\"", "seed = 1").replacen("[nav]", "[nav]\nekf.correction_delay_s = \"abc\"", 1);
        std::fs::write(&bad, &text).unwrap();
        let line = text.lines().position(|l| l.contains("\"abc\"")).unwrap() + 1;
        let (_, nav) = Profile::load(&bad, &[]).unwrap();
        let e = NavConfig::default().with(&nav).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!(
                "{}:{line}: nav.ekf.correction_delay_s = \"abc\": expected a number in s",
                bad.display()
            )),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_shipped_profiles_let_the_recorder_and_supervisor_yield_and_a_bad_niceness_is_refused() {
        let (p, _) = Profile::load(&shipped("replay.toml"), &[]).unwrap();
        let nice = |n: &str| p.processes.iter().find(|x| x.name == n).map(|x| x.nice);
        assert_eq!((nice("recorder"), nice("supervisor"), nice("strapdown")), (Some(10), Some(10), Some(0)));
        let mut bad = p.clone();
        bad.processes[0].nice = 25;
        let e = bad.check().unwrap_err();
        assert!(e.contains("nice = 25"), "{e}");
    }
}
