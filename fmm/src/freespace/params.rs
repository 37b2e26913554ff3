//! Parameters of a free-space plan from a tolerance: the splitting `xi`, the real-space cutoff `r_c`, the
//! grid, the window support `P` and shape `beta`, the truncation radius `R` of the Green's function, its
//! margin `delta` and the periodic boxes, chosen from truncation estimates and a cost model.
//!
//! ## Error model
//!
//! As for the periodic plan ([`crate::ewald::params`]), the estimates are RMS errors of a sum over
//! sources of independent random strength spread uniformly over the bounding box (volume `V`, longest side
//! `L`, `Q = sum |f|^2`), relative to the RMS of the sum. In free space the RMS of the Stokeslet sum is
//! `<|u|^2> = (Q/(3V)) (2 pi)^-3 int |S^(k)|_F^2 d^3k = 64 Q/(3 V k_min)` with
//! `|S^(k)|_F^2 = 2 (8 pi)^2/k^4` and the lowest wavenumber of the point set `k_min = 2 pi/L` (the sum
//! `1/r` is dominated by the far sources). `V` cancels from every relative estimate, which therefore
//! depends on `L`, `xi` and the parameters only:
//!
//! - real space (pairs beyond `r_c` dropped):
//!   `eps_R^2 = (3 k_min/64) int_{r_c}^inf 4 pi r^2 |S^R(r)|_F^2/3 dr`,
//!   asymptotically `eps_R ~ 2 e^{-xi^2 r_c^2} sqrt(3 pi r_c/(32 L))`;
//! - Fourier truncation (modes beyond `K` lost): `eps_F^2 = k_min int_K^inf H(k)^2 G_R(k)/k^2 dk`
//!   with the Hasimoto screening `H(k) = (1 + k^2/(4 xi^2)) e^{-k^2/(4 xi^2)}` and the gain of the
//!   truncated kernel's spectrum over the untruncated one, `|S_R^(k)|^2/|S^(k)|^2 =
//!   k^8 B_R^(k)^2/(8 pi)^2 = ((k R)^2 cos(k R)/2 - k R sin(k R) + 1 - cos(k R))^2`, averaged over its
//!   oscillation: `G_R(k) = 1 + (k R)^2/2 + (k R)^4/8`. The layers of `S_R` on the sphere `r = R` are as
//!   sharp as the screening allows (width `1/xi`), so at the resolved wavenumbers `K ~ 8 xi` the
//!   truncated spectrum is `(K R)^2/3` times the untruncated one: the modes lost and aliased carry the
//!   error of those far layers to every target, and the grid is finer than a periodic sum's at the same
//!   `xi` (measured: with the untruncated model the error was 100 times the tolerance);
//! - window (aliasing of spreading and gathering, as in the periodic model):
//!   `eps_W^2 = 6 k_min int_{k_min}^{pi/h} H(k)^2 G_R(k) <rho^2(k h mu)>_mu/k^2 dk` with
//!   `rho^2(theta) = sum_{p = +-1, +-2} (F(theta + 2 pi p)/F(theta))^2` of the window transform `F` and
//!   the mean over directions `<rho^2(theta mu)>_mu = (1/theta) int_0^theta rho^2`;
//! - truncation of the Green's function (module docs of [`super`]): `S_R^F = h * S_R` differs from
//!   `S^F` at `r < R - delta` and is non-zero beyond `R + delta` only through the Gaussian tails of the
//!   screening function `h(r) = (xi^3/pi^(3/2)) (5/2 - xi^2 r^2) e^{-xi^2 r^2}` convolved with the
//!   single and double layers of `S_R` on the sphere `r = R` (strength `~R`); relative to the sum this is
//!   `eps_T ~ (xi R)^2 (xi delta) e^{-xi^2 delta^2}`, so the margin is taken as
//!   `xi delta = sqrt(ln(1/eps) + 2 ln(xi R) + 2)`, which makes `eps_T` below `eps/2`.
//!
//! Each part is held to `eps = SAFETY tol/2` (four parts added in squares stay below `SAFETY tol`).
//! Surface point sets (a capsule) have other errors for the same parameters; the tests measure the sphere
//! surface and the run operator's test a capsule.
//!
//! ## Boxes
//!
//! With the points (sources and targets) in the box `[lo, hi]` of sides `L_d` and diagonal `D`:
//! `R = D + delta`, the FFT period per dimension `T_d = L_d + R + delta` (the images `x + p T` of a
//! source, `p != 0`, are then at least `R + delta` from every target), and the real-space cell list in a
//! periodic box of sides `L_d + r_c` (no image within the cutoff).
//!
//! ## Cost model
//!
//! Nanoseconds on one core of the development machine, roughly: `C_PAIR` per real-space pair within the
//! cutoff (the number of pairs is counted on a sample of targets), `C_GRID` per grid update of spreading
//! or gathering (`P^3` per point and component), `C_FFT` per grid point and `log2` per transform (three
//! forward, three inverse), `C_PASS` per grid point and component for zeroing, folding and unfolding,
//! and `C_WEIGHT` per point and support point for the window weights. `C_PAIR` (25) is calibrated on
//! the level-5 capsule of the run operator (143360 sources on a sphere, 10242 targets, tolerance 1e-4):
//! at `r_c = 0.445` the real-space sum took 2.4 s wall for about 7e7 pairs on a machine at load 13 (the
//! cell lists visit whole cells around a surface, so the candidates per pair are many); with 6 it
//! chose that cutoff, with 25 a grid of 216^3 and `r_c = 0.31`, for about the same total.

