//! Kernel tests: symmetry, divergence (finite differences), the Ewald split against the whole
//! (total independent of xi), Hasimoto's lattice constant and the free-space limit.
#![allow(clippy::needless_range_loop)] // index loops read as the tensor formulas

use hemobim_fmm::PeriodicBox;
use hemobim_fmm::direct::{self, ClassicalParams, EwaldPart, PeriodicGreen};
use hemobim_fmm::kernels::{stokeslet, stresslet};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn rand_vec(rng: &mut ChaCha8Rng, s: f64) -> [f64; 3] {
    [
        rng.gen_range(-s..s),
        rng.gen_range(-s..s),
        rng.gen_range(-s..s),
    ]
}

fn maxabs3(a: &[[f64; 3]; 3]) -> f64 {
    a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()))
}

#[test]
fn tensors_are_symmetric_and_odd() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..50 {
        let r = rand_vec(&mut rng, 1.0);
        let xi = rng.gen_range(0.5..5.0);
        for s in [
            stokeslet::free_space(r),
            stokeslet::real_space(r, xi),
            stokeslet::fourier(r, xi),
        ] {
            for i in 0..3 {
                for j in 0..3 {
                    assert!((s[i][j] - s[j][i]).abs() <= 1e-15 * maxabs3(&s));
                }
            }
        }
        let neg = [-r[0], -r[1], -r[2]];
        for (t, tn) in [
            (stresslet::free_space(r), stresslet::free_space(neg)),
            (stresslet::real_space(r, xi), stresslet::real_space(neg, xi)),
            (stresslet::fourier(r, xi), stresslet::fourier(neg, xi)),
        ] {
            let m = t
                .iter()
                .flatten()
                .flatten()
                .fold(0.0f64, |m, v| m.max(v.abs()));
            for i in 0..3 {
                for j in 0..3 {
                    for k in 0..3 {
                        // fully symmetric and odd, to round-off
                        assert!((t[i][j][k] - t[j][i][k]).abs() <= 1e-14 * m);
                        assert!((t[i][j][k] - t[k][j][i]).abs() <= 1e-14 * m);
                        assert!((t[i][j][k] + tn[i][j][k]).abs() <= 1e-14 * m);
                    }
                }
            }
        }
    }
}

#[test]
fn apply_forms_match_tensors() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for _ in 0..20 {
        let r = rand_vec(&mut rng, 1.0);
        let f = rand_vec(&mut rng, 1.0);
        let n = rand_vec(&mut rng, 1.0);
        let xi = 2.0;
        let s = stokeslet::real_space(r, xi);
        let u = stokeslet::real_space_apply(r, xi, f);
        let t = stresslet::real_space(r, xi);
        let w = stresslet::real_space_apply(r, xi, f, n);
        let q = stresslet::symmetric_dipole(f, n);
        let tf = stresslet::fourier(r, xi);
        let wf = stresslet::fourier_apply_sym(r, xi, q);
        for i in 0..3 {
            let si: f64 = (0..3).map(|j| s[i][j] * f[j]).sum();
            let ti: f64 = (0..3)
                .flat_map(|j| (0..3).map(move |k| (j, k)))
                .map(|(j, k)| t[i][j][k] * f[j] * n[k])
                .sum();
            let tfi: f64 = (0..3)
                .flat_map(|j| (0..3).map(move |k| (j, k)))
                .map(|(j, k)| tf[i][j][k] * f[j] * n[k])
                .sum();
            assert!((si - u[i]).abs() < 1e-12 * (1.0 + si.abs()));
            assert!((ti - w[i]).abs() < 1e-12 * (1.0 + ti.abs()));
            assert!((tfi - wf[i]).abs() < 1e-12 * (1.0 + tfi.abs()));
        }
    }
}

/// Central differences with step h have error h^2/6 |f'''|; at |r| ~ 0.5 and h = 1e-4 that is ~1e-8 of
/// the kernel's scale, so 1e-6 relative is a safe bound.
fn divergence<F: Fn([f64; 3]) -> [f64; 3]>(f: F, r: [f64; 3], h: f64) -> f64 {
    let mut d = 0.0;
    for i in 0..3 {
        let mut a = r;
        let mut b = r;
        a[i] += h;
        b[i] -= h;
        d += (f(a)[i] - f(b)[i]) / (2.0 * h);
    }
    d
}

