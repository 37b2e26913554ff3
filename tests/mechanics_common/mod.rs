//! Helpers shared by the mechanics integration tests: random deformations with fixed seeds, a central
//! finite-difference gradient check, translation/rotation invariance checks and a flat patch generator.
#![allow(dead_code)]

use hemobim::mesh::TriMesh;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A fixed-seed generator.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A uniformly random rotation matrix (from a random unit quaternion).
pub fn random_rotation(rng: &mut ChaCha8Rng) -> [[f64; 3]; 3] {
    let mut q = [0.0f64; 4];
    loop {
        for c in &mut q {
            *c = rng.gen_range(-1.0..1.0);
        }
        let n2: f64 = q.iter().map(|c| c * c).sum();
        if n2 > 1e-3 && n2 <= 1.0 {
            let n = n2.sqrt();
            for c in &mut q {
                *c /= n;
            }
            break;
        }
    }
    let [w, x, y, z] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// `m x`.
pub fn apply(m: [[f64; 3]; 3], x: [f64; 3]) -> [f64; 3] {
    [
        m[0][0] * x[0] + m[0][1] * x[1] + m[0][2] * x[2],
        m[1][0] * x[0] + m[1][1] * x[1] + m[1][2] * x[2],
        m[2][0] * x[0] + m[2][1] * x[1] + m[2][2] * x[2],
    ]
}

/// A random large deformation of `mesh`: a random affine map `x -> R (I + S) x + t` with stretches of up to
/// `strain`, plus independent vertex jitter of up to `jitter` (absolute length) per coordinate.
pub fn random_deformation(
    mesh: &TriMesh,
    rng: &mut ChaCha8Rng,
    strain: f64,
    jitter: f64,
) -> TriMesh {
    let r = random_rotation(rng);
    let mut s = [[0.0; 3]; 3];
    for (i, row) in s.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = if i == j { 1.0 } else { 0.0 } + rng.gen_range(-strain..strain);
        }
    }
    let t = [
        rng.gen_range(-1.0..1.0),
        rng.gen_range(-1.0..1.0),
        rng.gen_range(-1.0..1.0),
    ];
    let vertices = mesh
        .vertices
        .iter()
        .map(|&x| {
            let y = apply(r, apply(s, x));
            [
                y[0] + t[0] + rng.gen_range(-jitter..jitter),
                y[1] + t[1] + rng.gen_range(-jitter..jitter),
                y[2] + t[2] + rng.gen_range(-jitter..jitter),
            ]
        })
        .collect();
    TriMesh::new(vertices, mesh.faces.clone())
}

/// `mesh` with independent uniform vertex jitter of up to `amplitude` per coordinate (no rigid motion).
pub fn jittered(mesh: &TriMesh, rng: &mut ChaCha8Rng, amplitude: f64) -> TriMesh {
    let vertices = mesh
        .vertices
        .iter()
        .map(|x| {
            [
                x[0] + rng.gen_range(-amplitude..amplitude),
                x[1] + rng.gen_range(-amplitude..amplitude),
                x[2] + rng.gen_range(-amplitude..amplitude),
            ]
        })
        .collect();
    TriMesh::new(vertices, mesh.faces.clone())
}

/// Checks `force = -dE/dx` by central differences with step `step` on every vertex coordinate.
///
/// Returns the largest component error divided by the largest force component (a norm-wise relative error;
/// single components can be arbitrarily small, so a per-component relative error would be meaningless).
pub fn fd_relative_error<E>(mesh: &TriMesh, force: &[[f64; 3]], step: f64, energy: E) -> f64
where
    E: Fn(&TriMesh) -> f64,
{
    let mut m = mesh.clone();
    let scale = force.iter().flatten().fold(0.0f64, |a, f| a.max(f.abs()));
    assert!(scale > 0.0, "test needs a non-zero force");
    let mut worst = 0.0f64;
    assert_eq!(force.len(), mesh.vertices.len());
    for (i, fi) in force.iter().enumerate() {
        for (c, &fc) in fi.iter().enumerate() {
            let x = mesh.vertices[i][c];
            m.vertices[i][c] = x + step;
            let ep = energy(&m);
            m.vertices[i][c] = x - step;
            let em = energy(&m);
            m.vertices[i][c] = x;
            let fd = -(ep - em) / (2.0 * step);
            worst = worst.max((fd - fc).abs());
        }
    }
    worst / scale
}

/// The net force `sum F_i` and net torque `sum x_i x F_i`, each divided by its natural scale
/// (`sum |F_i|` and `sum |x_i| |F_i|`).
pub fn net_force_and_torque(mesh: &TriMesh, force: &[[f64; 3]]) -> (f64, f64) {
    let mut f = [0.0; 3];
    let mut t = [0.0; 3];
    let mut fs = 0.0;
    let mut ts = 0.0;
    for (x, g) in mesh.vertices.iter().zip(force) {
        for c in 0..3 {
            f[c] += g[c];
        }
        let tx = [
            x[1] * g[2] - x[2] * g[1],
            x[2] * g[0] - x[0] * g[2],
            x[0] * g[1] - x[1] * g[0],
        ];
        for c in 0..3 {
            t[c] += tx[c];
        }
        let gn = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
        fs += gn;
        ts += gn * (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
    }
    let n = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    (n(f) / fs, n(t) / ts)
}

/// A flat rectangular patch `[0, lx] x [0, ly]` in the plane z = 0 with `nx x ny` cells, each cut into two
/// triangles along alternating diagonals, counter-clockwise seen from +z.
pub fn flat_patch(nx: usize, ny: usize, lx: f64, ly: f64) -> TriMesh {
    let mut vertices = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            vertices.push([lx * i as f64 / nx as f64, ly * j as f64 / ny as f64, 0.0]);
        }
    }
    let id = |i: usize, j: usize| j * (nx + 1) + i;
    let mut faces = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if (i + j) % 2 == 0 {
                faces.push([a, b, c]);
                faces.push([a, c, d]);
            } else {
                faces.push([a, b, d]);
                faces.push([b, c, d]);
            }
        }
    }
    TriMesh::new(vertices, faces)
}
