//! Streaming CSV reader shared by every file of the contract.
//!
//! The format is deliberately simple (no quoting): a header line naming the columns in any
//! order, extra columns ignored, `#` comment lines and blank lines skipped, `,` separated
//! fields with surrounding blanks trimmed. Lines are split by hand rather than with a CSV
//! library so that every bad row is reported with its exact physical line number.

use std::fs::File;
use std::io::{BufRead, BufReader};
use std::marker::PhantomData;
use std::path::{Path, PathBuf};

/// Bad rows logged one by one per file; past this only the count grows (and the summary says so).
const LOGGED_PER_FILE: u64 = 20;
/// Bad rows kept with their details per file, for callers that want to show them.
const KEPT_PER_FILE: usize = 100;

/// A row type of one CSV file of the contract.
pub trait Record: Sized {
    /// The file's name inside a dataset or output directory, e.g. `imu.csv`.
    const FILE_NAME: &'static str;
    /// Column names in the order [`Record::parse`] indexes them and [`Record::write_fields`]
    /// writes them.
    const COLUMNS: &'static [&'static str];
    /// Columns of [`Record::COLUMNS`] that a header may omit (their fields read as empty):
    /// columns added to the contract after its first version.
    const OPTIONAL_COLUMNS: &'static [&'static str] = &[];
    /// Parse one row; `f.get(i)` is the field of `COLUMNS[i]`.
    fn parse(f: &Fields<'_>) -> Result<Self, BadRowReason>;
    /// The row's time `t` (s, on the dataset's clock): strictly increasing within a file.
    fn t(&self) -> f64;
    /// Append the row's fields, comma separated, in `COLUMNS` order (no newline).
    fn write_fields(&self, out: &mut String);
}

/// Why a row was skipped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BadRowReason {
    #[error("column `{column}` is empty or missing")]
    MissingField { column: &'static str },
    #[error("column `{column}`: cannot parse {text:?}")]
    Unparsable { column: &'static str, text: String },
    #[error("column `{column}` is not finite")]
    NonFinite { column: &'static str },
    #[error("column `{column}` = {value} is outside [{min}, {max}]")]
    OutOfRange { column: &'static str, value: f64, min: f64, max: f64 },
    #[error("t = {t} does not increase (previous row t = {previous})")]
    TimeNotIncreasing { t: f64, previous: f64 },
    #[error(
        "t = {t} jumps ahead of its neighbours (previous row t = {previous}, next row t = {next}): a time-stamp glitch"
    )]
    TimeGlitch { t: f64, previous: f64, next: f64 },
    #[error("column `{column}`: {message}")]
    Invalid { column: &'static str, message: String },
    #[error("line is not valid UTF-8")]
    NotUtf8,
}

/// One skipped row: where and why.
#[derive(Debug, Clone, PartialEq)]
pub struct BadRow {
    /// 1-based physical line number in the file.
    pub line: u64,
    pub reason: BadRowReason,
}

/// Bad rows of one file: how many, and the first few with their details.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BadRowSummary {
    /// The file as named in messages.
    pub file: String,
    /// Rows accepted.
    pub rows: u64,
    /// Rows skipped.
    pub bad: u64,
    /// The first skipped rows (at most 100).
    pub first: Vec<BadRow>,
}

/// Errors that stop reading a file (bad rows never do).
#[derive(Debug, thiserror::Error)]
pub enum CsvError {
    #[error("{path}: cannot open: {source}")]
    Open { path: PathBuf, source: std::io::Error },
    #[error("{path}: read error at line {line}: {source}")]
    Read { path: PathBuf, line: u64, source: std::io::Error },
    #[error("{path}: write error: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    #[error("{path}: no header line")]
    NoHeader { path: PathBuf },
    #[error("{path}: header lacks required column `{column}` (expected {expected})")]
    MissingColumn { path: PathBuf, column: &'static str, expected: String },
    #[error("{path}: header names column `{column}` twice")]
    DuplicateColumn { path: PathBuf, column: String },
    #[error(
        "{path}: no data rows after the header ({bad} bad row(s) skipped): an empty stream is not a \
         recording (remove an optional sensor's file instead)"
    )]
    NoRows { path: PathBuf, bad: u64 },
}

