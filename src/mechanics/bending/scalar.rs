//! Scalars for exact differentiation of the discrete bending energies (methods A and B).
//!
//! The energies are written once, generic over [`Real`], and evaluated either with `f64` (the energy) or with
//! the forward-mode dual number [`Dual`] (the energy and its exact gradient with respect to up to `N` seeded
//! coordinates). Forward-mode automatic differentiation applies the chain rule to every elementary
//! operation, so the gradient is exact up to round-off: no finite-difference step is involved.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// The arithmetic the generic energy kernels need: a field with `sqrt` and `atan2`.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Mul<f64, Output = Self>
{
    /// The constant `c` (zero derivative).
    fn cst(c: f64) -> Self;
    /// The value part (the `f64` itself, or the dual number's real part).
    fn val(self) -> f64;
    /// The square root.
    fn sqrt(self) -> Self;
    /// The four-quadrant arctangent `atan2(self, x)` in radians.
    fn atan2(self, x: Self) -> Self;
}

impl Real for f64 {
    #[inline]
    fn cst(c: f64) -> Self {
        c
    }
    #[inline]
    fn val(self) -> f64 {
        self
    }
    #[inline]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        f64::atan2(self, x)
    }
}

/// A forward-mode dual number `v + sum_k d_k eps_k` carrying the value and its partial derivatives with
/// respect to `N` seeded variables.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const N: usize> {
    /// Value.
    pub v: f64,
    /// Partial derivatives with respect to the seeded variables.
    pub d: [f64; N],
}

impl<const N: usize> Dual<N> {
    /// The variable number `k` (derivative 1 in slot `k`) with value `v`; `k >= N` gives a constant.
    #[inline]
    pub fn var(v: f64, k: usize) -> Self {
        let mut d = [0.0; N];
        if k < N {
            d[k] = 1.0;
        }
        Self { v, d }
    }

    /// The dual number with value `v` and derivative `a.d * da + b.d * db` (chain rule of a binary
    /// operation with partial derivatives `da`, `db`).
    #[inline]
    fn chain(v: f64, a: &Self, da: f64, b: &Self, db: f64) -> Self {
        let mut d = [0.0; N];
        for ((x, ya), yb) in d.iter_mut().zip(a.d).zip(b.d) {
            *x = ya * da + yb * db;
        }
        Self { v, d }
    }

    #[inline]
    fn unary(v: f64, a: &Self, da: f64) -> Self {
        let mut d = a.d;
        for x in &mut d {
            *x *= da;
        }
        Self { v, d }
    }
}

impl<const N: usize> Add for Dual<N> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Self::chain(self.v + o.v, &self, 1.0, &o, 1.0)
    }
}

impl<const N: usize> Sub for Dual<N> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Self::chain(self.v - o.v, &self, 1.0, &o, -1.0)
    }
}

impl<const N: usize> Mul for Dual<N> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        Self::chain(self.v * o.v, &self, o.v, &o, self.v)
    }
}

impl<const N: usize> Div for Dual<N> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        let q = self.v / o.v;
        Self::chain(q, &self, 1.0 / o.v, &o, -q / o.v)
    }
}

impl<const N: usize> Neg for Dual<N> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self::unary(-self.v, &self, -1.0)
    }
}

impl<const N: usize> Mul<f64> for Dual<N> {
    type Output = Self;
    #[inline]
    fn mul(self, c: f64) -> Self {
        Self::unary(self.v * c, &self, c)
    }
}

impl<const N: usize> Real for Dual<N> {
    #[inline]
    fn cst(c: f64) -> Self {
        Self { v: c, d: [0.0; N] }
    }
    #[inline]
    fn val(self) -> f64 {
        self.v
    }
    #[inline]
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        Self::unary(s, &self, 0.5 / s)
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        // d atan2(y, x) = (x dy - y dx) / (x^2 + y^2)
        let r2 = self.v * self.v + x.v * x.v;
        Self::chain(self.v.atan2(x.v), &self, x.v / r2, &x, -self.v / r2)
    }
}

/// A 3-vector of generic scalars.
pub(crate) type V3<T> = [T; 3];

#[inline]
pub(crate) fn sub3<T: Real>(a: V3<T>, b: V3<T>) -> V3<T> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
pub(crate) fn add3<T: Real>(a: V3<T>, b: V3<T>) -> V3<T> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline]
pub(crate) fn scale3<T: Real>(a: V3<T>, s: T) -> V3<T> {
    [a[0] * s, a[1] * s, a[2] * s]
}

#[inline]
pub(crate) fn dot3<T: Real>(a: V3<T>, b: V3<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
pub(crate) fn cross3<T: Real>(a: V3<T>, b: V3<T>) -> V3<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline]
pub(crate) fn norm3<T: Real>(a: V3<T>) -> T {
    dot3(a, a).sqrt()
}

#[cfg(test)]
mod tests {
    use super::{Dual, Real};

    /// d/dx of atan2(x^2, 1 + x) * sqrt(x) / x at x = 0.7 against the closed-form derivative.
    #[test]
    fn dual_matches_closed_form_derivative() {
        let x0 = 0.7_f64;
        let x = Dual::<1>::var(x0, 0);
        let f = (x * x).atan2(x + Dual::cst(1.0)) * x.sqrt() / x;
        let y = x0 * x0;
        let u = 1.0 + x0;
        let at = y.atan2(u);
        let dat = (u * 2.0 * x0 - y) / (y * y + u * u);
        // f = at * x^{-1/2}
        let expect = dat * x0.powf(-0.5) - 0.5 * at * x0.powf(-1.5);
        assert!((f.val() - at / x0.sqrt()).abs() < 1e-15);
        assert!((f.d[0] - expect).abs() < 1e-14, "{} vs {}", f.d[0], expect);
    }
}
