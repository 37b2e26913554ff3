//! The free-space spectral Ewald Stokeslet sum ([`hemobim_fmm::freespace`]) against the direct
//! `O(N M)` sum of [`hemobim_fmm::direct::free_space_stokeslet`]: the achieved RMS relative error over
//! targets at requested tolerances for random points in a box and on a sphere surface (targets apart from
//! the sources), independence of `xi`, a net force (the `k -> 0` modes), and input errors.
//!
//! Bounds. The plan's parts are each held to `tol/4` by its error model (module docs of
//! `freespace::params`), so the achieved error must be at most `tol`; the model is an RMS estimate for
//! random strengths, so it may overestimate, but not by more than a factor 100 (the window
//! `[tol/100, tol]` of the periodic plan's acceptance, issue 3).

use hemobim_fmm::FmmError;
use hemobim_fmm::direct::free_space_stokeslet;
use hemobim_fmm::freespace::{FreeSpaceOptions, FreeSpacePlan};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn box_points(rng: &mut ChaCha8Rng, n: usize, l: [f64; 3]) -> Vec<[f64; 3]> {
    (0..n)
        .map(|_| std::array::from_fn(|d| rng.gen_range(-0.5..0.5) * l[d]))
        .collect()
}

fn sphere_points(rng: &mut ChaCha8Rng, n: usize, radius: f64) -> Vec<[f64; 3]> {
    (0..n)
        .map(|_| {
            let v: [f64; 3] = loop {
                let v: [f64; 3] = std::array::from_fn(|_| rng.gen_range(-1.0..1.0));
                let s = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
                if s > 1e-2 && s <= 1.0 {
                    break v;
                }
            };
            let s = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            v.map(|x| radius * x / s + 0.3)
        })
        .collect()
}

fn strengths(rng: &mut ChaCha8Rng, n: usize) -> Vec<[f64; 3]> {
    (0..n)
        .map(|_| std::array::from_fn(|_| rng.gen_range(-1.0..1.0)))
        .collect()
}

/// RMS relative error of `u` against `r`.
fn rms_rel(u: &[[f64; 3]], r: &[[f64; 3]]) -> f64 {
    let (mut e, mut n) = (0.0, 0.0);
    for (a, b) in u.iter().zip(r) {
        for d in 0..3 {
            e += (a[d] - b[d]).powi(2);
            n += b[d] * b[d];
        }
    }
    (e / n).sqrt()
}

fn fast(
    src: &[[f64; 3]],
    f: &[[f64; 3]],
    tg: &[[f64; 3]],
    opts: FreeSpaceOptions,
) -> Vec<[f64; 3]> {
    let mut plan = FreeSpacePlan::new(src, tg, opts).unwrap();
    let mut out = vec![[0.0; 3]; tg.len()];
    plan.apply_stokeslet(f, &mut out).unwrap();
    // a second apply into the same buffers gives the same sums (no state carried between applies)
    let mut again = vec![[1.0; 3]; tg.len()];
    plan.apply_stokeslet(f, &mut again).unwrap();
    assert_eq!(out, again);
    out
}

/// Random points in a 1 x 1.5 x 0.7 box and on a sphere surface (radius 0.8, off-centre), 3000
/// sources and 400 separate targets, tolerances 1e-3, 1e-6, 1e-9.
#[test]
fn achieved_error_within_tolerance() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let sets = [
        (
            "box",
            box_points(&mut rng, 3000, [1.0, 1.5, 0.7]),
            box_points(&mut rng, 400, [1.0, 1.5, 0.7]),
        ),
        (
            "sphere",
            sphere_points(&mut rng, 3000, 0.8),
            sphere_points(&mut rng, 400, 0.8),
        ),
    ];
    for (name, src, tg) in &sets {
        let f = strengths(&mut rng, src.len());
        let reference = free_space_stokeslet(src, &f, tg).unwrap();
        for tol in [1e-3, 1e-6, 1e-9] {
            let u = fast(src, &f, tg, FreeSpaceOptions::new(tol));
            let e = rms_rel(&u, &reference);
            eprintln!("{name} tol {tol:e}: achieved {e:.3e}");
            assert!(e <= tol && e >= tol / 100.0, "{name}, tol {tol:e}: {e:e}");
        }
    }
}

/// The sum does not depend on `xi`: two splittings a factor 1.7 apart agree to the tolerance (each is
/// within `tol` of the direct sum, so they differ by at most `2 tol`).
#[test]
fn independent_of_xi() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let src = box_points(&mut rng, 2000, [1.0; 3]);
    let tg = box_points(&mut rng, 300, [1.0; 3]);
    let f = strengths(&mut rng, 2000);
    let tol = 1e-6;
    let mut o = FreeSpaceOptions::new(tol);
    o.xi = Some(8.0);
    let a = fast(&src, &f, &tg, o.clone());
    o.xi = Some(13.6);
    let b = fast(&src, &f, &tg, o);
    let e = rms_rel(&a, &b);
    assert!(e <= 2.0 * tol, "xi 8 vs 13.6: {e:e}");
}

