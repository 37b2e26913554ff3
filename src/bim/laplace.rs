//! The triply periodic Laplace Green's function and its gradient, by the classical Ewald sum.
//!
//! `G` solves `lap G(r) = delta(r) - 1/V` in a rectangular box of volume `V`, with zero box mean (the
//! `k = 0` Fourier mode dropped, the convention of the Stokes kernels in [`super::periodic`]). Near its
//! source `G(r) = -1/(4 pi |r|) + G_reg(r)` with `G_reg` smooth, so `Q grad G(x - c)` is the flow of a point
//! source of volume flux `Q` at `c` together with the uniform compensating sink `-Q/V` that periodicity
//! demands. The Ewald split (Ewald 1921; e.g. Hasimoto 1959 for the Stokes analogue) with splitting
//! parameter `xi` is
//!
//! ```text
//! G(r) = -(1/(4 pi)) sum_p erfc(xi |r + p|)/|r + p|
//!        - (1/V) sum_{k != 0} e^{-k^2/(4 xi^2)}/k^2 cos(k . r) + 1/(4 xi^2 V),
//! grad G(r) = (1/(4 pi)) sum_p [erfc(xi s)/s^3 + (2 xi/sqrt(pi)) e^{-xi^2 s^2}/s^2] (r + p)  (s = |r + p|)
//!        + (1/V) sum_{k != 0} e^{-k^2/(4 xi^2)}/k^2 k sin(k . r),
//! ```
//!
//! over lattice vectors `p` and wave vectors `k = 2 pi (n_1/L_1, n_2/L_2, n_3/L_3)`. The constant
//! `1/(4 xi^2 V)` removes the box mean of the real-space part (`int erfc(xi r)/r dV = pi/xi^2`), so the
//! total is independent of `xi`. Truncation: real space at `xi r_c = 6` (`erfc(6) = 2e-17`), Fourier space
//! at `k_c = 12 xi` (`e^{-36} = 2e-16`), which converges both parts to ~1e-14 relative to `1/L`; rounding
//! of the ~10^3 terms leaves ~1e-13 (tests: `xi` independence to 1e-12). With `xi = 2/V^(1/3)` an
//! evaluation costs about 700 images and 300 half-space modes, meant for few sources times many targets.
//!
//! At `r = 0` (modulo the box) the singular image is left out: [`PeriodicLaplace::green`] then returns the
//! regular part `G_reg(0)` and [`PeriodicLaplace::gradient`] returns `grad G_reg(0)` (zero by symmetry).

use super::error::{BimError, Result};
use hemobim_fmm::PeriodicBox;
use hemobim_fmm::kernels::special::erfc_and_gaussian;
use std::f64::consts::PI;

/// `xi r_c` of the real-space truncation.
const REAL_CUTOFF: f64 = 6.0;
/// `k_c/xi` of the Fourier-space truncation.
const FOURIER_CUTOFF: f64 = 12.0;
/// Separations below this fraction of the shortest box side count as coincident with the source.
const COINCIDENT_FRACTION: f64 = 1e-12;

/// The periodic Laplace Green's function of a box (`lap G = delta - 1/V`, zero mean), Ewald-summed with
/// its Fourier modes tabulated once.
#[derive(Clone, Debug)]
pub struct PeriodicLaplace {
    bx: PeriodicBox,
    xi: f64,
    r_c: f64,
    nimg: [i64; 3],
    /// Half-space modes `k` with the weight `2 e^{-k^2/(4 xi^2)}/(k^2 V)` (the factor 2 for `-k`).
    modes: Vec<([f64; 3], f64)>,
}

impl PeriodicLaplace {
    /// The Green's function of box `bx`, with `xi = 2/V^(1/3)` (images and modes balanced for one
    /// evaluation).
    pub fn new(bx: PeriodicBox) -> Result<Self> {
        bx.validate()
            .map_err(|e| BimError::invalid("box", format!("{:?}", bx.lengths), e.to_string()))?;
        Self::with_xi(bx, 2.0 / bx.volume().cbrt())
    }

