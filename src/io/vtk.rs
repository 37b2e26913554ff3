//! VTK output for ParaView: triangle meshes with point (and cell) data as XML PolyData (`.vtp`, ASCII or
//! inline base64 binary), and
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

/// How the data arrays of a `.vtp` file are encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum VtpEncoding {
    /// Human-readable decimal text (shortest round-trip form of each `f64`).
    #[default]
    Ascii,
    /// Inline base64 of the little-endian bytes, preceded by a `UInt64` byte count (VTK's `format="binary"`):
    /// about 11 characters per `f64` instead of up to 24, faster to read for large meshes, still exact.
    Base64,
}

/// Writes `mesh` with point and cell data in the chosen encoding (see [`write_vtp_with_cells`]).
pub fn write_vtp_encoded(
    path: impl AsRef<Path>,
    mesh: &TriMesh,
    point_data: &[(&str, Field)],
    cell_data: &[(&str, Field)],
    encoding: VtpEncoding,
) -> std::io::Result<()> {
    let text = vtp_string_encoded(mesh, point_data, cell_data, encoding)?;
    write_atomically(path.as_ref(), text.as_bytes())
}

/// The ASCII XML PolyData text (see [`write_vtp_with_cells`] for the checks).
pub fn vtp_string(
    mesh: &TriMesh,
    point_data: &[(&str, Field)],
    cell_data: &[(&str, Field)],
) -> std::io::Result<String> {
    vtp_string_encoded(mesh, point_data, cell_data, VtpEncoding::Ascii)
}

/// The XML PolyData text in the chosen encoding (see [`write_vtp_with_cells`] for the checks).
pub fn vtp_string_encoded(
    mesh: &TriMesh,
    point_data: &[(&str, Field)],
    cell_data: &[(&str, Field)],
    encoding: VtpEncoding,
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
    write_data_block(&mut s, "PointData", point_data, encoding);
    write_data_block(&mut s, "CellData", cell_data, encoding);
    let _ = writeln!(s, "<Points>");
    float_array(&mut s, "Points", 3, mesh.vertices.as_flattened(), encoding);
    let _ = writeln!(s, "</Points>\n<Polys>");
    let connectivity: Vec<i64> = mesh
        .faces
        .as_flattened()
        .iter()
        .map(|&i| i as i64)
        .collect();
    let offsets: Vec<i64> = (1..=nf as i64).map(|k| 3 * k).collect();
    int_array(&mut s, "connectivity", &connectivity, encoding);
    int_array(&mut s, "offsets", &offsets, encoding);
    let _ = writeln!(s, "</Polys>");
    let _ = writeln!(s, "</Piece>\n</PolyData>\n</VTKFile>");
    Ok(s)
}

fn write_data_block(s: &mut String, tag: &str, fields: &[(&str, Field)], encoding: VtpEncoding) {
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
            Field::Scalar(v) => float_array(s, name, 1, v, encoding),
            Field::Vector(v) => float_array(s, name, 3, v.as_flattened(), encoding),
        }
    }
    let _ = writeln!(s, "</{tag}>");
}

/// One `Float64` DataArray with `ncomp` components per tuple.
fn float_array(s: &mut String, name: &str, ncomp: usize, data: &[f64], encoding: VtpEncoding) {
    let format = match encoding {
        VtpEncoding::Ascii => "ascii",
        VtpEncoding::Base64 => "binary",
    };
    let _ = writeln!(
        s,
        "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"{ncomp}\" format=\"{format}\">"
    );
    match encoding {
        VtpEncoding::Ascii => {
            for tuple in data.chunks(ncomp) {
                for (k, x) in tuple.iter().enumerate() {
                    let _ = write!(s, "{}{x:?}", if k > 0 { " " } else { "" });
                }
                s.push('\n');
            }
        }
        VtpEncoding::Base64 => {
            let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
            push_base64_block(s, &bytes);
        }
    }
    let _ = writeln!(s, "</DataArray>");
}

/// One `Int64` DataArray.
fn int_array(s: &mut String, name: &str, data: &[i64], encoding: VtpEncoding) {
    let format = match encoding {
        VtpEncoding::Ascii => "ascii",
        VtpEncoding::Base64 => "binary",
    };
    let _ = writeln!(
        s,
        "<DataArray type=\"Int64\" Name=\"{name}\" format=\"{format}\">"
    );
    match encoding {
        VtpEncoding::Ascii => {
            for (k, x) in data.iter().enumerate() {
                let end = if (k + 1) % 12 == 0 || k + 1 == data.len() {
                    '\n'
                } else {
                    ' '
                };
                let _ = write!(s, "{x}{end}");
            }
        }
        VtpEncoding::Base64 => {
            let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
            push_base64_block(s, &bytes);
        }
    }
    let _ = writeln!(s, "</DataArray>");
}

/// Appends VTK's inline binary form of `bytes`: base64 of the `UInt64` little-endian byte count, followed by
/// base64 of the bytes (two separately padded streams, as VTK's own writer does for uncompressed data).
fn push_base64_block(s: &mut String, bytes: &[u8]) {
    base64_encode(s, &(bytes.len() as u64).to_le_bytes());
    base64_encode(s, bytes);
    s.push('\n');
}

/// Standard base64 (RFC 4648, alphabet `A-Z a-z 0-9 + /`, `=` padding) appended to `s`.
fn base64_encode(s: &mut String, bytes: &[u8]) {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                s.push(char::from(ALPHABET[((n >> (18 - 6 * k)) & 63) as usize]));
            } else {
                s.push('=');
            }
        }
    }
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

#[cfg(test)]
mod tests {
    use super::base64_encode;

    #[test]
    fn base64_matches_rfc4648_test_vectors() {
        // RFC 4648 section 10.
        for (plain, coded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            let mut s = String::new();
            base64_encode(&mut s, plain.as_bytes());
            assert_eq!(s, coded);
        }
    }
}
