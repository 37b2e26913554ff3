//! Reference sums: free-space `O(N^2)` sums, the classical Ewald sum (real-space images plus a direct
//! k-space sum, converged to about 1e-13 relative), and the pointwise periodic Green's tensors that a
//! dense boundary-integral operator assembles from. Everything fast is tested against these.
//!
//! Coincident pairs: a source at the target's position (within `1e-12` of the shortest box side, modulo
//! the box) is skipped. In the periodic sums its own singular image is dropped but its periodic images
//! and the smooth part are kept; for the Stokeslet this is the self term `-(4 xi/sqrt(pi)) f` of the
//! Ewald split ([`crate::kernels::stokeslet::self_term`]), for the stresslet the self term is zero. The
//! periodic sums drop the `k = 0` mode (DESIGN.md section 4): the Stokeslet sum has zero mean over the box;
//! for the stresslet the zero mode is that of [`crate::StressletZeroMode::None`].

use rayon::prelude::{IndexedParallelIterator, IntoParallelRefMutIterator, ParallelIterator};

use crate::error::{Result, check_finite, check_len};
use crate::kernels::{stokeslet, stresslet};
use crate::periodic_box::PeriodicBox;

/// Relative distance (to the shortest box side) below which a source counts as coincident with a target.
pub const COINCIDENT_FRACTION: f64 = 1e-12;

/// `xi r_c` and `k_max/(2 xi)` of the classical reference sums: `e^{-6.4^2} = 1.5e-18`, so the
/// truncated tails (with their polynomial prefactors, at most ~1e3 times larger) are below 1e-14 relative.
const REFERENCE_CUT: f64 = 6.4;

/// Free-space Stokeslet sum `u_i(x_t) = sum_s S_ij(x_t - x_s) f_j` at every target, coincident pairs
/// skipped; `O(N M)`, parallel over targets.
pub fn free_space_stokeslet(
    sources: &[[f64; 3]],
    forces: &[[f64; 3]],
    targets: &[[f64; 3]],
) -> Result<Vec<[f64; 3]>> {
    check_len("forces", forces, sources.len())?;
    check_finite("sources", sources)?;
    check_finite("forces", forces)?;
    check_finite("targets", targets)?;
    let mut out = vec![[0.0; 3]; targets.len()];
    out.par_iter_mut().enumerate().for_each(|(t, o)| {
        let x = targets[t];
        let mut u = [0.0; 3];
        for (y, f) in sources.iter().zip(forces) {
            let r = [x[0] - y[0], x[1] - y[1], x[2] - y[2]];
            if r == [0.0; 3] {
                continue;
            }
            let v = stokeslet::free_space_apply(r, *f);
            add(&mut u, v);
        }
        *o = u;
    });
    Ok(out)
}

/// Free-space stresslet sum `u_i(x_t) = sum_s T_ijk(x_t - x_s) f_j n_k` at every target, coincident pairs
/// skipped; `O(N M)`, parallel over targets.
pub fn free_space_stresslet(
    sources: &[[f64; 3]],
    forces: &[[f64; 3]],
    normals: &[[f64; 3]],
    targets: &[[f64; 3]],
) -> Result<Vec<[f64; 3]>> {
    check_len("forces", forces, sources.len())?;
    check_len("normals", normals, sources.len())?;
    check_finite("sources", sources)?;
    check_finite("forces", forces)?;
    check_finite("normals", normals)?;
    check_finite("targets", targets)?;
    let mut out = vec![[0.0; 3]; targets.len()];
    out.par_iter_mut().enumerate().for_each(|(t, o)| {
        let x = targets[t];
        let mut u = [0.0; 3];
        for s in 0..sources.len() {
            let y = sources[s];
            let r = [x[0] - y[0], x[1] - y[1], x[2] - y[2]];
            if r == [0.0; 3] {
                continue;
            }
            add(
                &mut u,
                stresslet::free_space_apply(r, forces[s], normals[s]),
            );
        }
        *o = u;
    });
    Ok(out)
}