use crate::error::{FmmError, Result};
use crate::ewald::params::{fast_size, invalid, simpson};
use crate::ewald::window::Window;
use crate::kernels::stokeslet;

/// Options of a [`super::FreeSpacePlan`]: a tolerance and, for experts, overrides.
#[derive(Clone, Debug, PartialEq)]
pub struct FreeSpaceOptions {
    /// Requested RMS relative error over targets, in `[1e-12, 1e-1]`.
    pub tolerance: f64,
    /// Override of the splitting parameter `xi` (1/length).
    pub xi: Option<f64>,
    /// Override of the window support `P` (grid points, 3..=16).
    pub support: Option<usize>,
    /// Use the AVX-512 real-space pair sums where the CPU has them (default `true`).
    pub simd: bool,
}

impl FreeSpaceOptions {
    /// Options with a tolerance; every parameter chosen automatically.
    pub fn new(tolerance: f64) -> Self {
        FreeSpaceOptions {
            tolerance,
            xi: None,
            support: None,
            simd: true,
        }
    }
}

/// Predicted RMS relative errors of the parts of a free-space sum (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreeSpaceErrorEstimate {
    /// Real-space truncation.
    pub real_space: f64,
    /// Fourier truncation.
    pub fourier: f64,
    /// Window aliasing.
    pub window: f64,
    /// Truncation of the Green's function at `R` (a bound).
    pub truncation: f64,
    /// `sqrt` of the sum of squares.
    pub total: f64,
}

/// The parameters of a free-space spectral Ewald sum (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct FreeSpaceParams {
    /// Splitting parameter (1/length).
    pub xi: f64,
    /// Real-space cutoff (length).
    pub r_c: f64,
    /// Truncation radius `R` of the Green's function (length).
    pub truncation_radius: f64,
    /// Margin `delta` of the screening tails (length).
    pub margin: f64,
    /// Lower corner of the points' bounding box.
    pub lo: [f64; 3],
    /// Upper corner of the points' bounding box.
    pub hi: [f64; 3],
    /// Period of the FFT grid per dimension, `T_d = L_d + R + delta`.
    pub fft_box: [f64; 3],
    /// Sides of the periodic box of the real-space cell list, `L_d + r_c` (plus round-off).
    pub real_box: [f64; 3],
    /// Grid points per dimension.
    pub grid: [usize; 3],
    /// Window support (grid points per dimension).
    pub support: usize,
    /// Window shape `beta` (ES window).
    pub beta: f64,
    /// Predicted errors.
    pub predicted: FreeSpaceErrorEstimate,
    /// Modelled cost of one Stokeslet apply (ns on one core, roughly; module docs).
    pub cost_ns: f64,
}

