//! Translation and rotation invariance of every bending method, and vanishing net force and torque on
//! closed meshes (issue 4 acceptance).
//!
//! Methods A and B derive from an energy that is invariant under rigid motions, so their resultant and
//! moment vanish identically (to round-off). The strong-form methods C, D and E keep this only up to their
//! discretisation error; by default they remove the residual with `remove_net_force_and_torque`, and the raw
//! residual of C is shown to shrink under refinement.

use hemobim::mechanics::bending::{
    BendingLaw, BendingMethod, CotangentStrongBending, HelfrichParams,
};
use hemobim::mesh::vec3::{cross, norm};
use hemobim::mesh::{TriMesh, icosphere};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A level-`level` icosphere stretched into an irregular ellipsoid-like closed surface, with random
/// vertex displacements of at most `jitter` times the edge length (fixed seed).
fn random_mesh(level: u32, jitter: f64, seed: u64) -> TriMesh {
    let u = icosphere(level, 1.0).unwrap();
    let h = 1.1 / 2f64.powi(level as i32);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let vertices = u
        .vertices
        .iter()
        .map(|x| {
            let d: [f64; 3] = [0, 1, 2].map(|_| rng.gen_range(-1.0..1.0) * jitter * h);
            [
                1.0 * x[0] + 0.2 * x[1] * x[1] + d[0],
                0.8 * x[1] + d[1],
                0.6 * x[2] + 0.1 * x[0] * x[0] + d[2],
            ]
        })
        .collect();
    TriMesh::new(vertices, u.faces.clone())
}

/// `(|sum F| / sum |F|, |sum x x F| / sum |x| |F|)`.
fn imbalance(mesh: &TriMesh, nodal: &[[f64; 3]]) -> (f64, f64) {
    let mut s = [0.0; 3];
    let mut t = [0.0; 3];
    let (mut fs, mut ts) = (0.0, 0.0);
    for (x, f) in mesh.vertices.iter().zip(nodal) {
        let tq = cross(*x, *f);
        for c in 0..3 {
            s[c] += f[c];
            t[c] += tq[c];
        }
        fs += norm(*f);
        ts += norm(*x) * norm(*f);
    }
    (norm(s) / fs, norm(t) / ts)
}

/// Every method, default settings: resultant and moment vanish to round-off (sums of ~10^3 terms of
/// mixed sign: 1e-11 relative is a few hundred ulps).
#[test]
fn net_force_and_torque_vanish_for_every_method() {
    let p = HelfrichParams::new(1.3, 0.7).unwrap();
    for seed in 0..3 {
        let mesh = random_mesh(2, 0.15, seed);
        for m in BendingMethod::ALL {
            let r = m.law(p).evaluate(&mesh).unwrap();
            let (f, t) = imbalance(&mesh, &r.force.nodal);
            assert!(
                f < 1e-11 && t < 1e-11,
                "method {}: net force {f:e}, torque {t:e}",
                m.letter()
            );
        }
    }
}

/// The raw (unbalanced) strong form C: its net force and torque are discretisation errors and shrink
/// under refinement. Two refinements halve h twice; even first-order convergence gives a factor 4, so
/// require the level-5 residual below 1/4 of the level-3 one.
#[test]
fn raw_strong_form_imbalance_shrinks_with_refinement() {
    let p = HelfrichParams::new(1.0, 0.3).unwrap();
    let law = CotangentStrongBending {
        params: p,
        balance_net_load: false,
    };
    let r3 = imbalance(
        &random_mesh(3, 0.0, 0),
        &law.evaluate(&random_mesh(3, 0.0, 0)).unwrap().force.nodal,
    );
    let r5 = imbalance(
        &random_mesh(5, 0.0, 0),
        &law.evaluate(&random_mesh(5, 0.0, 0)).unwrap().force.nodal,
    );
    assert!(r5.0 < 0.25 * r3.0, "net force {:e} -> {:e}", r3.0, r5.0);
    assert!(r5.1 < 0.25 * r3.1, "net torque {:e} -> {:e}", r3.1, r5.1);
}

/// Rotating and translating the mesh rotates the nodal forces and leaves the energy unchanged, for every
/// method. Tolerance 1e-9 of the largest force: the maps are exact in exact arithmetic, and round-off in
/// the local fits and sums stays far below it.
#[test]
fn forces_are_rigid_motion_equivariant() {
    let p = HelfrichParams::new(0.9, -0.4).unwrap();
    let mesh = random_mesh(2, 0.15, 7);
    let (ax, ang) = ([0.3, -0.5, 0.81], 1.1_f64);
    let n = norm(ax);
    let k = ax.map(|c| c / n);
    // Rodrigues rotation matrix.
    let (s, c) = ang.sin_cos();
    let rot = |v: [f64; 3]| -> [f64; 3] {
        let kxv = cross(k, v);
        let kv = k[0] * v[0] + k[1] * v[1] + k[2] * v[2];
        [0, 1, 2].map(|i| v[i] * c + kxv[i] * s + k[i] * kv * (1.0 - c))
    };
    let shift = [2.5, -1.0, 0.3];
    let moved = TriMesh::new(
        mesh.vertices
            .iter()
            .map(|&x| {
                let r = rot(x);
                [0, 1, 2].map(|i| r[i] + shift[i])
            })
            .collect(),
        mesh.faces.clone(),
    );
    for m in BendingMethod::ALL {
        let law = m.law(p);
        let a = law.evaluate(&mesh).unwrap();
        let b = law.evaluate(&moved).unwrap();
        let fmax = a.force.nodal.iter().map(|f| norm(*f)).fold(0.0, f64::max);
        for (fa, fb) in a.force.nodal.iter().zip(&b.force.nodal) {
            let ra = rot(*fa);
            let d = norm([ra[0] - fb[0], ra[1] - fb[1], ra[2] - fb[2]]);
            assert!(d < 1e-9 * fmax, "method {}: {d:e} of {fmax:e}", m.letter());
        }
        if let (Some(ea), Some(eb)) = (a.force.energy, b.force.energy) {
            assert!((ea - eb).abs() < 1e-12 * ea.abs());
        }
        for (ha, hb) in a.fields.mean_curvature.iter().zip(&b.fields.mean_curvature) {
            assert!((ha - hb).abs() < 1e-9 * ha.abs().max(1.0));
        }
    }
}
