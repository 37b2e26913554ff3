//! Two-cell scenes in a periodic box: the `Fast` solve against the `Dense` reference solve.
//!
//! Both backends discretise eq. (3.5) identically (same collocation, same singular and near-singular rules,
//! the fast sums' sources are the regular rule's points), so their solutions differ only by
//! - the fast layer's truncation (RMS relative error `tol` by hemobim-fmm's parameter choice),
//! - Fast's 7-point rule on the triangles between its correction radius and the dense near-field zone (its
//!   far-field quadrature error, a quarter of `tol` by its choice of the radius, `src/bim/fast.rs`),
//! - the dense reference's tabulated periodic kernel (interpolation error `tol`; the Ewald reference's
//!   kernels are converged to ~1e-13),
//! - the GMRES residual of each solve (relative `tol`), amplified by the condition number of the
//!   (preconditioned) second-kind system, which is O(1) for capsules and bubbles and, for the first-kind wall
//!   block, kept O(1) by its block preconditioner.
//!
//! Each source is at most `tol`, so the acceptance bound of the issue, 10 `tol` in the RMS relative
//! difference, leaves a factor of a few for the sum and the amplification.
//!
//! The traction jumps are smooth analytic fields on the surface (a normal pressure with a gradient plus a
//! smooth vector field, not vertex noise), so the velocities have the smoothness of real cell loads, and the
//! near-field corrections are exercised where they matter: in the 0.1 gaps between the RBC and its neighbour.
//!
//! References: at 1e-4 the reference is `DenseSolver` (periodic kernel tabulated to 1e-4). At 1e-7 that table
//! would need ~1e7 lattice-sum nodes, far too slow here, so the reference is `EwaldReferenceSolver`: the same
//! dense discretisation (at the same tolerance) with the periodic kernels from the classical Ewald sum,
//! ~1e-13 (real space assembled with exact `erfc` terms, k space as direct mode sums at every product; its
//! unit test holds it to the dense matrices from pointwise lattice sums at 2e-15), solved by the same
//! `solve_with` to a residual of 1e-9, ten times below that of `DenseSolver` at 1e-7. The CI runs use level
//! 1 meshes (42 vertices per closed surface) and a coarser wall at 1e-7, level 2 (162) at 1e-4; the issue's
//! resolution (642 vertices) takes minutes at either tolerance and is ignored (figures at the end of the
//! file). The comparison is between two backends on the same discretisation, so the mesh size does not
//! enter the tolerance.

// Vector components are indexed as in the formulas.
#![allow(clippy::needless_range_loop)]

use hemobim::bim::{
    BackgroundFlow, DenseSolver, Domain, EwaldReferenceSolver, FastSolver, Object, ObjectKind,
    Scene, Solution, SolverOptions,
};
use hemobim::mesh::TriMesh;
use hemobim::mesh::{channel, discocyte, icosphere};
use hemobim_fmm::PeriodicBox;

/// RMS relative difference of `a` from the reference `b`.
fn rms_rel(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let mut num = 0.0;
    let mut den = 0.0;
    for (x, y) in a.iter().zip(b) {
        for d in 0..3 {
            num += (x[d] - y[d]).powi(2);
            den += y[d] * y[d];
        }
    }
    (num / den).sqrt()
}

/// A copy of `m` translated by `c`.
fn shifted(mut m: TriMesh, c: [f64; 3]) -> TriMesh {
    for v in &mut m.vertices {
        for d in 0..3 {
            v[d] += c[d];
        }
    }
    m
}

/// Outward unit normal at each vertex: the area-weighted mean of the adjacent face normals.
fn vertex_normals(m: &TriMesh) -> Vec<[f64; 3]> {
    let mut n = vec![[0.0; 3]; m.vertices.len()];
    for t in &m.faces {
        let [a, b, c] = [m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]]];
        let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let cr = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        for &i in t {
            for d in 0..3 {
                n[i][d] += cr[d];
            }
        }
    }
    for v in &mut n {
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        for d in 0..3 {
            v[d] /= l;
        }
    }
    n
}

