//! Spectral Ewald against the classical Ewald sum (acceptance of issue 3): the achieved RMS relative
//! error at requested tolerances, the k-space part against the direct k-space sum over the same modes,
//! independence of xi and of the thread count, targets apart from sources, the zero-mode option and
//! input errors.
#![allow(clippy::needless_range_loop)] // index loops read as the formulas

use hemobim_fmm::direct::{self, ClassicalParams, EwaldPart};
use hemobim_fmm::ewald::WindowKind;
use hemobim_fmm::{EwaldOptions, EwaldPlan, FmmError, KernelKind, PeriodicBox, StressletZeroMode};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

struct Case {
    bx: PeriodicBox,
    src: Vec<[f64; 3]>,
    f: Vec<[f64; 3]>,
    n: Vec<[f64; 3]>,
}

fn case(l: [f64; 3], n: usize, seed: u64) -> Case {
    let bx = PeriodicBox::new(l).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let src = (0..n)
        .map(|_| std::array::from_fn(|d| rng.gen_range(0.0..l[d])))
        .collect();
    let f = (0..n)
        .map(|_| std::array::from_fn(|_| rng.gen_range(-1.0..1.0)))
        .collect();
    let nn = (0..n)
        .map(|_| {
            let v: [f64; 3] = std::array::from_fn(|_| rng.gen_range(-1.0..1.0));
            let s = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            v.map(|x| x / s)
        })
        .collect();
    Case { bx, src, f, n: nn }
}

fn apply(
    plan: &mut EwaldPlan,
    c: &Case,
    part: EwaldPart,
    targets: Option<&[[f64; 3]]>,
) -> Vec<[f64; 3]> {
    let mut out = vec![[0.0; 3]; targets.map_or(c.src.len(), |t| t.len())];
    let normals = match plan.kernel() {
        KernelKind::Stokeslet => None,
        KernelKind::Stresslet => Some(&c.n[..]),
    };
    plan.apply_part(part, &c.src, &c.f, normals, targets, &mut out)
        .unwrap();
    out
}

fn reference(c: &Case, kind: KernelKind, nt: usize) -> Vec<[f64; 3]> {
    let tg = &c.src[..nt];
    match kind {
        KernelKind::Stokeslet => direct::ewald_stokeslet(&c.bx, &c.src, &c.f, tg).unwrap(),
        KernelKind::Stresslet => direct::ewald_stresslet(&c.bx, &c.src, &c.f, &c.n, tg).unwrap(),
    }
}

/// N = 1e4 uniform points; the reference (converged to ~1e-13, see `direct`) at the first 150 sources,
/// which see all N sources with their own pair skipped. Acceptance: tol/100 <= achieved <= tol.
fn accuracy(l: [f64; 3], kind: KernelKind) {
    accuracy_with(
        l,
        kind,
        WindowKind::ExpSemicircle,
        &[1e-3, 1e-6, 1e-9, 1e-12],
    );
}

fn accuracy_with(l: [f64; 3], kind: KernelKind, window: WindowKind, tols: &[f64]) {
    let c = case(l, 10_000, 11);
    let nt = 150;
    let r = reference(&c, kind, nt);
    for &tol in tols {
        let mut opts = EwaldOptions::new(tol, c.src.len());
        opts.window = window;
        let mut plan = EwaldPlan::new(&c.bx, kind, opts).unwrap();
        assert_eq!(plan.params().window, window);
        let u = apply(&mut plan, &c, EwaldPart::Total, None);
        let e = direct::rms_relative_error(&u[..nt], &r);
        println!(
            "{kind} {l:?} tol {tol:e}: achieved {e:.3e}, predicted {:.3e}",
            plan.params().predicted.total
        );
        assert!(
            e <= tol && e >= tol / 100.0,
            "{kind} {l:?} tol {tol:e}: achieved {e:e}"
        );
    }
}

#[test]
fn accuracy_stokeslet_cube() {
    accuracy([1.0, 1.0, 1.0], KernelKind::Stokeslet);
}

#[test]
fn accuracy_stokeslet_box_1x2x3() {
    accuracy([1.0, 2.0, 3.0], KernelKind::Stokeslet);
}

#[test]
fn accuracy_stresslet_cube() {
    accuracy([1.0, 1.0, 1.0], KernelKind::Stresslet);
}

#[test]
fn accuracy_stresslet_box_1x2x3() {
    accuracy([1.0, 2.0, 3.0], KernelKind::Stresslet);
}

