//! Parameters from a tolerance: the splitting `xi`, the real-space cutoff `r_c`, the grid `M` and the
//! window support `P` (with its shape `beta`), chosen from truncation estimates and a cost model.
//!
//! The estimates are the expected squared errors of a sum over `N` independent, uniformly placed sources
//! of random strength (the derivation behind the estimates of formulas.md section 2, Lindbo and Tornberg
//! 2010, af Klinteberg and Tornberg 2014), evaluated by quadrature instead of by their asymptotic forms:
//!
//! - real space: `delta_R^2 = (Q/V) int_{r_c}^inf 4 pi r^2 g_R(r) dr` with `g_R` the mean of
//!   `|G^R(r) q|^2` over directions of a unit strength (for the Stokeslet
//!   `(a^2 + 2ab/3 + b^2/3)/r^2` with the Hasimoto brackets `a, b`; for the stresslet
//!   `sum_ijk (T^R_ijk)^2/9`); asymptotically `delta_R ~ sqrt(8 Q r_c/(3V)) e^{-xi^2 r_c^2}`, the formulas.md
//!   form up to a factor 1.2;
//! - Fourier truncation: `delta_F^2 = (Q/(c V)) (2 pi)^-3 int_{|k|>K} |G^F(k)|_F^2 d^3k` (`c = 3` or `9`
//!   strength components), with `K = pi (M - 2)/L` the largest resolved wavenumber of the shortest
//!   dimension;
//! - the window (aliasing of spreading and of gathering): a resolved mode `k` of the sum picks up, once
//!   in spreading and once in gathering, its aliases `k + 2 pi p/h` with amplitude ratios
//!   `F(theta + 2 pi p)/F(theta)` of the window transform (`theta = k_d h_d`, `p = +-1, +-2` per
//!   dimension). For random strengths the aliases are uncorrelated, so the squared error is the
//!   spectrum of the sum weighted by `rho^2(theta) = sum_p (F(theta + 2 pi p)/F(theta))^2`:
//!   `delta_W^2 = (2/(c V)) (2 pi)^-3 int |G^F(k)|_F^2 sum_d rho^2(k_d h_d) d^3k / <|u|^2>`. With
//!   `|G^F|` isotropic, the angular mean of `rho^2(k mu h)` over `mu = cos` is
//!   `R(min(k h, pi))/(k h)` with the tabulated `R(theta) = int_0^theta rho^2` (modes beyond the grid's
//!   Nyquist wavenumber are counted by the Fourier truncation), and the radial integral is done by
//!   Simpson's rule in `ln k`. The Stokeslet's spectrum weights low `k` (`1/k^2`), where `rho` is
//!   smallest, so this is sharper than the largest ratio over the modes that an earlier version used.
//!
//! The tolerance is relative to the RMS of the sum. The RMS is estimated in the same model: for the
//! Stokeslet `<|u|^2> = (Q/(3 V^2)) sum_{k != 0} 128 pi^2/k^4`; for the stresslet, whose near field
//! `~ 1/r^2` is not square integrable, `<|u|^2> = 16 pi Q/(V a)` from the near field down to a quarter of
//! the mean spacing, `a = (V/N)^(1/3)/4`. `Q` cancels, so the parameters depend on the kernel, the box,
//! `N` and the tolerance only. Point sets with a different structure (clusters, surfaces) have other
//! errors for the same parameters; the estimate is logged with the parameters.

use crate::error::{FmmError, Result};
use crate::kernels::{KernelKind, stokeslet, stresslet};
use crate::periodic_box::PeriodicBox;

use super::StressletZeroMode;
use super::window::{Window, WindowKind};