/// The fields of one row, indexed like [`Record::COLUMNS`].
pub struct Fields<'a> {
    columns: &'static [&'static str],
    values: &'a [&'a str],
}

impl<'a> Fields<'a> {
    /// Build from values already in `COLUMNS` order (tests and adapters).
    pub fn new(columns: &'static [&'static str], values: &'a [&'a str]) -> Self {
        Self { columns, values }
    }

    /// The column's name.
    pub fn column(&self, i: usize) -> &'static str {
        self.columns.get(i).copied().unwrap_or("?")
    }

    /// The raw (trimmed) text of column `i`; empty when absent.
    pub fn get(&self, i: usize) -> &'a str {
        self.values.get(i).copied().unwrap_or("")
    }

    /// True when column `i` is empty.
    pub fn is_empty(&self, i: usize) -> bool {
        self.get(i).is_empty()
    }

    /// A required finite number.
    pub fn f64(&self, i: usize) -> Result<f64, BadRowReason> {
        self.opt_f64(i)?.ok_or(BadRowReason::MissingField { column: self.column(i) })
    }

    /// An optional finite number: `None` when the field is empty.
    pub fn opt_f64(&self, i: usize) -> Result<Option<f64>, BadRowReason> {
        let text = self.get(i);
        if text.is_empty() {
            return Ok(None);
        }
        let v: f64 =
            text.parse().map_err(|_| BadRowReason::Unparsable { column: self.column(i), text: text.to_string() })?;
        if !v.is_finite() {
            return Err(BadRowReason::NonFinite { column: self.column(i) });
        }
        Ok(Some(v))
    }

    /// A required finite number within `[min, max]`.
    pub fn f64_in(&self, i: usize, min: f64, max: f64) -> Result<f64, BadRowReason> {
        let v = self.f64(i)?;
        check_range(self.column(i), v, min, max)
    }

    /// An optional finite number within `[min, max]`.
    pub fn opt_f64_in(&self, i: usize, min: f64, max: f64) -> Result<Option<f64>, BadRowReason> {
        self.opt_f64(i)?.map(|v| check_range(self.column(i), v, min, max)).transpose()
    }
}

fn check_range(column: &'static str, v: f64, min: f64, max: f64) -> Result<f64, BadRowReason> {
    if (min..=max).contains(&v) { Ok(v) } else { Err(BadRowReason::OutOfRange { column, value: v, min, max }) }
}

/// Streaming reader of one CSV file: yields good rows in file order, skips and reports bad
/// ones. Items are `Err` only for I/O errors, and for a file with no good row at all (an
/// empty stream is an error, not a 0-row success); either ends the iteration.
pub struct CsvReader<R: Record> {
    path: PathBuf,
    input: Box<dyn BufRead + Send>,
    line_no: u64,
    /// For each of `R::COLUMNS`, its position in the file's rows (`None`: optional, absent).
    column_pos: Vec<Option<usize>>,
    buf: Vec<u8>,
    /// time of the last row yielded
    last_t: Option<f64>,
    /// the row read ahead, not yielded yet, and its line: a row is yielded once the next one
    /// shows its time was not a glitch (a single row stamped ahead of its neighbours would
    /// otherwise make every later row "not increasing")
    held: Option<(R, u64)>,
    summary: BadRowSummary,
    done: bool,
    _row: PhantomData<R>,
}

impl<R: Record> CsvReader<R> {
    /// Open `path` and read its header.
    pub fn open(path: &Path) -> Result<Self, CsvError> {
        let file = File::open(path).map_err(|source| CsvError::Open { path: path.to_path_buf(), source })?;
        Self::from_reader(path, BufReader::with_capacity(1 << 16, file))
    }

