//! The run loop's matrix-free free-space operator (`hemobim::scene::free_space::FreeSpaceDirect`) against
//! the dense reference backend and exact identities.
//!
//! Both backends use the same quadrature policy ([`NearField`]): Radon's 7-point rule on far triangles, the
//! singular and adaptive rules on near ones. The matrix-free operator sums the far rule directly and adds the
//! near field as "accurate minus 7-point" corrections, so the two agree to round-off of sums of `~10^4`
//! terms (relative `1e-11` is generous for f64 with terms of one sign and size). The identities are exact
//! for the continuous operator and hold to the quadrature tolerance.

use hemobim::bim::system::solve_with;
use hemobim::bim::{
    BackgroundFlow, Dense, Domain, FreeSpace, Geometry, LayerOperator, NearField, Object,
    ObjectKind, Scene, SolvePath, SolverOptions, solve_dense,
};
use hemobim::mesh::{TriMesh, ellipsoid, icosphere};
use hemobim::scene::free_space::{FAST_TOLERANCE_RATIO, FarField, FreeSpaceDirect};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

fn two_objects() -> (TriMesh, TriMesh) {
    let a = ellipsoid(2, [1.2, 0.9, 0.7]).unwrap();
    let mut b = icosphere(2, 0.8).unwrap();
    b.translate([2.4, 0.5, -0.3]);
    (a, b)
}

fn random_field(n: usize, seed: u64) -> Vec<[f64; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            [
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
            ]
        })
        .collect()
}

fn max_rel(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let scale = b.iter().flatten().map(|x| x.abs()).fold(0.0, f64::max);
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
        / scale
}

#[test]
fn single_and_double_layer_equal_the_dense_backend() {
    let (a, b) = two_objects();
    let geometry = Geometry::new(&[&a, &b]).unwrap();
    let near = NearField::from_tolerance(1e-6).unwrap();
    let dl = [true, true];
    let dense = Dense::assemble(&geometry, &FreeSpace, &near, &dl).unwrap();
    let direct = FreeSpaceDirect::with_far_field(&geometry, &near, &dl, FarField::Direct);
    let n = geometry.n_vertices();
    let x = random_field(n, 7);
    for weights in [[1.0, 1.0], [0.0, 1.0], [0.5, -2.0]] {
        let mut yd = vec![[0.0; 3]; n];
        let mut ym = vec![[0.0; 3]; n];
        dense.single_layer(&x, &weights, &mut yd);
        direct.single_layer(&x, &weights, &mut ym);
        let e = max_rel(&ym, &yd);
        assert!(e < 1e-11, "single layer, weights {weights:?}: {e:e}");
        dense.double_layer(&x, &weights, &mut yd);
        direct.double_layer(&x, &weights, &mut ym);
        let e = max_rel(&ym, &yd);
        assert!(e < 1e-11, "double layer, weights {weights:?}: {e:e}");
    }
}

/// Double layer of a uniform density: on the target's own closed surface the singularity-subtracted
/// `K U = -4 pi U` exactly (the subtracted integral is computed with the same quadrature, so to round-off);
/// from another closed surface, with the target outside it, `int T n dS = 0` to the quadrature tolerance
/// (relative to the `8 pi` of the interior value).
#[test]
fn double_layer_of_a_uniform_density() {
    let (a, b) = two_objects();
    let geometry = Geometry::new(&[&a, &b]).unwrap();
    let tol = 1e-6;
    let near = NearField::from_tolerance(tol).unwrap();
    let direct = FreeSpaceDirect::with_far_field(&geometry, &near, &[true, true], FarField::Direct);
    let n = geometry.n_vertices();
    let u = vec![[0.3, -0.7, 0.2]; n];
    let mut own = vec![[0.0; 3]; n];
    direct.double_layer(&u, &[1.0, 0.0], &mut own);
    for y in &own[geometry.ranges[0].clone()] {
        for d in 0..3 {
            assert!((y[d] + 4.0 * PI * u[0][d]).abs() < 1e-10, "{y:?}");
        }
    }
    // Targets on object 1 see object 0 from outside: the exterior value 0.
    for y in &own[geometry.ranges[1].clone()] {
        for d in 0..3 {
            assert!(y[d].abs() < 10.0 * tol * 8.0 * PI, "{y:?}");
        }
    }
}

