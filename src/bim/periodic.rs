//! The triply periodic Green's functions for the dense backend, and the `k = 0` conventions of eq. (3.5).
//!
//! # Kernels
//!
//! `S^per(r) = sum_p S(r + p)` and `T^per(r) = sum_p T(r + p)` in the Ewald sense with the `k = 0` Fourier
//! mode dropped (hemobim-fmm's [`hemobim_fmm::direct::PeriodicGreen`], converged to ~1e-13). Near the
//! target, the kernel is split into the free-space part `S(r)`, singular and integrated by the near-field
//! quadrature, and the remainder `R(r) = S^per(r) - S(r)`, which is analytic for `|r_d| < L_d` (its nearest
//! singularities are the images at `r = p != 0`). `R` is tabulated once on a grid covering the minimum-image
//! cell plus a margin of one triangle radius, and interpolated by tricubic Lagrange polynomials. The
//! interpolation error is `O((h/d)^4)` with `d >= L/2 - margin` the distance to the nearest image
//! singularity; the spacing `h = 0.15 L tol^(1/4)` keeps it below `tol` relative to the kernel at `|r| ~ L/2`
//! (measured in `tests::table_matches_pointwise_green`). A rectangular box makes `R` symmetric under each
//! reflection `r_d -> -r_d` (components change sign with the number of indices equal to `d`), so only the
//! octant `r >= 0` is tabulated.
//!
//! # The `k = 0` convention and the flux terms
//!
//! With the `k = 0` mode dropped, `S^per` and `T^per` have zero box mean, and
//! `d_k T^per_ijk(x - x0) = -8 pi delta_ij (delta(x - x0) - 1/V)` (divergence in `x`). Integrating over the
//! interior `V_S` of a closed surface `S` with `x0` on it gives the double-layer self-integral
//! `PV int_S T^per_ijk(x - x0) n_k dS(x) = -8 pi (1/2 - V_S/V) delta_ij`
//! ([`GreensFunction::double_layer_self`]), and `-8 pi (1 - V_S/V)` inside, `8 pi V_S/V` outside.
//!
//! The Lorentz reciprocal theorem over the fluid `Omega` and over each object's interior (weighted by
//! `lb_q`; rigid objects move rigidly, bubbles have `lb = 0`) with these kernels gives, for `x0` in the fluid,
//!
//! ```text
//! u(x0) = (1/V) [ int_Omega u dV + sum_q lb_q int_{O_q} u dV ] - (1/(8 pi mu)) sum_q N_q Delta f
//!         + (1/(8 pi)) sum_q (1 - lb_q) K_q u.
//! ```
//!
//! With `<u> = (1/V) int_box u dV` the mean over the whole box (fluid and object interiors), and
//! `int_{O_q} u dV = oint_q x (u . n) dS - Q_q chi(O_q)` (divergence theorem, `div u = Q_q/V_q` inside a
//! bubble, 0 inside capsules), the bracket is
//! `<u> + (1/V) sum_bubbles Q_q chi(B_q) - (1/V) sum_q (1 - lb_q) oint_q x (u . n) dS`.
//! The first two terms are those of eq. (3.4)-(3.5). The last term is the spectral Ewald zero-mode term
//! `(8 pi/V) sum_s x_s (n_s . f_s)` (with `f = u`) moved out of the stresslet sum: eq. (3.5) holds as written
//! with the zero-mode stresslet, and with the `k = 0`-dropped stresslet used here it holds with this extra
//! term, which the system adds explicitly ([`super::system`]). On the surface the usual limit multiplies the
//! left side by `(1 + lb_k)/2`. `<u>` is the imposed mean velocity: in a periodic box the frame is the one in
//! which the box average of the velocity of fluid and objects together is `<u>`.
//!
//! # Bubble fluxes and the flux balance
//!
//! Taking the flux of the bubble rows of eq. (3.5), with `oint_{x0 on B} n_j(x0) T^per_ijk(x - x0) dS(x0) =
//! 8 pi (chi_B(x) - V_B/V) delta_ik` (the divergence identity in `x0`), gives for the surface fluxes
//! `Phi_k = oint_k u . n`: `Phi_k + 2 phi_k sum_q Phi_q = Q_k` with `phi_k = V_k/V`. With `sum Q = 0` this
//! yields `Phi_k = Q_k` exactly, as the seed requires (section 3.2: the fluxes sum to zero). Without a
//! further term a single bubble would get `Phi = Q/(1 + 2 phi)`, which is no physical state: a net flux
//! needs a compensating sink.
//!
//! # A net flux
//!
//! A periodic box holds no net source. Bubbles of strengths `Q_k` with `Q = sum_k Q_k != 0` come with a
//! uniform sink of density `s` over the compressible part of the box (fluid and bubble interiors; the
//! capsule-like objects and rigid particles stay incompressible), `s = Q/(V - V_inc)`. For a single bubble
//! this is the flow of the periodic Laplace Green's function ([`super::laplace`], `lap G = delta - 1/V`):
//! a point source `Q` with the sink `-Q/V` everywhere. The bubble surface then carries
//! `Phi_k = Q_k - s V_k` ([`super::system::NetFlux`]), `Phi = Q (1 - phi_b)` for one bubble; `sum Q = 0`
//! gives `s = 0` and the path above unchanged.
//!
//! In the fluid `div u = -s`. In the reciprocal theorem the Stokeslet flow `v = S^per g/(8 pi mu)` with
//! pressure `q = P^per . g/(8 pi)` (`P(r) = 2 r/|r|^3` free, `P^per = -2 grad Lambda`,
//! `lap Lambda = -4 pi (delta - 1/V)`) now meets `tau : grad u - sigma : grad v = -q div u = s q`, so the
//! fluid identity gains `E(x0) = (s/(8 pi)) int_Omega P^per(x - x0) dV(x)`. `P^per` has zero box mean, so
//! `int_Omega = -sum_q int_{O_q}` over all objects. Over an object, `T_kjk = -3 P_j` (the trace of
//! `T_ijk = -delta_ik P_j + d_k S_ij + d_i S_kj`, with `S` divergence-free) and the divergence theorem with
//! `d_k T^per_ijk = -8 pi delta_ij (delta - 1/V)` give
//! `int_{O_q} P^per_j(x - x0) dV = -(1/3) [ (K_q (x - c_q))_j(x0) + 8 pi chi_q(x0) (x0 - c_q)_j ]`,
//! the double layer of the linear density `x - c_q` (`c_q` the volume centroid), which linear elements hold
//! exactly. Hence
//!
//! ```text
//! E(x0) = (s/(24 pi)) sum_q [ (K_q (x - c_q))(x0) + 8 pi chi_q(x0) (x0 - c_q) ],
//! ```
//!
//! continuous across every surface (on `O_k`: principal value, `chi_k = 1/2`). It is a known velocity and
//! enters eq. (3.5) beside `<u>`, in every row (capsules, bubbles, walls): the interior identities of
//! incompressible objects are unchanged. [`super::system::sink_velocity`] computes it with the backend's own
//! double layer, so Dense and Fast share it. Two more terms change with a net flux: the bubble interior in
//! the box mean has `div u = Phi_q/V_q`, so the known term of eq. (3.4) is `(1/V) sum Phi_q chi(B_q)`, and
//! the Wielandt term of bubble `k` fixes `oint u . n` to `Phi_k`. The flux balance of the bubble rows then
//! reads `Phi_k^u - Phi_k = 2 phi_k (s |Omega| - sum_q Phi_q^u)` plus zero (capsule fluxes vanish), using
//! `oint_{x0 on B_k} n . E = s phi_k |Omega|` (`div_{x0} P^per(x - x0) = -8 pi (delta - 1/V)`); with the
//! mass balance `sum_q Phi_q = s |Omega|` the prescribed `Phi_k` solve it exactly, for any number of
//! bubbles and capsules. For a sphere, `E` outside equals the flow `sum_q s V_q grad G(x0 - c_q)` of point
//! sources at the centres (Newton's theorem for `1/r`, the mean-value property for the smooth rest), which
//! `tests/bim_bubble.rs` checks. Open walls are refused with a net flux: the region beyond them is neither
//! fluid nor an object.