/// Options of an [`super::EwaldPlan`]: a tolerance and, for experts, overrides of each parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct EwaldOptions {
    /// Requested RMS relative error over targets, in `[1e-14, 1e-1]`.
    pub tolerance: f64,
    /// Expected number of sources (and targets, unless `n_targets_hint` is given), for the cost model and
    /// the stresslet's RMS estimate.
    pub n_sources_hint: usize,
    /// Expected number of targets; `None`: as many as sources.
    pub n_targets_hint: Option<usize>,
    /// Override of the splitting parameter `xi` (1/length).
    pub xi: Option<f64>,
    /// Override of the real-space cutoff `r_c` (length).
    pub r_c: Option<f64>,
    /// Override of the grid size `[M1, M2, M3]` (each even, at least 8).
    pub grid: Option<[usize; 3]>,
    /// Override of the window support `P` (grid points, 3..=16).
    pub support: Option<usize>,
    /// Override of the window shape `beta`.
    pub beta: Option<f64>,
    /// The window's shape (expert option; the exponential of semicircle by default).
    pub window: WindowKind,
    /// Zero-mode convention of the stresslet sum (ignored by the Stokeslet).
    pub zero_mode: StressletZeroMode,
    /// Use the explicit SIMD (AVX-512) inner loops where the CPU has them (default `true`; `false`
    /// runs the portable scalar code, which agrees to rounding: for A/B timings and tests).
    pub simd: bool,
}

impl EwaldOptions {
    /// Options with a tolerance and the expected number of points; every parameter chosen automatically.
    pub fn new(tolerance: f64, n_sources_hint: usize) -> Self {
        EwaldOptions {
            tolerance,
            n_sources_hint,
            n_targets_hint: None,
            xi: None,
            r_c: None,
            grid: None,
            support: None,
            beta: None,
            window: WindowKind::ExpSemicircle,
            zero_mode: StressletZeroMode::None,
            simd: true,
        }
    }
}

/// Predicted RMS relative errors of the parts of the sum (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorEstimate {
    /// Real-space truncation.
    pub real_space: f64,
    /// Fourier truncation.
    pub fourier: f64,
    /// Window (aliasing of spreading and gathering).
    pub window: f64,
    /// `sqrt` of the sum of squares.
    pub total: f64,
}

/// The parameters of a spectral Ewald sum.
#[derive(Clone, Debug, PartialEq)]
pub struct EwaldParams {
    /// Splitting parameter (1/length).
    pub xi: f64,
    /// Real-space cutoff (length).
    pub r_c: f64,
    /// Grid points per dimension.
    pub grid: [usize; 3],
    /// Window support, grid points per dimension.
    pub support: usize,
    /// Window shape parameter.
    pub beta: f64,
    /// The window's shape.
    pub window: WindowKind,
    /// Predicted errors.
    pub predicted: ErrorEstimate,
    /// Modelled cost of one apply (arbitrary units, nanoseconds on one core of this machine roughly).
    pub cost: f64,
}

/// Largest memory of the grids of a plan (1.5 GiB), so that a plan at N = 1e6 stays below 2 GiB.
const MAX_GRID_BYTES: usize = 3 << 29;

/// Bytes of the grids of a plan for `ncomp` strength components: the padded real grid and one
/// spectrum per component (after the z and y transforms; the fused x pass,
/// [`super::fft3d::Fft3d::x_fused`], overwrites the first three with the velocity components).
pub fn grid_memory(grid: [usize; 3], support: usize, ncomp: usize) -> usize {
    let real: usize = (grid[0] + support + 2)
        * (grid[1] + support + 2)
        * (grid[2] + support + 2).next_multiple_of(8)
        * 8;
    let complex = grid[0] * grid[1] * (grid[2] / 2 + 1) * 16;
    real + ncomp * complex
}

/// Candidate window shapes `beta/P` of the ES window.
const BETA_PER_P: [f64; 7] = [1.5, 1.7, 1.9, 2.1, 2.3, 2.5, 2.7];
/// Candidate shapes `beta/P` of the Gaussian window (Lindbo and Tornberg 2010 take about 1.42).
const BETA_PER_P_GAUSSIAN: [f64; 7] = [0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0];
/// Safety factor on the tolerance: the parts are each held to `SAFETY * tol/sqrt(3)`.
const SAFETY: f64 = 0.5;