/// The full solve with lambda != 1 (GMRES on eq. (3.5), matrix-free) and with lambda = 1 (explicit) gives the
/// dense reference solution to the GMRES tolerance.
#[test]
fn solve_with_the_matrix_free_operator_matches_the_dense_solve() {
    let (a, b) = two_objects();
    let n = a.vertices.len() + b.vertices.len();
    let f = random_field(n, 11);
    let tol = 1e-7;
    let opts = SolverOptions {
        tolerance: tol,
        ..Default::default()
    };
    for lambda in [5.0, 1.0] {
        let scene = Scene {
            objects: vec![
                Object {
                    mesh: &a,
                    kind: ObjectKind::Capsule {
                        viscosity_ratio: lambda,
                    },
                    traction_jump: f[..a.vertices.len()].to_vec(),
                },
                Object {
                    mesh: &b,
                    kind: ObjectKind::Capsule {
                        viscosity_ratio: 0.5 * lambda,
                    },
                    traction_jump: f[a.vertices.len()..].to_vec(),
                },
            ],
            viscosity: 1.0,
            background: BackgroundFlow::shear(0.8),
            domain: Domain::FreeSpace,
        };
        let reference = solve_dense(&scene, &opts).unwrap();
        let geometry = Geometry::new(&[&a, &b]).unwrap();
        let near = NearField::from_tolerance(tol).unwrap();
        let dl = [lambda != 1.0, 0.5 * lambda != 1.0];
        let op = FreeSpaceDirect::new(&geometry, &near, &dl);
        let sol = solve_with(&scene, &geometry, &op, &opts, |_| None).unwrap();
        assert_eq!(
            matches!(sol.path, SolvePath::Explicit),
            lambda == 1.0 && 0.5 * lambda == 1.0
        );
        for k in 0..2 {
            // GMRES stops at relative residual tol; a well-conditioned second-kind system (lambda > 0)
            // has an error of the same order, 10 tol allows for its condition number.
            let e = max_rel(&sol.velocity[k], &reference.velocity[k]);
            assert!(e < 10.0 * tol, "lambda {lambda}, object {k}: {e:e}");
        }
    }
}

/// The fast far field (free-space spectral Ewald over the 7-point sources) against the direct one on a
/// level-3 capsule (642 vertices, 8960 sources), with the near-field corrections of both: the single
/// layers differ by the plan's error only, whose RMS relative value over the targets is at most the plan
/// tolerance `FAST_TOLERANCE_RATIO x` the quadrature tolerance (the plan's bound, `fmm/tests/freespace.rs`;
/// the corrections are identical, and they shrink the relative difference, never grow it, when the far
/// sum is the larger part). Random and smooth (`f = (x^2, y z, 1)`) strengths, quadrature tolerances
/// 1e-3 (the capsule runs') and 1e-6.
#[test]
fn fast_far_field_matches_the_direct_one_on_a_level_3_capsule() {
    let a = icosphere(3, 1.0).unwrap();
    let geometry = Geometry::new(&[&a]).unwrap();
    let n = geometry.n_vertices();
    let smooth: Vec<[f64; 3]> = geometry
        .positions
        .iter()
        .map(|p| [p[0] * p[0], p[1] * p[2], 1.0])
        .collect();
    for tol in [1e-3, 1e-6] {
        let near = NearField::from_tolerance(tol).unwrap();
        let direct = FreeSpaceDirect::with_far_field(&geometry, &near, &[false], FarField::Direct);
        let fast = FreeSpaceDirect::with_far_field(&geometry, &near, &[false], FarField::Fast);
        assert_eq!(fast.far_field(), FarField::Fast);
        for (name, f) in [("random", random_field(n, 5)), ("smooth", smooth.clone())] {
            let mut yd = vec![[0.0; 3]; n];
            let mut yf = vec![[0.0; 3]; n];
            direct.single_layer(&f, &[1.0], &mut yd);
            fast.single_layer(&f, &[1.0], &mut yf);
            let (mut e, mut s) = (0.0, 0.0);
            for (a, b) in yf.iter().zip(&yd) {
                for d in 0..3 {
                    e += (a[d] - b[d]).powi(2);
                    s += b[d] * b[d];
                }
            }
            let e = (e / s).sqrt();
            eprintln!("tolerance {tol:e}, {name}: RMS relative {e:.3e}");
            assert!(
                e <= FAST_TOLERANCE_RATIO * tol,
                "tolerance {tol:e}, {name}: {e:e}"
            );
        }
    }
}