/// A smooth membrane-like traction jump: a normal part `(p0 + p1 z) n` (Laplace pressure with a hydrostatic
/// gradient) plus a smooth tangential-and-normal field of unit wavelength order, evaluated at the vertices.
fn smooth_traction(m: &TriMesh, p0: f64, p1: f64) -> Vec<[f64; 3]> {
    let n = vertex_normals(m);
    m.vertices
        .iter()
        .zip(&n)
        .map(|(x, n)| {
            let p = p0 + p1 * x[2];
            let g = [
                0.3 * (2.0 * x[1]).sin(),
                0.2 * (1.5 * x[2] + x[0]).cos(),
                0.25 * (x[0] - x[1]).sin(),
            ];
            [p * n[0] + g[0], p * n[1] + g[1], p * n[2] + g[2]]
        })
        .collect()
}

/// The reference solve of a comparison.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Reference {
    /// `DenseSolver`: periodic kernel tabulated to the tolerance.
    Table,
    /// `EwaldReferenceSolver`: the dense discretisation at `tol` with classical Ewald kernels (~1e-13),
    /// solved with GMRES to a residual of `tol/100` (ten times tighter than `DenseSolver` at `tol`).
    Ewald,
}

/// Solve `scene` with both backends at `tol` (the reference as `reference` says); return the largest
/// RMS relative difference over the velocities of the objects `velocity_of`, and that over the solved
/// traction jumps of the walls `traction_of` (0 when none).
fn fast_vs_dense(
    scene: &Scene<'_>,
    tol: f64,
    reference: Reference,
    velocity_of: &[usize],
    traction_of: &[usize],
) -> (f64, f64) {
    let o = SolverOptions {
        tolerance: tol,
        ..Default::default()
    };
    let t = std::time::Instant::now();
    let d: Solution = match reference {
        Reference::Table => DenseSolver::new(scene, &o)
            .unwrap()
            .solve(scene, &o)
            .unwrap(),
        Reference::Ewald => {
            let tight = SolverOptions {
                tolerance: 0.1 * tol,
                ..o
            };
            let r = EwaldReferenceSolver::new(scene, &o).unwrap();
            let p = r.operator.params();
            let (ta, tk) = r.operator.setup_seconds();
            eprintln!(
                "Ewald reference: xi {:.3}, r_c {:.2}, k_max {:.1}; assembly {ta:.1} s, k-space subtraction {tk:.1} s",
                p.xi,
                p.r_c,
                p.k_max.unwrap_or(0.0)
            );
            r.solve(scene, &tight).unwrap()
        }
    };
    let td = t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    let f: Solution = FastSolver::new(scene, &o)
        .unwrap()
        .solve(scene, &o)
        .unwrap();
    let tf = t.elapsed().as_secs_f64();
    let mut worst: f64 = 0.0;
    let mut worst_traction: f64 = 0.0;
    for &k in velocity_of {
        let e = rms_rel(&f.velocity[k], &d.velocity[k]);
        eprintln!("tol {tol:.0e}: object {k} velocity, Fast vs Dense ({reference:?}) {e:.2e}");
        worst = worst.max(e);
    }
    for &k in traction_of {
        let e = rms_rel(&f.traction_jump[k], &d.traction_jump[k]);
        eprintln!("tol {tol:.0e}: object {k} wall traction, Fast vs Dense ({reference:?}) {e:.2e}");
        worst_traction = worst_traction.max(e);
    }
    eprintln!(
        "tol {tol:.0e}: GMRES iterations Fast {:?}, Dense ({reference:?}) {:?}; wall time (not a benchmark) Dense {td:.1} s, Fast {tf:.1} s",
        f.gmres.as_ref().map(|r| r.iterations),
        d.gmres.as_ref().map(|r| r.iterations),
    );
    (worst, worst_traction)
}

/// An RBC (lambda = 5, rim radius 0.9, axis z, at the origin) between two bubbles with opposite fluxes +-Q
/// (a net flux in a box is refused by design): one beside the rim, one above the dimple, both with gaps of
/// about 0.1 to the RBC.
fn rbc_and_bubbles(level: u32, tol: f64, reference: Reference) -> f64 {
    let bx = PeriodicBox::new([3.2, 3.0, 3.4]).unwrap();
    let rbc = discocyte(level, 0.9).unwrap();
    let rb = 0.35;
    let b1 = shifted(icosphere(level, rb).unwrap(), [1.35, 0.0, 0.05]);
    let b2 = shifted(icosphere(level, rb).unwrap(), [0.0, 0.1, 0.75]);
    let q = 0.2;
    let scene = Scene {
        objects: vec![
            Object {
                mesh: &rbc,
                kind: ObjectKind::Capsule {
                    viscosity_ratio: 5.0,
                },
                traction_jump: smooth_traction(&rbc, 0.0, 1.0),
            },
            Object {
                mesh: &b1,
                kind: ObjectKind::Bubble { flux: q },
                traction_jump: smooth_traction(&b1, 2.0 / rb, 0.5),
            },
            Object {
                mesh: &b2,
                kind: ObjectKind::Bubble { flux: -q },
                traction_jump: smooth_traction(&b2, 2.0 / rb, -0.5),
            },
        ],
        viscosity: 1.0,
        background: BackgroundFlow::None,
        domain: Domain::Periodic {
            bx,
            mean_velocity: [0.05, 0.0, 0.02],
        },
    };
    fast_vs_dense(&scene, tol, reference, &[0, 1, 2], &[]).0
}

