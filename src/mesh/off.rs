//! Reading and writing triangle meshes in the OFF format (Geomview Object File Format):
//!
//! ```text
//! OFF
//! # comments start with '#'
//! n_vertices n_faces n_edges
//! x y z              (n_vertices lines)
//! 3 i j k            (n_faces lines; 0-based indices, counter-clockwise seen from outside)
//! ```
//!
//! Only triangles are accepted; a polygon with another vertex count is refused with its line number. Extra
//! numbers after a face's three indices (colours, allowed by the format) are ignored. Coordinates are written
//! in Rust's shortest round-trip form, so a write-read round trip is exact.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::TriMesh;
use super::error::{MeshError, Result};

/// Reads a triangle mesh from an OFF file; errors name the file, the line and what was expected. The mesh is
/// checked for finite coordinates and face indices in range.
pub fn read_off(path: impl AsRef<Path>) -> Result<TriMesh> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| MeshError::Io {
        action: "read",
        path: path.to_path_buf(),
        source,
    })?;
    parse_off(&text, path)
}

/// Writes `mesh` as an OFF file (created or truncated).
pub fn write_off(mesh: &TriMesh, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    std::fs::write(path, to_off_string(mesh)).map_err(|source| MeshError::Io {
        action: "write",
        path: path.to_path_buf(),
        source,
    })
}

/// The OFF text of `mesh`.
pub fn to_off_string(mesh: &TriMesh) -> String {
    let mut s = String::with_capacity(40 * (mesh.vertices.len() + mesh.faces.len()) + 64);
    let n_edges = super::adjacency::unique_edges(&mesh.faces).len();
    // Writing to a String cannot fail.
    let _ = writeln!(
        s,
        "OFF\n{} {} {}",
        mesh.vertices.len(),
        mesh.faces.len(),
        n_edges
    );
    for v in &mesh.vertices {
        let _ = writeln!(s, "{:?} {:?} {:?}", v[0], v[1], v[2]);
    }
    for f in &mesh.faces {
        let _ = writeln!(s, "3 {} {} {}", f[0], f[1], f[2]);
    }
    s
}

/// Parses OFF text; `path` is used in error messages only.
pub fn parse_off(text: &str, path: &Path) -> Result<TriMesh> {
    let err = |line: usize, message: String| MeshError::Parse {
        path: PathBuf::from(path),
        line,
        message,
    };
    // Non-empty, comment-stripped lines with their 1-based numbers.
    let mut lines = text.lines().enumerate().filter_map(|(i, l)| {
        let l = l.split('#').next().unwrap_or("").trim();
        (!l.is_empty()).then_some((i + 1, l))
    });
    let (hline, header) = lines
        .next()
        .ok_or_else(|| err(0, "empty file; expected the header `OFF`".into()))?;
    let rest = header
        .strip_prefix("OFF")
        .ok_or_else(|| {
            err(
                hline,
                format!("expected the header `OFF`, found `{header}`"),
            )
        })?
        .trim();
    let (cline, counts) = if rest.is_empty() {
        lines.next().ok_or_else(|| {
            err(
                0,
                "file ends before the counts line `n_vertices n_faces n_edges`".into(),
            )
        })?
    } else {
        (hline, rest)
    };
    let nums: Vec<&str> = counts.split_whitespace().collect();
    if nums.len() < 2 {
        return Err(err(
            cline,
            format!("expected `n_vertices n_faces n_edges`, found `{counts}`"),
        ));
    }
    let parse_count = |s: &str, what: &str| {
        s.parse::<usize>().map_err(|_| {
            err(
                cline,
                format!("{what} must be a non-negative integer, found `{s}`"),
            )
        })
    };
    let nv = parse_count(nums[0], "n_vertices")?;
    let nf = parse_count(nums[1], "n_faces")?;
    let mut vertices = Vec::with_capacity(nv.min(1 << 24));
    for k in 0..nv {
        let (ln, l) = lines
            .next()
            .ok_or_else(|| err(0, format!("file ends after {k} of {nv} vertices")))?;
        let t: Vec<&str> = l.split_whitespace().collect();
        if t.len() < 3 {
            return Err(err(
                ln,
                format!("vertex {k}: expected 3 coordinates, found `{l}`"),
            ));
        }
        let mut p = [0.0; 3];
        for c in 0..3 {
            p[c] = t[c]
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    err(
                        ln,
                        format!("vertex {k}: coordinate `{}` is not a finite number", t[c]),
                    )
                })?;
        }
        vertices.push(p);
    }
    let mut faces = Vec::with_capacity(nf.min(1 << 24));
    for k in 0..nf {
        let (ln, l) = lines
            .next()
            .ok_or_else(|| err(0, format!("file ends after {k} of {nf} faces")))?;
        let t: Vec<&str> = l.split_whitespace().collect();
        let n: usize = t.first().and_then(|s| s.parse().ok()).ok_or_else(|| {
            err(
                ln,
                format!("face {k}: expected a vertex count, found `{l}`"),
            )
        })?;
        if n != 3 {
            return Err(err(
                ln,
                format!("face {k} has {n} vertices; only triangles (3) are supported"),
            ));
        }
        if t.len() < 4 {
            return Err(err(
                ln,
                format!("face {k}: expected 3 vertex indices, found `{l}`"),
            ));
        }
        let mut f = [0usize; 3];
        for c in 0..3 {
            f[c] = t[c + 1]
                .parse::<usize>()
                .ok()
                .filter(|&i| i < nv)
                .ok_or_else(|| {
                    err(
                        ln,
                        format!("face {k}: vertex index `{}` is not in 0..{nv}", t[c + 1]),
                    )
                })?;
        }
        faces.push(f);
    }
    if let Some((ln, l)) = lines.next() {
        return Err(err(
            ln,
            format!("unexpected content after {nv} vertices and {nf} faces: `{l}`"),
        ));
    }
    Ok(TriMesh::new(vertices, faces))
}
