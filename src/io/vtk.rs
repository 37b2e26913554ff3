//! VTK output for ParaView: triangle meshes with point (and cell) data as XML PolyData (`.vtp`, ASCII), and
//! `.pvd` collection files that list frames with their times.
//!
//! Files are written to a temporary sibling first and then renamed into place, so a reader never sees a
//! half-written file.

use std::fmt::Write as _;
use std::io::{Error, ErrorKind};
use std::path::{Path, PathBuf};

use crate::mesh::TriMesh;

/// A data array attached to the mesh's points (one value per vertex) or cells (one per face).
#[derive(Clone, Copy, Debug)]
pub enum Field<'a> {
    /// One scalar per entry.
    Scalar(&'a [f64]),
    /// One 3-vector per entry.
    Vector(&'a [[f64; 3]]),
}

impl Field<'_> {
    fn len(&self) -> usize {
        match self {
            Field::Scalar(s) => s.len(),
            Field::Vector(v) => v.len(),
        }
    }
}

fn invalid(msg: String) -> Error {
    Error::new(ErrorKind::InvalidInput, msg)
}

/// Writes `mesh` with point data as an ASCII XML PolyData file (`.vtp`) readable by ParaView. Each field
/// must have one entry per vertex and finite values; names must be non-empty XML-safe strings. Errors are
/// `InvalidInput` naming the field and the problem, or the I/O error of the write.
pub fn write_vtp(
    path: impl AsRef<Path>,
    mesh: &TriMesh,
    point_data: &[(&str, Field)],
) -> std::io::Result<()> {
    write_vtp_with_cells(path, mesh, point_data, &[])
}

/// [`write_vtp`] with cell data as well: each cell field has one entry per face.
pub fn write_vtp_with_cells(
    path: impl AsRef<Path>,
    mesh: &TriMesh,
    point_data: &[(&str, Field)],
    cell_data: &[(&str, Field)],
) -> std::io::Result<()> {
    let text = vtp_string(mesh, point_data, cell_data)?;
    write_atomically(path.as_ref(), text.as_bytes())
}

fn check_fields(fields: &[(&str, Field)], n: usize, kind: &str) -> std::io::Result<()> {
    for (name, f) in fields {
        if name.is_empty()
            || name
                .chars()
                .any(|c| matches!(c, '<' | '>' | '&' | '"' | '\''))
        {
            return Err(invalid(format!(
                "{kind} field name {name:?} must be non-empty without the characters < > & \" '"
            )));
        }
        if f.len() != n {
            return Err(invalid(format!(
                "{kind} field `{name}` has {} entries; the mesh needs {n} (one per {})",
                f.len(),
                if kind == "point" { "vertex" } else { "face" }
            )));
        }
        let bad = match f {
            Field::Scalar(s) => s.iter().position(|x| !x.is_finite()),
            Field::Vector(v) => v.iter().position(|x| !x.iter().all(|c| c.is_finite())),
        };
        if let Some(i) = bad {
            return Err(invalid(format!(
                "{kind} field `{name}` has a non-finite value at entry {i}; only finite values are written"
            )));
        }
    }
    Ok(())
}

/// The ASCII XML PolyData text (see [`write_vtp_with_cells`] for the checks).
pub fn vtp_string(
    mesh: &TriMesh,
    point_data: &[(&str, Field)],
    cell_data: &[(&str, Field)],
) -> std::io::Result<String> {
    let nv = mesh.vertices.len();
    let nf = mesh.faces.len();
    if let Some(i) = mesh
        .vertices
        .iter()
        .position(|v| !v.iter().all(|c| c.is_finite()))
    {
        return Err(invalid(format!(
            "vertex {i} has non-finite coordinates {:?}",
            mesh.vertices[i]
        )));
    }
    if let Some((f, _)) = mesh
        .faces
        .iter()
        .enumerate()
        .find(|(_, f)| f.iter().any(|&i| i >= nv))
    {
        return Err(invalid(format!(
            "face {f} = {:?} refers to a vertex beyond {nv}",
            mesh.faces[f]
        )));
    }
    check_fields(point_data, nv, "point")?;
    check_fields(cell_data, nf, "cell")?;
    let mut s = String::with_capacity(64 * (nv + nf) * (1 + point_data.len()) + 1024);
    // Writing to a String cannot fail.
    let _ = writeln!(s, "<?xml version=\"1.0\"?>");
    let _ = writeln!(
        s,
        "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
    );
    let _ = writeln!(s, "<PolyData>");
    let _ = writeln!(
        s,
        "<Piece NumberOfPoints=\"{nv}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"{nf}\">"
    );
    write_data_block(&mut s, "PointData", point_data);
    write_data_block(&mut s, "CellData", cell_data);
    let _ = writeln!(
        s,
        "<Points>\n<DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" format=\"ascii\">"
    );
    for v in &mesh.vertices {
        let _ = writeln!(s, "{:?} {:?} {:?}", v[0], v[1], v[2]);
    }
    let _ = writeln!(s, "</DataArray>\n</Points>");
    let _ = writeln!(
        s,
        "<Polys>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">"
    );
    for f in &mesh.faces {
        let _ = writeln!(s, "{} {} {}", f[0], f[1], f[2]);
    }
    let _ = writeln!(
        s,
        "</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">"
    );
    for k in 1..=nf {
        let _ = write!(
            s,
            "{}{}",
            3 * k,
            if k % 16 == 0 || k == nf { '\n' } else { ' ' }
        );
    }
    let _ = writeln!(s, "</DataArray>\n</Polys>");
    let _ = writeln!(s, "</Piece>\n</PolyData>\n</VTKFile>");
    Ok(s)
}

