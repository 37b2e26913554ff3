//! A uniform spatial hash of triangles by their bounding boxes, free-space or triply periodic, shared by the
//! contact force and the intersection check.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use crate::mechanics::{MechanicsError, Result};
use crate::mesh::TriMesh;
use crate::mesh::vec3::{add_scaled, dot, sub};

/// A rectangular periodic box `[0, L_x) x [0, L_y) x [0, L_z)` for minimum-image distances.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeriodicBox {
    lengths: [f64; 3],
}

impl PeriodicBox {
    /// A periodic box with side lengths `lengths` (each finite and > 0).
    pub fn new(lengths: [f64; 3]) -> Result<Self> {
        for &l in &lengths {
            if !(l.is_finite() && l > 0.0) {
                return Err(MechanicsError::InvalidParameter {
                    name: "periodic box length",
                    value: l,
                    allowed: "must be finite and > 0",
                });
            }
        }
        Ok(Self { lengths })
    }

    /// The side lengths.
    pub fn lengths(&self) -> [f64; 3] {
        self.lengths
    }

    /// The minimum image of a separation vector `d`: `d - L round(d / L)` per axis.
    pub fn minimum_image(&self, d: [f64; 3]) -> [f64; 3] {
        let mut out = d;
        for k in 0..3 {
            out[k] -= self.lengths[k] * (d[k] / self.lengths[k]).round();
        }
        out
    }
}

/// Which surface of a scene: an object (cell, capsule, bubble, ...) or a wall, by its index in its list.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum SurfaceId {
    /// Object number `i`.
    Object(usize),
    /// Wall number `i`.
    Wall(usize),
}

impl std::fmt::Display for SurfaceId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SurfaceId::Object(i) => write!(f, "object {i}"),
            SurfaceId::Wall(i) => write!(f, "wall {i}"),
        }
    }
}

/// Largest number of hash cells one triangle's bounding box may cover (a wall triangle much larger than the
/// contact range would otherwise fill memory).
pub const MAX_CELLS_PER_BOX: f64 = 1e6;

/// Largest |coordinate / cell size| accepted, so that cell indices stay far from `i64` overflow.
const MAX_CELL_INDEX: f64 = 1e15;

/// Key of a hash cell.
pub(crate) type Cell = [i64; 3];

/// A cheap multiplicative hasher for integer cell keys, in the manner of rustc's FxHash (rotate, xor,
/// multiply); the default SipHash took a fifth of the contact cost.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct CellHasher(u64);

impl Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        // Integer slices (the `[i64; 3]` key) arrive here as one byte string: mix it 8 bytes at a time.
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            let mut word = [0u8; 8];
            word.copy_from_slice(c);
            self.write_u64(u64::from_le_bytes(word));
        }
        for &b in chunks.remainder() {
            self.write_u64(u64::from(b));
        }
    }

    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }

    fn write_i64(&mut self, v: i64) {
        self.write_u64(v as u64);
    }

    fn write_usize(&mut self, v: usize) {
        self.write_u64(v as u64);
    }
}

type CellMap<V> = HashMap<Cell, V, BuildHasherDefault<CellHasher>>;

/// A uniform grid of cubic (free space) or box-fitted (periodic) cells.
#[derive(Clone, Debug)]
pub(crate) struct CellGrid {
    size: [f64; 3],
    counts: Option<[i64; 3]>,
}

impl CellGrid {
    /// Cells of side at least `cell_size` (> 0); in a periodic box each side holds a whole number of cells.
    pub fn new(cell_size: f64, periodic: Option<&PeriodicBox>) -> Self {
        match periodic {
            None => Self {
                size: [cell_size; 3],
                counts: None,
            },
            Some(b) => {
                let mut size = [0.0; 3];
                let mut counts = [0; 3];
                for k in 0..3 {
                    let n = ((b.lengths[k] / cell_size).floor() as i64).max(1);
                    counts[k] = n;
                    size[k] = b.lengths[k] / n as f64;
                }
                Self {
                    size,
                    counts: Some(counts),
                }
            }
        }
    }

    fn raw(&self, x: [f64; 3]) -> Cell {
        [
            (x[0] / self.size[0]).floor() as i64,
            (x[1] / self.size[1]).floor() as i64,
            (x[2] / self.size[2]).floor() as i64,
        ]
    }

