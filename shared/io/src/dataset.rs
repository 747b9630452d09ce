//! Dataset directories: `dataset.toml` plus the sensor and truth files.

use crate::reader::{CsvError, CsvReader, Record};
use crate::records::{BaroRow, CheckpointRow, GpsRow, ImuRow, MagRow, TruthRow};
use crate::writer::CsvWriter;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use strapnav_earth::magnetic::CivilDate;

/// The dataset format version this build reads and writes.
pub const FORMAT_VERSION: i64 = 1;
/// Name of the manifest inside a dataset directory.
pub const MANIFEST: &str = "dataset.toml";

/// Why a dataset directory cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("{0}: not a dataset directory (it does not exist or is not a directory)")]
    NotADirectory(PathBuf),
    #[error("{dir}: required file {file} is missing")]
    MissingFile { dir: PathBuf, file: &'static str },
    #[error("{path}: cannot read: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("{path}: cannot write: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    #[error("{path}: {message}")]
    Manifest { path: PathBuf, message: String },
    #[error("{path}: unsupported dataset format {found} (this build reads format {FORMAT_VERSION})")]
    UnsupportedFormat { path: PathBuf, found: String },
    #[error(transparent)]
    Csv(#[from] CsvError),
}

/// The `[dataset]` table of `dataset.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetMeta {
    /// Format version; only [`FORMAT_VERSION`] is accepted.
    pub format: i64,
    /// Short name.
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// The day the data was taken (for the magnetic model); `None`: the day of the run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub date: Option<CivilDate>,
}

impl DatasetMeta {
    pub fn new(name: impl Into<String>) -> Self {
        Self { format: FORMAT_VERSION, name: name.into(), description: None, date: None }
    }
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    dataset: DatasetMeta,
}

/// An opened, validated dataset directory. Readers are created on demand and stream.
#[derive(Debug, Clone)]
pub struct Dataset {
    pub dir: PathBuf,
    pub meta: DatasetMeta,
}

impl Dataset {
    /// Open `dir`: `dataset.toml` must parse with a supported format, `imu.csv` and `gps.csv`
    /// must exist.
    pub fn open(dir: &Path) -> Result<Self, DatasetError> {
        if !dir.is_dir() {
            return Err(DatasetError::NotADirectory(dir.to_path_buf()));
        }
        let path = dir.join(MANIFEST);
        if !path.is_file() {
            return Err(DatasetError::MissingFile { dir: dir.to_path_buf(), file: MANIFEST });
        }
        let text =
            std::fs::read_to_string(&path).map_err(|source| DatasetError::Read { path: path.clone(), source })?;
        let meta = parse_manifest(&path, &text)?;
        for file in [ImuRow::FILE_NAME, GpsRow::FILE_NAME] {
            if !dir.join(file).is_file() {
                return Err(DatasetError::MissingFile { dir: dir.to_path_buf(), file });
            }
        }
        Ok(Self { dir: dir.to_path_buf(), meta })
    }

    /// Create `dir` (and parents) and write its `dataset.toml`.
    pub fn create(dir: &Path, meta: DatasetMeta) -> Result<Self, DatasetError> {
        std::fs::create_dir_all(dir).map_err(|source| DatasetError::Write { path: dir.to_path_buf(), source })?;
        let path = dir.join(MANIFEST);
        let text = toml::to_string(&Manifest { dataset: meta.clone() })
            .map_err(|e| DatasetError::Manifest { path: path.clone(), message: e.to_string() })?;
        std::fs::write(&path, text).map_err(|source| DatasetError::Write { path, source })?;
        Ok(Self { dir: dir.to_path_buf(), meta })
    }

    /// Path of a file of this dataset.
    pub fn path_of<R: Record>(&self) -> PathBuf {
        self.dir.join(R::FILE_NAME)
    }

    /// True when the dataset has the (optional) file of `R`.
    pub fn has<R: Record>(&self) -> bool {
        self.path_of::<R>().is_file()
    }

    /// A reader of the file of `R` (an error if it is absent).
    pub fn reader<R: Record>(&self) -> Result<CsvReader<R>, DatasetError> {
        Ok(CsvReader::open(&self.path_of::<R>())?)
    }

    /// A reader of an optional file: `None` when the dataset does not have it.
    pub fn optional_reader<R: Record>(&self) -> Result<Option<CsvReader<R>>, DatasetError> {
        if self.has::<R>() { self.reader().map(Some) } else { Ok(None) }
    }

    /// A writer creating (truncating) the file of `R` in this dataset.
    pub fn writer<R: Record>(&self) -> Result<CsvWriter<R>, DatasetError> {
        Ok(CsvWriter::create(&self.path_of::<R>())?)
    }

    pub fn imu(&self) -> Result<CsvReader<ImuRow>, DatasetError> {
        self.reader()
    }
    pub fn gps(&self) -> Result<CsvReader<GpsRow>, DatasetError> {
        self.reader()
    }
    pub fn baro(&self) -> Result<Option<CsvReader<BaroRow>>, DatasetError> {
        self.optional_reader()
    }
    pub fn mag(&self) -> Result<Option<CsvReader<MagRow>>, DatasetError> {
        self.optional_reader()
    }
    pub fn truth(&self) -> Result<Option<CsvReader<TruthRow>>, DatasetError> {
        self.optional_reader()
    }
    pub fn checkpoints(&self) -> Result<Option<CsvReader<CheckpointRow>>, DatasetError> {
        self.optional_reader()
    }
}

/// Parse and validate a manifest. The format version is checked first, so a newer dataset is
/// reported as such rather than as an unknown key.
pub fn parse_manifest(path: &Path, text: &str) -> Result<DatasetMeta, DatasetError> {
    let bad = |message: String| DatasetError::Manifest { path: path.to_path_buf(), message };
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| bad(e.to_string()))?;
    let dataset =
        table.get("dataset").and_then(|d| d.as_table()).ok_or_else(|| bad("missing [dataset] table".into()))?;
    match dataset.get("format") {
        None => return Err(bad("[dataset] lacks the required key `format`".into())),
        Some(toml::Value::Integer(FORMAT_VERSION)) => {}
        Some(other) => {
            return Err(DatasetError::UnsupportedFormat { path: path.to_path_buf(), found: other.to_string() });
        }
    }
    let manifest: Manifest = toml::from_str(text).map_err(|e| bad(e.to_string()))?;
    if manifest.dataset.name.trim().is_empty() {
        return Err(bad("[dataset] name is empty".into()));
    }
    Ok(manifest.dataset)
}