#[test]
fn free_space_kernels_are_divergence_free() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..20 {
        let mut r = rand_vec(&mut rng, 1.0);
        r[0] += 1.0;
        let f = rand_vec(&mut rng, 1.0);
        let n = rand_vec(&mut rng, 1.0);
        let rn = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
        let d = divergence(|x| stokeslet::free_space_apply(x, f), r, 1e-4);
        assert!(d.abs() < 1e-6 / (rn * rn), "div S f = {d}");
        let d = divergence(|x| stresslet::free_space_apply(x, f, n), r, 1e-4);
        assert!(d.abs() < 1e-6 / (rn * rn * rn), "div T fn = {d}");
    }
}

/// The periodic Stokeslet is divergence-free; the periodic stresslet (k = 0 dropped) has
/// `d_i T_ijk = 8 pi delta_jk / V` away from its source (the uniform sink of the dropped mode).
#[test]
fn periodic_kernels_divergence() {
    let bx = PeriodicBox::new([1.0, 1.3, 0.8]).unwrap();
    let g = PeriodicGreen::new(&bx).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let v = bx.volume();
    for _ in 0..5 {
        let r = [
            rng.gen_range(0.2..0.4),
            rng.gen_range(0.2..0.5),
            rng.gen_range(0.2..0.3),
        ];
        let f = rand_vec(&mut rng, 1.0);
        let n = rand_vec(&mut rng, 1.0);
        let su = |x: [f64; 3]| {
            let s = g.stokeslet(x);
            std::array::from_fn(|i| (0..3).map(|j| s[i][j] * f[j]).sum())
        };
        let tu = |x: [f64; 3]| {
            let t = g.stresslet(x);
            std::array::from_fn(|i| {
                (0..3)
                    .flat_map(|j| (0..3).map(move |k| (j, k)))
                    .map(|(j, k)| t[i][j][k] * f[j] * n[k])
                    .sum()
            })
        };
        let d = divergence(su, r, 1e-4);
        assert!(d.abs() < 1e-6 * 50.0, "div S^per f = {d}");
        let fdotn = f[0] * n[0] + f[1] * n[1] + f[2] * n[2];
        let expect = 8.0 * std::f64::consts::PI * fdotn / v;
        let d = divergence(tu, r, 1e-4);
        assert!(
            (d - expect).abs() < 1e-6 * 100.0,
            "div T^per fn = {d}, expected {expect}"
        );
    }
}

/// The Ewald sum does not depend on the split: real + Fourier = the whole lattice sum. Two xi differing
/// by a factor 2.5, each converged to ~1e-13, must agree to 1e-12 relative.
#[test]
fn ewald_total_is_independent_of_xi() {
    let bx = PeriodicBox::new([1.0, 2.0, 3.0]).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let n = 40;
    let src: Vec<[f64; 3]> = (0..n)
        .map(|_| std::array::from_fn(|d| rng.gen_range(0.0..bx.lengths[d])))
        .collect();
    let f: Vec<[f64; 3]> = (0..n).map(|_| rand_vec(&mut rng, 1.0)).collect();
    let nn: Vec<[f64; 3]> = (0..n).map(|_| rand_vec(&mut rng, 1.0)).collect();
    let mut tgt: Vec<[f64; 3]> = (0..10)
        .map(|_| std::array::from_fn(|d| rng.gen_range(0.0..bx.lengths[d])))
        .collect();
    tgt.extend_from_slice(&src[..5]);
    {
        let xi = (1.2, 3.0);
        let pa = ClassicalParams::from_xi(&bx, xi.0);
        let pb = ClassicalParams::from_xi(&bx, xi.1);
        let a = direct::ewald_stokeslet_with(&bx, &pa, EwaldPart::Total, &src, &f, &tgt).unwrap();
        let b = direct::ewald_stokeslet_with(&bx, &pb, EwaldPart::Total, &src, &f, &tgt).unwrap();
        let e = direct::rms_relative_error(&a, &b);
        assert!(e < 1e-12, "stokeslet xi dependence {e}");
        let a =
            direct::ewald_stresslet_with(&bx, &pa, EwaldPart::Total, &src, &f, &nn, &tgt).unwrap();
        let b =
            direct::ewald_stresslet_with(&bx, &pb, EwaldPart::Total, &src, &f, &nn, &tgt).unwrap();
        let e = direct::rms_relative_error(&a, &b);
        assert!(e < 1e-12, "stresslet xi dependence {e}");
    }
}

