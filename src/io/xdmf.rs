//! XDMF 3 sidecars: the light-data XML that tells ParaView (and VisIt) how to read triangle meshes with point
//! fields out of an HDF5 file as a time series.
//!
//! The layout follows the XDMF 3 model (xdmf.org, "XDMF Model and Format"): one `Domain` holding a
//! `Grid` with `GridType="Collection" CollectionType="Temporal"`; each time is a spatial collection with a
//! `Time` element and one `Uniform` grid per part (object), whose `Topology` (`Triangle`), `Geometry` (`XYZ`)
//! and node-centred `Attribute`s are `DataItem`s of `Format="HDF"` that name a dataset as `file.h5:/path`.
//! ParaView opens the file as a multiblock time series, one block per part.
//!
//! This module only writes XML; it does not open the HDF5 file (see `super::hdf5` with feature `hdf5`), so the
//! caller states every dataset's shape and the test suite checks them against the file.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Errors of the XDMF writer.
#[derive(Debug, thiserror::Error)]
pub enum XdmfError {
    /// A frame, part or field does not describe a valid dataset.
    #[error("xdmf {what}: {message}")]
    Invalid {
        /// Which frame, part or field (for example `frame 3, part "rbc_a"`).
        what: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// The file could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, XdmfError>;

/// A node-centred field of one part: one scalar or one 3-vector per vertex, stored as an `f64` dataset of shape
/// `(n_vertices,)` or `(n_vertices, 3)`.
#[derive(Clone, Debug, PartialEq)]
pub struct XdmfAttribute {
    /// The field's name as ParaView shows it (say the unit in it, e.g. `velocity_m_per_s`).
    pub name: String,
    /// Components per vertex: 1 (`Scalar`) or 3 (`Vector`).
    pub components: usize,
    /// The dataset's path inside the HDF5 file, starting with `/`.
    pub dataset: String,
}

/// One part (object) at one time: a triangle mesh whose vertices are an `f64` dataset of shape
/// `(n_vertices, 3)` and whose connectivity is an integer dataset of shape `(n_triangles, 3)` holding 0-based
/// vertex indices.
#[derive(Clone, Debug, PartialEq)]
pub struct XdmfPart {
    /// The part's name (the block name in ParaView).
    pub name: String,
    /// Number of vertices.
    pub vertices: usize,
    /// Number of triangles.
    pub triangles: usize,
    /// Dataset path of the vertex positions.
    pub geometry: String,
    /// Dataset path of the connectivity.
    pub topology: String,
    /// Bytes per connectivity integer in the file (4 or 8).
    pub topology_precision: usize,
    /// Point fields.
    pub attributes: Vec<XdmfAttribute>,
}

/// One time of the series.
#[derive(Clone, Debug, PartialEq)]
pub struct XdmfFrame {
    /// The time (the caller states its unit in the docs; hemobim writes seconds).
    pub time: f64,
    /// The parts present at this time.
    pub parts: Vec<XdmfPart>,
}

/// `s` with the five XML special characters replaced by entities, for attribute values and text.
fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

fn invalid(what: String, message: impl Into<String>) -> XdmfError {
    XdmfError::Invalid {
        what,
        message: message.into(),
    }
}

/// Checks an HDF5 dataset path: absolute, non-empty components, no control characters.
fn check_dataset(what: &str, path: &str) -> Result<()> {
    let ok = path.starts_with('/')
        && path.len() > 1
        && path[1..].split('/').all(|c| !c.is_empty())
        && !path.chars().any(char::is_control);
    if ok {
        Ok(())
    } else {
        Err(invalid(
            what.to_string(),
            format!(
                "dataset path {path:?} must be absolute (\"/group/name\") with non-empty components and \
                 no control characters"
            ),
        ))
    }
}

/// One `DataItem` of `Format="HDF"`.
fn data_item(s: &mut String, indent: &str, kind: &str, precision: usize, dims: &str, href: &str) {
    // Writing to a String cannot fail.
    let _ = writeln!(
        s,
        "{indent}<DataItem DataType=\"{kind}\" Precision=\"{precision}\" Dimensions=\"{dims}\" \
         Format=\"HDF\">{}</DataItem>",
        escape(href)
    );
}

/// The XDMF 3 text of the time series `frames`, whose datasets live in the HDF5 file `h5_file` (written as
/// given: make it relative to the sidecar's folder, normally the bare file name, so the folder can move).
/// Times must be finite and strictly increasing; every part needs at least one vertex and one triangle, a
/// name without control characters, `topology_precision` 4 or 8, and absolute dataset paths; attributes have
/// 1 or 3 components. Errors are [`XdmfError::Invalid`] naming the frame, part or field.
pub fn xdmf_string(h5_file: &str, frames: &[XdmfFrame]) -> Result<String> {
    if h5_file.is_empty() || h5_file.contains(':') || h5_file.chars().any(char::is_control) {
        return Err(invalid(
            "HDF5 file name".into(),
            format!(
                "{h5_file:?} must be non-empty without ':' (the separator of file and dataset in XDMF) \
                 or control characters"
            ),
        ));
    }
    let mut s = String::with_capacity(1024 + 512 * frames.len());
    let _ = writeln!(s, "<?xml version=\"1.0\" encoding=\"utf-8\"?>");
    let _ = writeln!(s, "<Xdmf Version=\"3.0\">");
    let _ = writeln!(s, "  <Domain>");
    let _ = writeln!(
        s,
        "    <Grid Name=\"time_series\" GridType=\"Collection\" CollectionType=\"Temporal\">"
    );
    let mut last: Option<f64> = None;
    for (k, frame) in frames.iter().enumerate() {
        if !frame.time.is_finite() {
            return Err(invalid(
                format!("frame {k}"),
                format!("time {} must be finite", frame.time),
            ));
        }
        if let Some(t0) = last
            && frame.time <= t0
        {
            return Err(invalid(
                format!("frame {k}"),
                format!(
                    "time {:?} must be after the previous frame's {t0:?} (strictly increasing)",
                    frame.time
                ),
            ));
        }
        last = Some(frame.time);
        let _ = writeln!(
            s,
            "      <Grid Name=\"frame_{k:06}\" GridType=\"Collection\" CollectionType=\"Spatial\">"
        );
        let _ = writeln!(s, "        <Time Value=\"{:?}\"/>", frame.time);
        for part in &frame.parts {
            write_part(&mut s, h5_file, k, part)?;
        }
        let _ = writeln!(s, "      </Grid>");
    }
    let _ = writeln!(s, "    </Grid>");
    let _ = writeln!(s, "  </Domain>");
    let _ = writeln!(s, "</Xdmf>");
    Ok(s)
}

fn write_part(s: &mut String, h5_file: &str, k: usize, part: &XdmfPart) -> Result<()> {
    let what = format!("frame {k}, part {:?}", part.name);
    if part.name.is_empty() || part.name.chars().any(char::is_control) {
        return Err(invalid(
            what,
            "the part name must be non-empty without control characters",
        ));
    }
    if part.vertices == 0 || part.triangles == 0 {
        return Err(invalid(
            what,
            format!(
                "{} vertices and {} triangles: a part needs at least one of each",
                part.vertices, part.triangles
            ),
        ));
    }
    if !matches!(part.topology_precision, 4 | 8) {
        return Err(invalid(
            what,
            format!(
                "topology_precision = {}: the connectivity integers have 4 or 8 bytes",
                part.topology_precision
            ),
        ));
    }
    check_dataset(&what, &part.geometry)?;
    check_dataset(&what, &part.topology)?;
    let (nv, nf) = (part.vertices, part.triangles);
    let _ = writeln!(
        s,
        "        <Grid Name=\"{}\" GridType=\"Uniform\">",
        escape(&part.name)
    );
    let _ = writeln!(
        s,
        "          <Topology TopologyType=\"Triangle\" NumberOfElements=\"{nf}\">"
    );
    data_item(
        s,
        "            ",
        "Int",
        part.topology_precision,
        &format!("{nf} 3"),
        &format!("{h5_file}:{}", part.topology),
    );
    let _ = writeln!(s, "          </Topology>");
    let _ = writeln!(s, "          <Geometry GeometryType=\"XYZ\">");
    data_item(
        s,
        "            ",
        "Float",
        8,
        &format!("{nv} 3"),
        &format!("{h5_file}:{}", part.geometry),
    );
    let _ = writeln!(s, "          </Geometry>");
    for a in &part.attributes {
        let what = format!("{what}, field {:?}", a.name);
        if a.name.is_empty() || a.name.chars().any(char::is_control) {
            return Err(invalid(
                what,
                "the field name must be non-empty without control characters",
            ));
        }
        check_dataset(&what, &a.dataset)?;
        let (kind, dims) = match a.components {
            1 => ("Scalar", format!("{nv}")),
            3 => ("Vector", format!("{nv} 3")),
            c => {
                return Err(invalid(
                    what,
                    format!("{c} components: allowed are 1 (scalar) and 3 (vector)"),
                ));
            }
        };
        let _ = writeln!(
            s,
            "          <Attribute Name=\"{}\" AttributeType=\"{kind}\" Center=\"Node\">",
            escape(&a.name)
        );
        data_item(
            s,
            "            ",
            "Float",
            8,
            &dims,
            &format!("{h5_file}:{}", a.dataset),
        );
        let _ = writeln!(s, "          </Attribute>");
    }
    let _ = writeln!(s, "        </Grid>");
    Ok(())
}

/// Writes [`xdmf_string`] to `path` through a temporary sibling file and a rename, so that a reader never sees
/// a half-written sidecar.
pub fn write_xdmf(path: impl AsRef<Path>, h5_file: &str, frames: &[XdmfFrame]) -> Result<()> {
    let path = path.as_ref();
    let text = xdmf_string(h5_file, frames)?;
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let io = |source| XdmfError::Io {
        path: path.to_path_buf(),
        source,
    };
    std::fs::write(&tmp, text.as_bytes()).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

#[cfg(test)]
mod tests {
    use super::{XdmfAttribute, XdmfFrame, XdmfPart, xdmf_string};

    fn part(name: &str) -> XdmfPart {
        XdmfPart {
            name: name.into(),
            vertices: 4,
            triangles: 4,
            geometry: "/objects/a/frames/000000/positions".into(),
            topology: "/objects/a/connectivity".into(),
            topology_precision: 8,
            attributes: vec![XdmfAttribute {
                name: "h".into(),
                components: 1,
                dataset: "/objects/a/frames/000000/h".into(),
            }],
        }
    }

    #[test]
    fn names_are_escaped_and_bad_input_refused() {
        let f = |t: f64, p: XdmfPart| XdmfFrame {
            time: t,
            parts: vec![p],
        };
        let s = xdmf_string("run.h5", &[f(0.0, part("a<&\"b"))]).unwrap();
        assert!(s.contains("Name=\"a&lt;&amp;&quot;b\""));
        assert!(s.contains(">run.h5:/objects/a/connectivity</DataItem>"));
        assert!(s.contains("Dimensions=\"4\" Format=\"HDF\">run.h5:/objects/a/frames/000000/h<"));
        // Times must increase.
        let e = xdmf_string("run.h5", &[f(1.0, part("a")), f(1.0, part("a"))]).unwrap_err();
        assert!(e.to_string().contains("frame 1"), "{e}");
        // Two components, a relative dataset path, a colon in the file name.
        let mut p = part("a");
        p.attributes[0].components = 2;
        assert!(xdmf_string("run.h5", &[f(0.0, p)]).is_err());
        let mut p = part("a");
        p.geometry = "positions".into();
        assert!(xdmf_string("run.h5", &[f(0.0, p)]).is_err());
        assert!(xdmf_string("c:run.h5", &[f(0.0, part("a"))]).is_err());
        assert!(xdmf_string("run.h5", &[f(f64::NAN, part("a"))]).is_err());
    }
}
