//! The observables CSV: one row per output time, a header that states the unit of every column.
//!
//! Format: comment lines starting with `#` (free text: the scene, the unit system), then one header line
//! `name [unit],name [unit],...`, then rows of numbers. The first column is the time. Numbers are written in
//! Rust's shortest round-trip exponent form (`{:e}`, e.g. `1.25e-3`), so reading a row back gives the same
//! `f64` bit for bit. Non-finite values are refused (an error naming the column): a garbage row is never
//! written.
//!
//! On restart, [`ObservablesWriter::resume`] keeps the rows up to the checkpoint's time and continues
//! after them, so that a resumed run's file equals an uninterrupted run's.

use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Errors of the observables CSV; each names the file and, where known, the line or column.
#[derive(Debug, thiserror::Error)]
pub enum ObservablesError {
    /// Reading or writing failed.
    #[error("cannot {action} {}: {source}", path.display())]
    Io {
        /// `"create"`, `"write"`, `"read"`, `"rename"`.
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A column name or unit cannot be written into the header.
    #[error("column {index} name {name:?} / unit {unit:?}: {allowed}")]
    BadColumn {
        /// Column index.
        index: usize,
        /// Its name.
        name: String,
        /// Its unit.
        unit: String,
        /// What is allowed.
        allowed: &'static str,
    },
    /// A row has the wrong number of values.
    #[error("{}: a row has {got} values, but the header has {expected} columns", path.display())]
    RowLength {
        /// The file.
        path: PathBuf,
        /// Values given.
        got: usize,
        /// Columns in the header.
        expected: usize,
    },
    /// A value is NaN or infinite.
    #[error("{}: column `{column}` has the non-finite value {value}; observables must be finite", path.display())]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// Column name.
        column: String,
        /// The value.
        value: f64,
    },
    /// On resume, the existing file's header differs from the one expected.
    #[error("{}: existing header {found:?} differs from the expected {expected:?}; cannot resume into it", path.display())]
    HeaderMismatch {
        /// The file.
        path: PathBuf,
        /// The header found.
        found: String,
        /// The header expected.
        expected: String,
    },
    /// On resume, a row of the existing file is not readable.
    #[error("{}:{line}: {message}", path.display())]
    BadRow {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

/// Result alias of the observables CSV.
pub type Result<T> = std::result::Result<T, ObservablesError>;

/// A column of the observables CSV: its name and its unit (e.g. `"um"`, `"um/s"`, `"1"` for dimensionless).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Column {
    /// Column name: no comma, bracket, quote or line break.
    pub name: String,
    /// Unit: no comma, bracket, quote or line break.
    pub unit: String,
}

impl Column {
    /// A column from a name and a unit.
    pub fn new(name: impl Into<String>, unit: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            unit: unit.into(),
        }
    }
}

fn header_line(columns: &[Column]) -> Result<String> {
    let bad = |s: &str| s.contains([',', '[', ']', '"', '\n', '\r']) || s.trim() != s;
    let mut parts = Vec::with_capacity(columns.len());
    for (index, c) in columns.iter().enumerate() {
        if c.name.is_empty() || bad(&c.name) || c.unit.is_empty() || bad(&c.unit) {
            return Err(ObservablesError::BadColumn {
                index,
                name: c.name.clone(),
                unit: c.unit.clone(),
                allowed: "name and unit must be non-empty, without commas, brackets, quotes, line breaks or \
                          surrounding spaces",
            });
        }
        parts.push(format!("{} [{}]", c.name, c.unit));
    }
    if parts.is_empty() {
        return Err(ObservablesError::BadColumn {
            index: 0,
            name: String::new(),
            unit: String::new(),
            allowed: "at least one column (the time) is needed",
        });
    }
    Ok(parts.join(","))
}

/// Writes the observables CSV row by row (module docs).
#[derive(Debug)]
pub struct ObservablesWriter {
    out: BufWriter<File>,
    path: PathBuf,
    names: Vec<String>,
}

