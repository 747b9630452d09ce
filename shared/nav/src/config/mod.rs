//! Navigation configuration: every parameter with its unit and a default (the paper's value
//! where it gives one, the sensors' specifications otherwise). Read from TOML, overridden with
//! `--set key.path=value`, unknown keys refused.

mod filter;
mod sensors;
mod validate;
mod vehicle;

pub use filter::{EkfConfig, OutputConfig, PaperConfig, SupervisorConfig};
pub use sensors::{BaroConfig, GpsConfig, ImuConfig, MagConfig};
pub use vehicle::{AlignConfig, NhcConfig, ZuptConfig};

use serde::{Deserialize, Serialize};

/// Why a configuration cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    #[error("{origin}: {message}")]
    Parse { origin: String, message: String },
    #[error("--set {assignment:?}: expected KEY=VALUE")]
    NotAnAssignment { assignment: String },
    #[error("--set {key}: no such configuration key")]
    UnknownKey { key: String },
    #[error("--set {key}={value}: {message}")]
    BadValue { key: String, value: String, message: String },
    #[error("configuration: {0}")]
    Invalid(String),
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
                key: "filter".into(),
                value: s.into(),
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
    /// Parse TOML (`origin` names it in messages) and validate.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let c: NavConfig =
            toml::from_str(text).map_err(|e| ConfigError::Parse { origin: origin.into(), message: e.to_string() })?;
        c.validate()?;
        Ok(c)
    }

    /// The configuration as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Apply `key.path=value` overrides: the key must exist, the value is a TOML literal (a bare
    /// word is taken as a string), and the result must validate.
    pub fn with_overrides<S: AsRef<str>>(&self, sets: &[S]) -> Result<Self, ConfigError> {
        let mut root = toml::Value::try_from(self).map_err(|e| ConfigError::Invalid(e.to_string()))?;
        for a in sets {
            let a = a.as_ref();
            let (key, value) =
                a.split_once('=').ok_or_else(|| ConfigError::NotAnAssignment { assignment: a.to_string() })?;
            let (key, value) = (key.trim(), value.trim());
            let mut node = &mut root;
            let parts: Vec<&str> = key.split('.').collect();
            for (i, part) in parts.iter().enumerate() {
                let table = node.as_table_mut().ok_or_else(|| ConfigError::UnknownKey { key: key.to_string() })?;
                let is_optional_leaf = i + 1 == parts.len() && OPTIONAL_KEYS.contains(&key);
                if !table.contains_key(*part) && !is_optional_leaf {
                    return Err(ConfigError::UnknownKey { key: key.to_string() });
                }
                node = table.entry(part.to_string()).or_insert(toml::Value::Boolean(false));
            }
            *node = parse_literal(value).map_err(|message| ConfigError::BadValue {
                key: key.into(),
                value: value.into(),
                message,
            })?;
        }
        let text = toml::to_string(&root).map_err(|e| ConfigError::Invalid(e.to_string()))?;
        let c: NavConfig =
            toml::from_str(&text).map_err(|e| ConfigError::Invalid(format!("after --set: {}", e.message())))?;
        c.validate()?;
        Ok(c)
    }
}

/// Keys whose absence in the serialised form means `None` (so `--set` may create them).
const OPTIONAL_KEYS: &[&str] = &["mag.declination_deg"];

fn parse_literal(value: &str) -> Result<toml::Value, String> {
    let doc = format!("v = {value}");
    match doc.parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").ok_or_else(|| "no value".to_string()),
        // a bare word such as `paper` is a string
        Err(_) if !value.is_empty() && value.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') => {
            Ok(toml::Value::String(value.to_string()))
        }
        Err(e) => Err(e.message().to_string()),
    }
}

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
        let e = c.with_overrides(&["paper.c1=fast"]).unwrap_err().to_string();
        assert!(e.contains("after --set"), "{e}");
        let e = c.with_overrides(&["ekf.correction_delay_s=0"]).unwrap_err().to_string();
        assert!(e.contains("correction_delay_s"), "{e}");
    }
}
