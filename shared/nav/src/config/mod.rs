//! Navigation configuration: every parameter with its unit and a default (the paper's value
//! where it gives one, the sensors' specifications otherwise). Read from TOML, overridden with
//! `--set key.path=value`, unknown keys refused.

mod derived;
mod filter;
pub mod keys;
mod sensors;
mod validate;
mod vehicle;

pub use derived::duration_ns;
pub use filter::{EkfConfig, OutputConfig, PaperConfig, SupervisorConfig};
pub use keys::Origin;
pub use sensors::{BaroConfig, GpsConfig, IMU_MODEL_KEYS, IMU_MODELS, ImuConfig, MagConfig};
pub use vehicle::{AlignConfig, NhcConfig, ZuptConfig};

use serde::{Deserialize, Serialize};

/// Why a configuration cannot be used. Every message names where (the command line's
/// `--set`, or a file and line) and the key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A file that does not parse, or a value in it that does not fit.
    #[error("{origin}: {message}")]
    Parse { origin: String, message: String },
    #[error("--set {assignment:?}: expected KEY=VALUE")]
    NotAnAssignment { assignment: String },
    /// `at` says where (`--set key` or `file:line: key`).
    #[error("{at}: unknown key {key}{}", keys::did_you_mean(suggestion.as_deref()))]
    UnknownKey { at: String, key: String, suggestion: Option<String> },
    /// `at` says where and what (`--set key=value` or `file:line: key = value`).
    #[error("{at}: {message}")]
    BadValue { at: String, key: String, message: String },
    #[error("configuration: {0}")]
    Invalid(String),
}

/// One override of a key: `key=value` (a TOML literal; a bare word is a string), and where it
/// was given.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    pub key: String,
    pub value: String,
    pub origin: Origin,
    /// The key as it was written (`nav.ekf.x` in a launch profile for the key `ekf.x`), for
    /// messages.
    pub written: String,
}

impl Override {
    /// `KEY=VALUE` as given on the command line.
    pub fn parse(assignment: &str) -> Result<Self, ConfigError> {
        let (key, value) = assignment
            .split_once('=')
            .ok_or_else(|| ConfigError::NotAnAssignment { assignment: assignment.to_string() })?;
        let key = key.trim().to_string();
        Ok(Self { written: key.clone(), key, value: value.trim().to_string(), origin: Origin::CommandLine })
    }

    /// Where and what, for a message: `--set key=value` or `file:line: key = value`.
    pub fn at(&self) -> String {
        self.origin.about(&self.written, &self.value)
    }
}

/// Which filter runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FilterKind {
    /// The paper: damping loops, control signals, PI magnetometer aiding.
    Paper,
    /// A closed-loop error-state EKF with full reset and land-vehicle aiding.
    Eskf,
}

impl std::str::FromStr for FilterKind {
    type Err = ConfigError;
    fn from_str(s: &str) -> Result<Self, ConfigError> {
        match s {
            "paper" => Ok(FilterKind::Paper),
            "eskf" => Ok(FilterKind::Eskf),
            _ => Err(ConfigError::BadValue {
                at: format!("--filter {s}"),
                key: "filter".into(),
                message: "expected paper or eskf".into(),
            }),
        }
    }
}

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NavConfig {
    pub filter: FilterKind,
    pub imu: ImuConfig,
    pub align: AlignConfig,
    pub gps: GpsConfig,
    pub baro: BaroConfig,
    pub mag: MagConfig,
    pub nhc: NhcConfig,
    pub zupt: ZuptConfig,
    pub ekf: EkfConfig,
    pub paper: PaperConfig,
    pub supervisor: SupervisorConfig,
    pub output: OutputConfig,
}

impl Default for NavConfig {
    fn default() -> Self {
        Self {
            filter: FilterKind::Eskf,
            imu: ImuConfig::default(),
            align: AlignConfig::default(),
            gps: GpsConfig::default(),
            baro: BaroConfig::default(),
            mag: MagConfig::default(),
            nhc: NhcConfig::default(),
            zupt: ZuptConfig::default(),
            ekf: EkfConfig::default(),
            paper: PaperConfig::default(),
            supervisor: SupervisorConfig::default(),
            output: OutputConfig::default(),
        }
    }
}

