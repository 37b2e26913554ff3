//! A fast `erfc` for the real-space kernels: `erfc(x) = e^{-x^2} erfcx(x)`, with the scaled function
//! `erfcx` tabulated once as piecewise polynomials (degree 11 on 32 intervals of width 1/4 on `[0, 8)`,
//! interpolated at Chebyshev nodes from `libm::erfc`, evaluated by Clenshaw's recurrence). The result agrees with `libm::erfc` to
//! 2e-15 relative (test `matches_libm`; interpolation and rounding of the coefficients), times `1 + x^2`
//! for the rounding of `e^{-x^2}`. Outside `[0, 8)` it defers to `libm::erfc`.

use std::sync::OnceLock;

const WIDTH: f64 = 0.25;
const INTERVALS: usize = 32;
const DEGREE: usize = 11;

fn table() -> &'static [[f64; DEGREE + 1]; INTERVALS] {
    static T: OnceLock<[[f64; DEGREE + 1]; INTERVALS]> = OnceLock::new();
    T.get_or_init(|| {
        let mut t = [[0.0; DEGREE + 1]; INTERVALS];
        let n = DEGREE + 1;
        for (i, row) in t.iter_mut().enumerate() {
            let c0 = (i as f64 + 0.5) * WIDTH;
            // Chebyshev coefficients of erfcx(c0 + u WIDTH/2), u in [-1, 1]
            let vals: Vec<f64> = (0..n)
                .map(|j| {
                    let u = (std::f64::consts::PI * (j as f64 + 0.5) / n as f64).cos();
                    let x = c0 + 0.5 * WIDTH * u;
                    libm::erfc(x) * (x * x).exp()
                })
                .collect();
            let mut cheb = vec![0.0; n];
            for (k, ck) in cheb.iter_mut().enumerate() {
                let mut s = 0.0;
                for (j, v) in vals.iter().enumerate() {
                    s += v * (std::f64::consts::PI * k as f64 * (j as f64 + 0.5) / n as f64).cos();
                }
                *ck = s * 2.0 / n as f64;
            }
            cheb[0] *= 0.5;
            row.copy_from_slice(&cheb);
        }
        t
    })
}

/// `erfcx(x) = e^{x^2} erfc(x)` for `x` in `[0, 8)`; outside, from `libm::erfc`.
#[inline]
pub fn erfcx(x: f64) -> f64 {
    if (0.0..8.0).contains(&x) {
        let t = table();
        let i = ((x / WIDTH) as usize).min(INTERVALS - 1);
        let u = (x - (i as f64 + 0.5) * WIDTH) * (2.0 / WIDTH);
        let c = &t[i];
        // Clenshaw recurrence for sum_k c_k T_k(u)
        let (mut b1, mut b2) = (0.0, 0.0);
        let u2 = 2.0 * u;
        for k in (1..=DEGREE).rev() {
            let b0 = c[k] + u2 * b1 - b2;
            b2 = b1;
            b1 = b0;
        }
        c[0] + u * b1 - b2
    } else {
        libm::erfc(x) * (x * x).exp()
    }
}

/// `erfc(x)` and `e^{-x^2}`, sharing one exponential.
#[inline]
pub fn erfc_and_gaussian(x: f64) -> (f64, f64) {
    let g = (-x * x).exp();
    if (0.0..8.0).contains(&x) {
        (g * erfcx(x), g)
    } else {
        (libm::erfc(x), g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_libm() {
        let mut worst: f64 = 0.0;
        for i in 0..200_000 {
            let x = i as f64 * 8.5 / 200_000.0;
            let (e, _) = erfc_and_gaussian(x);
            let r = libm::erfc(x);
            // the rounding of e^{-x^2} gives ~x^2 ulp; allow 8 ulp (1 + x^2)
            let rel = (e - r).abs() / r / (1.0 + x * x);
            worst = worst.max(rel);
        }
        assert!(worst < 8.0 * f64::EPSILON, "worst {worst:e}");
    }
}