/// The pointwise Green's tensor agrees with the classical sum over one source.
#[test]
fn pointwise_green_matches_sum() {
    let bx = PeriodicBox::new([1.0, 1.5, 2.0]).unwrap();
    let g = PeriodicGreen::new(&bx).unwrap();
    let src = [[0.1, 0.2, 0.3]];
    let f = [[0.3, -0.5, 0.7]];
    let n = [[0.6, 0.0, -0.8]];
    let tgt = [[0.7, 1.1, 1.9], [0.1, 0.2, 0.3]];
    let us = direct::ewald_stokeslet(&bx, &src, &f, &tgt).unwrap();
    let ut = direct::ewald_stresslet(&bx, &src, &f, &n, &tgt).unwrap();
    for (t, x) in tgt.iter().enumerate() {
        let r = [x[0] - src[0][0], x[1] - src[0][1], x[2] - src[0][2]];
        let s = g.stokeslet(r);
        let tt = g.stresslet(r);
        for i in 0..3 {
            let a: f64 = (0..3).map(|j| s[i][j] * f[0][j]).sum();
            let b: f64 = (0..3)
                .flat_map(|j| (0..3).map(move |k| (j, k)))
                .map(|(j, k)| tt[i][j][k] * f[0][j] * n[0][k])
                .sum();
            assert!((a - us[t][i]).abs() < 1e-12, "{a} vs {}", us[t][i]);
            assert!((b - ut[t][i]).abs() < 1e-12, "{b} vs {}", ut[t][i]);
        }
    }
}

/// Hasimoto (1959): the drag on a simple cubic array, 1/K = 1 - 1.7601 c + ..., c = phi^(1/3), fixes the
/// regular part of the periodic Stokeslet at its source: `S^per(r) - S(r) -> r0 I` with
/// `(3/4) a r0 = -1.7601 (4 pi/3)^(1/3) a/L`. 1.7601 has 5 digits, hence 1e-4. Near the source,
/// `S^per(r) - S(r) - r0 I = O(r^2/L^3)`, so at `r = 1e-3 L` the free-space limit holds to 1e-5 of `r0`.
#[test]
fn hasimoto_constant_and_free_space_limit() {
    let l = 2.0;
    let bx = PeriodicBox::cube(l).unwrap();
    let g = PeriodicGreen::new(&bx).unwrap();
    let r0 = -1.7601 * (4.0 * std::f64::consts::PI / 3.0f64).cbrt() * 4.0 / 3.0 / l;
    let s0 = g.stokeslet([0.0; 3]);
    for i in 0..3 {
        assert!(
            (s0[i][i] - r0).abs() < 1e-4 * r0.abs(),
            "{} vs {r0}",
            s0[i][i]
        );
        for j in 0..3 {
            if i != j {
                assert!(s0[i][j].abs() < 1e-12);
            }
        }
    }
    let r = [1e-3 * l * 0.6, 1e-3 * l * 0.8, 0.0];
    let sp = g.stokeslet(r);
    let sf = stokeslet::free_space(r);
    for i in 0..3 {
        for j in 0..3 {
            let d = sp[i][j] - sf[i][j] - if i == j { s0[i][i] } else { 0.0 };
            assert!(d.abs() < 1e-5 * r0.abs(), "({i},{j}) {d}");
        }
    }
    // the stresslet's regular part vanishes at the source (odd lattice sum)
    let t0 = g.stresslet([0.0; 3]);
    assert!(t0.iter().flatten().flatten().all(|v| v.abs() < 1e-12));
}

/// Free-space sums: coincident pairs skipped, values as the pair kernels.
#[test]
fn free_space_sums() {
    let src = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
    let f = [[1.0, 2.0, 3.0], [0.0, 1.0, 0.0]];
    let n = [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]];
    let tgt = [[0.0, 0.0, 0.0]];
    let u = direct::free_space_stokeslet(&src, &f, &tgt).unwrap();
    // S(-e_x) e_y = e_y/1
    assert!((u[0][1] - 1.0).abs() < 1e-15 && u[0][0].abs() < 1e-15);
    let w = direct::free_space_stresslet(&src, &f, &n, &tgt).unwrap();
    // T(-e_x) e_y e_x: r.f = 0 -> 0
    assert!(w[0].iter().all(|v| v.abs() < 1e-15));
    assert!(direct::free_space_stokeslet(&src, &f[..1], &tgt).is_err());
    assert!(direct::free_space_stokeslet(&[[f64::NAN, 0.0, 0.0]], &f[..1], &tgt).is_err());
}