/// A cached fast plan re-bound to a moved geometry ([`FreeSpaceDirect::with_cached_plan`]) gives bit for
/// bit the single layer of a plan made anew for it (the plan's parameters depend on the planning box's
/// sides and the geometry alone), and the result is within the plan's tolerance of the direct far field
/// as in the test above. A level-3 capsule (642 vertices) is deformed by 1 % (`x -> 0.99 x + 0.01 y`)
/// and translated (the planning box's sides are unchanged, which the test checks); a deformation that changes
/// a side makes a new plan.
#[test]
fn a_cached_fast_plan_equals_a_new_one_on_a_moved_capsule() {
    use hemobim::scene::free_space::planning_box;
    let tol = 1e-3;
    let near = NearField::from_tolerance(tol).unwrap();
    let a = icosphere(3, 1.0).unwrap();
    let ga = Geometry::new(&[&a]).unwrap();
    let first = FreeSpaceDirect::with_far_field(&ga, &near, &[false], FarField::Fast);
    assert!(!first.fast_plan_reused());
    // x -> stretch x + shear y + shift, y -> y + shift
    let sheared = |stretch: f64, shear: f64, shift: f64| {
        let mut b = a.clone();
        for p in b.vertices.iter_mut() {
            p[0] = stretch * p[0] + shear * p[1] + shift;
            p[1] += shift;
        }
        Geometry::new(&[&b]).unwrap()
    };
    let sides = |g: &Geometry| {
        let (lo, hi) = planning_box(&g.positions, &g.positions);
        [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]]
    };
    // a shift by a multiple of the quantum (1/16 or 1/8 for sides near 2) keeps the box's sides
    let gb = sheared(0.99, 0.01, 0.125);
    assert_eq!(sides(&ga), sides(&gb));
    let n = gb.n_vertices();
    let f = random_field(n, 7);
    let cached =
        FreeSpaceDirect::with_cached_plan(&gb, &near, &[false], FarField::Fast, first.into_plan());
    assert!(cached.fast_plan_reused());
    let fresh = FreeSpaceDirect::with_far_field(&gb, &near, &[false], FarField::Fast);
    let direct = FreeSpaceDirect::with_far_field(&gb, &near, &[false], FarField::Direct);
    let (mut yc, mut yf, mut yd) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
    cached.single_layer(&f, &[1.0], &mut yc);
    fresh.single_layer(&f, &[1.0], &mut yf);
    direct.single_layer(&f, &[1.0], &mut yd);
    assert!(
        yc.iter()
            .flatten()
            .zip(yf.iter().flatten())
            .all(|(x, y)| x.to_bits() == y.to_bits()),
        "the re-bound plan differs from a new one"
    );
    let (mut e, mut s) = (0.0, 0.0);
    for (x, y) in yc.iter().flatten().zip(yd.iter().flatten()) {
        e += (x - y).powi(2);
        s += y * y;
    }
    let e = (e / s).sqrt();
    assert!(e <= FAST_TOLERANCE_RATIO * tol, "RMS relative {e:e}");
    // a 30 % stretch changes the box: a new plan, still right
    let gc = sheared(1.3, 0.0, 0.0);
    assert_ne!(sides(&ga), sides(&gc));
    let again =
        FreeSpaceDirect::with_cached_plan(&gc, &near, &[false], FarField::Fast, cached.into_plan());
    assert!(!again.fast_plan_reused());
    let fresh = FreeSpaceDirect::with_far_field(&gc, &near, &[false], FarField::Fast);
    let (mut ya, mut yf) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
    again.single_layer(&f, &[1.0], &mut ya);
    fresh.single_layer(&f, &[1.0], &mut yf);
    assert!(
        ya.iter()
            .flatten()
            .zip(yf.iter().flatten())
            .all(|(x, y)| x.to_bits() == y.to_bits())
    );
}