/// Model constants (ns on one core; only their ratios matter to the choice): a real-space pair within
/// the cutoff (with its share of the candidates of the staged blocks, `COST_CANDIDATE` per candidate
/// cell volume), one grid update of spreading or gathering per component, one FFT point per log2 and per
/// transform, one pass over a grid point per component (zeroing, folding, unfolding), the window weights
/// and sort of one point. Recalibrated after the AVX-512 real-space sums and the 512-bit spreading and
/// gathering loops by the ratios of the phase timings to the FFT's in one run (`examples/bench_table`,
/// N = 1e6, tolerance 1e-6, uniform, 2 threads, 2026-12-14 01:25 UTC, load average 20: real space 4.5 s,
/// spreading + gathering 4.5 s, FFT 7.7 s, weights 1.65 s, grid 320^3, P = 8): a pair costs about 37 FFT
/// point-logs (was 80 before the SIMD code), a grid update 1.0 (was 1.6). The stresslet's pair costs
/// 1.3 Stokeslet pairs. `COST_PAIR` was then tuned on an idle machine (2026-12-14 02:30 UTC, load 1.9, same
/// command, 2 threads, Stokeslet / stresslet apply in s at N = 1e5 and 1e6):
/// 20 -> 0.352 / 0.597, 3.44 / 5.61 (grid 320^3, peak 1865 MiB);
/// 10 -> 0.358 / 0.481, 3.33 / 5.50 (grid 240^3, 978 MiB);
/// 14 -> 0.345 / 0.493, 3.25 / 5.14 (grid 288^3, 1371 MiB), the fastest and kept.
const COST_PAIR: f64 = 14.0;
const COST_CANDIDATE: f64 = 0.14;
const COST_GRID_UPDATE: f64 = 0.55;
const COST_FFT: f64 = 0.55;
const COST_GRID_PASS: f64 = 1.0;
const COST_WINDOW_POINT: f64 = 300.0;

/// The error of a parameter outside its range (also used by [`crate::freespace::params`]).
pub(crate) fn invalid(
    name: &'static str,
    value: impl std::fmt::Display,
    allowed: &str,
) -> FmmError {
    FmmError::InvalidParameter {
        name,
        value: format!("{value}"),
        allowed: allowed.into(),
    }
}

/// Checks the options.
pub fn validate(opts: &EwaldOptions) -> Result<()> {
    let t = opts.tolerance;
    if !(t.is_finite() && (1e-14..=1e-1).contains(&t)) {
        return Err(invalid(
            "tolerance",
            t,
            "a relative tolerance in [1e-14, 1e-1]",
        ));
    }
    if opts.n_sources_hint == 0 {
        return Err(invalid("n_sources_hint", 0, "at least 1"));
    }
    if let Some(xi) = opts.xi
        && !(xi.is_finite() && xi > 0.0)
    {
        return Err(invalid("xi", xi, "a finite value > 0 (1/length)"));
    }
    if let Some(rc) = opts.r_c
        && !(rc.is_finite() && rc > 0.0)
    {
        return Err(invalid("r_c", rc, "a finite length > 0"));
    }
    if let Some(g) = opts.grid
        && g.iter()
            .any(|&m| !(8..=4096).contains(&m) || !m.is_multiple_of(2))
    {
        return Err(invalid("grid", format!("{g:?}"), "even sizes in [8, 4096]"));
    }
    if let Some(p) = opts.support
        && !(3..=16).contains(&p)
    {
        return Err(invalid("support", p, "an integer in [3, 16]"));
    }
    if let Some(b) = opts.beta
        && !(b.is_finite() && b > 0.0)
    {
        return Err(invalid("beta", b, "a finite value > 0"));
    }
    Ok(())
}

/// The smallest even `n >= m` of the form `2^a 3^b 5^c` (a fast FFT size).
pub fn fast_size(m: usize) -> usize {
    let mut n = m.max(2);
    loop {
        if n.is_multiple_of(2) {
            let mut r = n;
            for p in [2, 3, 5] {
                while r.is_multiple_of(p) {
                    r /= p;
                }
            }
            if r == 1 {
                return n;
            }
        }
        n += 1;
    }
}

