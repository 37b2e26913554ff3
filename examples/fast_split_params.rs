//! The Ewald parameters of the Fast backend's plans on the `bench bim` scenes (642-vertex RBCs, hematocrit
//! 15 %), and the length of the correction rows they imply: per scene, hemobim-fmm's stand-alone choice
//! and the Fast backend's (`hemobim::bim::fast::split_parameters`) of `(xi, r_c, grid)` for both kernels,
//! the gaps of the lattice, and the source vertices per target of the rows (the vertices of the faces
//! whose centroid lies within the rows' reach, the largest `r_c` plus the largest face radius, nearest
//! image), averaged over the targets of cell 0, at the scene's reach and at a fixed reach.
//!
//! `cargo run --release --example fast_split_params -- 10,50,100,200 [tol]`; with `OLD_LATTICE=1` the cells
//! are placed on the lattice of `bench::rbc_lattice` before session 6 (densest in-plane packing).

use hemobim::bim::Geometry;
use hemobim::bim::bench::rbc_lattice;
use hemobim::bim::fast::split_parameters;
use hemobim::mesh::vec3::{dist, sub};
use hemobim_fmm::ewald::params::select;
use hemobim_fmm::{EwaldOptions, KernelKind};

/// Mean over the targets of cell 0 of the source vertices of faces with centroid within `reach`.
fn pairs_per_target(g: &Geometry, bx: &hemobim_fmm::PeriodicBox, reach: f64) -> f64 {
    let r0 = g.ranges[0].clone();
    let mut total = 0usize;
    let mut mark = vec![usize::MAX; g.n_vertices()];
    for t in r0.clone() {
        let x0 = g.positions[t];
        for f in g.faces.iter().flatten() {
            let d = bx.min_image(sub(f.centroid, x0));
            if (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() < reach {
                for &v in &f.vertices {
                    if mark[v] != t {
                        mark[v] = t;
                        total += 1;
                    }
                }
            }
        }
    }
    total as f64 / r0.len() as f64
}

/// The lattice `bench::rbc_lattice` used until session 6: the densest in-plane packing,
/// `m = floor(L/2.1)`, `mz = ceil(n/m^2)` (for comparison; the cells are those of `rbc_lattice`, moved).
fn old_lattice(meshes: &mut [hemobim::mesh::TriMesh], l: f64) {
    let n = meshes.len();
    let m = ((l / 2.1).floor() as usize).max(1);
    let mz = n.div_ceil(m * m);
    let (sx, sz) = (l / m as f64, l / mz as f64);
    for (c, mesh) in meshes.iter_mut().enumerate() {
        let k = mesh.vertices.len() as f64;
        let centre: [f64; 3] =
            std::array::from_fn(|d| mesh.vertices.iter().map(|v| v[d]).sum::<f64>() / k);
        let (i, j, kk) = (c % m, (c / m) % m, c / (m * m));
        let off = [
            (i as f64 + 0.5) * sx,
            (j as f64 + 0.5) * sx,
            (kk as f64 + 0.5) * sz,
        ];
        for v in &mut mesh.vertices {
            for d in 0..3 {
                v[d] += off[d] - centre[d];
            }
        }
    }
}

/// Mean over the targets of cell 0 of the faces of *other* cells whose centroid lies within `zone`.
fn near_faces_per_target(g: &Geometry, bx: &hemobim_fmm::PeriodicBox, zone: f64) -> f64 {
    let r0 = g.ranges[0].clone();
    let mut total = 0usize;
    for t in r0.clone() {
        let x0 = g.positions[t];
        for f in g.faces[1..].iter().flatten() {
            let d = bx.min_image(sub(f.centroid, x0));
            if (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() < zone {
                total += 1;
            }
        }
    }
    total as f64 / r0.len() as f64
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let cells: Vec<usize> = args
        .get(1)
        .map_or("10,50,100,200", |s| s.as_str())
        .split(',')
        .map(|s| {
            s.parse()
                .expect("cells: a comma-separated list of integers")
        })
        .collect();
    let tol: f64 = args
        .get(2)
        .map_or(1e-6, |s| s.parse().expect("tol: a number"));
    println!("cells box kernel | hemobim-fmm: xi r_c grid | Fast: xi r_c grid");
    for &n in &cells {
        let (mut meshes, bx) = rbc_lattice(n, 3, 0.15).expect("lattice");
        let old = std::env::var_os("OLD_LATTICE").is_some();
        if old {
            old_lattice(&mut meshes, bx.lengths[0]);
        }
        let refs: Vec<_> = meshes.iter().collect();
        let g = Geometry::new(&refs).expect("geometry");
        let nq = 7 * g.faces.iter().map(|f| f.len()).sum::<usize>();
        let mut opts = EwaldOptions::new(tol, nq);
        opts.n_targets_hint = Some(g.n_vertices());
        let fr = g
            .faces
            .iter()
            .flatten()
            .map(|f| {
                f.corners
                    .iter()
                    .map(|c| dist(*c, f.centroid))
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        let mut reach = 0.0f64;
        for kind in [KernelKind::Stokeslet, KernelKind::Stresslet] {
            let p = select(&bx, kind, &opts).expect("parameters");
            let q = split_parameters(&bx, kind, &opts).expect("split parameters");
            reach = reach.max(q.r_c + fr);
            println!(
                "{n} {:.3} {kind} | {:.3} {:.3} {:?} | {:.3} {:.3} {:?}",
                bx.lengths[0], p.xi, p.r_c, p.grid, q.xi, q.r_c, q.grid
            );
        }
        // Nearest-neighbour gap between cells (vertex to vertex).
        let gap = g.ranges[1..]
            .iter()
            .flat_map(|r| r.clone())
            .map(|s| {
                g.ranges[0]
                    .clone()
                    .map(|t| {
                        let d = bx.min_image(sub(g.positions[s], g.positions[t]));
                        (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
                    })
                    .fold(f64::MAX, f64::min)
            })
            .fold(f64::MAX, f64::min);
        let zone = hemobim::bim::fast::correction_radii(&g, tol)[0];
        println!(
            "{n}   {} lattice: gap {gap:.3}  reach {reach:.3}  pairs/target {:.1}  (at reach 0.82: {:.1}, \
             0.90: {:.1}, 0.93: {:.1})  other cells' faces in the near zone {zone:.3}: {:.2} per target",
            if old { "old" } else { "new" },
            pairs_per_target(&g, &bx, reach),
            pairs_per_target(&g, &bx, 0.82),
            pairs_per_target(&g, &bx, 0.90),
            pairs_per_target(&g, &bx, 0.93),
            near_faces_per_target(&g, &bx, zone)
        );
    }
}