    /// Errors if the box `[lo, hi]` (grown by `pad` cells) would cover more than [`MAX_CELLS_PER_BOX`] cells or
    /// lies so far out that its cell indices would overflow.
    pub fn check_box(
        &self,
        lo: [f64; 3],
        hi: [f64; 3],
        pad: i64,
        what: impl Fn() -> String,
    ) -> Result<()> {
        let mut cells = 1.0;
        for k in 0..3 {
            let (a, b) = (lo[k] / self.size[k], hi[k] / self.size[k]);
            if !(a.abs() < MAX_CELL_INDEX && b.abs() < MAX_CELL_INDEX) {
                return Err(MechanicsError::Mesh(format!(
                    "{} lies at {lo:?}..{hi:?}, too far out for a hash of cell size {:e}",
                    what(),
                    self.size[k]
                )));
            }
            let n = (b.floor() - a.floor() + 1.0 + 2.0 * pad as f64).max(1.0);
            cells *= match self.counts {
                Some(c) => n.min(c[k] as f64),
                None => n,
            };
        }
        if cells > MAX_CELLS_PER_BOX {
            return Err(MechanicsError::Mesh(format!(
                "{} spans {cells:e} cells of size {:?} (at most {MAX_CELLS_PER_BOX:e} allowed); \
                 refine that mesh or enlarge the contact range",
                what(),
                self.size
            )));
        }
        Ok(())
    }

    /// All cell keys covering the axis-aligned box `[lo, hi]`, optionally grown by `pad` cells per side.
    pub fn cells_of_box(&self, lo: [f64; 3], hi: [f64; 3], pad: i64) -> Vec<Cell> {
        let a = self.raw(lo);
        let b = self.raw(hi);
        let mut ranges: [Vec<i64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        for k in 0..3 {
            let (l, h) = (a[k] - pad, b[k] + pad);
            ranges[k] = match self.counts {
                Some(n) if h - l + 1 >= n[k] => (0..n[k]).collect(),
                Some(n) => (l..=h).map(|i| i.rem_euclid(n[k])).collect(),
                None => (l..=h).collect(),
            };
        }
        let mut out = Vec::with_capacity(ranges[0].len() * ranges[1].len() * ranges[2].len());
        for &i in &ranges[0] {
            for &j in &ranges[1] {
                for &k in &ranges[2] {
                    out.push([i, j, k]);
                }
            }
        }
        out
    }
}

/// Triangles of several bodies hashed by bounding box, addressed by a global face id
/// (`offset[body] + face`).
#[derive(Clone, Debug)]
pub(crate) struct TriangleHash {
    grid: CellGrid,
    cells: CellMap<Vec<(u32, u32)>>,
    offsets: Vec<usize>,
}

/// Per-thread scratch of [`TriangleHash::candidates_into`]: the last query tag that saw each global face
/// (de-duplication without sorting).
#[derive(Clone, Debug)]
pub(crate) struct QueryScratch {
    seen: Vec<usize>,
    tag: usize,
}

impl TriangleHash {
    /// Hashes every face of the given bodies by its bounding box (in a periodic box, of its contiguous
    /// image about its first corner). Errors if a triangle's box is too large for the grid
    /// ([`CellGrid::check_box`]).
    pub fn new(
        bodies: &[&TriMesh],
        grid: CellGrid,
        periodic: Option<&PeriodicBox>,
    ) -> Result<Self> {
        let mut cells: CellMap<Vec<(u32, u32)>> = CellMap::default();
        let mut offsets = Vec::with_capacity(bodies.len() + 1);
        let mut id = 0;
        for (body, mesh) in bodies.iter().enumerate() {
            offsets.push(id);
            for f in 0..mesh.faces.len() {
                let p = face_corners(mesh, f, periodic);
                let (lo, hi) = bounding_box(&p);
                grid.check_box(lo, hi, 1, || format!("triangle {f} of surface {body}"))?;
                for c in grid.cells_of_box(lo, hi, 0) {
                    // Meshes hold far fewer than 2^32 faces (the mesh generators stop at 4e6 vertices).
                    cells.entry(c).or_default().push((body as u32, f as u32));
                }
                id += 1;
            }
        }
        offsets.push(id);
        Ok(Self {
            grid,
            cells,
            offsets,
        })
    }

    /// The cell grid.
    pub fn grid(&self) -> &CellGrid {
        &self.grid
    }

    /// A fresh query scratch for this hash.
    pub fn scratch(&self) -> QueryScratch {
        QueryScratch {
            seen: vec![usize::MAX; *self.offsets.last().unwrap_or(&0)],
            tag: 0,
        }
    }