fn write_data_block(s: &mut String, tag: &str, fields: &[(&str, Field)]) {
    if fields.is_empty() {
        return;
    }
    let scalars = fields
        .iter()
        .find(|(_, f)| matches!(f, Field::Scalar(_)))
        .map(|(n, _)| *n);
    let vectors = fields
        .iter()
        .find(|(_, f)| matches!(f, Field::Vector(_)))
        .map(|(n, _)| *n);
    let _ = write!(s, "<{tag}");
    if let Some(n) = scalars {
        let _ = write!(s, " Scalars=\"{n}\"");
    }
    if let Some(n) = vectors {
        let _ = write!(s, " Vectors=\"{n}\"");
    }
    let _ = writeln!(s, ">");
    for (name, f) in fields {
        match f {
            Field::Scalar(v) => {
                let _ = writeln!(
                    s,
                    "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"1\" format=\"ascii\">"
                );
                for x in *v {
                    let _ = writeln!(s, "{x:?}");
                }
            }
            Field::Vector(v) => {
                let _ = writeln!(
                    s,
                    "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"3\" format=\"ascii\">"
                );
                for x in *v {
                    let _ = writeln!(s, "{:?} {:?} {:?}", x[0], x[1], x[2]);
                }
            }
        }
        let _ = writeln!(s, "</DataArray>");
    }
    let _ = writeln!(s, "</{tag}>");
}

/// Writes `bytes` to `path` through a temporary sibling file and a rename.
fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path)
}

/// Writes a ParaView collection (`.pvd`) listing `(time, file)` frames; `file` is written as given, so make it
/// relative to the `.pvd` file's folder for a movable output folder. Times must be finite; file names must not
/// contain the characters `< > & "`. Time units are the caller's (say them in the file name or the docs).
pub fn write_pvd(path: impl AsRef<Path>, frames: &[(f64, &str)]) -> std::io::Result<()> {
    let mut s = String::new();
    let _ = writeln!(s, "<?xml version=\"1.0\"?>");
    let _ = writeln!(
        s,
        "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n<Collection>"
    );
    for (k, (t, f)) in frames.iter().enumerate() {
        if !t.is_finite() {
            return Err(invalid(format!("pvd frame {k} has non-finite time {t}")));
        }
        if f.is_empty() || f.chars().any(|c| matches!(c, '<' | '>' | '&' | '"')) {
            return Err(invalid(format!(
                "pvd frame {k} has file name {f:?}: must be non-empty without < > & \""
            )));
        }
        let _ = writeln!(
            s,
            "<DataSet timestep=\"{t:?}\" group=\"\" part=\"0\" file=\"{f}\"/>"
        );
    }
    let _ = writeln!(s, "</Collection>\n</VTKFile>");
    write_atomically(path.as_ref(), s.as_bytes())
}

/// A `.pvd` time series that is rewritten (atomically) each time a frame is added, so that it is valid
/// whenever a run stops.
#[derive(Clone, Debug)]
pub struct PvdSeries {
    path: PathBuf,
    frames: Vec<(f64, String)>,
}

impl PvdSeries {
    /// A new, empty series to be written at `path`.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Self {
            path: path.into(),
            frames: Vec::new(),
        }
    }

    /// Adds the frame `(time, file)` and rewrites the `.pvd` file.
    pub fn push(&mut self, time: f64, file: impl Into<String>) -> std::io::Result<()> {
        self.frames.push((time, file.into()));
        let frames: Vec<(f64, &str)> = self.frames.iter().map(|(t, f)| (*t, f.as_str())).collect();
        let r = write_pvd(&self.path, &frames);
        if r.is_err() {
            self.frames.pop();
        }
        r
    }

    /// The frames so far.
    pub fn frames(&self) -> &[(f64, String)] {
        &self.frames
    }
}
