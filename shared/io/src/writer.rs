//! CSV writer for the contract's files: header first, floats in shortest round-trip form.

use crate::reader::{CsvError, Record};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::marker::PhantomData;
use std::path::{Path, PathBuf};

/// Writes rows of one record type.
pub struct CsvWriter<R: Record, W: Write = File> {
    path: PathBuf,
    out: BufWriter<W>,
    line: String,
    _row: PhantomData<R>,
}

impl<R: Record> CsvWriter<R, File> {
    /// Create (truncate) `path` and write the header.
    pub fn create(path: &Path) -> Result<Self, CsvError> {
        let file = File::create(path).map_err(|source| CsvError::Write { path: path.to_path_buf(), source })?;
        Self::new(path, file)
    }
}

impl<R: Record, W: Write> CsvWriter<R, W> {
    /// Write to any output; `name` is used in messages.
    pub fn new(name: impl AsRef<Path>, out: W) -> Result<Self, CsvError> {
        let mut w = Self {
            path: name.as_ref().to_path_buf(),
            out: BufWriter::with_capacity(1 << 16, out),
            line: String::with_capacity(256),
            _row: PhantomData,
        };
        w.line.push_str(&R::COLUMNS.join(","));
        w.flush_line()?;
        Ok(w)
    }

    /// Append one row.
    pub fn write(&mut self, row: &R) -> Result<(), CsvError> {
        row.write_fields(&mut self.line);
        self.flush_line()
    }

    fn flush_line(&mut self) -> Result<(), CsvError> {
        self.line.push('\n');
        let r = self.out.write_all(self.line.as_bytes());
        self.line.clear();
        r.map_err(|source| CsvError::Write { path: self.path.clone(), source })
    }

    /// Flush and return the output.
    pub fn finish(self) -> Result<W, CsvError> {
        let path = self.path;
        self.out.into_inner().map_err(|e| CsvError::Write { path, source: e.into_error() })
    }
}

/// Append `x` in the shortest form that reads back to the same bits (Ryū).
pub fn push_f64(out: &mut String, x: f64) {
    let mut buf = ryu::Buffer::new();
    out.push_str(buf.format(x));
}

/// Append `,` then `x`.
pub fn push_sep_f64(out: &mut String, x: f64) {
    out.push(',');
    push_f64(out, x);
}

/// Append `,` then `x`, or just `,` for `None`.
pub fn push_sep_opt(out: &mut String, x: Option<f64>) {
    out.push(',');
    if let Some(x) = x {
        push_f64(out, x);
    }
}
