//! Launch profiles: which processes run, where each sensor stream comes from, the navigation
//! configuration, and each process's restart policy.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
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
    /// Scheduling niceness (0 normal … 19 lowest): where the cores are contended, a process
    /// with a higher value yields to the navigation (the profiles give the recorder and the
    /// supervisor 10, so in `--fast` the strapdown–filter loop gets the cores first).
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
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
    #[error("--set {0:?}: expected KEY=VALUE")]
    NotAnAssignment(String),
}

impl Profile {
    /// Read `path`, apply the `--set` overrides (dotted keys into the profile; `nav.…` keys go
    /// to the navigation configuration; `sources.S.kind` set to another kind replaces the
    /// source's table), and check it.
    pub fn load(path: &Path, sets: &[String]) -> Result<(Self, Vec<String>), ProfileError> {
        let invalid = |message: String| ProfileError::Invalid { path: path.into(), message };
        let text = std::fs::read_to_string(path).map_err(|source| ProfileError::Read { path: path.into(), source })?;
        let mut root: toml::Table = text.parse().map_err(|e: toml::de::Error| invalid(e.message().to_string()))?;
        let mut nav_sets = Vec::new();
        for a in sets {
            let (key, value) = a.split_once('=').ok_or_else(|| ProfileError::NotAnAssignment(a.clone()))?;
            let (key, value) = (key.trim(), value.trim());
            if let Some(k) = key.strip_prefix("nav.") {
                nav_sets.push(format!("{k}={value}"));
                continue;
            }
            let v = parse_literal(value).map_err(|m| invalid(format!("--set {key}={value}: {m}")))?;
            let parts: Vec<&str> = key.split('.').collect();
            let mut node = &mut root;
            for p in &parts[..parts.len() - 1] {
                node = node
                    .entry(p.to_string())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()))
                    .as_table_mut()
                    .ok_or_else(|| invalid(format!("--set {key}: {p} is not a table")))?;
            }
            let leaf = parts[parts.len() - 1];
            // a source of another kind starts afresh: `sources.gps.kind=dataset` drops the
            // simulator's keys (scenario, seed), then `sources.gps.dir=…` fills the new kind
            if parts.len() == 3 && parts[0] == "sources" && leaf == "kind" && node.get("kind") != Some(&v) {
                node.clear();
            }
            node.insert(leaf.to_string(), v);
        }
        let profile: Profile =
            toml::Value::Table(root).try_into().map_err(|e: toml::de::Error| invalid(e.message().to_string()))?;
        profile.check().map_err(invalid)?;
        // the profile's [nav] table first, then the command line's
        let mut all: Vec<String> = flatten("", &profile.nav);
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
        if let Some(p) = self.processes.iter().find(|p| !(0..=19).contains(&p.nice)) {
            return Err(format!("process {}: nice = {} must be in 0..=19", p.name, p.nice));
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
        Ok(())
    }

    pub fn has(&self, binary: &str) -> bool {
        self.processes.iter().any(|p| p.binary == binary)
    }
}

/// `a.b = v` assignments of a (nested) table.
fn flatten(prefix: &str, t: &toml::Table) -> Vec<String> {
    let mut out = Vec::new();
    for (k, v) in t {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            toml::Value::Table(inner) => out.extend(flatten(&key, inner)),
            other => out.push(format!("{key}={other}")),
        }
    }
    out
}

fn parse_literal(value: &str) -> Result<toml::Value, String> {
    let doc = format!("v = {value}");
    match doc.parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").ok_or_else(|| "no value".to_string()),
        Err(_) if !value.is_empty() && value.chars().all(|c| !c.is_whitespace() && c != '"' && c != '=') => {
            Ok(toml::Value::String(value.to_string()))
        }
        Err(e) => Err(e.message().to_string()),
    }
}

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
    fn an_unknown_key_is_named_with_the_file() {
        let e = Profile::load(&shipped("paper.toml"), &["run.colour=1".to_string()]).unwrap_err().to_string();
        assert!(e.contains("paper.toml") && e.contains("colour"), "{e}");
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