use super::error::{BimError, Result};
use super::green::{GreensFunction, Mat3, stokeslet_free, stresslet_n_free};
use hemobim_fmm::PeriodicBox;
use hemobim_fmm::direct::PeriodicGreen;
use rayon::prelude::*;

/// Index of the symmetric 3-tensor component `(i, j, k)` in the 10-component storage.
const SYM3: [[[usize; 3]; 3]; 3] = {
    let mut t = [[[0; 3]; 3]; 3];
    let list = [
        [0, 0, 0],
        [0, 0, 1],
        [0, 0, 2],
        [0, 1, 1],
        [0, 1, 2],
        [0, 2, 2],
        [1, 1, 1],
        [1, 1, 2],
        [1, 2, 2],
        [2, 2, 2],
    ];
    let mut n = 0;
    while n < 10 {
        let [a, b, c] = list[n];
        t[a][b][c] = n;
        t[a][c][b] = n;
        t[b][a][c] = n;
        t[b][c][a] = n;
        t[c][a][b] = n;
        t[c][b][a] = n;
        n += 1;
    }
    t
};

/// A tabulated smooth field on a regular grid with tricubic Lagrange interpolation.
#[derive(Clone, Debug)]
struct Table<const C: usize> {
    origin: [f64; 3],
    h: [f64; 3],
    n: [usize; 3],
    values: Vec<[f64; C]>,
}

