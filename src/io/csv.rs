//! CSV tables of numbers with a header line, as read and written by `hemobim ewald`: point positions and
//! strengths in, velocities out.
//!
//! A file is read with the header's column names (trimmed, in any order) matched against the columns the
//! caller needs: a missing or an unexpected column is an error that names it, as is a value that is not a
//! finite number (with its line and column) and a file without data rows. Lines starting with `#` are
//! comments.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Errors of reading or writing a CSV table; each names the file, and where known the line and column.
#[derive(Debug, thiserror::Error)]
pub enum CsvError {
    /// The file cannot be opened or read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file cannot be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The header is missing, lacks a column or has one too many.
    #[error("{}: header {header:?}: {message}", path.display())]
    Header {
        /// The file.
        path: PathBuf,
        /// The header line as read.
        header: String,
        /// What is wrong and what is expected.
        message: String,
    },
    /// A data row is malformed.
    #[error("{}:{line}: {message}", path.display())]
    Row {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// What is wrong and what is expected.
        message: String,
    },
    /// The file has a header but no data rows.
    #[error("{}: no data rows after the header; at least one row is needed", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
}

/// Result alias of the CSV module.
pub type Result<T> = std::result::Result<T, CsvError>;

/// A table of finite numbers: `n_rows` rows of `columns.len()` values, stored row by row.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Column names, in the order the caller asked for.
    pub columns: Vec<String>,
    /// The values, row-major.
    pub values: Vec<f64>,
    /// The 1-based line of each row in the file (for messages about a row).
    pub lines: Vec<u64>,
}

impl Table {
    /// Number of rows.
    pub fn n_rows(&self) -> usize {
        self.lines.len()
    }

    /// Row `i`, values in the order of `columns`.
    pub fn row(&self, i: usize) -> &[f64] {
        let w = self.columns.len();
        &self.values[i * w..(i + 1) * w]
    }

    /// Three consecutive columns starting at `first` of every row, as 3-vectors (positions, forces).
    pub fn vectors(&self, first: usize) -> Vec<[f64; 3]> {
        (0..self.n_rows())
            .map(|i| {
                let r = self.row(i);
                [r[first], r[first + 1], r[first + 2]]
            })
            .collect()
    }
}