/// The parameters of a classical Ewald sum: splitting `xi` (1/length), real-space cutoff `r_c` (length)
/// and the integer mode range `n_max` per dimension (modes `|n_d| <= n_max[d]` with `|k| <= k_max`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClassicalParams {
    /// Ewald splitting parameter (1/length).
    pub xi: f64,
    /// Real-space cutoff (length).
    pub r_c: f64,
    /// Spherical k-space cutoff (1/length); `None` keeps the whole box `|n_d| <= n_max[d]`.
    pub k_max: Option<f64>,
    /// Largest mode index per dimension.
    pub n_max: [i64; 3],
}

impl ClassicalParams {
    /// Parameters converged to ~1e-13 relative: `xi r_c = k_max/(2 xi) = 6.4`, with `xi` balancing the
    /// real-space pair count `n_t n_s (4/3) pi r_c^3/V` against the mode count times `n_s + n_t`.
    pub fn converged(bx: &PeriodicBox, n_sources: usize, n_targets: usize) -> Self {
        let v13 = bx.volume().cbrt();
        let ns = n_sources.max(1) as f64;
        let nt = n_targets.max(1) as f64;
        // real: nt ns 4/3 pi c^3 / u^3 (weight 12: erfc and the image candidates); k: (ns + nt) (4/3 pi (2c)^3 u^3/(8 pi^3))/2.
        let c = REFERENCE_CUT;
        let real = 12.0 * nt * ns * 4.0 / 3.0 * std::f64::consts::PI * c.powi(3);
        let kspace = (ns + nt) * 0.5 * 4.0 / 3.0 * std::f64::consts::PI * (2.0 * c).powi(3)
            / (8.0 * std::f64::consts::PI.powi(3));
        let u = (real / kspace).powf(1.0 / 6.0).max(1.0);
        Self::from_xi(bx, u / v13)
    }

    /// Converged parameters (`xi r_c = k_max/(2 xi) = 6.4`) at a given `xi`.
    pub fn from_xi(bx: &PeriodicBox, xi: f64) -> Self {
        let r_c = REFERENCE_CUT / xi;
        let k_max = 2.0 * xi * REFERENCE_CUT;
        let n_max = std::array::from_fn(|d| {
            (k_max * bx.lengths[d] / (2.0 * std::f64::consts::PI)).floor() as i64
        });
        ClassicalParams {
            xi,
            r_c,
            k_max: Some(k_max),
            n_max,
        }
    }
}

/// Which part of an Ewald sum to evaluate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EwaldPart {
    /// Real-space images within `r_c`, plus the self term at coincident pairs.
    Real,
    /// The k-space sum over the modes `0 < |n_d| ...` of the parameters, `k = 0` dropped.
    Fourier,
    /// Both.
    Total,
}

/// Classical Ewald Stokeslet sum `u_i(x_t) = sum_s sum_p S_ij(x_t - x_s - p) f_j` (the periodic Stokeslet,
/// `k = 0` dropped) at every target, converged to ~1e-13 relative ([`ClassicalParams::converged`]).
pub fn ewald_stokeslet(
    bx: &PeriodicBox,
    sources: &[[f64; 3]],
    forces: &[[f64; 3]],
    targets: &[[f64; 3]],
) -> Result<Vec<[f64; 3]>> {
    let p = ClassicalParams::converged(bx, sources.len(), targets.len());
    ewald_stokeslet_with(bx, &p, EwaldPart::Total, sources, forces, targets)
}

/// Classical Ewald stresslet sum `u_i(x_t) = sum_s sum_p T_ijk(x_t - x_s - p) f_j n_k` (zero mode
/// dropped) at every target, converged to ~1e-13 relative.
pub fn ewald_stresslet(
    bx: &PeriodicBox,
    sources: &[[f64; 3]],
    forces: &[[f64; 3]],
    normals: &[[f64; 3]],
    targets: &[[f64; 3]],
) -> Result<Vec<[f64; 3]>> {
    let p = ClassicalParams::converged(bx, sources.len(), targets.len());
    ewald_stresslet_with(bx, &p, EwaldPart::Total, sources, forces, normals, targets)
}