impl NavConfig {
    /// Parse TOML (`origin` names it in messages: a file's path) and validate. An error names
    /// the line and the key.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            let line = e.span().map(|r| keys::line_of(text, r.start)).unwrap_or(0);
            ConfigError::Parse { origin: format!("{origin}:{line}"), message: e.message().to_string() }
        })?;
        let lines = keys::key_lines(text);
        let mut table = table;
        // an IMU model gives the keys beside it that the file leaves out
        if let Some(toml::Value::Table(imu)) = table.get_mut("imu")
            && let Some(toml::Value::String(model)) = imu.get("model").cloned()
        {
            let preset = ImuConfig::of_model(&model).ok_or_else(|| ConfigError::Parse {
                origin: format!("{origin}:{}: imu.model", keys::line_in(&lines, "imu.model")),
                message: unknown_model(&model),
            })?;
            for (k, v) in model_values(&preset) {
                imu.entry(k).or_insert(v);
            }
        }
        let c: NavConfig = keys::locate(toml::Value::Table(table)).map_err(|e| ConfigError::Parse {
            origin: format!("{origin}:{}: {}", keys::line_in(&lines, &e.key), e.key),
            message: e.message,
        })?;
        c.validate()?;
        Ok(c)
    }

    /// The configuration as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Every key with its default value (dotted paths, as `--set` takes them).
    pub fn keys() -> std::collections::BTreeMap<String, toml::Value> {
        let mut all = match toml::Value::try_from(NavConfig::default()) {
            Ok(toml::Value::Table(t)) => keys::flatten(&t),
            _ => Default::default(),
        };
        for (k, shape) in OPTIONAL_KEYS {
            all.insert(k.to_string(), shape.clone());
        }
        all
    }

    /// Whether `key`'s first part names a section (or top-level key) of this configuration:
    /// how `strapnav run --set` tells a navigation key from a launch profile's.
    pub fn is_section(first: &str) -> bool {
        Self::keys().keys().any(|k| k.split('.').next() == Some(first))
    }

    /// Apply `key.path=value` overrides from the command line (see [`Self::with`]).
    pub fn with_overrides<S: AsRef<str>>(&self, sets: &[S]) -> Result<Self, ConfigError> {
        let parsed = sets.iter().map(|a| Override::parse(a.as_ref())).collect::<Result<Vec<_>, _>>()?;
        self.with(&parsed)
    }

    /// Apply overrides in order: the key must exist (else the nearest known one is
    /// suggested), the value must have the default's shape (a number, an array of three, …),
    /// and the result must validate. Every error names where the override came from.
    pub fn with(&self, overrides: &[Override]) -> Result<Self, ConfigError> {
        let mut root = toml::Value::try_from(self).map_err(|e| ConfigError::Invalid(e.to_string()))?;
        let known = Self::keys();
        for o in overrides {
            let (key, value) = (o.key.as_str(), o.value.as_str());
            let Some(default) = known.get(key) else {
                return Err(ConfigError::UnknownKey {
                    at: o.at(),
                    key: key.to_string(),
                    suggestion: keys::nearest(key, known.keys().map(String::as_str)).map(str::to_string),
                });
            };
            let bad = |message: String| ConfigError::BadValue { at: o.at(), key: key.into(), message };
            let v = keys::parse_literal(value).map_err(bad)?;
            if !keys::fits(&v, default) {
                let optional = OPTIONAL_KEYS.iter().any(|(k, _)| *k == key);
                let message = if optional {
                    let unit = keys::unit_of(key).map(|u| format!(" in {u}")).unwrap_or_default();
                    format!(
                        "expected {}{unit} (default: none), got {}",
                        keys::shape_of(default),
                        keys::describe_value(&v)
                    )
                } else {
                    keys::expected(key, default, &v)
                };
                return Err(bad(message));
            }
            let table = root.as_table_mut().ok_or_else(|| ConfigError::Invalid("not a table".into()))?;
            let (parent, leaf) = keys::parent_of(table, key).map_err(bad)?;
            // an IMU model sets its keys (the overrides after it may change them again)
            if key == "imu.model" {
                let name = v.as_str().unwrap_or_default();
                let preset = ImuConfig::of_model(name).ok_or_else(|| bad(unknown_model(name)))?;
                parent.extend(model_values(&preset));
            }
            parent.insert(leaf.to_string(), v);
        }
        let c: NavConfig = keys::locate(root).map_err(|e| {
            // the last override of that key (or of a key inside it) is the one that failed
            match overrides.iter().rev().find(|o| o.key == e.key || o.key.starts_with(&format!("{}.", e.key))) {
                Some(o) => ConfigError::BadValue { at: o.at(), key: o.key.clone(), message: e.message },
                None => ConfigError::Invalid(format!("{}: {}", e.key, e.message)),
            }
        })?;
        // a value out of its range: said where the override that set it was given
        c.validate().map_err(|e| match e {
            ConfigError::Invalid(m) => match overrides.iter().rev().find(|o| m.starts_with(o.key.as_str())) {
                Some(o) => ConfigError::BadValue { at: o.at(), key: o.key.clone(), message: m },
                None => ConfigError::Invalid(m),
            },
            other => other,
        })?;
        Ok(c)
    }
}