/// Reads the CSV file at `path`, whose header must name exactly the `columns` (in any order). Returns the
/// values in the order of `columns`. Every value must be a finite number; at least one row is needed.
pub fn read_table(path: &Path, columns: &[&str]) -> Result<Table> {
    let file = std::fs::File::open(path).map_err(|source| CsvError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let mut reader = ::csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(::csv::Trim::All)
        .comment(Some(b'#'))
        .flexible(true)
        .from_reader(std::io::BufReader::new(file));
    let csv_error = |e: ::csv::Error| -> CsvError {
        let line = e.position().map_or(0, |p| p.line());
        match e.into_kind() {
            ::csv::ErrorKind::Io(source) => CsvError::Read {
                path: path.to_path_buf(),
                source,
            },
            other => CsvError::Row {
                path: path.to_path_buf(),
                line,
                message: format!("not valid CSV: {other:?}"),
            },
        }
    };
    let header = reader.headers().map_err(csv_error)?.clone();
    let header_text = header.iter().collect::<Vec<_>>().join(",");
    let expected = columns.join(",");
    let header_error = |message: String| CsvError::Header {
        path: path.to_path_buf(),
        header: header_text.clone(),
        message,
    };
    if header.is_empty() || header.iter().all(|h| h.is_empty()) {
        return Err(header_error(format!(
            "the first line must be a header naming the columns {expected}"
        )));
    }
    let mut index = Vec::with_capacity(columns.len());
    for c in columns {
        match header.iter().position(|h| h == *c) {
            Some(k) => index.push(k),
            None => {
                return Err(header_error(format!(
                    "missing column `{c}`; the columns must be {expected}"
                )));
            }
        }
    }
    for (k, h) in header.iter().enumerate() {
        if !columns.contains(&h) {
            return Err(header_error(format!(
                "unexpected column `{h}`; the columns must be {expected}"
            )));
        }
        if header.iter().take(k).any(|g| g == h) {
            return Err(header_error(format!("column `{h}` appears twice")));
        }
    }
    let mut values = Vec::new();
    let mut lines = Vec::new();
    for record in reader.records() {
        let record = record.map_err(csv_error)?;
        let line = record.position().map_or(0, |p| p.line());
        if record.len() != header.len() {
            return Err(CsvError::Row {
                path: path.to_path_buf(),
                line,
                message: format!(
                    "{} values, but the header has {} columns ({expected})",
                    record.len(),
                    header.len()
                ),
            });
        }
        for (c, &k) in columns.iter().zip(&index) {
            let text = &record[k];
            let v: f64 = text.parse().map_err(|_| CsvError::Row {
                path: path.to_path_buf(),
                line,
                message: format!("column `{c}` = {text:?} is not a number"),
            })?;
            if !v.is_finite() {
                return Err(CsvError::Row {
                    path: path.to_path_buf(),
                    line,
                    message: format!("column `{c}` = {text:?}: values must be finite numbers"),
                });
            }
            values.push(v);
        }
        lines.push(line);
    }
    if lines.is_empty() {
        return Err(CsvError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(Table {
        columns: columns.iter().map(|c| c.to_string()).collect(),
        values,
        lines,
    })
}

/// Writes a CSV file with the header `columns` and one line per row, numbers in Rust's shortest
/// round-trip form (so that reading them back gives the same `f64`).
pub fn write_table<'a>(
    path: &Path,
    columns: &[&str],
    rows: impl IntoIterator<Item = &'a [f64]>,
) -> Result<()> {
    let write_error = |source: std::io::Error| CsvError::Write {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::create(path).map_err(write_error)?;
    let mut w = BufWriter::new(file);
    writeln!(w, "{}", columns.join(",")).map_err(write_error)?;
    let mut line = String::new();
    for row in rows {
        line.clear();
        for (k, v) in row.iter().enumerate() {
            if k > 0 {
                line.push(',');
            }
            line.push_str(&format!("{v:?}"));
        }
        writeln!(w, "{line}").map_err(write_error)?;
    }
    w.flush().map_err(write_error)
}

#[cfg(test)]
mod tests {
    use super::{CsvError, read_table, write_table};

    fn file(name: &str, text: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("hemobim-csv-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn columns_in_any_order_round_trip() {
        let p = file("a.csv", "# a comment\ny, x ,z\n2,1,3\n5,4,6.5e-3\n");
        let t = read_table(&p, &["x", "y", "z"]).unwrap();
        assert_eq!(t.vectors(0), vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.5e-3]]);
        assert_eq!(t.lines, vec![3, 4]);
        let out = p.with_file_name("b.csv");
        let values = [0.1 + 0.2, -1e-300, 7.0];
        write_table(&out, &["x", "y", "z"], [&values[..]]).unwrap();
        let back = read_table(&out, &["x", "y", "z"]).unwrap();
        assert_eq!(back.row(0), &values[..]);
    }

    #[test]
    fn bad_files_name_the_problem() {
        let cases = [
            ("m.csv", "x,y\n1,2\n", "missing column `z`"),
            ("u.csv", "x,y,z,w\n1,2,3,4\n", "unexpected column `w`"),
            (
                "n.csv",
                "x,y,z\n1,2,3\n1,NaN,3\n",
                ":3: column `y` = \"NaN\"",
            ),
            (
                "t.csv",
                "x,y,z\n1,2,abc\n",
                "column `z` = \"abc\" is not a number",
            ),
            ("s.csv", "x,y,z\n1,2\n", ":2: 2 values"),
            ("e.csv", "x,y,z\n", "no data rows"),
        ];
        for (name, text, fragment) in cases {
            let e = read_table(&file(name, text), &["x", "y", "z"]).unwrap_err();
            assert!(e.to_string().contains(fragment), "{name}: {e}");
        }
        let e = read_table(std::path::Path::new("/nonexistent/p.csv"), &["x"]).unwrap_err();
        assert!(matches!(e, CsvError::Read { .. }));
    }
}