/// Safety factor on the tolerance (module docs).
const SAFETY: f64 = 0.5;
/// `beta/P` of the ES window (the periodic selector picks 2.1 to 2.5 for these tolerances).
const BETA_PER_P: f64 = 2.3;
/// Cost constants (module docs), ns on one core.
const C_PAIR: f64 = 25.0;
const C_GRID: f64 = 1.0;
const C_FFT: f64 = 0.6;
const C_PASS: f64 = 1.5;
const C_WEIGHT: f64 = 15.0;
/// Largest memory of the grids (1.5 GiB).
const MAX_GRID_BYTES: f64 = 1.5 * (1u64 << 30) as f64;
/// Points of the alias tables on `[0, pi]`.
const ALIAS_POINTS: usize = 48;

/// Checks the options.
pub fn validate(opts: &FreeSpaceOptions) -> Result<()> {
    let t = opts.tolerance;
    if !(t.is_finite() && (1e-12..=1e-1).contains(&t)) {
        return Err(invalid(
            "tolerance",
            t,
            "a relative tolerance in [1e-12, 1e-1]",
        ));
    }
    if let Some(xi) = opts.xi
        && !(xi.is_finite() && xi > 0.0)
    {
        return Err(invalid("xi", xi, "a finite value > 0 (1/length)"));
    }
    if let Some(p) = opts.support
        && !(3..=16).contains(&p)
    {
        return Err(invalid("support", p, "an integer in [3, 16]"));
    }
    Ok(())
}

/// `H(k)^2`, the squared Hasimoto screening.
fn screen2(k: f64, xi: f64) -> f64 {
    let s = k * k / (4.0 * xi * xi);
    let h = (1.0 + s) * (-s).exp();
    h * h
}

/// Relative real-space truncation error (module docs).
fn eps_real(xi: f64, rc: f64, kmin: f64) -> f64 {
    let g = |r: f64| {
        let s = stokeslet::real_space([r, 0.0, 0.0], xi);
        4.0 * std::f64::consts::PI * r * r * s.iter().flatten().map(|x| x * x).sum::<f64>() / 3.0
    };
    let i = simpson(rc, rc + 10.0 / xi, 200, g);
    (3.0 * kmin / 64.0 * i.max(0.0)).sqrt()
}

/// The mean over oscillations of `k^8 B_R^(k)^2/(8 pi)^2`, the squared truncated kernel's spectrum
/// relative to the untruncated one (module docs): `1 + (k R)^2/2 + (k R)^4/8`.
fn truncation_gain(k: f64, rtrunc: f64) -> f64 {
    let x2 = (k * rtrunc).powi(2);
    1.0 + 0.5 * x2 + 0.125 * x2 * x2
}

/// Relative Fourier truncation error beyond `k_max` (module docs).
fn eps_fourier(xi: f64, kmax: f64, kmin: f64, rtrunc: f64) -> f64 {
    let i = simpson(kmax, kmax + 20.0 * xi, 200, |k| {
        screen2(k, xi) * truncation_gain(k, rtrunc) / (k * k)
    });
    (kmin * i.max(0.0)).sqrt()
}

/// Smallest `x` in `[a, b]` (geometric bisection) with `err(x) <= tol`, given that `err` decreases.
fn smallest(mut a: f64, mut b: f64, tol: f64, err: impl Fn(f64) -> f64) -> Option<f64> {
    if err(b) > tol {
        return None;
    }
    for _ in 0..40 {
        let m = (a * b).sqrt();
        if err(m) > tol {
            a = m;
        } else {
            b = m;
        }
    }
    Some(b)
}

/// Aliasing table of one ES window: `R(theta_i) = int_0^theta_i rho^2`, `theta_i = i pi/ALIAS_POINTS`.
struct AliasTable {
    beta: f64,
    cum: Vec<f64>,
}