/// Classical Ewald Stokeslet sum (or one part of it) with explicit parameters.
pub fn ewald_stokeslet_with(
    bx: &PeriodicBox,
    p: &ClassicalParams,
    part: EwaldPart,
    sources: &[[f64; 3]],
    forces: &[[f64; 3]],
    targets: &[[f64; 3]],
) -> Result<Vec<[f64; 3]>> {
    bx.validate()?;
    check_len("forces", forces, sources.len())?;
    check_finite("sources", sources)?;
    check_finite("forces", forces)?;
    check_finite("targets", targets)?;
    let strengths: Vec<[f64; 6]> = forces
        .iter()
        .map(|f| [f[0], f[1], f[2], 0.0, 0.0, 0.0])
        .collect();
    Ok(ewald_generic(
        bx,
        p,
        part,
        Kind::Stokeslet,
        sources,
        &strengths,
        targets,
    ))
}

/// Classical Ewald stresslet sum (or one part of it) with explicit parameters.
pub fn ewald_stresslet_with(
    bx: &PeriodicBox,
    p: &ClassicalParams,
    part: EwaldPart,
    sources: &[[f64; 3]],
    forces: &[[f64; 3]],
    normals: &[[f64; 3]],
    targets: &[[f64; 3]],
) -> Result<Vec<[f64; 3]>> {
    bx.validate()?;
    check_len("forces", forces, sources.len())?;
    check_len("normals", normals, sources.len())?;
    check_finite("sources", sources)?;
    check_finite("forces", forces)?;
    check_finite("normals", normals)?;
    check_finite("targets", targets)?;
    let strengths: Vec<[f64; 6]> = forces
        .iter()
        .zip(normals)
        .map(|(f, n)| [f[0], f[1], f[2], n[0], n[1], n[2]])
        .collect();
    Ok(ewald_generic(
        bx,
        p,
        part,
        Kind::Stresslet,
        sources,
        &strengths,
        targets,
    ))
}

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Stokeslet,
    Stresslet,
}

fn ewald_generic(
    bx: &PeriodicBox,
    p: &ClassicalParams,
    part: EwaldPart,
    kind: Kind,
    sources: &[[f64; 3]],
    strengths: &[[f64; 6]],
    targets: &[[f64; 3]],
) -> Vec<[f64; 3]> {
    let mut out = vec![[0.0; 3]; targets.len()];
    if part != EwaldPart::Fourier {
        real_part(bx, p, kind, sources, strengths, targets, &mut out);
    }
    if part != EwaldPart::Real {
        fourier_part(bx, p, kind, sources, strengths, targets, &mut out);
    }
    out
}

fn real_part(
    bx: &PeriodicBox,
    p: &ClassicalParams,
    kind: Kind,
    sources: &[[f64; 3]],
    strengths: &[[f64; 6]],
    targets: &[[f64; 3]],
    out: &mut [[f64; 3]],
) {
    let l = bx.lengths;
    let coincident = COINCIDENT_FRACTION * bx.min_length();
    let nimg: [i64; 3] = std::array::from_fn(|d| ((p.r_c + 0.5 * l[d]) / l[d]).ceil() as i64);
    let rc2 = p.r_c * p.r_c;
    let xi = p.xi;
    out.par_iter_mut().enumerate().for_each(|(t, o)| {
        let x = targets[t];
        let mut u = [0.0; 3];
        for (y, q) in sources.iter().zip(strengths) {
            let r0 = bx.min_image([x[0] - y[0], x[1] - y[1], x[2] - y[2]]);
            for i in -nimg[0]..=nimg[0] {
                for j in -nimg[1]..=nimg[1] {
                    for k in -nimg[2]..=nimg[2] {
                        let r = [
                            r0[0] + i as f64 * l[0],
                            r0[1] + j as f64 * l[1],
                            r0[2] + k as f64 * l[2],
                        ];
                        let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
                        if r2 >= rc2 {
                            continue;
                        }
                        let f = [q[0], q[1], q[2]];
                        if r2.sqrt() <= coincident {
                            if kind == Kind::Stokeslet {
                                let c = stokeslet::self_coefficient(xi);
                                add(&mut u, [c * f[0], c * f[1], c * f[2]]);
                            }
                            continue;
                        }
                        let v = match kind {
                            Kind::Stokeslet => stokeslet::real_space_apply(r, xi, f),
                            Kind::Stresslet => {
                                stresslet::real_space_apply(r, xi, f, [q[3], q[4], q[5]])
                            }
                        };
                        add(&mut u, v);
                    }
                }
            }
        }
        add(o, u);
    });
}