impl ObservablesWriter {
    /// Creates (or truncates) the file at `path` and writes the `comments` (each line prefixed with `# `) and
    /// the header.
    pub fn create(path: impl AsRef<Path>, columns: &[Column], comments: &[&str]) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let header = header_line(columns)?;
        let file = File::create(&path).map_err(|source| ObservablesError::Io {
            action: "create",
            path: path.clone(),
            source,
        })?;
        let mut w = Self {
            out: BufWriter::new(file),
            path,
            names: columns.iter().map(|c| c.name.clone()).collect(),
        };
        let mut text = String::new();
        for c in comments {
            for line in c.lines() {
                text.push_str("# ");
                text.push_str(line);
                text.push('\n');
            }
        }
        text.push_str(&header);
        text.push('\n');
        w.write_str(&text)?;
        Ok(w)
    }

    /// Reopens an existing file for a resumed run: checks that its header equals the one of `columns`, keeps
    /// the comment lines and the rows whose first value (the time) is `<= t_resume`, drops the later ones
    /// (written after the checkpoint), and continues after them. The file is rewritten atomically.
    pub fn resume(path: impl AsRef<Path>, columns: &[Column], t_resume: f64) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let expected = header_line(columns)?;
        let io_err = |action, source| ObservablesError::Io {
            action,
            path: path.clone(),
            source,
        };
        let file = File::open(&path).map_err(|e| io_err("read", e))?;
        let mut kept = String::new();
        let mut header_seen = false;
        for (i, line) in BufReader::new(file).lines().enumerate() {
            let line = line.map_err(|e| io_err("read", e))?;
            if !header_seen {
                if line.starts_with('#') {
                    kept.push_str(&line);
                    kept.push('\n');
                    continue;
                }
                if line != expected {
                    return Err(ObservablesError::HeaderMismatch {
                        path: path.clone(),
                        found: line,
                        expected,
                    });
                }
                header_seen = true;
                kept.push_str(&line);
                kept.push('\n');
                continue;
            }
            let first = line.split(',').next().unwrap_or("");
            let t: f64 = first.trim().parse().map_err(|_| ObservablesError::BadRow {
                path: path.clone(),
                line: i + 1,
                message: format!("the time {first:?} is not a number"),
            })?;
            if t <= t_resume {
                kept.push_str(&line);
                kept.push('\n');
            }
        }
        if !header_seen {
            return Err(ObservablesError::HeaderMismatch {
                path: path.clone(),
                found: String::new(),
                expected,
            });
        }
        let tmp = temporary_path(&path);
        std::fs::write(&tmp, kept.as_bytes()).map_err(|e| io_err("write", e))?;
        std::fs::rename(&tmp, &path).map_err(|e| io_err("rename", e))?;
        let file = OpenOptions::new()
            .append(true)
            .open(&path)
            .map_err(|e| io_err("write", e))?;
        Ok(Self {
            out: BufWriter::new(file),
            path,
            names: columns.iter().map(|c| c.name.clone()).collect(),
        })
    }

    fn write_str(&mut self, s: &str) -> Result<()> {
        self.out
            .write_all(s.as_bytes())
            .map_err(|source| ObservablesError::Io {
                action: "write",
                path: self.path.clone(),
                source,
            })
    }

    /// Writes one row; it must have one finite value per column.
    pub fn write_row(&mut self, values: &[f64]) -> Result<()> {
        if values.len() != self.names.len() {
            return Err(ObservablesError::RowLength {
                path: self.path.clone(),
                got: values.len(),
                expected: self.names.len(),
            });
        }
        if let Some((name, &value)) = self.names.iter().zip(values).find(|(_, v)| !v.is_finite()) {
            return Err(ObservablesError::NonFinite {
                path: self.path.clone(),
                column: name.clone(),
                value,
            });
        }
        let row: Vec<String> = values.iter().map(|v| format!("{v:e}")).collect();
        let mut line = row.join(",");
        line.push('\n');
        self.write_str(&line)
    }

    /// Flushes the buffered rows to the file (done also on drop, silently).
    pub fn flush(&mut self) -> Result<()> {
        self.out.flush().map_err(|source| ObservablesError::Io {
            action: "write",
            path: self.path.clone(),
            source,
        })
    }
}

/// A temporary file name next to `path` (same directory, so that a rename is atomic).
pub(crate) fn temporary_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}