impl AliasTable {
    fn new(support: usize) -> Self {
        let beta = BETA_PER_P * support as f64;
        let w = Window::new(support, beta);
        let tp = 2.0 * std::f64::consts::PI;
        let n = ALIAS_POINTS;
        let mut arg = Vec::with_capacity(5 * (n + 1));
        for i in 0..=n {
            let t = std::f64::consts::PI * i as f64 / n as f64;
            arg.extend_from_slice(&[t, t - tp, t + tp, t - 2.0 * tp, t + 2.0 * tp]);
        }
        let f = w.transforms(&arg);
        let rho2: Vec<f64> = f
            .chunks(5)
            .map(|c| c[1..].iter().map(|v| v * v).sum::<f64>() / (c[0] * c[0]))
            .collect();
        let dt = std::f64::consts::PI / n as f64;
        let mut cum = vec![0.0; n + 1];
        for i in 1..=n {
            cum[i] = cum[i - 1] + 0.5 * dt * (rho2[i - 1] + rho2[i]);
        }
        AliasTable { beta, cum }
    }

    /// `<rho^2(theta mu)>_mu = R(min(theta, pi))/theta`.
    fn mean_rho2(&self, theta: f64) -> f64 {
        let n = ALIAS_POINTS as f64;
        let t = (theta.min(std::f64::consts::PI) / std::f64::consts::PI * n).max(0.0);
        let i = (t as usize).min(ALIAS_POINTS - 1);
        let u = t - i as f64;
        let r = self.cum[i] * (1.0 - u) + self.cum[i + 1] * u;
        if theta > 1e-9 {
            r / theta
        } else {
            self.cum[1] / (std::f64::consts::PI / n)
        }
    }

    /// Relative window error on a grid of largest spacing `h` (module docs), Simpson in `ln k`.
    fn error(&self, xi: f64, h: f64, kmin: f64, rtrunc: f64) -> f64 {
        let kmax = std::f64::consts::PI / h;
        if kmax <= kmin {
            return f64::INFINITY;
        }
        let (a, b) = (kmin.ln(), kmax.ln());
        // dk/k^2 = d(ln k)/k
        let i = simpson(a, b, 64, |l| {
            let k = l.exp();
            screen2(k, xi) * truncation_gain(k, rtrunc) * self.mean_rho2(k * h) / k
        });
        (6.0 * kmin * i.max(0.0)).sqrt()
    }
}

/// The point-set geometry the selection needs.
pub(crate) struct PointSet<'a> {
    pub(crate) lo: [f64; 3],
    pub(crate) hi: [f64; 3],
    pub(crate) n_sources: usize,
    pub(crate) n_targets: usize,
    /// Mean number of sources within `r` of a target.
    pub(crate) pairs: &'a dyn Fn(f64) -> f64,
}