/// An RBC (lambda = 5, rim radius 0.6, axis z) in a periodic rectangular duct along x (width 1.6, height
/// 1.2), its rim 0.1 from the wall y = 0.8, driven by a mean flow along the duct; the walls are no-slip.
///
///
/// The channel's end rings are duplicated (vertex `(n_axial, k)` is the periodic image of `(0, k)`); the
/// solver ties each pair by traction continuity (`System::with_periodic_seams`). Without that the duplicate
/// collocation rows made the system rank-deficient and Fast and Dense differed by 0.2 in the wall traction
/// (measured before the fix).
///
/// Returns the RMS relative differences of the RBC velocity and of the wall traction.
fn rbc_in_channel(level: u32, edge: f64, tol: f64, reference: Reference) -> (f64, f64) {
    let length = 2.4;
    let bx = PeriodicBox::new([length, 2.4, 2.0]).unwrap();
    let wall = channel(length, 1.6, 1.2, [0.0, 0.0], edge).unwrap();
    let rbc = shifted(discocyte(level, 0.6).unwrap(), [1.2, 0.1, 0.05]);
    let scene = Scene {
        objects: vec![
            Object {
                mesh: &rbc,
                kind: ObjectKind::Capsule {
                    viscosity_ratio: 5.0,
                },
                traction_jump: smooth_traction(&rbc, 0.0, 1.0),
            },
            Object {
                mesh: &wall,
                kind: ObjectKind::Wall {
                    velocity: vec![[0.0; 3]; wall.vertices.len()],
                },
                traction_jump: vec![],
            },
        ],
        viscosity: 1.0,
        background: BackgroundFlow::None,
        domain: Domain::Periodic {
            bx,
            mean_velocity: [0.3, 0.0, 0.0],
        },
    };
    fast_vs_dense(&scene, tol, reference, &[0], &[1])
}

#[test]
fn rbc_and_bubble_pair_fast_matches_dense_at_1e_4() {
    let tol = 1e-4;
    let e = rbc_and_bubbles(2, tol, Reference::Table);
    assert!(
        e < 10.0 * tol,
        "Fast vs Dense {e:.3e} > 10 tol = {:.1e}",
        10.0 * tol
    );
}

#[test]
fn rbc_and_bubble_pair_fast_matches_dense_at_1e_7() {
    // Level 1 meshes and the Ewald reference: see the module doc.
    let tol = 1e-7;
    let e = rbc_and_bubbles(1, tol, Reference::Ewald);
    assert!(
        e < 10.0 * tol,
        "Fast vs Dense {e:.3e} > 10 tol = {:.1e}",
        10.0 * tol
    );
}

#[test]
fn rbc_near_channel_wall_fast_matches_dense_at_1e_4() {
    let tol = 1e-4;
    let (e, et) = rbc_in_channel(2, 0.2, tol, Reference::Table);
    assert!(
        e < 10.0 * tol,
        "RBC velocity: Fast vs Dense {e:.3e} > 10 tol = {:.1e}",
        10.0 * tol
    );
    // The wall traction solves a first-kind equation; both backends precondition the wall rows with the
    // wall's single-layer self block (LU), so GMRES resolves the traction's fine-scale components and the
    // issue's bound, 10 tol, applies as for the velocities.
    assert!(
        et < 10.0 * tol,
        "wall traction: Fast vs Dense {et:.3e} > 10 tol = {:.1e}",
        10.0 * tol
    );
}