/// The Gaussian window (expert option) meets the same acceptance as the default ES window, with the
/// deconvolution by its (numerically computed) transform: both kernels, cube and 1 x 2 x 3 box.
#[test]
fn accuracy_gaussian_window() {
    for l in [[1.0, 1.0, 1.0], [1.0, 2.0, 3.0]] {
        for kind in [KernelKind::Stokeslet, KernelKind::Stresslet] {
            accuracy_with(l, kind, WindowKind::Gaussian, &[1e-3, 1e-6, 1e-9]);
        }
    }
}

/// The SE k-space part differs from the direct k-space sum over the same modes (all `|n_d| < M_d/2`,
/// `k = 0` dropped) only by the window's aliasing error. A plan for tolerance 1e-13 holds that below
/// 3e-14 of the total (its window estimate, asserted first), so the two agree to 1e-12.
#[test]
fn kspace_part_equals_direct_mode_sum() {
    for (l, kind) in [
        ([1.0, 1.0, 1.0], KernelKind::Stokeslet),
        ([1.0, 2.0, 3.0], KernelKind::Stresslet),
    ] {
        let c = case(l, 500, 12);
        let opts = EwaldOptions::new(1e-13, c.src.len());
        let mut plan = EwaldPlan::new(&c.bx, kind, opts).unwrap();
        assert!(
            plan.params().predicted.window < 3e-14,
            "{:?}",
            plan.params()
        );
        let g = plan.params().grid;
        let p = ClassicalParams {
            xi: plan.xi(),
            r_c: plan.r_c(),
            k_max: None,
            n_max: std::array::from_fn(|d| g[d] as i64 / 2 - 1),
        };
        let u = apply(&mut plan, &c, EwaldPart::Fourier, None);
        let tg = &c.src[..100];
        let r = match kind {
            KernelKind::Stokeslet => {
                direct::ewald_stokeslet_with(&c.bx, &p, EwaldPart::Fourier, &c.src, &c.f, tg)
                    .unwrap()
            }
            KernelKind::Stresslet => {
                direct::ewald_stresslet_with(&c.bx, &p, EwaldPart::Fourier, &c.src, &c.f, &c.n, tg)
                    .unwrap()
            }
        };
        let e = direct::rms_relative_error(&u[..100], &r);
        println!("{kind}: SE k-space vs direct mode sum {e:e}");
        assert!(e < 1e-12, "{kind}: {e:e}");
    }
}

/// Two plans at xi differing by a factor 2 (other parameters chosen for tolerance 1e-9) agree to the sum
/// of their errors, below 2e-9.
#[test]
fn total_is_independent_of_xi() {
    let c = case([1.0, 1.5, 2.0], 3000, 13);
    for kind in [KernelKind::Stokeslet, KernelKind::Stresslet] {
        let auto = EwaldPlan::new(&c.bx, kind, EwaldOptions::new(1e-9, c.src.len())).unwrap();
        let xi = auto.xi();
        let mut res = Vec::new();
        for s in [0.7, 1.4] {
            let mut o = EwaldOptions::new(1e-9, c.src.len());
            o.xi = Some(s * xi);
            let mut plan = EwaldPlan::new(&c.bx, kind, o).unwrap();
            res.push(apply(&mut plan, &c, EwaldPart::Total, None));
        }
        let e = direct::rms_relative_error(&res[0], &res[1]);
        println!("{kind}: xi {:.2} vs {:.2}: {e:e}", 0.7 * xi, 1.4 * xi);
        assert!(e < 2e-9, "{kind}: {e:e}");
    }
}

/// Targets apart from the sources (including one that coincides with a source and one outside the box,
/// wrapped), against the classical sum; and one thread against two, to round-off.
#[test]
fn separate_targets_and_threads() {
    let c = case([1.0, 2.0, 1.5], 2000, 14);
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let mut tg: Vec<[f64; 3]> = (0..60)
        .map(|_| std::array::from_fn(|d| rng.gen_range(0.0..c.bx.lengths[d])))
        .collect();
    tg.push(c.src[3]);
    tg.push([c.src[5][0] + 1.0, c.src[5][1] - 2.0, c.src[5][2] + 3.0]);
    tg.push([-0.3, 5.1, 0.2]);
    for kind in [KernelKind::Stokeslet, KernelKind::Stresslet] {
        let tol = 1e-8;
        let mut plan = EwaldPlan::new(&c.bx, kind, EwaldOptions::new(tol, c.src.len())).unwrap();
        let u = apply(&mut plan, &c, EwaldPart::Total, Some(&tg));
        let r = match kind {
            KernelKind::Stokeslet => direct::ewald_stokeslet(&c.bx, &c.src, &c.f, &tg).unwrap(),
            KernelKind::Stresslet => {
                direct::ewald_stresslet(&c.bx, &c.src, &c.f, &c.n, &tg).unwrap()
            }
        };
        let e = direct::rms_relative_error(&u, &r);
        assert!(e <= tol, "{kind}: {e:e}");
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let u1 = one.install(|| apply(&mut plan, &c, EwaldPart::Total, Some(&tg)));
        let e = direct::rms_relative_error(&u1, &u);
        assert!(e < 1e-14, "{kind}: threads {e:e}");
    }
}