    /// Appends to `out` (after clearing it) each `(body, face)` hashed in the cells covering `[lo, hi]` grown
    /// by `pad` cells, once, for which `keep(body)` holds; `out` is sorted.
    pub fn candidates_into(
        &self,
        lo: [f64; 3],
        hi: [f64; 3],
        pad: i64,
        keep: impl Fn(usize) -> bool,
        scratch: &mut QueryScratch,
        out: &mut Vec<(usize, usize)>,
    ) {
        out.clear();
        scratch.tag = scratch.tag.wrapping_add(1);
        for c in self.grid.cells_of_box(lo, hi, pad) {
            if let Some(entries) = self.cells.get(&c) {
                for &(body, face) in entries {
                    let (body, face) = (body as usize, face as usize);
                    if !keep(body) {
                        continue;
                    }
                    let id = self.offsets[body] + face;
                    if scratch.seen[id] != scratch.tag {
                        scratch.seen[id] = scratch.tag;
                        out.push((body, face));
                    }
                }
            }
        }
        out.sort_unstable();
    }
}

/// The corners of face `f`; in a periodic box the second and third corner are the minimum images relative
/// to the first, so that the triangle is contiguous.
pub(crate) fn face_corners(
    mesh: &TriMesh,
    f: usize,
    periodic: Option<&PeriodicBox>,
) -> [[f64; 3]; 3] {
    let [a, b, c] = mesh.faces[f];
    let x0 = mesh.vertices[a];
    let mut p = [x0, mesh.vertices[b], mesh.vertices[c]];
    if let Some(pb) = periodic {
        for q in p.iter_mut().skip(1) {
            let d = pb.minimum_image([q[0] - x0[0], q[1] - x0[1], q[2] - x0[2]]);
            *q = [x0[0] + d[0], x0[1] + d[1], x0[2] + d[2]];
        }
    }
    p
}

/// Axis-aligned bounding box of points.
pub(crate) fn bounding_box(p: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for x in p {
        for k in 0..3 {
            lo[k] = lo[k].min(x[k]);
            hi[k] = hi[k].max(x[k]);
        }
    }
    (lo, hi)
}

/// Mean length of the unique edges of all bodies (0 if there are none); in a periodic box each edge is
/// measured by its minimum image.
pub fn mean_edge_length(bodies: &[&TriMesh], periodic: Option<&PeriodicBox>) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for m in bodies {
        let mut edges: Vec<(usize, usize)> = m
            .faces
            .iter()
            .flat_map(|f| (0..3).map(move |k| (f[k].min(f[(k + 1) % 3]), f[k].max(f[(k + 1) % 3]))))
            .collect();
        edges.sort_unstable();
        edges.dedup();
        for (a, b) in edges {
            let mut d = sub(m.vertices[b], m.vertices[a]);
            if let Some(pb) = periodic {
                d = pb.minimum_image(d);
            }
            sum += (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            n += 1;
        }
    }
    if n == 0 { 0.0 } else { sum / n as f64 }
}

/// Mean over all faces of the largest side of the face's bounding box (0 if there are no faces); in a
/// periodic box each face is taken contiguous about its first corner.
pub fn mean_face_extent(bodies: &[&TriMesh], periodic: Option<&PeriodicBox>) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for m in bodies {
        for f in 0..m.faces.len() {
            let (lo, hi) = bounding_box(&face_corners(m, f, periodic));
            sum += (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
            n += 1;
        }
    }
    if n == 0 { 0.0 } else { sum / n as f64 }
}

/// The point of triangle `(a, b, c)` closest to `p`, and its barycentric coordinates `[w_a, w_b, w_c]`
/// (Ericson 2005, Real-Time Collision Detection, section 5.1.5: Voronoi regions of vertices, edges, face).
pub fn closest_point_on_triangle(
    p: [f64; 3],
    a: [f64; 3],
    b: [f64; 3],
    c: [f64; 3],
) -> ([f64; 3], [f64; 3]) {
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, [1.0, 0.0, 0.0]);
    }
    let bp = sub(p, b);
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, [0.0, 1.0, 0.0]);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (add_scaled(a, v, ab), [1.0 - v, v, 0.0]);
    }
    let cp = sub(p, c);
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, [0.0, 0.0, 1.0]);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (add_scaled(a, w, ac), [1.0 - w, 0.0, w]);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (add_scaled(b, w, sub(c, b)), [0.0, 1.0 - w, w]);
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    (add_scaled(add_scaled(a, v, ab), w, ac), [1.0 - v - w, v, w])
}