#[test]
fn rbc_near_channel_wall_fast_matches_dense_at_1e_7() {
    // Level 1 RBC, a coarser wall and the Ewald reference: see the module doc.
    let tol = 1e-7;
    let (e, et) = rbc_in_channel(1, 0.3, tol, Reference::Ewald);
    assert!(
        e < 10.0 * tol,
        "RBC velocity: Fast vs Dense {e:.3e} > 10 tol = {:.1e}",
        10.0 * tol
    );
    // The wall traction solves a first-kind equation; both backends precondition the wall rows with the
    // wall's single-layer self block (LU), so GMRES resolves the traction's fine-scale components and the
    // issue's bound, 10 tol, applies as for the velocities.
    assert!(
        et < 10.0 * tol,
        "wall traction: Fast vs Dense {et:.3e} > 10 tol = {:.1e}",
        10.0 * tol
    );
}

/// Two RBCs (lambda = 5, rim radius 0.9, axes z) side by side with a rim gap of 0.1, the second tilted by
/// 0.3 rad about x and raised by 0.05, under opposite smooth loads and a mean flow.
fn two_rbcs(level: u32, tol: f64, reference: Reference) -> f64 {
    let bx = PeriodicBox::new([4.2, 2.6, 2.4]).unwrap();
    let a = discocyte(level, 0.9).unwrap();
    let mut b = discocyte(level, 0.9).unwrap();
    let (c, s) = (0.3f64.cos(), 0.3f64.sin());
    for v in &mut b.vertices {
        let (y, z) = (v[1], v[2]);
        *v = [v[0] + 1.9, c * y - s * z, s * y + c * z + 0.05];
    }
    let scene = Scene {
        objects: vec![
            Object {
                mesh: &a,
                kind: ObjectKind::Capsule {
                    viscosity_ratio: 5.0,
                },
                traction_jump: smooth_traction(&a, 0.0, 1.0),
            },
            Object {
                mesh: &b,
                kind: ObjectKind::Capsule {
                    viscosity_ratio: 5.0,
                },
                traction_jump: smooth_traction(&b, 0.5, -1.0),
            },
        ],
        viscosity: 1.0,
        background: BackgroundFlow::None,
        domain: Domain::Periodic {
            bx,
            mean_velocity: [0.05, 0.0, 0.02],
        },
    };
    fast_vs_dense(&scene, tol, reference, &[0, 1], &[]).0
}

#[test]
fn two_rbcs_lambda_5_fast_matches_dense_at_1e_4() {
    let tol = 1e-4;
    let e = two_rbcs(2, tol, Reference::Table);
    assert!(e < 10.0 * tol, "Fast vs Dense {e:.3e} > 10 tol");
}

#[test]
fn two_rbcs_lambda_5_fast_matches_dense_at_1e_7() {
    // Level 1 meshes and the Ewald reference: see the module doc.
    let tol = 1e-7;
    let e = two_rbcs(1, tol, Reference::Ewald);
    assert!(e < 10.0 * tol, "Fast vs Dense {e:.3e} > 10 tol");
}

// The resolution, 642 vertices per closed surface, at 1e-4 (the tabulated dense reference). These
// take minutes on a loaded machine (dense assembly of 1300-1900 vertices): run them with
// `cargo test --release --test bim_two_cells -- --ignored _1e_4`. At 1e-7 the tabulated reference at this
// size (a 1e-7 table) or the pointwise lattice sums (~3e6 target-triangle pairs, hundreds of lattice terms
// each) do not fit a test; the 642-vertex 1e-7 runs below use `EwaldReferenceSolver`.
// Measured once (session 5, rows with every periodic image and tabulated real space; machine at load ~14;
// the whole file with `--include-ignored` took 127 s): RMS relative Fast vs Dense at 1e-4, 642 vertices:
// two RBCs 2.5e-5 / 1.8e-5 (objects 0 / 1); RBC and bubbles 3.7e-5 / 6.8e-5 / 1.3e-4; RBC near the channel
// wall 2.6e-5 (velocity), 1.1e-4 (wall traction); all within 10 tol. The level-1 scenes at 1e-7 in the
// same run (then against the pointwise dense reference): two RBCs 2.3e-8 / 2.8e-8, RBC and bubbles 2.5e-8 /
// 3.7e-8 / 3.8e-8, channel 4.1e-8 / 8.1e-8. Against the Ewald reference (session 6, load ~10): two RBCs
// 2.30e-8 / 2.71e-8, RBC and bubbles 2.70e-8 / 3.31e-8 / 3.80e-8, channel 3.69e-8 / 8.09e-8; the three
// level-1 tests took 13.6 s against 41.0 s with the pointwise reference (reference solves 6.8 s against
// 35.0 s), same machine, minutes apart.