impl<const C: usize> Table<C> {
    fn build(
        origin: [f64; 3],
        h: [f64; 3],
        n: [usize; 3],
        f: impl Fn([f64; 3]) -> [f64; C] + Sync,
    ) -> Self {
        let values = (0..n[0] * n[1] * n[2])
            .into_par_iter()
            .map(|idx| {
                let i = idx / (n[1] * n[2]);
                let j = (idx / n[2]) % n[1];
                let k = idx % n[2];
                f([
                    origin[0] + i as f64 * h[0],
                    origin[1] + j as f64 * h[1],
                    origin[2] + k as f64 * h[2],
                ])
            })
            .collect();
        Self {
            origin,
            h,
            n,
            values,
        }
    }

    #[inline]
    fn eval(&self, x: [f64; 3]) -> [f64; C] {
        let mut base = [0usize; 3];
        let mut w = [[0.0; 4]; 3];
        for d in 0..3 {
            let s = (x[d] - self.origin[d]) / self.h[d];
            let i0 = (s.floor() as isize - 1).clamp(0, self.n[d] as isize - 4) as usize;
            let t = s - i0 as f64; // in [1, 2) normally
            // Lagrange weights on nodes 0, 1, 2, 3.
            w[d] = [
                -(t - 1.0) * (t - 2.0) * (t - 3.0) / 6.0,
                t * (t - 2.0) * (t - 3.0) / 2.0,
                -t * (t - 1.0) * (t - 3.0) / 2.0,
                t * (t - 1.0) * (t - 2.0) / 6.0,
            ];
            base[d] = i0;
        }
        let mut out = [0.0; C];
        for (a, wa) in w[0].iter().enumerate() {
            for (b, wb) in w[1].iter().enumerate() {
                let wab = wa * wb;
                let row = ((base[0] + a) * self.n[1] + base[1] + b) * self.n[2] + base[2];
                for (c, wc) in w[2].iter().enumerate() {
                    let v = &self.values[row + c];
                    let wt = wab * wc;
                    for (o, vi) in out.iter_mut().zip(v) {
                        *o += wt * vi;
                    }
                }
            }
        }
        out
    }
}

/// Periodic Green's functions of a box with `k = 0` dropped, as free-space part plus a tabulated remainder.
#[derive(Clone, Debug)]
pub struct Periodic {
    bx: PeriodicBox,
    stokeslet_table: Table<6>,
    stresslet_table: Option<Table<10>>,
}