    /// Read from any buffered input; `name` is the file name used in messages.
    pub fn from_reader(name: impl AsRef<Path>, input: impl BufRead + Send + 'static) -> Result<Self, CsvError> {
        let path = name.as_ref().to_path_buf();
        let mut reader = Self {
            summary: BadRowSummary { file: path.display().to_string(), ..Default::default() },
            path,
            input: Box::new(input),
            line_no: 0,
            column_pos: Vec::new(),
            buf: Vec::with_capacity(256),
            last_t: None,
            held: None,
            done: false,
            _row: PhantomData,
        };
        reader.read_header()?;
        Ok(reader)
    }

    /// The file as named in messages.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Rows accepted and skipped so far.
    pub fn summary(&self) -> &BadRowSummary {
        &self.summary
    }

    /// Read the remaining rows into a vector (for small files and tests).
    pub fn read_all(mut self) -> Result<(Vec<R>, BadRowSummary), CsvError> {
        let mut rows = Vec::new();
        for row in &mut self {
            rows.push(row?);
        }
        Ok((rows, self.summary))
    }

    /// The next line that is neither blank nor a comment, trimmed of the line ending.
    fn next_content_line(&mut self) -> Result<bool, CsvError> {
        loop {
            self.buf.clear();
            let n = self.input.read_until(b'\n', &mut self.buf).map_err(|source| CsvError::Read {
                path: self.path.clone(),
                line: self.line_no + 1,
                source,
            })?;
            if n == 0 {
                return Ok(false);
            }
            self.line_no += 1;
            while matches!(self.buf.last(), Some(b'\n' | b'\r')) {
                self.buf.pop();
            }
            if self.line_no == 1 && self.buf.starts_with(&[0xEF, 0xBB, 0xBF]) {
                self.buf.drain(..3);
            }
            // blank and comment lines, with "blank" as fields are trimmed (Unicode whitespace)
            let rest = match std::str::from_utf8(&self.buf) {
                Ok(text) => text.trim_start().as_bytes(),
                Err(_) => &self.buf[..],
            };
            if rest.is_empty() || rest[0] == b'#' {
                continue;
            }
            return Ok(true);
        }
    }

    fn read_header(&mut self) -> Result<(), CsvError> {
        if !self.next_content_line()? {
            return Err(CsvError::NoHeader { path: self.path.clone() });
        }
        let text = String::from_utf8_lossy(&self.buf).into_owned();
        let names: Vec<&str> = text.split(',').map(str::trim).collect();
        for (i, n) in names.iter().enumerate() {
            if !n.is_empty() && names[..i].contains(n) {
                return Err(CsvError::DuplicateColumn { path: self.path.clone(), column: n.to_string() });
            }
        }
        self.column_pos = Vec::with_capacity(R::COLUMNS.len());
        for &col in R::COLUMNS {
            let pos = names.iter().position(|n| *n == col);
            if pos.is_none() && !R::OPTIONAL_COLUMNS.contains(&col) {
                return Err(CsvError::MissingColumn {
                    path: self.path.clone(),
                    column: col,
                    expected: R::COLUMNS.join(","),
                });
            }
            self.column_pos.push(pos);
        }
        Ok(())
    }

    fn parse_current(&self) -> Result<R, BadRowReason> {
        let line = std::str::from_utf8(&self.buf).map_err(|_| BadRowReason::NotUtf8)?;
        let raw: Vec<&str> = line.split(',').map(str::trim).collect();
        let values: Vec<&str> =
            self.column_pos.iter().map(|p| p.and_then(|p| raw.get(p).copied()).unwrap_or("")).collect();
        let row = R::parse(&Fields::new(R::COLUMNS, &values))?;
        let t = row.t();
        if !t.is_finite() {
            return Err(BadRowReason::NonFinite { column: "t" });
        }
        if let Some(previous) = self.last_t
            && t <= previous
        {
            return Err(BadRowReason::TimeNotIncreasing { t, previous });
        }
        Ok(row)
    }