/// Chooses the parameters for a point set from the options (module docs).
pub(crate) fn select(set: &PointSet<'_>, opts: &FreeSpaceOptions) -> Result<FreeSpaceParams> {
    validate(opts)?;
    let ext: [f64; 3] = std::array::from_fn(|d| set.hi[d] - set.lo[d]);
    let lmax = ext.iter().cloned().fold(0.0, f64::max);
    let scale = lmax.max(
        set.lo
            .iter()
            .chain(&set.hi)
            .fold(0.0f64, |m, v| m.max(v.abs())),
    );
    // a point set of one point (or of coincident points) gets a box of unit relative size
    let lmax = if lmax > 1e-9 * scale {
        lmax
    } else {
        scale.max(1.0) * 1e-3
    };
    let ext = ext.map(|e| e.max(1e-3 * lmax));
    let diag = (ext[0] * ext[0] + ext[1] * ext[1] + ext[2] * ext[2]).sqrt();
    let kmin = 2.0 * std::f64::consts::PI / lmax;
    let eps = SAFETY * opts.tolerance / 2.0;
    let (ns, nt) = (set.n_sources as f64, set.n_targets as f64);
    let mut tables: Vec<Option<AliasTable>> = (0..=16).map(|_| None).collect();
    let xis: Vec<f64> = match opts.xi {
        Some(x) => vec![x],
        None => (0..=40)
            .map(|i| 10f64.powf(i as f64 / 13.0) / diag)
            .collect(),
    };
    let mut best: Option<FreeSpaceParams> = None;
    for &xi in &xis {
        let Some(rc) = smallest(1e-3 / xi, 20.0 / xi, eps, |rc| eps_real(xi, rc, kmin)) else {
            continue;
        };
        if opts.xi.is_none() && rc > 0.5 * diag {
            // the error model assumes sources beyond the cutoff in every direction (uniform density):
            // with `r_c` near the diagonal there are few, the estimates overshoot by orders of
            // magnitude, and the real-space sum approaches the direct sum
            continue;
        }
        let log_term = (xi * (diag + rc)).max(1.0).ln();
        let margin = ((1.0 / eps).ln() + 2.0 * log_term + 2.0).sqrt() / xi;
        let rtrunc = diag + margin;
        let Some(kneed) = smallest(1e-3 * xi, 80.0 * xi, eps, |k| {
            eps_fourier(xi, k, kmin, rtrunc)
        }) else {
            continue;
        };
        let fft_box: [f64; 3] = std::array::from_fn(|d| ext[d] + rtrunc + margin);
        for s in [1.0, 1.1, 1.2, 1.35, 1.5, 1.7] {
            let htarget = std::f64::consts::PI / (s * kneed);
            let grid: [usize; 3] =
                std::array::from_fn(|d| fast_size(((fft_box[d] / htarget).ceil() as usize).max(8)));
            let h = (0..3)
                .map(|d| fft_box[d] / grid[d] as f64)
                .fold(0.0, f64::max);
            let supports: Vec<usize> = match opts.support {
                Some(p) => vec![p],
                None => (3..=16).collect(),
            };
            let mut window = None;
            for p in supports {
                let t = tables[p].get_or_insert_with(|| AliasTable::new(p));
                let e = t.error(xi, h, kmin, rtrunc);
                if e <= eps || opts.support.is_some() {
                    window = Some((p, t.beta, e));
                    break;
                }
            }
            let Some((p, beta, ew)) = window else {
                continue;
            };
            let mtot = grid.iter().map(|&m| m as f64).product::<f64>();
            let bytes = grid.iter().map(|&m| (m + p + 2) as f64).product::<f64>() * 8.0
                + 4.0 * 16.0 * mtot / 2.0
                + 8.0 * mtot / 2.0;
            if bytes > MAX_GRID_BYTES {
                continue;
            }
            let pf = p as f64;
            let cost = nt * (set.pairs)(rc) * C_PAIR
                + 3.0 * (ns + nt) * pf.powi(3) * C_GRID
                + 6.0 * mtot * (mtot.log2() * C_FFT / 2.0 + C_PASS)
                + (ns + nt) * 3.0 * pf * C_WEIGHT;
            let er = eps_real(xi, rc, kmin);
            let kres = std::f64::consts::PI / h;
            let ef = eps_fourier(xi, kres, kmin, rtrunc);
            let et = (xi * rtrunc).powi(2) * xi * margin * (-(xi * margin).powi(2)).exp();
            let cand = FreeSpaceParams {
                xi,
                r_c: rc,
                truncation_radius: rtrunc,
                margin,
                lo: set.lo,
                hi: set.hi,
                fft_box,
                real_box: std::array::from_fn(|d| ext[d] + rc * (1.0 + 1e-9) + 1e-9 * lmax),
                grid,
                support: p,
                beta,
                predicted: FreeSpaceErrorEstimate {
                    real_space: er,
                    fourier: ef,
                    window: ew,
                    truncation: et,
                    total: (er * er + ef * ef + ew * ew + et * et).sqrt(),
                },
                cost_ns: cost,
            };
            if best.as_ref().is_none_or(|b| cand.cost_ns < b.cost_ns) {
                best = Some(cand);
            }
        }
    }
    let best = best.ok_or_else(|| {
        FmmError::Unsupported(format!(
            "no free-space spectral Ewald parameters reach tolerance {} for points in [{:?}, {:?}] \
             (grid memory at most 1.5 GiB, support at most 16)",
            opts.tolerance, set.lo, set.hi
        ))
    })?;
    tracing::debug!(
        tolerance = opts.tolerance,
        xi = best.xi,
        r_c = best.r_c,
        truncation_radius = best.truncation_radius,
        margin = best.margin,
        grid = ?best.grid,
        support = best.support,
        predicted_total = best.predicted.total,
        cost_ns = best.cost_ns,
        "free-space spectral Ewald parameters"
    );
    Ok(best)
}