    /// The Green's function of box `bx` with an explicit Ewald splitting parameter `xi` (1/length, positive;
    /// the result does not depend on it beyond rounding). `xi` must lie in `[0.5, 8]/V^(1/3)` so that the
    /// sums stay short.
    pub fn with_xi(bx: PeriodicBox, xi: f64) -> Result<Self> {
        bx.validate()
            .map_err(|e| BimError::invalid("box", format!("{:?}", bx.lengths), e.to_string()))?;
        let scale = bx.volume().cbrt();
        if !(xi.is_finite() && (0.5..=8.0).contains(&(xi * scale))) {
            return Err(BimError::invalid(
                "xi",
                xi,
                format!(
                    "an Ewald parameter in [0.5, 8]/V^(1/3) = [{}, {}]",
                    0.5 / scale,
                    8.0 / scale
                ),
            ));
        }
        let l = bx.lengths;
        let v = bx.volume();
        let r_c = REAL_CUTOFF / xi;
        let nimg = std::array::from_fn(|d| ((r_c + 0.5 * l[d]) / l[d]).ceil() as i64);
        let k_c = FOURIER_CUTOFF * xi;
        let nk: [i64; 3] = std::array::from_fn(|d| (k_c * l[d] / (2.0 * PI)).ceil() as i64);
        let mut modes = Vec::new();
        for a in -nk[0]..=nk[0] {
            for b in -nk[1]..=nk[1] {
                for c in -nk[2]..=nk[2] {
                    // Half space: the first non-zero index positive.
                    let first = if a != 0 {
                        a
                    } else if b != 0 {
                        b
                    } else {
                        c
                    };
                    if first <= 0 {
                        continue;
                    }
                    let k = bx.wave_vector([a, b, c]);
                    let k2 = k[0] * k[0] + k[1] * k[1] + k[2] * k[2];
                    if k2 > k_c * k_c {
                        continue;
                    }
                    modes.push((k, 2.0 * (-k2 / (4.0 * xi * xi)).exp() / (k2 * v)));
                }
            }
        }
        Ok(Self {
            bx,
            xi,
            r_c,
            nimg,
            modes,
        })
    }

    /// The box.
    pub fn periodic_box(&self) -> &PeriodicBox {
        &self.bx
    }

    /// `G(r)` (units 1/length); at `r = 0` modulo the box, the regular part `G_reg(0)`.
    pub fn green(&self, r: [f64; 3]) -> f64 {
        let r0 = self.bx.min_image(r);
        let mut g = 1.0 / (4.0 * self.xi * self.xi * self.bx.volume());
        let mut real = 0.0;
        let coincident = COINCIDENT_FRACTION * self.bx.min_length();
        self.for_images(r0, |_, s| {
            if s <= coincident {
                // lim_{s -> 0} (erfc(xi s) - 1)/s = -2 xi/sqrt(pi).
                real -= 2.0 * self.xi / PI.sqrt();
            } else {
                real += erfc_and_gaussian(self.xi * s).0 / s;
            }
        });
        g -= real / (4.0 * PI);
        for (k, w) in &self.modes {
            g -= w * (k[0] * r0[0] + k[1] * r0[1] + k[2] * r0[2]).cos();
        }
        g
    }

    /// `grad G(r)` (units 1/length^2), the gradient with respect to `r`; at `r = 0` modulo the box, the
    /// gradient of the regular part.
    pub fn gradient(&self, r: [f64; 3]) -> [f64; 3] {
        let r0 = self.bx.min_image(r);
        let mut g = [0.0; 3];
        let coincident = COINCIDENT_FRACTION * self.bx.min_length();
        let c = 2.0 * self.xi / PI.sqrt();
        self.for_images(r0, |ri, s| {
            if s > coincident {
                let (erfc, gauss) = erfc_and_gaussian(self.xi * s);
                let f = (erfc / s + c * gauss) / (s * s * 4.0 * PI);
                for d in 0..3 {
                    g[d] += f * ri[d];
                }
            }
        });
        for (k, w) in &self.modes {
            let s = w * (k[0] * r0[0] + k[1] * r0[1] + k[2] * r0[2]).sin();
            for d in 0..3 {
                g[d] += s * k[d];
            }
        }
        g
    }

    fn for_images(&self, r0: [f64; 3], mut f: impl FnMut([f64; 3], f64)) {
        let l = self.bx.lengths;
        let rc2 = self.r_c * self.r_c;
        let n = self.nimg;
        for i in -n[0]..=n[0] {
            for j in -n[1]..=n[1] {
                for k in -n[2]..=n[2] {
                    let r = [
                        r0[0] + i as f64 * l[0],
                        r0[1] + j as f64 * l[1],
                        r0[2] + k as f64 * l[2],
                    ];
                    let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
                    if r2 < rc2 {
                        f(r, r2.sqrt());
                    }
                }
            }
        }
    }