/// Quadrature of `int_a^b f` by composite Simpson with `n` (even) intervals.
pub(crate) fn simpson(a: f64, b: f64, n: usize, f: impl Fn(f64) -> f64) -> f64 {
    let h = (b - a) / n as f64;
    let mut s = f(a) + f(b);
    for i in 1..n {
        s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(a + i as f64 * h);
    }
    s * h / 3.0
}

/// The error model of one kernel in one box (module docs), per unit `Q`.
pub(crate) struct ErrorModel {
    kind: KernelKind,
    bx: PeriodicBox,
    /// `<|u|^2>/Q`.
    u2: f64,
}

impl ErrorModel {
    pub(crate) fn new(kind: KernelKind, bx: &PeriodicBox, n: usize) -> Self {
        let v = bx.volume();
        let u2 = match kind {
            KernelKind::Stokeslet => {
                // (1/(3V^2)) sum_{k != 0} 128 pi^2/k^4, lattice sum to |n_d| <= 16 plus the tail integral.
                let nm = 16i64;
                let mut s = 0.0;
                for i in -nm..=nm {
                    for j in -nm..=nm {
                        for k in -nm..=nm {
                            if i == 0 && j == 0 && k == 0 {
                                continue;
                            }
                            let kv = bx.wave_vector([i, j, k]);
                            let k2 = kv[0] * kv[0] + kv[1] * kv[1] + kv[2] * kv[2];
                            s += 1.0 / (k2 * k2);
                        }
                    }
                }
                let kmin = (0..3)
                    .map(|d| 2.0 * std::f64::consts::PI * nm as f64 / bx.lengths[d])
                    .fold(f64::MAX, f64::min);
                s += v / (8.0 * std::f64::consts::PI.powi(3)) * 4.0 * std::f64::consts::PI / kmin;
                128.0 * std::f64::consts::PI.powi(2) * s / (3.0 * v * v)
            }
            KernelKind::Stresslet => {
                let a = 0.25 * (v / n as f64).cbrt();
                16.0 * std::f64::consts::PI / (v * a)
            }
        };
        ErrorModel { kind, bx: *bx, u2 }
    }

    /// Predicted RMS relative real-space truncation error at `(xi, r_c)`.
    pub(crate) fn real_space(&self, xi: f64, rc: f64) -> f64 {
        let v = self.bx.volume();
        let g = |r: f64| -> f64 {
            match self.kind {
                KernelKind::Stokeslet => {
                    let s = stokeslet::real_space([r, 0.0, 0.0], xi);
                    // mean over unit f of |S f|^2 = |S|_F^2/3
                    s.iter().flatten().map(|x| x * x).sum::<f64>() / 3.0
                }
                KernelKind::Stresslet => {
                    let t = stresslet::real_space([r, 0.0, 0.0], xi);
                    t.iter().flatten().flatten().map(|x| x * x).sum::<f64>() / 9.0
                }
            }
        };
        let b = rc + 10.0 / xi;
        let i = simpson(rc, b, 240, |r| 4.0 * std::f64::consts::PI * r * r * g(r));
        (i.max(0.0) / v / self.u2).sqrt()
    }

    /// Predicted RMS relative Fourier truncation error beyond `k_max`.
    pub(crate) fn fourier(&self, xi: f64, kmax: f64) -> f64 {
        let v = self.bx.volume();
        let g = |k: f64| -> f64 {
            match self.kind {
                KernelKind::Stokeslet => {
                    let s = stokeslet::fourier([k, 0.0, 0.0], xi);
                    s.iter().flatten().map(|x| x * x).sum::<f64>() / 3.0
                }
                KernelKind::Stresslet => {
                    let t = stresslet::fourier([k, 0.0, 0.0], xi);
                    t.iter().flatten().flatten().map(|x| x * x).sum::<f64>() / 9.0
                }
            }
        };
        let b = kmax + 20.0 * xi;
        let i = simpson(kmax, b, 240, |k| 4.0 * std::f64::consts::PI * k * k * g(k))
            / (8.0 * std::f64::consts::PI.powi(3));
        (i.max(0.0) / v / self.u2).sqrt()
    }
}

/// Points of the alias tables on `[0, pi]`.
const ALIAS_POINTS: usize = 96;