/// Integer modes of the half space (`n > 0` lexicographically) within the parameters' cutoffs.
fn half_modes(bx: &PeriodicBox, p: &ClassicalParams) -> Vec<([i64; 3], [f64; 3])> {
    let mut modes = Vec::new();
    let nm = p.n_max;
    for i in 0..=nm[0] {
        for j in -nm[1]..=nm[1] {
            for k in -nm[2]..=nm[2] {
                let pos = i > 0 || (i == 0 && (j > 0 || (j == 0 && k > 0)));
                if !pos {
                    continue;
                }
                let kv = bx.wave_vector([i, j, k]);
                let k2 = kv[0] * kv[0] + kv[1] * kv[1] + kv[2] * kv[2];
                if p.k_max.is_some_and(|km| k2 > km * km) {
                    continue;
                }
                modes.push(([i, j, k], kv));
            }
        }
    }
    modes
}

/// Per-point phase tables `e^{-i 2 pi n x_d/L_d}` for `n = -n_max..=n_max`, `(re, im)` pairs.
fn phase_tables(bx: &PeriodicBox, nm: [i64; 3], pts: &[[f64; 3]]) -> Vec<[Vec<(f64, f64)>; 3]> {
    pts.iter()
        .map(|x| {
            std::array::from_fn(|d| {
                let n = nm[d];
                let th = -2.0 * std::f64::consts::PI * x[d] / bx.lengths[d];
                (-n..=n)
                    .map(|m| {
                        let a = th * m as f64;
                        (a.cos(), a.sin())
                    })
                    .collect()
            })
        })
        .collect()
}

#[inline]
fn cmul(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0)
}

fn fourier_part(
    bx: &PeriodicBox,
    p: &ClassicalParams,
    kind: Kind,
    sources: &[[f64; 3]],
    strengths: &[[f64; 6]],
    targets: &[[f64; 3]],
    out: &mut [[f64; 3]],
) {
    use rayon::prelude::IntoParallelRefIterator;
    let modes = half_modes(bx, p);
    let nm = p.n_max;
    let sp = phase_tables(bx, nm, sources);
    let tp = phase_tables(bx, nm, targets);
    let v = bx.volume();
    let xi = p.xi;
    // For each half-space mode: w(k) = G(k) q^(k), complex 3-vector; u = (2/V) sum_half Re(w e^{ikx}).
    let w: Vec<[(f64, f64); 3]> = modes
        .par_iter()
        .map(|(n, kv)| {
            let idx = [
                (n[0] + nm[0]) as usize,
                (n[1] + nm[1]) as usize,
                (n[2] + nm[2]) as usize,
            ];
            let mut qh = [(0.0, 0.0); 6];
            let ncomp = if kind == Kind::Stokeslet { 3 } else { 6 };
            for (s, q) in strengths.iter().enumerate() {
                let e = cmul(cmul(sp[s][0][idx[0]], sp[s][1][idx[1]]), sp[s][2][idx[2]]);
                let qs = match kind {
                    Kind::Stokeslet => [q[0], q[1], q[2], 0.0, 0.0, 0.0],
                    Kind::Stresslet => {
                        stresslet::symmetric_dipole([q[0], q[1], q[2]], [q[3], q[4], q[5]])
                    }
                };
                for c in 0..ncomp {
                    qh[c].0 += qs[c] * e.0;
                    qh[c].1 += qs[c] * e.1;
                }
            }
            match kind {
                Kind::Stokeslet => {
                    let re = stokeslet::fourier_apply(*kv, xi, [qh[0].0, qh[1].0, qh[2].0]);
                    let im = stokeslet::fourier_apply(*kv, xi, [qh[0].1, qh[1].1, qh[2].1]);
                    [(re[0], im[0]), (re[1], im[1]), (re[2], im[2])]
                }
                Kind::Stresslet => {
                    let re = stresslet::fourier_apply_sym(*kv, xi, qh.map(|c| c.0));
                    let im = stresslet::fourier_apply_sym(*kv, xi, qh.map(|c| c.1));
                    // i (re + i im) = -im + i re
                    [(-im[0], re[0]), (-im[1], re[1]), (-im[2], re[2])]
                }
            }
        })
        .collect();
    out.par_iter_mut().enumerate().for_each(|(t, o)| {
        let mut u = [0.0; 3];
        for ((n, _), wk) in modes.iter().zip(&w) {
            let idx = [
                (n[0] + nm[0]) as usize,
                (n[1] + nm[1]) as usize,
                (n[2] + nm[2]) as usize,
            ];
            // e^{+ikx} = conj of the table entry
            let e = cmul(cmul(tp[t][0][idx[0]], tp[t][1][idx[1]]), tp[t][2][idx[2]]);
            for c in 0..3 {
                u[c] += wk[c].0 * e.0 + wk[c].1 * e.1;
            }
        }
        for c in 0..3 {
            o[c] += 2.0 * u[c] / v;
        }
    });
}