impl Periodic {
    /// Tabulate the remainders for box `bx` to relative accuracy `tolerance`, for displacements up to
    /// `margin` beyond the minimum-image cell (the largest triangle radius). `with_stresslet` also tabulates
    /// the stresslet remainder (needed when a double layer is).
    pub fn new(bx: PeriodicBox, tolerance: f64, margin: f64, with_stresslet: bool) -> Result<Self> {
        bx.validate()
            .map_err(|e| BimError::invalid("box", format!("{:?}", bx.lengths), e.to_string()))?;
        if !(1e-12..=1e-2).contains(&tolerance) {
            return Err(BimError::invalid(
                "tolerance",
                tolerance,
                "a relative tolerance in [1e-12, 1e-2]",
            ));
        }
        let lmin = bx.min_length();
        if !(margin >= 0.0 && margin < 0.25 * lmin) {
            return Err(BimError::invalid(
                "triangle size",
                margin,
                format!("triangles smaller than a quarter of the shortest box side {lmin}"),
            ));
        }
        let green = PeriodicGreen::new(&bx)
            .map_err(|e| BimError::invalid("box", format!("{:?}", bx.lengths), e.to_string()))?;
        let mut origin = [0.0; 3];
        let mut h = [0.0; 3];
        let mut n = [0usize; 3];
        for d in 0..3 {
            let l = bx.lengths[d];
            let half = 0.5 * l + margin;
            let target = 0.15 * l * tolerance.powf(0.25);
            let cells = (half / target).ceil().max(4.0) as usize;
            h[d] = half / cells as f64;
            // One extra node below 0 and two beyond the end for the cubic stencil.
            origin[d] = -h[d];
            n[d] = cells + 4;
        }
        tracing::info!(
            nodes = n[0] * n[1] * n[2],
            "bim: tabulating the periodic Green's function remainder"
        );
        let stokeslet_table = Table::build(origin, h, n, |r| {
            let s = green.stokeslet(r);
            let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
            let f = if r2 > 0.0 {
                stokeslet_free(r)
            } else {
                [[0.0; 3]; 3]
            };
            [
                s[0][0] - f[0][0],
                s[1][1] - f[1][1],
                s[2][2] - f[2][2],
                s[0][1] - f[0][1],
                s[0][2] - f[0][2],
                s[1][2] - f[1][2],
            ]
        });
        let stresslet_table = with_stresslet.then(|| {
            Table::build(origin, h, n, |r| {
                let t = green.stresslet(r);
                let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
                let mut out = [0.0; 10];
                let list = [
                    [0, 0, 0],
                    [0, 0, 1],
                    [0, 0, 2],
                    [0, 1, 1],
                    [0, 1, 2],
                    [0, 2, 2],
                    [1, 1, 1],
                    [1, 1, 2],
                    [1, 2, 2],
                    [2, 2, 2],
                ];
                for (o, [i, j, k]) in out.iter_mut().zip(list) {
                    let free = if r2 > 0.0 {
                        -6.0 * r[i] * r[j] * r[k] / (r2 * r2 * r2.sqrt())
                    } else {
                        0.0
                    };
                    *o = t[i][j][k] - free;
                }
                out
            })
        });
        Ok(Self {
            bx,
            stokeslet_table,
            stresslet_table,
        })
    }

    /// The box.
    pub fn periodic_box(&self) -> &PeriodicBox {
        &self.bx
    }

    /// Whether the stresslet remainder is tabulated.
    pub fn has_stresslet(&self) -> bool {
        self.stresslet_table.is_some()
    }

    #[inline]
    fn stokeslet_remainder(&self, r: [f64; 3]) -> Mat3 {
        let (a, sg) = octant(r);
        let v = self.stokeslet_table.eval(a);
        let (xy, xz, yz) = (
            sg[0] * sg[1] * v[3],
            sg[0] * sg[2] * v[4],
            sg[1] * sg[2] * v[5],
        );
        [[v[0], xy, xz], [xy, v[1], yz], [xz, yz, v[2]]]
    }

    #[inline]
    fn stresslet_remainder_n(&self, r: [f64; 3], n: [f64; 3]) -> Mat3 {
        let Some(t) = &self.stresslet_table else {
            return [[0.0; 3]; 3];
        };
        let (a, sg) = octant(r);
        let v = t.eval(a);
        let mut m = [[0.0; 3]; 3];
        for (i, mi) in m.iter_mut().enumerate() {
            for (j, mij) in mi.iter_mut().enumerate() {
                *mij = (0..3)
                    .map(|k| sg[i] * sg[j] * sg[k] * v[SYM3[i][j][k]] * n[k])
                    .sum();
            }
        }
        m
    }
}

/// `(|r_0|, |r_1|, |r_2|)` and the signs of the components.
#[inline]
fn octant(r: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let s = r.map(|c| if c < 0.0 { -1.0 } else { 1.0 });
    (r.map(f64::abs), s)
}

fn add3(a: Mat3, b: Mat3) -> Mat3 {
    let mut c = a;
    for (ci, bi) in c.iter_mut().zip(&b) {
        for (x, y) in ci.iter_mut().zip(bi) {
            *x += y;
        }
    }
    c
}