/// `imu.model`'s error for an unknown name.
fn unknown_model(name: &str) -> String {
    let near = keys::nearest_name(name, &IMU_MODELS);
    format!("unknown IMU model {name:?}{} (known: {})", keys::did_you_mean(near), IMU_MODELS.join(", "))
}

/// The values an IMU model sets ([`IMU_MODEL_KEYS`]).
fn model_values(preset: &ImuConfig) -> Vec<(String, toml::Value)> {
    let Ok(toml::Value::Table(t)) = toml::Value::try_from(preset) else { return Vec::new() };
    IMU_MODEL_KEYS.iter().filter_map(|k| t.get(*k).map(|v| (k.to_string(), v.clone()))).collect()
}

/// Keys whose absence in the serialised form means `None` (so `--set` may create them), with
/// the shape of their value.
const OPTIONAL_KEYS: [(&str, toml::Value); 1] = [("mag.declination_deg", toml::Value::Float(0.0))];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_round_trip() {
        let c = NavConfig::default();
        c.validate().unwrap();
        assert_eq!(NavConfig::from_toml(&c.to_toml(), "rt").unwrap(), c);
    }

    #[test]
    fn overrides_set_existing_keys_and_refuse_unknown_ones() {
        let c = NavConfig::default();
        let d = c
            .with_overrides(&[
                "filter=paper",
                "paper.c1=0.6",
                "gps.lever_arm_m=[0.1, 0, -1]",
                "mag.declination_deg=4.5",
            ])
            .unwrap();
        assert_eq!(d.filter, FilterKind::Paper);
        assert_eq!(d.paper.c1, 0.6);
        assert_eq!(d.gps.lever_arm_m, [0.1, 0.0, -1.0]);
        assert_eq!(d.mag.declination_deg, Some(4.5));
        assert!(matches!(c.with_overrides(&["paper.c3=1"]), Err(ConfigError::UnknownKey { .. })));
        assert!(matches!(c.with_overrides(&["paper.c1"]), Err(ConfigError::NotAnAssignment { .. })));
        let e = c.with_overrides(&["ekf.correction_delay_s=0"]).unwrap_err().to_string();
        assert!(e.contains("correction_delay_s"), "{e}");
    }

    #[test]
    fn a_bad_override_names_the_key_its_type_unit_and_default() {
        let c = NavConfig::default();
        let e = c.with_overrides(&["ekf.correction_delay_s=abc"]).unwrap_err().to_string();
        assert_eq!(
            e,
            "--set ekf.correction_delay_s=abc: expected a number in s (default 0.05), got the string \"abc\""
        );
        let e = c.with_overrides(&["gps.lever_arm_m=1"]).unwrap_err().to_string();
        assert_eq!(
            e,
            "--set gps.lever_arm_m=1: expected an array of 3 numbers in m (default [0.0, 0.0, 0.0]), got the integer 1"
        );
        let e = c.with_overrides(&["ekf.corection_delay_s=1"]).unwrap_err().to_string();
        assert_eq!(
            e,
            "--set ekf.corection_delay_s=1: unknown key ekf.corection_delay_s; did you mean ekf.correction_delay_s?"
        );
        let e = c.with_overrides(&["ekf.correction_delay_s=0"]).unwrap_err().to_string();
        assert!(e.starts_with("--set ekf.correction_delay_s=0: ekf.correction_delay_s = 0 must be in (0, 1]"), "{e}");
        let e = c.with_overrides(&["filter=papr"]).unwrap_err().to_string();
        assert!(e.starts_with("--set filter=papr: unknown value papr; did you mean paper?"), "{e}");
        let e = c.with_overrides(&["nhc.pitch_per_accel_sigma_deg_s2=inf"]).unwrap_err().to_string();
        assert!(e.starts_with("--set nhc.pitch_per_accel_sigma_deg_s2=inf: ") && e.contains("in [0, 2]"), "{e}");
        let e = c.with_overrides(&["mag.declination_deg=east"]).unwrap_err().to_string();
        assert!(e.contains("expected a number in ° (default: none)"), "{e}");
    }

    #[test]
    fn an_infinite_noise_is_refused_by_its_key() {
        for key in ["mag.noise_ut", "baro.noise_m", "nhc.sigma_lateral_m_s"] {
            let e = NavConfig::default().with_overrides(&[&format!("{key}=inf")]).unwrap_err().to_string();
            assert!(e.contains(key) && e.contains("finite"), "{e}");
        }
        // where infinite means "never", it stays allowed
        assert!(NavConfig::default().with_overrides(&["gps.reanchor_after_s=inf"]).is_ok());
        assert!(NavConfig::default().with_overrides(&["gps.gate_sigma=inf"]).is_ok());
        // any other 1-σ, and any number at all that is not one, by its key
        for (set, key) in [
            ("mag.hard_iron_sigma_ut=inf", "mag.hard_iron_sigma_ut"),
            ("imu.gyro_scale_sigma=[0.01, -0.02, 0.01]", "imu.gyro_scale_sigma"),
            ("ekf.initial_velocity_sigma_m_s=nan", "ekf.initial_velocity_sigma_m_s"),
            ("gps.lever_arm_m=[0.0, nan, 0.0]", "gps.lever_arm_m"),
        ] {
            let e = NavConfig::default().with_overrides(&[set]).unwrap_err().to_string();
            assert!(e.contains(key), "{set}: {e}");
        }
    }

    #[test]
    fn every_imu_model_names_itself_and_sets_only_its_keys() {
        let default = toml::Value::try_from(ImuConfig::default()).unwrap();
        for name in IMU_MODELS {
            let m = ImuConfig::of_model(name).unwrap();
            assert_eq!(m.model, name);
            // what differs from the defaults is among the keys a model sets
            let v = toml::Value::try_from(&m).unwrap();
            for (k, x) in v.as_table().unwrap() {
                assert!(
                    k == "model" || IMU_MODEL_KEYS.contains(&k.as_str()) || default.get(k) == Some(x),
                    "{name}: {k}"
                );
            }
        }
        assert!(ImuConfig::of_model("bmi088").is_none());
    }

    #[test]
    fn an_imu_model_sets_its_noise_and_later_keys_win() {
        let mems = ImuConfig::of_model("consumer-mems").unwrap();
        let c = NavConfig::default().with_overrides(&["imu.model=consumer-mems"]).unwrap();
        assert_eq!(c.imu, mems);
        assert_ne!(c.imu.gyro_bias_walk_deg_s_sqrt_s, NavConfig::default().imu.gyro_bias_walk_deg_s_sqrt_s);
        // a key set after the model wins; the model's other keys stay
        let c = NavConfig::default()
            .with_overrides(&["imu.model=consumer-mems", "imu.gyro_white_deg_sqrt_s=[1e-3, 1e-3, 1e-3]"])
            .unwrap();
        assert_eq!(c.imu.gyro_white_deg_sqrt_s, [1e-3; 3]);
        assert_eq!(c.imu.accel_white_m_s_sqrt_s, mems.accel_white_m_s_sqrt_s);
        // back to the paper's
        let c = c.with_overrides(&["imu.model=paper"]).unwrap();
        assert_eq!(c.imu, ImuConfig::default());
        // in a file, the keys beside the model win wherever they are written
        let text = "[imu]\ngyro_white_deg_sqrt_s = [1e-3, 1e-3, 1e-3]\nmodel = \"consumer-mems\"\n";
        let c = NavConfig::from_toml(text, "nav.toml").unwrap();
        assert_eq!(c.imu.gyro_white_deg_sqrt_s, [1e-3; 3]);
        assert_eq!(c.imu.gyro_bias_walk_deg_s_sqrt_s, mems.gyro_bias_walk_deg_s_sqrt_s);
        // an unknown model: named, with the nearest and the known ones
        let e = NavConfig::default().with_overrides(&["imu.model=consumer"]).unwrap_err().to_string();
        assert!(
            e.starts_with("--set imu.model=consumer: unknown IMU model \"consumer\"; did you mean consumer-mems?"),
            "{e}"
        );
        let e = NavConfig::default().with_overrides(&["imu.model=consuer"]).unwrap_err().to_string();
        assert!(e.contains("did you mean consumer-mems?"), "{e}");
        let e = NavConfig::from_toml("[imu]\nmodel = \"papr\"\n", "nav.toml").unwrap_err().to_string();
        assert!(e.starts_with("nav.toml:2: imu.model: unknown IMU model \"papr\"; did you mean paper?"), "{e}");
    }

    #[test]
    fn a_bad_key_in_a_file_names_its_line() {
        let text = "[ekf]\npredict_interval_s = 0.1\ncorrection_delay_s = \"abc\"\n[gps]\nlever_arm = 1\n";
        let e = NavConfig::from_toml(text, "nav.toml").unwrap_err().to_string();
        assert!(e.starts_with("nav.toml:3: ekf.correction_delay_s: expected a number"), "{e}");
        let e = NavConfig::from_toml("[gps]\nlever_arm = 1\n", "nav.toml").unwrap_err().to_string();
        assert!(
            e.starts_with("nav.toml:2: gps.lever_arm: unknown key gps.lever_arm; did you mean gps.lever_arm_m?"),
            "{e}"
        );
        let e = NavConfig::from_toml("[gps\n", "nav.toml").unwrap_err().to_string();
        assert!(e.starts_with("nav.toml:1: "), "{e}");
    }

    #[test]
    fn every_number_has_a_unit_in_its_name_or_is_known_to_have_none() {
        // counts, ratios and gains without a unit; everything else says its unit in its name
        const UNITLESS: [&str; 25] = [
            "accel_scale_factor",
            "gyro_scale_factor",
            "gyro_scale_sigma",
            "correlated_fraction",
            "soft_iron",
            "soft_iron_sigma",
            "c1",
            "c2",
            "k1e",
            "k1n",
            "k2e",
            "k2n",
            "k_att",
            "k_dkf",
            "k_ekf",
            "k_nkf",
            "kg",
            "ki",
            "kp",
            "outage_gain_manoeuvre",
            "outage_gain_stationary",
            "outage_gain_straight",
            "gyro_damping",
            "decimation",
            "norm_tolerance",
        ];
        let counts = ["rejections_for_outage", "reset_after_rejections", "stuck_samples", "frozen_samples"];
        for (key, v) in NavConfig::keys() {
            let numeric = match &v {
                toml::Value::Float(_) | toml::Value::Integer(_) => true,
                toml::Value::Array(a) => a.iter().all(|x| x.is_float() || x.is_integer() || x.is_array()),
                _ => false,
            };
            let leaf = key.rsplit('.').next().unwrap_or(&key);
            if numeric && !UNITLESS.contains(&leaf) && !counts.contains(&leaf) {
                assert!(keys::unit_of(&key).is_some(), "{key}: no unit in its name");
            }
        }
    }
}