/// The pointwise periodic Green's tensors of a box, with the k-space multipliers tabulated once:
/// `S^per(r) = sum_p S(r + p)` and `T^per(r) = sum_p T(r + p)` (lattice sums in the Ewald sense,
/// `k = 0` dropped), converged to ~1e-13 relative. At `r = 0` (modulo the box) the singular image is
/// dropped and the self term added: the regular part of the periodic kernel at its own source.
#[derive(Clone, Debug)]
pub struct PeriodicGreen {
    bx: PeriodicBox,
    p: ClassicalParams,
    /// Half-space modes with `S^F(k)/V` (6 symmetric components) and `B(k)/V` factor `c(k)/V`.
    modes: Vec<([f64; 3], f64, f64)>,
    nimg: [i64; 3],
}

impl PeriodicGreen {
    /// Tabulates the modes of a box; `xi` balances images against modes for a single evaluation
    /// (`xi V^{1/3} = 2`, about 130 images and 130 half-space modes).
    pub fn new(bx: &PeriodicBox) -> Result<Self> {
        bx.validate()?;
        let p = ClassicalParams::from_xi(bx, 2.0 / bx.volume().cbrt());
        let v = bx.volume();
        let modes = half_modes(bx, &p)
            .into_iter()
            .map(|(_, k)| {
                let k2 = k[0] * k[0] + k[1] * k[1] + k[2] * k[2];
                let cs = 8.0 * std::f64::consts::PI * crate::kernels::hasimoto_screen(k2, p.xi)
                    / (k2 * k2)
                    / v;
                let ct = stresslet::fourier_coefficient(k2, p.xi) / v;
                (k, cs, ct)
            })
            .collect();
        let l = bx.lengths;
        let nimg = std::array::from_fn(|d| ((p.r_c + 0.5 * l[d]) / l[d]).ceil() as i64);
        Ok(PeriodicGreen {
            bx: *bx,
            p,
            modes,
            nimg,
        })
    }

    /// The box.
    pub fn periodic_box(&self) -> &PeriodicBox {
        &self.bx
    }