/// A net force (all strengths equal): the sum is dominated by the long-range `1/r` part, which sits
/// in the lowest modes of the truncated kernel (`k ~ 1/R`; the `k = 0` mode itself is exactly zero).
/// A periodic sum with the `k = 0` mode dropped would miss it; here it is held to the tolerance.
#[test]
fn net_force_kept() {
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let src = box_points(&mut rng, 2000, [1.0, 0.5, 2.0]);
    let tg = box_points(&mut rng, 300, [1.0, 0.5, 2.0]);
    let f = vec![[0.3, -1.0, 0.5]; 2000];
    let reference = free_space_stokeslet(&src, &f, &tg).unwrap();
    let tol = 1e-6;
    let u = fast(&src, &f, &tg, FreeSpaceOptions::new(tol));
    let e = rms_rel(&u, &reference);
    assert!(e <= tol, "net force: {e:e}");
}

/// Bad input gets an error naming the field.
#[test]
fn bad_input_refused() {
    let src = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
    let tg = vec![[0.5, 0.5, 0.0]];
    let opts = FreeSpaceOptions::new(1e-6);
    let mut bad = src.clone();
    bad[1][2] = f64::NAN;
    assert!(matches!(
        FreeSpacePlan::new(&bad, &tg, opts.clone()),
        Err(FmmError::NonFinite {
            name: "sources",
            ..
        })
    ));
    assert!(matches!(
        FreeSpacePlan::new(&src, &[], opts.clone()),
        Err(FmmError::InvalidParameter {
            name: "targets",
            ..
        })
    ));
    assert!(matches!(
        FreeSpacePlan::new(&src, &tg, FreeSpaceOptions::new(0.0)),
        Err(FmmError::InvalidParameter {
            name: "tolerance",
            ..
        })
    ));
    let mut plan = FreeSpacePlan::new(&src, &tg, opts).unwrap();
    let mut out = vec![[0.0; 3]; 1];
    assert!(matches!(
        plan.apply_stokeslet(&[[1.0; 3]], &mut out),
        Err(FmmError::LengthMismatch { name: "forces", .. })
    ));
    assert!(matches!(
        plan.apply_stokeslet(&[[1.0; 3], [f64::INFINITY; 3]], &mut out),
        Err(FmmError::NonFinite { name: "forces", .. })
    ));
}

/// A plan made in a planning box larger than the points ([`FreeSpacePlan::parameters_in`]) and re-bound
/// to moved points of other numbers ([`FreeSpacePlan::set_points`]) sums bit for bit what a new plan
/// with the same parameters over those points sums, and is within the tolerance of the direct sum (the
/// error model's box is the planning box, which holds the points). Points whose bounding box is wider
/// than the planned one are refused, naming the field.
#[test]
fn a_plan_re_bound_to_moved_points_equals_a_new_one() {
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    let tol = 1e-6;
    let opts = FreeSpaceOptions::new(tol);
    let src = box_points(&mut rng, 2000, [1.0, 0.8, 0.6]);
    let tg = box_points(&mut rng, 300, [1.0, 0.8, 0.6]);
    let (lo, hi) = ([-0.6, -0.5, -0.4], [0.6, 0.5, 0.4]);
    let params = FreeSpacePlan::parameters_in(&src, &tg, lo, hi, &opts).unwrap();
    assert_eq!((params.lo, params.hi), (lo, hi));
    let mut plan = FreeSpacePlan::with_parameters(&src, &tg, opts.clone(), params.clone()).unwrap();
    // other points, shifted by 3 (the box's position does not matter), still inside a 1.2 x 1 x 0.8 box
    let src2: Vec<[f64; 3]> = box_points(&mut rng, 2500, [1.1, 0.9, 0.7])
        .into_iter()
        .map(|p| [p[0] + 3.0, p[1] - 3.0, p[2]])
        .collect();
    let tg2: Vec<[f64; 3]> = box_points(&mut rng, 250, [1.1, 0.9, 0.7])
        .into_iter()
        .map(|p| [p[0] + 3.0, p[1] - 3.0, p[2]])
        .collect();
    let f2 = strengths(&mut rng, src2.len());
    plan.set_points(&src2, &tg2).unwrap();
    assert_eq!((plan.n_sources(), plan.n_targets()), (2500, 250));
    let mut a = vec![[0.0; 3]; tg2.len()];
    plan.apply_stokeslet(&f2, &mut a).unwrap();
    let mut fresh = FreeSpacePlan::with_parameters(&src2, &tg2, opts, params).unwrap();
    let mut b = vec![[0.0; 3]; tg2.len()];
    fresh.apply_stokeslet(&f2, &mut b).unwrap();
    assert!(
        a.iter()
            .flatten()
            .zip(b.iter().flatten())
            .all(|(x, y)| x.to_bits() == y.to_bits()),
        "re-bound plan differs from a new one"
    );
    let reference = free_space_stokeslet(&src2, &f2, &tg2).unwrap();
    let e = rms_rel(&a, &reference);
    assert!(e <= tol, "re-bound plan: {e:e}");
    // wider than planned along x: refused
    let wide = box_points(&mut rng, 100, [1.5, 0.5, 0.5]);
    assert!(matches!(
        plan.set_points(&wide, &tg2),
        Err(FmmError::InvalidParameter { name: "points", .. })
    ));
    // a planning box that does not hold the points: refused
    assert!(matches!(
        FreeSpacePlan::parameters_in(&wide, &tg, lo, hi, &FreeSpaceOptions::new(tol)),
        Err(FmmError::InvalidParameter {
            name: "planning box",
            ..
        })
    ));
}