impl ErrorModel {
    /// The window error's spectral weights at `xi` (module docs): Simpson in `ln k` from `k_min` to
    /// `12 xi` (where the screening `H^2` is below `1e-28`). For the Stokeslet `k_min = 64/(3 V <|u|^2>)`
    /// makes the weights of the unscreened kernel integrate to 1, as the lattice sum of `<|u|^2>` does;
    /// for the stresslet (whose mean square the near field dominates) `k_min = 2 pi/L_max`.
    fn window_weights(&self, xi: f64) -> WindowWeights {
        let v = self.bx.volume();
        let kmin = match self.kind {
            KernelKind::Stokeslet => 64.0 / (3.0 * v * self.u2),
            KernelKind::Stresslet => {
                2.0 * std::f64::consts::PI / self.bx.lengths.iter().cloned().fold(0.0, f64::max)
            }
        };
        let kmax = (12.0 * xi).max(2.0 * kmin);
        let n = 200;
        let (a, b) = (kmin.ln(), kmax.ln());
        let dl = (b - a) / n as f64;
        let nodes = (0..=n)
            .map(|i| {
                let k = (a + i as f64 * dl).exp();
                let sw = if i == 0 || i == n {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                let g = match self.kind {
                    KernelKind::Stokeslet => {
                        let s = stokeslet::fourier([k, 0.0, 0.0], xi);
                        s.iter().flatten().map(|x| x * x).sum::<f64>() / 3.0
                    }
                    KernelKind::Stresslet => {
                        let t = stresslet::fourier([k, 0.0, 0.0], xi);
                        t.iter().flatten().flatten().map(|x| x * x).sum::<f64>() / 9.0
                    }
                };
                // dk = k d(ln k)
                let w = sw * dl / 3.0 * k * 4.0 * std::f64::consts::PI * k * k * g
                    / (8.0 * std::f64::consts::PI.powi(3) * v * self.u2);
                (k, w)
            })
            .collect();
        WindowWeights { nodes }
    }
}

/// Tabulated aliasing of a window candidate.
struct WindowCandidate {
    support: usize,
    beta: f64,
    /// `R(theta_i) = int_0^theta_i rho^2`, `theta_i = i pi/ALIAS_POINTS`, with
    /// `rho^2(theta) = sum_{p = +-1, +-2} (F(theta + 2 pi p)/F(theta))^2`.
    cum: Vec<f64>,
}

impl WindowCandidate {
    fn new(kind: WindowKind, support: usize, beta: f64) -> Self {
        let w = Window::with_kind(kind, support, beta);
        let tp = 2.0 * std::f64::consts::PI;
        let n = ALIAS_POINTS;
        let th: Vec<f64> = (0..=n)
            .map(|i| std::f64::consts::PI * i as f64 / n as f64)
            .collect();
        let mut arg = Vec::with_capacity(5 * (n + 1));
        for &t in &th {
            arg.extend_from_slice(&[t, t - tp, t + tp, t - 2.0 * tp, t + 2.0 * tp]);
        }
        let f = w.transforms(&arg);
        let rho2: Vec<f64> = f
            .chunks(5)
            .map(|c| {
                let f0 = c[0] * c[0];
                if f0 > 0.0 {
                    c[1..].iter().map(|v| v * v).sum::<f64>() / f0
                } else {
                    f64::INFINITY
                }
            })
            .collect();
        let dt = std::f64::consts::PI / n as f64;
        let mut cum = vec![0.0; n + 1];
        for i in 1..=n {
            cum[i] = cum[i - 1] + 0.5 * dt * (rho2[i - 1] + rho2[i]);
        }
        WindowCandidate { support, beta, cum }
    }

    /// `R(min(theta, pi))/theta` (linear interpolation), the mean of `rho^2` over `[0, theta]` capped at
    /// the resolved modes.
    #[inline]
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