/// The `MeanDipole` convention adds `(8 pi/V) sum_s x_s (n_s . f_s)` to every target.
#[test]
fn stresslet_zero_mode_option() {
    let c = case([1.0, 1.0, 2.0], 300, 16);
    let mut plan =
        EwaldPlan::new(&c.bx, KernelKind::Stresslet, EwaldOptions::new(1e-6, 300)).unwrap();
    let a = apply(&mut plan, &c, EwaldPart::Total, None);
    let mut o = EwaldOptions::new(1e-6, 300);
    o.zero_mode = StressletZeroMode::MeanDipole;
    let mut plan = EwaldPlan::new(&c.bx, KernelKind::Stresslet, o).unwrap();
    let b = apply(&mut plan, &c, EwaldPart::Total, None);
    let mut m = [0.0; 3];
    for s in 0..300 {
        let fnn: f64 = (0..3).map(|d| c.f[s][d] * c.n[s][d]).sum();
        for d in 0..3 {
            m[d] += 8.0 * std::f64::consts::PI / c.bx.volume() * c.src[s][d] * fnn;
        }
    }
    for t in 0..300 {
        for d in 0..3 {
            assert!((b[t][d] - a[t][d] - m[d]).abs() < 1e-12 * (1.0 + m[d].abs()));
        }
    }
}

/// Repeated applies at the same size reuse the plan's buffers.
#[test]
fn apply_reuses_buffers() {
    let c = case([1.0, 1.0, 1.0], 1000, 17);
    let mut plan =
        EwaldPlan::new(&c.bx, KernelKind::Stokeslet, EwaldOptions::new(1e-6, 1000)).unwrap();
    let a = apply(&mut plan, &c, EwaldPart::Total, None);
    let m = plan.memory_bytes();
    let b = apply(&mut plan, &c, EwaldPart::Total, None);
    assert_eq!(m, plan.memory_bytes());
    assert_eq!(a, b);
    let t = plan.timings();
    assert!(
        t.total > 0.0
            && t.real_space > 0.0
            && t.fft > 0.0
            && t.spreading > 0.0
            && t.gathering > 0.0
    );
}

#[test]
fn bad_input_is_refused() {
    let bx = PeriodicBox::cube(1.0).unwrap();
    assert!(matches!(
        PeriodicBox::new([1.0, 0.0, 1.0]),
        Err(FmmError::InvalidParameter { name: "box.L2", .. })
    ));
    let e = EwaldPlan::new(&bx, KernelKind::Stokeslet, EwaldOptions::new(0.0, 10)).unwrap_err();
    assert!(
        matches!(
            e,
            FmmError::InvalidParameter {
                name: "tolerance",
                ..
            }
        ),
        "{e}"
    );
    let mut o = EwaldOptions::new(1e-6, 10);
    o.support = Some(40);
    assert!(matches!(
        EwaldPlan::new(&bx, KernelKind::Stokeslet, o),
        Err(FmmError::InvalidParameter {
            name: "support",
            ..
        })
    ));
    let mut plan = EwaldPlan::new(&bx, KernelKind::Stokeslet, EwaldOptions::new(1e-6, 10)).unwrap();
    let x = vec![[0.5; 3]; 10];
    let mut out = vec![[0.0; 3]; 10];
    assert!(matches!(
        plan.apply_stokeslet(&x, &x[..9], None, &mut out),
        Err(FmmError::LengthMismatch { name: "forces", .. })
    ));
    let mut bad = x.clone();
    bad[4][1] = f64::NAN;
    assert!(matches!(
        plan.apply_stokeslet(&bad, &x, None, &mut out),
        Err(FmmError::NonFinite {
            name: "sources",
            index: 4,
            ..
        })
    ));
    assert!(
        plan.apply_part(EwaldPart::Total, &x, &x, Some(&x), None, &mut out)
            .is_err()
    );
}