    /// `S^per_ij(r)`, units 1/length.
    pub fn stokeslet(&self, r: [f64; 3]) -> [[f64; 3]; 3] {
        let r0 = self.bx.min_image(r);
        let mut s = [[0.0; 3]; 3];
        let coincident = COINCIDENT_FRACTION * self.bx.min_length();
        self.for_images(r0, |ri, r2| {
            if r2.sqrt() <= coincident {
                let c = stokeslet::self_coefficient(self.p.xi);
                for (i, row) in s.iter_mut().enumerate() {
                    row[i] += c;
                }
            } else {
                let t = stokeslet::real_space(ri, self.p.xi);
                for i in 0..3 {
                    for j in 0..3 {
                        s[i][j] += t[i][j];
                    }
                }
            }
        });
        for (k, cs, _) in &self.modes {
            let c = 2.0 * cs * (k[0] * r0[0] + k[1] * r0[1] + k[2] * r0[2]).cos();
            let k2 = k[0] * k[0] + k[1] * k[1] + k[2] * k[2];
            for i in 0..3 {
                for j in 0..3 {
                    let d = if i == j { k2 } else { 0.0 };
                    s[i][j] += c * (d - k[i] * k[j]);
                }
            }
        }
        s
    }

    /// `T^per_ijk(r)`, units 1/length^2.
    pub fn stresslet(&self, r: [f64; 3]) -> [[[f64; 3]; 3]; 3] {
        let r0 = self.bx.min_image(r);
        let mut t = [[[0.0; 3]; 3]; 3];
        let coincident = COINCIDENT_FRACTION * self.bx.min_length();
        self.for_images(r0, |ri, r2| {
            if r2.sqrt() > coincident {
                let a = stresslet::real_space(ri, self.p.xi);
                for i in 0..3 {
                    for j in 0..3 {
                        for l in 0..3 {
                            t[i][j][l] += a[i][j][l];
                        }
                    }
                }
            }
        });
        // (1/V) sum_k i B e^{ikr} over +-k = -(2/V) sum_half B sin(k.r)
        for (k, _, ct) in &self.modes {
            let c = -2.0 * ct * (k[0] * r0[0] + k[1] * r0[1] + k[2] * r0[2]).sin();
            let k2 = k[0] * k[0] + k[1] * k[1] + k[2] * k[2];
            for i in 0..3 {
                for j in 0..3 {
                    for l in 0..3 {
                        let mut s = -2.0 * k[i] * k[j] * k[l];
                        if i == j {
                            s += k2 * k[l];
                        }
                        if j == l {
                            s += k2 * k[i];
                        }
                        if l == i {
                            s += k2 * k[j];
                        }
                        t[i][j][l] += c * s;
                    }
                }
            }
        }
        t
    }

    fn for_images(&self, r0: [f64; 3], mut f: impl FnMut([f64; 3], f64)) {
        let l = self.bx.lengths;
        let rc2 = self.p.r_c * self.p.r_c;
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
                        f(r, r2);
                    }
                }
            }
        }
    }
}

/// The periodic Stokeslet `S^per(r)` of a box at one separation (builds a [`PeriodicGreen`]; for many
/// evaluations build one and reuse it).
pub fn periodic_stokeslet(bx: &PeriodicBox, r: [f64; 3]) -> Result<[[f64; 3]; 3]> {
    Ok(PeriodicGreen::new(bx)?.stokeslet(r))
}

/// The periodic stresslet `T^per(r)` of a box at one separation (builds a [`PeriodicGreen`]).
pub fn periodic_stresslet(bx: &PeriodicBox, r: [f64; 3]) -> Result<[[[f64; 3]; 3]; 3]> {
    Ok(PeriodicGreen::new(bx)?.stresslet(r))
}

/// The RMS relative error `sqrt(sum_t |u_t - v_t|^2 / sum_t |v_t|^2)` of `u` against the reference `v`.
pub fn rms_relative_error(u: &[[f64; 3]], reference: &[[f64; 3]]) -> f64 {
    let mut num = 0.0;
    let mut den = 0.0;
    for (a, b) in u.iter().zip(reference) {
        for c in 0..3 {
            num += (a[c] - b[c]).powi(2);
            den += b[c] * b[c];
        }
    }
    (num / den).sqrt()
}

#[inline]
fn add(u: &mut [f64; 3], v: [f64; 3]) {
    u[0] += v[0];
    u[1] += v[1];
    u[2] += v[2];
}
