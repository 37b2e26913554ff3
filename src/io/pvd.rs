//! ParaView collections (`.pvd`) of several parts at one or more times: one dataset per object or wall and
//! frame, so that ParaView opens a scene as a multiblock dataset with one block per part.
//!
//! [`super::vtk::write_pvd`] writes a time series of a single part; this module writes the multi-part form
//! `<DataSet timestep=".." part=".." name=".." file=".."/>`.

use std::fmt::Write as _;
use std::io::{Error, ErrorKind};
use std::path::{Path, PathBuf};

/// One dataset of a collection.
#[derive(Clone, Debug, PartialEq)]
pub struct PvdDataSet {
    /// The time of the frame (the caller states its unit).
    pub time: f64,
    /// The part index: one per object or wall.
    pub part: usize,
    /// The part's name, shown by ParaView as the block name.
    pub name: String,
    /// The `.vtp` file, relative to the `.pvd` file's folder.
    pub file: String,
}

fn xml_safe(s: &str) -> bool {
    !s.is_empty() && !s.chars().any(|c| matches!(c, '<' | '>' | '&' | '"' | '\''))
}

/// The `.pvd` XML text of `datasets`. Times must be finite; names and files non-empty without
/// `< > & " '`. Errors are `InvalidInput` naming the dataset.
pub fn pvd_string(datasets: &[PvdDataSet]) -> std::io::Result<String> {
    let mut s = String::new();
    // Writing to a String cannot fail.
    let _ = writeln!(s, "<?xml version=\"1.0\"?>");
    let _ = writeln!(
        s,
        "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n<Collection>"
    );
    for (k, d) in datasets.iter().enumerate() {
        if !d.time.is_finite() {
            return Err(Error::new(
                ErrorKind::InvalidInput,
                format!("pvd dataset {k} has non-finite time {}", d.time),
            ));
        }
        if !xml_safe(&d.name) || !xml_safe(&d.file) {
            return Err(Error::new(
                ErrorKind::InvalidInput,
                format!(
                    "pvd dataset {k} has name {:?} and file {:?}: both must be non-empty without < > & \" '",
                    d.name, d.file
                ),
            ));
        }
        let _ = writeln!(
            s,
            "<DataSet timestep=\"{:?}\" group=\"\" part=\"{}\" name=\"{}\" file=\"{}\"/>",
            d.time, d.part, d.name, d.file
        );
    }
    let _ = writeln!(s, "</Collection>\n</VTKFile>");
    Ok(s)
}

/// Writes the collection to `path` through a temporary sibling file and a rename, so that a reader never
/// sees a half-written file.
pub fn write_pvd_parts(path: impl AsRef<Path>, datasets: &[PvdDataSet]) -> std::io::Result<()> {
    let path = path.as_ref();
    let text = pvd_string(datasets)?;
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, text.as_bytes())?;
    std::fs::rename(&tmp, path)
}

#[cfg(test)]
mod tests {
    use super::{PvdDataSet, pvd_string};

    #[test]
    fn parts_are_listed_and_bad_names_refused() {
        let d = |part: usize, name: &str| PvdDataSet {
            time: 0.0,
            part,
            name: name.into(),
            file: format!("{name}.vtp"),
        };
        let s = pvd_string(&[d(0, "rbc_a"), d(1, "wall0")]).unwrap();
        assert!(s.contains("part=\"0\" name=\"rbc_a\" file=\"rbc_a.vtp\""));
        assert!(s.contains("part=\"1\" name=\"wall0\" file=\"wall0.vtp\""));
        assert!(pvd_string(&[d(0, "a\"b")]).is_err());
    }
}