    /// A good row `row` read at `line`, the held one (if any) before it: what to yield now.
    /// In order: the held row goes, `row` is held. Strictly between the last yielded row and
    /// the held one: the held row was a glitch (skipped), `row` is held instead. Otherwise (at
    /// or before the held row's time and not after the last one's, or no row yielded yet to
    /// tell a glitch by): `row` is the bad one.
    fn take(&mut self, row: R, line: u64) -> Option<R> {
        let Some((held, held_line)) = self.held.take() else {
            self.held = Some((row, line));
            return None;
        };
        let (t, th) = (row.t(), held.t());
        if t > th {
            self.held = Some((row, line));
            return Some(held);
        }
        if let Some(previous) = self.last_t
            && t < th
            && t > previous
        {
            self.report_at(held_line, BadRowReason::TimeGlitch { t: th, previous, next: t });
            self.held = Some((row, line));
        } else {
            self.held = Some((held, held_line));
            self.report_at(line, BadRowReason::TimeNotIncreasing { t, previous: th });
        }
        None
    }

    fn report(&mut self, reason: BadRowReason) {
        self.report_at(self.line_no, reason);
    }

    fn report_at(&mut self, line: u64, reason: BadRowReason) {
        self.summary.bad += 1;
        if self.summary.bad <= LOGGED_PER_FILE {
            tracing::warn!("{}:{}: bad row skipped: {}", self.summary.file, line, reason);
        } else if self.summary.bad == LOGGED_PER_FILE + 1 {
            tracing::warn!("{}: more bad rows; only their count is reported from here on", self.summary.file);
        }
        if self.summary.first.len() < KEPT_PER_FILE {
            self.summary.first.push(BadRow { line, reason });
        }
    }
}

impl<R: Record> Iterator for CsvReader<R> {
    type Item = Result<R, CsvError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        loop {
            match self.next_content_line() {
                Err(e) => {
                    self.done = true;
                    return Some(Err(e));
                }
                Ok(false) => {
                    // the last row: nothing after it to doubt it by
                    if let Some((row, _)) = self.held.take() {
                        self.last_t = Some(row.t());
                        self.summary.rows += 1;
                        return Some(Ok(row));
                    }
                    self.done = true;
                    if self.summary.rows == 0 {
                        return Some(Err(CsvError::NoRows { path: self.path.clone(), bad: self.summary.bad }));
                    }
                    if self.summary.bad > 0 {
                        tracing::warn!(
                            "{}: {} bad row(s) skipped, {} read",
                            self.summary.file,
                            self.summary.bad,
                            self.summary.rows
                        );
                    }
                    return None;
                }
                Ok(true) => match self.parse_current() {
                    Ok(row) => {
                        if let Some(row) = self.take(row, self.line_no) {
                            self.last_t = Some(row.t());
                            self.summary.rows += 1;
                            return Some(Ok(row));
                        }
                    }
                    Err(reason) => self.report(reason),
                },
            }
        }
    }
}

/// The `t` of a file's last row that has one, read from its end (for a progress display's
/// total: no need to read a long file through). `None`: no such row.
pub fn last_time(path: &Path) -> Result<Option<f64>, CsvError> {
    use std::io::{Read, Seek, SeekFrom};
    const TAIL: u64 = 1 << 16;
    let open_err = |source| CsvError::Open { path: path.to_path_buf(), source };
    let mut file = File::open(path).map_err(open_err)?;
    let mut header = String::new();
    BufReader::new(&mut file).read_line(&mut header).map_err(|source| CsvError::Read {
        path: path.to_path_buf(),
        line: 1,
        source,
    })?;
    let Some(col) = header.trim_start_matches('\u{feff}').trim().split(',').position(|c| c.trim() == "t") else {
        return Ok(None);
    };
    let len = file.metadata().map_err(open_err)?.len();
    file.seek(SeekFrom::Start(len.saturating_sub(TAIL))).map_err(open_err)?;
    let mut tail = Vec::new();
    file.read_to_end(&mut tail).map_err(open_err)?;
    let text = String::from_utf8_lossy(&tail);
    Ok(text.lines().rev().filter_map(|l| l.split(',').nth(col)?.trim().parse::<f64>().ok()).find(|t| t.is_finite()))
}