    /// The potential flow `u(x) = sum_s Q_s grad G(x - c_s)` of point sources of volume flux `Q_s` at `c_s`
    /// with their uniform compensating sink `-(sum_s Q_s)/V` (velocity, units of `Q`/length^2), at each
    /// target. A target on a source (modulo the box) gets that source's regular part only.
    pub fn point_source_velocity(
        &self,
        sources: &[([f64; 3], f64)],
        targets: &[[f64; 3]],
    ) -> Vec<[f64; 3]> {
        use rayon::prelude::*;
        targets
            .par_iter()
            .map(|&x| {
                let mut u = [0.0; 3];
                for &(c, q) in sources {
                    let g = self.gradient([x[0] - c[0], x[1] - c[1], x[2] - c[2]]);
                    for d in 0..3 {
                        u[d] += q * g[d];
                    }
                }
                u
            })
            .collect()
    }
}

/// The free-space Laplace Green's function `-1/(4 pi |r|)` (`lap G = delta`), units 1/length.
pub fn free_space_green(r: [f64; 3]) -> f64 {
    -1.0 / (4.0 * PI * (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt())
}

/// The gradient `r/(4 pi |r|^3)` of [`free_space_green`], units 1/length^2.
pub fn free_space_gradient(r: [f64; 3]) -> [f64; 3] {
    let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    let c = 1.0 / (4.0 * PI * r2 * r2.sqrt());
    r.map(|x| c * x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_points(bx: &PeriodicBox, n: usize, seed: u64) -> Vec<[f64; 3]> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| std::array::from_fn(|d| rng.gen_range(-0.5..0.5) * bx.lengths[d]))
            .collect()
    }

    #[test]
    fn independent_of_the_splitting_parameter() {
        // The Ewald total does not depend on xi; both truncations are at ~1e-14 of 1/L, rounding of the
        // ~10^3 terms ~1e-13, so two xi agree to 1e-12 relative to 1/L (G) and 1/L^2 (grad G).
        let bx = PeriodicBox::new([1.0, 1.3, 0.8]).unwrap();
        let s = bx.volume().cbrt();
        let a = PeriodicLaplace::with_xi(bx, 1.5 / s).unwrap();
        let b = PeriodicLaplace::with_xi(bx, 4.0 / s).unwrap();
        for r in random_points(&bx, 50, 1).into_iter().chain([[0.0; 3]]) {
            assert!(
                (a.green(r) - b.green(r)).abs() < 1e-12 / s,
                "G at {r:?}: {} vs {}",
                a.green(r),
                b.green(r)
            );
            let (ga, gb) = (a.gradient(r), b.gradient(r));
            for d in 0..3 {
                assert!((ga[d] - gb[d]).abs() < 1e-12 / (s * s), "grad G at {r:?}");
            }
        }
    }

    #[test]
    fn symmetric_and_lattice_periodic() {
        // G is even and grad G odd (the box is symmetric under r -> -r), both periodic, and the mean of G
        // over the box is zero (k = 0 dropped): the midpoint rule on a 24^3 grid is exact for the Fourier
        // modes below 24 per side and the others carry e^{-k^2/(4 xi^2)} < 1e-14, but the 1/r singularity
        // makes the grid sum converge only as h^2 -> bound 2e-3/L.
        let bx = PeriodicBox::new([1.0, 1.3, 0.8]).unwrap();
        let g = PeriodicLaplace::new(bx).unwrap();
        for r in random_points(&bx, 30, 2) {
            let m = r.map(|c| -c);
            assert!((g.green(r) - g.green(m)).abs() < 1e-13);
            let shifted = [r[0] + 2.0, r[1] - 1.3, r[2] + 3.0 * 0.8];
            assert!((g.green(r) - g.green(shifted)).abs() < 1e-12);
            let (a, b, c) = (g.gradient(r), g.gradient(m), g.gradient(shifted));
            for d in 0..3 {
                assert!((a[d] + b[d]).abs() < 1e-12);
                assert!((a[d] - c[d]).abs() < 1e-11);
            }
        }
        assert!(g.gradient([0.0; 3]).iter().all(|c| c.abs() < 1e-12));
        let n = 24;
        let mut mean = 0.0;
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    let r = [
                        (i as f64 + 0.37) / n as f64 * 1.0,
                        (j as f64 + 0.37) / n as f64 * 1.3,
                        (k as f64 + 0.37) / n as f64 * 0.8,
                    ];
                    mean += g.green(r);
                }
            }
        }
        mean /= (n * n * n) as f64;
        assert!(mean.abs() < 2e-3, "box mean of G = {mean}");
    }

    #[test]
    fn laplacian_is_minus_one_over_v_away_from_the_source() {
        // lap G = div grad G = -1/V off the source. Fourth-order central differences of the analytic
        // gradient with h = 1e-3 L: truncation h^4 |d^5 G|/30 ~ 1e-12 |r|^-6 and rounding
        // ~ 1e-16 |grad G|/h ~ 1e-12; at |r| >= 0.2 L both are below 1e-6 of 1/V.
        // The gradient itself is checked against differences of G the same way.
        let bx = PeriodicBox::new([1.0, 1.3, 0.8]).unwrap();
        let v = bx.volume();
        let g = PeriodicLaplace::new(bx).unwrap();
        let h = 1e-3;
        let d4 = |f: &dyn Fn(f64) -> f64| {
            (8.0 * (f(h) - f(-h)) - (f(2.0 * h) - f(-2.0 * h))) / (12.0 * h)
        };
        let mut n = 0;
        for r in random_points(&bx, 60, 3) {
            let norm = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
            if norm < 0.2 {
                continue;
            }
            n += 1;
            let mut lap = 0.0;
            let grad = g.gradient(r);
            for d in 0..3 {
                let at = |t: f64| {
                    let mut x = r;
                    x[d] += t;
                    x
                };
                lap += d4(&|t| g.gradient(at(t))[d]);
                let fd = d4(&|t| g.green(at(t)));
                assert!(
                    (fd - grad[d]).abs() < 1e-8,
                    "grad G at {r:?}: {} vs {fd}",
                    grad[d]
                );
            }
            assert!(
                (lap + 1.0 / v).abs() < 1e-6 / v,
                "lap G at {r:?} = {lap}, expected {}",
                -1.0 / v
            );
        }
        assert!(n > 20);
    }

    #[test]
    fn free_space_limit() {
        // Near its source, G - (-1/(4 pi r)) is smooth: in a cube the cubic symmetry makes the Hessian of
        // G_reg at 0 isotropic, lap G_reg = -1/V, so grad G(r) = r/(4 pi r^3) - r/(3 V) + O(r^3/L^5) (the
        // next term is a cubic harmonic of order 3, ~ r^3/L^5 with an O(1) coefficient). At r ~ 1e-2 L the
        // remainder is ~(r/L)^2 ~ 1e-4 relative to r/(3V), below the 1e-3 allowed here.
        let l = 2.0;
        let bx = PeriodicBox::cube(l).unwrap();
        let v = bx.volume();
        let g = PeriodicLaplace::new(bx).unwrap();
        let r = [0.011, -0.007, 0.013];
        let gr = g.gradient(r);
        let fr = free_space_gradient(r);
        for d in 0..3 {
            let expect = fr[d] - r[d] / (3.0 * v);
            assert!(
                (gr[d] - expect).abs() < 1e-3 * (r[d] / (3.0 * v)).abs(),
                "{d}: {} vs {expect}",
                gr[d]
            );
        }
        // As the box grows at fixed r, grad G tends to the free-space gradient; the difference r/(3V)
        // shrinks like L^-3.
        let r = [0.3, -0.2, 0.4];
        for l in [10.0, 40.0] {
            let g = PeriodicLaplace::new(PeriodicBox::cube(l).unwrap()).unwrap();
            let gr = g.gradient(r);
            let fr = free_space_gradient(r);
            let nr = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
            for d in 0..3 {
                assert!(
                    (gr[d] - fr[d]).abs() < 1.01 * nr / (3.0 * l * l * l),
                    "L = {l}, {d}: {} vs {}",
                    gr[d],
                    fr[d]
                );
            }
        }
    }

    #[test]
    fn bad_parameters_are_refused() {
        let bx = PeriodicBox::cube(1.0).unwrap();
        let e = PeriodicLaplace::with_xi(bx, 100.0).unwrap_err().to_string();
        assert!(e.contains("xi") && e.contains("100"), "{e}");
        let bad = PeriodicBox {
            lengths: [1.0, -1.0, 1.0],
        };
        let e = PeriodicLaplace::new(bad).unwrap_err().to_string();
        assert!(e.contains("box"), "{e}");
    }
}
