//! Prepared points ([`EwaldPlan::prepare`], [`EwaldPlan::apply_prepared`]): the same sums as `apply`
//! on the same points. Prepared and unprepared applies run the same code on the same sorted arrays in
//! the same order (the cell lists and window weights are built by the same functions, every per-target
//! sum is sequential, spreading is race-free by slabs and the FFT is deterministic), so the results are
//! required to be identical bit for bit, not merely close.

use hemobim_fmm::direct::EwaldPart;
use hemobim_fmm::{
    EwaldOptions, EwaldPlan, FmmError, KernelKind, PeriodicBox, PreparedPoints, StressletZeroMode,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn points(rng: &mut ChaCha8Rng, l: [f64; 3], n: usize) -> Vec<[f64; 3]> {
    (0..n)
        .map(|_| std::array::from_fn(|d| rng.gen_range(-0.3 * l[d]..1.3 * l[d])))
        .collect()
}

fn vectors(rng: &mut ChaCha8Rng, n: usize) -> Vec<[f64; 3]> {
    (0..n)
        .map(|_| std::array::from_fn(|_| rng.gen_range(-1.0..1.0)))
        .collect()
}

/// Applies through `prep` for three strength sets and compares each with the unprepared apply.
fn check_identical(kind: KernelKind, targets_apart: bool, zero_mode: StressletZeroMode) {
    let l = [1.0, 2.0, 3.0];
    let bx = PeriodicBox::new(l).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let (ns, nt) = (3000, 1100);
    let src = points(&mut rng, l, ns);
    let tg = points(&mut rng, l, nt);
    let targets = targets_apart.then_some(&tg[..]);
    let nout = if targets_apart { nt } else { ns };
    let mut opts = EwaldOptions::new(1e-6, ns);
    opts.zero_mode = zero_mode;
    let mut plan = EwaldPlan::new(&bx, kind, opts).unwrap();
    let prep = plan.prepare(&src, targets).unwrap();
    assert_eq!(prep.n_sources(), ns);
    assert_eq!(prep.n_targets(), nout);
    let mut a = vec![[0.0; 3]; nout];
    let mut b = vec![[0.0; 3]; nout];
    for _ in 0..3 {
        let f = vectors(&mut rng, ns);
        let n = vectors(&mut rng, ns);
        let normals = (kind == KernelKind::Stresslet).then_some(&n[..]);
        for part in [EwaldPart::Total, EwaldPart::Real, EwaldPart::Fourier] {
            plan.apply_part(part, &src, &f, normals, targets, &mut a)
                .unwrap();
            plan.apply_prepared_part(part, &prep, &f, normals, &mut b)
                .unwrap();
            assert!(a.iter().any(|v| v[0] != 0.0));
            for (i, (x, y)) in a.iter().zip(&b).enumerate() {
                assert_eq!(x, y, "{kind:?} {part:?} target {i}");
            }
        }
        plan.apply_prepared(&prep, &f, normals, &mut b).unwrap();
        plan.apply_part(EwaldPart::Total, &src, &f, normals, targets, &mut a)
            .unwrap();
        assert_eq!(a, b);
    }
}

#[test]
fn prepared_stokeslet_identical_to_apply() {
    check_identical(KernelKind::Stokeslet, false, StressletZeroMode::None);
    check_identical(KernelKind::Stokeslet, true, StressletZeroMode::None);
}

#[test]
fn prepared_stresslet_identical_to_apply() {
    check_identical(KernelKind::Stresslet, false, StressletZeroMode::None);
    check_identical(KernelKind::Stresslet, true, StressletZeroMode::MeanDipole);
}

#[test]
fn prepared_points_refused_by_another_plan() {
    let bx = PeriodicBox::new([1.0, 1.0, 1.0]).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let src = points(&mut rng, [1.0; 3], 500);
    let f = vectors(&mut rng, 500);
    let mut loose =
        EwaldPlan::new(&bx, KernelKind::Stokeslet, EwaldOptions::new(1e-3, 500)).unwrap();
    let mut tight =
        EwaldPlan::new(&bx, KernelKind::Stokeslet, EwaldOptions::new(1e-9, 500)).unwrap();
    let prep = loose.prepare(&src, None).unwrap();
    let mut out = vec![[0.0; 3]; 500];
    let e = tight.apply_prepared(&prep, &f, None, &mut out).unwrap_err();
    assert!(
        matches!(
            e,
            FmmError::InvalidParameter {
                name: "prepared points",
                ..
            }
        ),
        "{e}"
    );
    let e = tight
        .apply_prepared(&PreparedPoints::default(), &f, None, &mut out)
        .unwrap_err();
    assert!(matches!(e, FmmError::InvalidParameter { .. }), "{e}");
    let e = loose
        .apply_prepared(&prep, &f[..499], None, &mut out)
        .unwrap_err();
    assert!(
        matches!(e, FmmError::LengthMismatch { name: "forces", .. }),
        "{e}"
    );
    let e = loose
        .apply_prepared(&prep, &f, Some(&f), &mut out)
        .unwrap_err();
    assert!(matches!(e, FmmError::Unsupported(_)), "{e}");
    let mut bad = f.clone();
    bad[7][1] = f64::NAN;
    let e = loose
        .apply_prepared(&prep, &bad, None, &mut out)
        .unwrap_err();
    assert!(
        matches!(
            e,
            FmmError::NonFinite {
                name: "forces",
                index: 7,
                ..
            }
        ),
        "{e}"
    );
}

/// Points prepared for one part ([`EwaldPlan::prepare_part`]) give that part bit for bit as the
/// unprepared apply (same weights or cell lists, same code), and another part is refused.
#[test]
fn points_prepared_for_one_part() {
    let l = [1.0, 1.5, 2.0];
    let bx = PeriodicBox::new(l).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(29);
    let (ns, nt) = (2000, 700);
    let src = points(&mut rng, l, ns);
    let tg = points(&mut rng, l, nt);
    for kind in [KernelKind::Stokeslet, KernelKind::Stresslet] {
        let mut plan = EwaldPlan::new(&bx, kind, EwaldOptions::new(1e-6, ns)).unwrap();
        let f = vectors(&mut rng, ns);
        let n = vectors(&mut rng, ns);
        let normals = (kind == KernelKind::Stresslet).then_some(&n[..]);
        for (part, other) in [
            (EwaldPart::Fourier, EwaldPart::Real),
            (EwaldPart::Real, EwaldPart::Fourier),
        ] {
            let prep = plan.prepare_part(part, &src, Some(&tg)).unwrap();
            let mut a = vec![[0.0; 3]; nt];
            let mut b = vec![[0.0; 3]; nt];
            plan.apply_part(part, &src, &f, normals, Some(&tg), &mut a)
                .unwrap();
            plan.apply_prepared_part(part, &prep, &f, normals, &mut b)
                .unwrap();
            assert!(a.iter().any(|v| v[0] != 0.0));
            assert_eq!(a, b, "{kind:?} {part:?}");
            for refused in [other, EwaldPart::Total] {
                let e = plan.apply_prepared_part(refused, &prep, &f, normals, &mut b);
                assert!(
                    matches!(
                        e,
                        Err(FmmError::InvalidParameter {
                            name: "prepared points",
                            ..
                        })
                    ),
                    "{kind:?} {part:?} then {refused:?}: {e:?}"
                );
            }
        }
    }
}