    /// The predicted RMS relative aliasing error on the grid of spacings `h` (module docs), with the
    /// kernel's spectral weights `q` of [`ErrorModel::window_weights`].
    fn error(&self, q: &WindowWeights, h: [f64; 3]) -> f64 {
        let mut e2 = 0.0;
        for &(k, w) in &q.nodes {
            let mut s = 0.0;
            for hd in h {
                s += self.mean_rho2(k * hd);
            }
            e2 += w * 2.0 * s;
        }
        e2.max(0.0).sqrt()
    }
}

/// Quadrature nodes `(k, weight)` of the window error for one `xi`: `weight` integrates
/// `(1/V) (2 pi)^-3 4 pi k^2 g(k) dk/<|u|^2>` over `k` in `[k_min, 12 xi]`.
struct WindowWeights {
    nodes: Vec<(f64, f64)>,
}

/// Chooses the parameters of a plan for `kind` in `bx` from the options (module docs).
pub fn select(bx: &PeriodicBox, kind: KernelKind, opts: &EwaldOptions) -> Result<EwaldParams> {
    bx.validate()?;
    validate(opts)?;
    let n = opts.n_sources_hint as f64;
    let nt = opts.n_targets_hint.unwrap_or(opts.n_sources_hint) as f64;
    let model = ErrorModel::new(kind, bx, opts.n_sources_hint);
    let part_tol = SAFETY * opts.tolerance / 3f64.sqrt();
    let v = bx.volume();
    let lmax = bx.lengths.iter().cloned().fold(0.0, f64::max);
    let ncomp_in = match kind {
        KernelKind::Stokeslet => 3.0,
        KernelKind::Stresslet => 6.0,
    };
    let pair_cost = match kind {
        KernelKind::Stokeslet => COST_PAIR,
        KernelKind::Stresslet => 1.3 * COST_PAIR,
    };
    let wk = opts.window;
    let betas: &[f64] = match wk {
        WindowKind::ExpSemicircle => &BETA_PER_P,
        WindowKind::Gaussian => &BETA_PER_P_GAUSSIAN,
    };
    let candidates: Vec<WindowCandidate> = match (opts.support, opts.beta) {
        (Some(p), Some(b)) => vec![WindowCandidate::new(wk, p, b)],
        (Some(p), None) => betas
            .iter()
            .map(|c| WindowCandidate::new(wk, p, c * p as f64))
            .collect(),
        (None, Some(b)) => (3..=16).map(|p| WindowCandidate::new(wk, p, b)).collect(),
        (None, None) => (3..=16)
            .flat_map(|p| betas.iter().map(move |c| (p, c * p as f64)))
            .map(|(p, b)| WindowCandidate::new(wk, p, b))
            .collect(),
    };
    let xis: Vec<f64> = match opts.xi {
        Some(x) => vec![x],
        None => {
            // xi V^(1/3) from 1 to 1e4 and xi r_c within the box
            let lo = 1.0 / v.cbrt();
            (0..64).map(|i| lo * 10f64.powf(i as f64 / 16.0)).collect()
        }
    };
    let mut best: Option<EwaldParams> = None;
    for &xi in &xis {
        let rc = match opts.r_c {
            Some(rc) => rc,
            None => {
                // smallest r_c with the real-space error below part_tol (bisection on log r_c)
                let (mut a, mut b) = (1e-3 / xi, 20.0 / xi);
                if model.real_space(xi, b) > part_tol {
                    continue;
                }
                for _ in 0..36 {
                    let m = (a * b).sqrt();
                    if model.real_space(xi, m) > part_tol {
                        a = m;
                    } else {
                        b = m;
                    }
                }
                b
            }
        };
        if opts.r_c.is_none() && rc > 2.0 * lmax {
            continue;
        }
        // the Fourier truncation fixes the smallest resolved wavenumber; larger grids trade against
        // smaller windows
        let kneed = {
            let (mut a, mut b) = (1e-3 * xi, 40.0 * xi);
            for _ in 0..36 {
                let m = (a * b).sqrt();
                if model.fourier(xi, m) > part_tol {
                    a = m;
                } else {
                    b = m;
                }
            }
            b
        };
        let grids: Vec<[usize; 3]> = match opts.grid {
            Some(g) => vec![g],
            None => {
                let mut v: Vec<[usize; 3]> = Vec::new();
                for i in 0..13 {
                    let s = 1.0 + 0.05 * i as f64;
                    let g: [usize; 3] = std::array::from_fn(|d| {
                        let need =
                            (s * kneed * bx.lengths[d] / std::f64::consts::PI).ceil() as usize + 2;
                        fast_size(need.max(8))
                    });
                    if g.iter().all(|&m| m <= 1024) && !v.contains(&g) {
                        v.push(g);
                    }
                }
                v
            }
        };
        let q = &model.window_weights(xi);
        for grid in grids {
            let h: [f64; 3] = std::array::from_fn(|d| bx.lengths[d] / grid[d] as f64);
            let kres = (0..3)
                .map(|d| std::f64::consts::PI * (grid[d] as f64 - 2.0) / bx.lengths[d])
                .fold(f64::MAX, f64::min);
            let mut window: Option<(usize, f64, f64)> = None;
            for c in &candidates {
                if window.as_ref().is_some_and(|(p, _, _)| c.support > *p) {
                    break;
                }
                let e = c.error(q, h);
                let better = match &window {
                    None => true,
                    Some((p, _, eb)) => c.support < *p || e < *eb,
                };
                if (e <= part_tol || opts.support.is_some()) && better {
                    window = Some((c.support, c.beta, e));
                }
            }
            let Some((p, beta, ew)) = window else {
                continue;
            };
            if grid_memory(grid, p, ncomp_in as usize) > MAX_GRID_BYTES {
                continue;
            }
            let er = model.real_space(xi, rc);
            let ef = model.fourier(xi, kres);
            let mtot = (grid[0] * grid[1] * grid[2]) as f64;
            let pf = p as f64;
            let cells = neighbour_volume_factor(rc, bx);
            let cost = nt * (n / v) * (4.0 / 3.0 * std::f64::consts::PI * rc.powi(3)) * pair_cost
                + nt * (n / v) * cells * COST_CANDIDATE
                + (n + nt) * COST_WINDOW_POINT
                + (n * ncomp_in + nt * 3.0) * pf.powi(3) * COST_GRID_UPDATE
                + (ncomp_in + 3.0) * mtot * (mtot.log2() * COST_FFT + COST_GRID_PASS);
            let total = (er * er + ef * ef + ew * ew).sqrt();
            let cand = EwaldParams {
                xi,
                r_c: rc,
                grid,
                support: p,
                beta,
                window: wk,
                predicted: ErrorEstimate {
                    real_space: er,
                    fourier: ef,
                    window: ew,
                    total,
                },
                cost,
            };
            if best.as_ref().is_none_or(|b| cand.cost < b.cost) {
                best = Some(cand);
            }
        }
    }
    let best = best.ok_or_else(|| {
        FmmError::Unsupported(format!(
            "no spectral Ewald parameters reach tolerance {} for the {kind} in box {:?} with the given \
             overrides (grid at most 1024 per side, r_c at most twice the longest side, support at most 16)",
            opts.tolerance, bx.lengths
        ))
    })?;
    tracing::info!(
        kernel = %kind,
        tolerance = opts.tolerance,
        xi = best.xi,
        r_c = best.r_c,
        grid = ?best.grid,
        support = best.support,
        beta = best.beta,
        window = %best.window,
        predicted_total = best.predicted.total,
        predicted_real = best.predicted.real_space,
        predicted_fourier = best.predicted.fourier,
        predicted_window = best.predicted.window,
        "spectral Ewald parameters"
    );
    Ok(best)
}

/// The volume of the candidate cells visited per target, in units of `r_c^3`, for the cell layout of
/// [`super::realspace::CellList`].
fn neighbour_volume_factor(rc: f64, bx: &PeriodicBox) -> f64 {
    let layout = super::realspace::CellLayout::new(bx, rc, usize::MAX);
    let mut vol = 1.0;
    for d in 0..3 {
        let cells = (2 * layout.reach[d] + 1) as f64;
        vol *= cells * bx.lengths[d] / layout.cells[d] as f64;
    }
    vol
}