impl GreensFunction for Periodic {
    fn wrap(&self, r: [f64; 3]) -> [f64; 3] {
        self.bx.min_image(r)
    }
    fn stokeslet(&self, r: [f64; 3]) -> Mat3 {
        add3(stokeslet_free(r), self.stokeslet_remainder(r))
    }
    fn stresslet_n(&self, r: [f64; 3], n: [f64; 3]) -> Mat3 {
        add3(stresslet_n_free(r, n), self.stresslet_remainder_n(r, n))
    }
    fn remainder(&self, r: [f64; 3], n: [f64; 3]) -> Option<(Mat3, Mat3)> {
        Some((
            self.stokeslet_remainder(r),
            self.stresslet_remainder_n(r, n),
        ))
    }
    fn double_layer_self(&self, enclosed: f64) -> f64 {
        -8.0 * std::f64::consts::PI * (0.5 - enclosed / self.bx.volume())
    }
    fn is_free_space(&self) -> bool {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn table_matches_pointwise_green() {
        // The interpolated kernels against the converged pointwise lattice sums, at random displacements in
        // the cell (away from r = 0 where the free part dominates anyway). Error relative to the kernel's
        // size 1/|r| at |r| ~ L/2, bounded by the requested tolerance.
        let bx = PeriodicBox::new([2.0, 2.5, 3.0]).unwrap();
        let tol = 1e-4;
        let p = Periodic::new(bx, tol, 0.1, true).unwrap();
        let g = PeriodicGreen::new(&bx).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let n = [0.6, -0.48, 0.64];
        for _ in 0..200 {
            let r: [f64; 3] =
                std::array::from_fn(|d| rng.gen_range(-0.5..0.5) * bx.lengths[d] * 1.04);
            let s = p.stokeslet(r);
            let e = g.stokeslet(r);
            let t = p.stresslet_n(r, n);
            let te = g.stresslet(r);
            for i in 0..3 {
                for j in 0..3 {
                    assert!(
                        (s[i][j] - e[i][j]).abs() < tol,
                        "S at {r:?}: {} vs {}",
                        s[i][j],
                        e[i][j]
                    );
                    let tn: f64 = (0..3).map(|k| te[i][j][k] * n[k]).sum();
                    assert!(
                        (t[i][j] - tn).abs() < tol,
                        "T at {r:?}: {} vs {tn}",
                        t[i][j]
                    );
                }
            }
        }
    }
}

/// Periodic Green's functions evaluated pointwise by hemobim-fmm's converged lattice sums (~1e-13), without
/// a table: exact but slow (hundreds of kernel terms per call). For references on small meshes.
#[derive(Clone, Debug)]
pub struct PointwisePeriodic {
    green: PeriodicGreen,
}

impl PointwisePeriodic {
    /// The pointwise kernels of box `bx`.
    pub fn new(bx: PeriodicBox) -> Result<Self> {
        let green = PeriodicGreen::new(&bx)
            .map_err(|e| BimError::invalid("box", format!("{:?}", bx.lengths), e.to_string()))?;
        Ok(Self { green })
    }

    fn remainders(&self, r: [f64; 3], n: [f64; 3]) -> (Mat3, Mat3) {
        let s = self.green.stokeslet(r);
        let t = self.green.stresslet(r);
        let f = stokeslet_free(r);
        let tf = stresslet_n_free(r, n);
        let mut rs = [[0.0; 3]; 3];
        let mut rt = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                rs[i][j] = s[i][j] - f[i][j];
                rt[i][j] = (0..3).map(|k| t[i][j][k] * n[k]).sum::<f64>() - tf[i][j];
            }
        }
        (rs, rt)
    }
}

impl GreensFunction for PointwisePeriodic {
    fn wrap(&self, r: [f64; 3]) -> [f64; 3] {
        self.green.periodic_box().min_image(r)
    }
    fn stokeslet(&self, r: [f64; 3]) -> Mat3 {
        self.green.stokeslet(r)
    }
    fn stresslet_n(&self, r: [f64; 3], n: [f64; 3]) -> Mat3 {
        let t = self.green.stresslet(r);
        let mut m = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] = (0..3).map(|k| t[i][j][k] * n[k]).sum();
            }
        }
        m
    }
    fn remainder(&self, r: [f64; 3], n: [f64; 3]) -> Option<(Mat3, Mat3)> {
        Some(self.remainders(r, n))
    }
    fn double_layer_self(&self, enclosed: f64) -> f64 {
        -8.0 * std::f64::consts::PI * (0.5 - enclosed / self.green.periodic_box().volume())
    }
    fn is_free_space(&self) -> bool {
        false
    }
}