#[test]
#[ignore = "642-vertex dense reference: minutes"]
fn two_rbcs_642_fast_matches_dense_at_1e_4() {
    let tol = 1e-4;
    let e = two_rbcs(3, tol, Reference::Table);
    assert!(e < 10.0 * tol, "Fast vs Dense {e:.3e} > 10 tol");
}

#[test]
#[ignore = "642-vertex dense reference: minutes"]
fn rbc_and_bubble_pair_642_fast_matches_dense_at_1e_4() {
    let tol = 1e-4;
    let e = rbc_and_bubbles(3, tol, Reference::Table);
    assert!(e < 10.0 * tol, "Fast vs Dense {e:.3e} > 10 tol");
}

#[test]
#[ignore = "642-vertex dense reference: minutes"]
fn rbc_642_near_channel_wall_fast_matches_dense_at_1e_4() {
    let tol = 1e-4;
    let (e, et) = rbc_in_channel(3, 0.15, tol, Reference::Table);
    assert!(
        e < 10.0 * tol,
        "RBC velocity: Fast vs Dense {e:.3e} > 10 tol"
    );
    assert!(
        et < 10.0 * tol,
        "wall traction: Fast vs Dense {et:.3e} > 10 tol"
    );
}

// The resolution at 1e-7: 642 vertices per closed surface, the same scenes as the 1e-4 runs above,
// against `EwaldReferenceSolver` (the dense discretisation at 1e-7 with classical Ewald kernels, ~1e-13,
// assembled real space and matrix-free k space; GMRES to 1e-9). Its error is the Ewald truncation (~1e-13)
// plus the GMRES residual 1e-9 times the O(1) conditioning, far below tol, so the difference is Fast's own:
// its Ewald truncation, its 7-point far field outside its correction zone (a quarter of tol by its zone
// choice), and its GMRES residual 1e-8 amplified by the conditioning. Each is at most tol, so 10 tol holds
// with a factor of a few for their sum and the amplification, as at 1e-4.
// Run with `cargo test --release --test bim_two_cells -- --ignored --test-threads=1 ewald_reference`.
// Measured once (session 6, machine at load 12-13, 2 threads): RMS relative Fast vs the Ewald reference at
// 1e-7, 642 vertices: two RBCs 1.94e-8 / 1.88e-8 (objects 0 / 1); RBC and bubbles 3.53e-8 / 5.99e-8 /
// 9.15e-8; RBC near the channel wall 1.34e-8 (velocity), 1.25e-7 (wall traction, 646 wall vertices); all
// within 10 tol. GMRES iterations Fast / reference: 15 / 18, 19 / 21, 38 / 40. Wall times (reference,
// of which assembly; Fast): two RBCs 111 s (8.1 s), RBC and bubbles 120 s (69 s; 8.5 s), channel 75 s
// (52 s; 8.3 s); a rerun of the two RBCs at load ~8 gave the same figures in 48 s (35 s; 4.0 s). The
// balanced xi was 1.82 (two RBCs), 1.81 (bubbles) and 2.39 (channel), k_max 23-31.

#[test]
#[ignore = "642-vertex Ewald reference: minutes"]
fn two_rbcs_642_fast_matches_ewald_reference_at_1e_7() {
    let tol = 1e-7;
    let e = two_rbcs(3, tol, Reference::Ewald);
    assert!(e < 10.0 * tol, "Fast vs Dense {e:.3e} > 10 tol");
}

#[test]
#[ignore = "642-vertex Ewald reference: minutes"]
fn rbc_and_bubble_pair_642_fast_matches_ewald_reference_at_1e_7() {
    let tol = 1e-7;
    let e = rbc_and_bubbles(3, tol, Reference::Ewald);
    assert!(e < 10.0 * tol, "Fast vs Dense {e:.3e} > 10 tol");
}

#[test]
#[ignore = "642-vertex Ewald reference: minutes"]
fn rbc_642_near_channel_wall_fast_matches_ewald_reference_at_1e_7() {
    let tol = 1e-7;
    let (e, et) = rbc_in_channel(3, 0.15, tol, Reference::Ewald);
    assert!(
        e < 10.0 * tol,
        "RBC velocity: Fast vs Dense {e:.3e} > 10 tol"
    );
    // The wall traction: as at 1e-4 (both backends precondition the wall rows with a wall self block).
    assert!(
        et < 10.0 * tol,
        "wall traction: Fast vs Dense {et:.3e} > 10 tol"
    );
}
