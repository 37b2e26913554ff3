//! Reading back the triangle meshes hemobim writes: XML PolyData (`.vtp`) with point data, ASCII or inline
//! base64 binary (the two encodings of [`super::vtk`]), and `.pvd` collections (the multi-part form of
//! [`super::pvd`] and the single-part form of [`super::vtk::write_pvd`]).
//!
//! The reader accepts what hemobim and ParaView write for triangle surfaces: `Float32`/`Float64` points and
//! point data, `Int32`/`Int64`/`UInt32`/`UInt64` connectivity and offsets, uncompressed. Anything else
//! (compressed or appended data, polygons that are not triangles) is refused with an error that names the
//! file and the element.

use std::path::{Path, PathBuf};

use base64::Engine as _;

use crate::mesh::TriMesh;

/// What reading a `.vtp` or `.pvd` file can fail with.
#[derive(Debug, thiserror::Error)]
pub enum VtpReadError {
    /// The file cannot be read.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not well-formed XML.
    #[error("{}: not well-formed XML: {message}", path.display())]
    Xml {
        /// The file.
        path: PathBuf,
        /// The parser's message (with line and column).
        message: String,
    },
    /// The file is XML but not the VTK content this reader supports.
    #[error("{}: {message}", path.display())]
    Content {
        /// The file.
        path: PathBuf,
        /// What is wrong and where.
        message: String,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, VtpReadError>;

/// A triangle mesh read from a `.vtp` file with its point data arrays.
#[derive(Clone, Debug)]
pub struct VtpSurface {
    /// Vertices and faces, in the file's length unit.
    pub mesh: TriMesh,
    /// Point data arrays with one component: (name, one value per vertex).
    pub scalars: Vec<(String, Vec<f64>)>,
    /// Point data arrays with three components: (name, one vector per vertex).
    pub vectors: Vec<(String, Vec<[f64; 3]>)>,
}

impl VtpSurface {
    /// The point scalar `name`, or, for a vector field, its Euclidean norm per vertex.
    pub fn scalar_or_norm(&self, name: &str) -> Option<Vec<f64>> {
        if let Some((_, v)) = self.scalars.iter().find(|(n, _)| n == name) {
            return Some(v.clone());
        }
        self.vectors.iter().find(|(n, _)| n == name).map(|(_, v)| {
            v.iter()
                .map(|a| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt())
                .collect()
        })
    }

    /// Names of all point data arrays, scalars first.
    pub fn field_names(&self) -> Vec<String> {
        self.scalars
            .iter()
            .map(|(n, _)| n.clone())
            .chain(self.vectors.iter().map(|(n, _)| n.clone()))
            .collect()
    }
}

/// One entry of a `.pvd` collection.
#[derive(Clone, Debug, PartialEq)]
pub struct PvdEntry {
    /// The frame's time (in the unit the writer stated).
    pub time: f64,
    /// The part index (0 when the collection has a single part).
    pub part: usize,
    /// The part's name (empty when the collection does not name parts).
    pub name: String,
    /// The dataset file, resolved against the `.pvd` file's folder.
    pub file: PathBuf,
}

fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|source| VtpReadError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn parse_xml<'a>(path: &Path, text: &'a str) -> Result<roxmltree::Document<'a>> {
    roxmltree::Document::parse(text).map_err(|e| VtpReadError::Xml {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Reads the entries of a `.pvd` collection, in file order. Each `DataSet` needs `timestep` and `file`;
/// `part` defaults to 0 and `name` to empty.
pub fn read_pvd(path: impl AsRef<Path>) -> Result<Vec<PvdEntry>> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let doc = parse_xml(path, &text)?;
    let content = |message: String| VtpReadError::Content {
        path: path.to_path_buf(),
        message,
    };
    let folder = path.parent().unwrap_or(Path::new("."));
    let mut out = Vec::new();
    for (k, node) in doc
        .descendants()
        .filter(|n| n.has_tag_name("DataSet"))
        .enumerate()
    {
        let time = node
            .attribute("timestep")
            .ok_or_else(|| content(format!("DataSet {k} has no timestep attribute")))?;
        let time: f64 = time
            .trim()
            .parse()
            .map_err(|_| content(format!("DataSet {k}: timestep {time:?} is not a number")))?;
        let part = match node.attribute("part") {
            None | Some("") => 0,
            Some(p) => p.trim().parse().map_err(|_| {
                content(format!(
                    "DataSet {k}: part {p:?} is not a non-negative integer"
                ))
            })?,
        };
        let file = node
            .attribute("file")
            .ok_or_else(|| content(format!("DataSet {k} has no file attribute")))?;
        out.push(PvdEntry {
            time,
            part,
            name: node.attribute("name").unwrap_or("").to_string(),
            file: folder.join(file),
        });
    }
    if out.is_empty() {
        return Err(content("the collection lists no DataSet".into()));
    }
    Ok(out)
}

/// Reads a triangle surface with its point data from a `.vtp` file (first `Piece` only).
pub fn read_vtp(path: impl AsRef<Path>) -> Result<VtpSurface> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let doc = parse_xml(path, &text)?;
    let content = |message: String| VtpReadError::Content {
        path: path.to_path_buf(),
        message,
    };
    let root = doc.root_element();
    if root.attribute("type") != Some("PolyData") {
        return Err(content(format!(
            "VTKFile type is {:?}; expected \"PolyData\"",
            root.attribute("type").unwrap_or("")
        )));
    }
    if root.attribute("compressor").is_some() {
        return Err(content(
            "compressed data is not supported; write the file uncompressed".into(),
        ));
    }
    let header64 = root.attribute("header_type") == Some("UInt64");
    let piece = doc
        .descendants()
        .find(|n| n.has_tag_name("Piece"))
        .ok_or_else(|| content("no Piece element".into()))?;
    let count = |attr: &str| -> Result<usize> {
        piece
            .attribute(attr)
            .unwrap_or("0")
            .trim()
            .parse()
            .map_err(|_| content(format!("Piece {attr} is not a non-negative integer")))
    };
    let nv = count("NumberOfPoints")?;
    let nf = count("NumberOfPolys")?;
    let child = |tag: &str| piece.children().find(|n| n.has_tag_name(tag));
    let array = |node: roxmltree::Node, what: &str| -> Result<Vec<f64>> {
        decode_array(node, header64).map_err(|m| content(format!("{what}: {m}")))
    };

    let points = child("Points")
        .and_then(|p| p.children().find(|n| n.has_tag_name("DataArray")))
        .ok_or_else(|| content("no Points DataArray".into()))?;
    let xyz = array(points, "Points")?;
    if xyz.len() != 3 * nv {
        return Err(content(format!(
            "Points has {} values; NumberOfPoints = {nv} needs {}",
            xyz.len(),
            3 * nv
        )));
    }
    let vertices: Vec<[f64; 3]> = xyz.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();

    let polys = child("Polys").ok_or_else(|| content("no Polys element".into()))?;
    let named = |name: &str| {
        polys
            .children()
            .find(|n| n.has_tag_name("DataArray") && n.attribute("Name") == Some(name))
    };
    let conn = array(
        named("connectivity").ok_or_else(|| content("Polys has no connectivity".into()))?,
        "connectivity",
    )?;
    let offsets = array(
        named("offsets").ok_or_else(|| content("Polys has no offsets".into()))?,
        "offsets",
    )?;
    if offsets.len() != nf {
        return Err(content(format!(
            "Polys has {} offsets; NumberOfPolys = {nf}",
            offsets.len()
        )));
    }
    let mut faces = Vec::with_capacity(nf);
    let mut start = 0usize;
    for (f, &end) in offsets.iter().enumerate() {
        let end = end as usize;
        if end != start + 3 || end > conn.len() {
            return Err(content(format!(
                "polygon {f} is not a triangle (offsets {start}..{end}); only triangle surfaces are supported"
            )));
        }
        let mut tri = [0usize; 3];
        for (t, &c) in tri.iter_mut().zip(&conn[start..end]) {
            if c < 0.0 || c as usize >= nv {
                return Err(content(format!(
                    "polygon {f} refers to point {c}, beyond NumberOfPoints = {nv}"
                )));
            }
            *t = c as usize;
        }
        faces.push(tri);
        start = end;
    }

    let mut surface = VtpSurface {
        mesh: TriMesh { vertices, faces },
        scalars: Vec::new(),
        vectors: Vec::new(),
    };
    if let Some(pd) = child("PointData") {
        for node in pd.children().filter(|n| n.has_tag_name("DataArray")) {
            let name = node.attribute("Name").unwrap_or("").to_string();
            let ncomp: usize = node
                .attribute("NumberOfComponents")
                .unwrap_or("1")
                .trim()
                .parse()
                .map_err(|_| content(format!("PointData {name}: bad NumberOfComponents")))?;
            let values = array(node, &format!("PointData {name}"))?;
            if values.len() != ncomp * nv {
                return Err(content(format!(
                    "PointData {name} has {} values; {ncomp} x {nv} points expected",
                    values.len()
                )));
            }
            match ncomp {
                1 => surface.scalars.push((name, values)),
                3 => surface.vectors.push((
                    name,
                    values.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
                )),
                // Tensors and other widths are kept out of the surface; nothing here reads them.
                _ => {}
            }
        }
    }
    Ok(surface)
}

/// The values of one uncompressed `DataArray` as `f64`.
fn decode_array(node: roxmltree::Node, header64: bool) -> std::result::Result<Vec<f64>, String> {
    let ty = node.attribute("type").unwrap_or("");
    let width = match ty {
        "Float32" | "Int32" | "UInt32" => 4,
        "Float64" | "Int64" | "UInt64" => 8,
        other => return Err(format!("data type {other:?} is not supported")),
    };
    let text: String = node
        .children()
        .filter_map(|c| c.text())
        .collect::<Vec<_>>()
        .concat();
    match node.attribute("format").unwrap_or("ascii") {
        "ascii" => text
            .split_ascii_whitespace()
            .map(|t| {
                t.parse::<f64>()
                    .map_err(|_| format!("{t:?} is not a number"))
            })
            .collect(),
        "binary" => {
            let stripped: String = text.chars().filter(|c| !c.is_ascii_whitespace()).collect();
            let header_len: usize = if header64 { 8 } else { 4 };
            // The header and the data are two separately padded base64 streams; the header's base64 is
            // 4 ceil(header_len / 3) characters.
            let header_chars = 4 * header_len.div_ceil(3);
            if stripped.len() < header_chars {
                return Err("binary data shorter than its header".into());
            }
            let engine = base64::engine::general_purpose::STANDARD;
            let header = engine
                .decode(&stripped[..header_chars])
                .map_err(|e| format!("bad base64 header: {e}"))?;
            let nbytes = if header64 {
                u64::from_le_bytes(header[..8].try_into().map_err(|_| "short header")?) as usize
            } else {
                u32::from_le_bytes(header[..4].try_into().map_err(|_| "short header")?) as usize
            };
            let bytes = engine
                .decode(&stripped[header_chars..])
                .map_err(|e| format!("bad base64 data: {e}"))?;
            if bytes.len() < nbytes || nbytes % width != 0 {
                return Err(format!(
                    "binary data has {} bytes; its header says {nbytes} of {width}-byte values",
                    bytes.len()
                ));
            }
            Ok(bytes[..nbytes]
                .chunks_exact(width)
                .map(|c| match ty {
                    "Float32" => f64::from(f32::from_le_bytes([c[0], c[1], c[2], c[3]])),
                    "Int32" => f64::from(i32::from_le_bytes([c[0], c[1], c[2], c[3]])),
                    "UInt32" => f64::from(u32::from_le_bytes([c[0], c[1], c[2], c[3]])),
                    "Float64" => f64::from_le_bytes(c.try_into().unwrap_or([0; 8])),
                    "Int64" => i64::from_le_bytes(c.try_into().unwrap_or([0; 8])) as f64,
                    _ => u64::from_le_bytes(c.try_into().unwrap_or([0; 8])) as f64,
                })
                .collect())
        }
        other => Err(format!(
            "format {other:?} is not supported (ascii or binary, uncompressed)"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::{read_pvd, read_vtp};
    use crate::io::pvd::{PvdDataSet, write_pvd_parts};
    use crate::io::vtk::{Field, VtpEncoding, write_vtp_encoded};
    use crate::mesh::icosphere;

    #[test]
    fn round_trip_both_encodings_bitwise() {
        let dir = std::env::temp_dir().join(format!("hemobim_vtp_read_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mesh = icosphere(2, 1.3).unwrap();
        let h: Vec<f64> = (0..mesh.vertices.len())
            .map(|i| 0.1 * i as f64 - 3.7)
            .collect();
        let u: Vec<[f64; 3]> = mesh
            .vertices
            .iter()
            .map(|v| [v[1], -v[0], 1e-300])
            .collect();
        for (k, enc) in [VtpEncoding::Ascii, VtpEncoding::Base64]
            .into_iter()
            .enumerate()
        {
            let path = dir.join(format!("s{k}.vtp"));
            write_vtp_encoded(
                &path,
                &mesh,
                &[("H", Field::Scalar(&h)), ("velocity", Field::Vector(&u))],
                &[],
                enc,
            )
            .unwrap();
            let s = read_vtp(&path).unwrap();
            assert_eq!(s.mesh.faces, mesh.faces);
            assert_eq!(
                s.mesh.vertices, mesh.vertices,
                "positions must round-trip bitwise"
            );
            assert_eq!(s.scalars[0].1, h);
            assert_eq!(s.vectors[0].1, u);
            assert_eq!(
                s.field_names(),
                vec!["H".to_string(), "velocity".to_string()]
            );
        }
        write_pvd_parts(
            dir.join("scene.pvd"),
            &[PvdDataSet {
                time: 0.5,
                part: 1,
                name: "rbc".into(),
                file: "s0.vtp".into(),
            }],
        )
        .unwrap();
        let e = read_pvd(dir.join("scene.pvd")).unwrap();
        assert_eq!(e.len(), 1);
        assert_eq!((e[0].time, e[0].part, e[0].name.as_str()), (0.5, 1, "rbc"));
        assert!(read_vtp(&e[0].file).is_ok());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn refuses_non_vtk_with_the_file_name() {
        let dir = std::env::temp_dir().join(format!("hemobim_vtp_bad_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("bad.vtp");
        std::fs::write(&p, "<VTKFile type=\"UnstructuredGrid\"></VTKFile>").unwrap();
        let e = read_vtp(&p).unwrap_err().to_string();
        assert!(e.contains("bad.vtp") && e.contains("PolyData"), "{e}");
        std::fs::write(&p, "<VTKFile").unwrap();
        let e = read_vtp(&p).unwrap_err().to_string();
        assert!(e.contains("not well-formed"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
