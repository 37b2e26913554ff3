//! `hemobim ewald`: periodic Stokeslet or stresslet sums for points a user supplies in CSV files,
//! evaluated by the spectral Ewald plan of `hemobim-fmm` to a requested tolerance, with an optional check
//! against the classical Ewald sum.
//!
//! Input (CSV with a header, columns in any order; `#` lines are comments):
//! - sources `x,y,z,fx,fy,fz` for the Stokeslet, `x,y,z,fx,fy,fz,nx,ny,nz` for the stresslet;
//! - targets `x,y,z` (default: the sources).
//!
//! Output `x,y,z,ux,uy,uz` per target with `u_i = sum_s sum_p S_ij(r) f_j` or
//! `u_i = sum_s sum_p T_ijk(r) f_j n_k`, `r = x_target - x_source - p` over the periodic images `p`,
//! `S_ij = delta_ij/r + r_i r_j/r^3`, `T_ijk = -6 r_i r_j r_k/r^5`, no `1/(8 pi mu)` prefactor, the
//! `k = 0` mode dropped (so the box average of the Stokeslet sum is zero), and coincident source-target
//! pairs skipped (with the Ewald self term of the Stokeslet). Lengths are in whatever unit the file uses;
//! the box lengths use the same unit. Every point must lie in the box `[0, L1) x [0, L2) x [0, L3)`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, ValueEnum};
use hemobim_fmm::direct::{ewald_stokeslet, ewald_stresslet};
use hemobim_fmm::{EwaldOptions, EwaldPlan, FmmError, KernelKind, PeriodicBox, StressletZeroMode};
use rand::SeedableRng;
use rand::seq::index::sample;
use rand_chacha::ChaCha8Rng;

use super::{CliError, Result};
use crate::io::csv::{Table, read_table, write_table};

/// The kernel of the sum.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum KernelArg {
    /// `S_ij(r) = delta_ij/r + r_i r_j/r^3`; sources `x,y,z,fx,fy,fz`.
    Stokeslet,
    /// `T_ijk(r) = -6 r_i r_j r_k/r^5`; sources `x,y,z,fx,fy,fz,nx,ny,nz`.
    Stresslet,
}

/// The stresslet's zero-mode convention.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ZeroModeArg {
    /// The k = 0 mode dropped (default): the periodic sum of zero mean.
    None,
    /// Adds (8 pi/V) sum_s x_s (n_s . f_s), the term of the spectral Ewald literature.
    MeanDipole,
}

/// Arguments of `ewald`.
#[derive(Debug, Args)]
pub struct EwaldArgs {
    /// The kernel.
    #[arg(long, value_enum)]
    pub kernel: KernelArg,
    /// The periodic box lengths L1,L2,L3 (the unit of the CSV coordinates).
    #[arg(long = "box", value_name = "L1,L2,L3", value_parser = parse_box)]
    pub box_lengths: [f64; 3],
    /// Requested RMS relative error over the targets, 1e-14 ..= 1e-1.
    #[arg(long = "tol", value_name = "EPS")]
    pub tolerance: f64,
    /// Source CSV file (header x,y,z,fx,fy,fz, plus nx,ny,nz for the stresslet).
    #[arg(long, value_name = "S.csv")]
    pub sources: PathBuf,
    /// Target CSV file (header x,y,z); default: the sources.
    #[arg(long, value_name = "T.csv")]
    pub targets: Option<PathBuf>,
    /// Output CSV file: x,y,z,ux,uy,uz per target.
    #[arg(long, value_name = "U.csv")]
    pub out: PathBuf,
    /// Compare N randomly chosen targets against the classical Ewald sum and print the achieved error.
    #[arg(long, value_name = "N")]
    pub check: Option<usize>,
    /// Seed of the random choice of --check targets.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Stresslet zero-mode convention.
    #[arg(long, value_enum, default_value_t = ZeroModeArg::None)]
    pub zero_mode: ZeroModeArg,
    /// Expert override of the Ewald splitting parameter xi (1/length).
    #[arg(long)]
    pub xi: Option<f64>,
    /// Expert override of the real-space cutoff r_c (length).
    #[arg(long = "r-c", value_name = "R_C")]
    pub r_c: Option<f64>,
    /// Expert override of the grid M1,M2,M3 (each even, at least 8).
    #[arg(long, value_name = "M1,M2,M3", value_parser = parse_grid)]
    pub grid: Option<[usize; 3]>,
    /// Expert override of the window support P (grid points).
    #[arg(long, value_name = "P")]
    pub support: Option<usize>,
}

fn parse_three<T: std::str::FromStr>(s: &str, what: &str) -> std::result::Result<[T; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!(
            "expected three comma-separated {what} like 1,2,3; got {} value(s)",
            parts.len()
        ));
    }
    let mut out = Vec::with_capacity(3);
    for p in parts {
        out.push(
            p.parse::<T>()
                .map_err(|_| format!("{p:?} is not a valid {what}"))?,
        );
    }
    out.try_into()
        .map_err(|_| "expected three values".to_string())
}

fn parse_box(s: &str) -> std::result::Result<[f64; 3], String> {
    let l: [f64; 3] = parse_three(s, "lengths")?;
    if l.iter().all(|x| x.is_finite() && *x > 0.0) {
        Ok(l)
    } else {
        Err("box lengths must be finite numbers > 0".into())
    }
}

fn parse_grid(s: &str) -> std::result::Result<[usize; 3], String> {
    parse_three(s, "grid sizes")
}

/// Column sets of the input files.
const STOKESLET_COLUMNS: [&str; 6] = ["x", "y", "z", "fx", "fy", "fz"];
const STRESSLET_COLUMNS: [&str; 9] = ["x", "y", "z", "fx", "fy", "fz", "nx", "ny", "nz"];
const TARGET_COLUMNS: [&str; 3] = ["x", "y", "z"];
const OUTPUT_COLUMNS: [&str; 6] = ["x", "y", "z", "ux", "uy", "uz"];

/// Refuses a point outside `[0, L)`, naming the file, its line and the coordinate.
fn check_in_box(path: &Path, table: &Table, bx: &PeriodicBox) -> Result<()> {
    for (i, p) in table.vectors(0).iter().enumerate() {
        for (k, &x) in p.iter().enumerate() {
            let l = bx.lengths[k];
            if !(0.0..l).contains(&x) {
                return Err(CliError::BadArgument(format!(
                    "{}:{}: point ({}, {}, {}) is outside the box: {} = {x} must lie in [0, {l})",
                    path.display(),
                    table.lines[i],
                    p[0],
                    p[1],
                    p[2],
                    ["x", "y", "z"][k]
                )));
            }
        }
    }
    Ok(())
}

/// The fast layer's errors: a refused parameter is bad input (exit 2), anything else an internal failure.
pub(crate) fn fmm_error(e: FmmError) -> CliError {
    match e {
        FmmError::InvalidParameter { .. } | FmmError::Unsupported(_) => CliError::BadArgument(
            format!("{e} (from --tol, --box, --xi, --r-c, --grid or --support)"),
        ),
        other => CliError::Internal(other.to_string()),
    }
}

/// Runs `hemobim ewald`.
pub fn run(args: &EwaldArgs) -> Result<()> {
    let bx = PeriodicBox::new(args.box_lengths).map_err(fmm_error)?;
    if !(args.tolerance.is_finite() && args.tolerance > 0.0) {
        return Err(CliError::BadArgument(format!(
            "--tol = {}: the tolerance must be a finite number in [1e-14, 1e-1]",
            args.tolerance
        )));
    }
    if args.check == Some(0) {
        return Err(CliError::BadArgument(
            "--check = 0: give the number of targets to check, at least 1".into(),
        ));
    }
    let (kernel, columns): (KernelKind, &[&str]) = match args.kernel {
        KernelArg::Stokeslet => (KernelKind::Stokeslet, &STOKESLET_COLUMNS),
        KernelArg::Stresslet => (KernelKind::Stresslet, &STRESSLET_COLUMNS),
    };
    let table = read_table(&args.sources, columns)?;
    check_in_box(&args.sources, &table, &bx)?;
    let sources = table.vectors(0);
    let forces = table.vectors(3);
    let normals = (kernel == KernelKind::Stresslet).then(|| table.vectors(6));
    let targets = match &args.targets {
        Some(path) => {
            let t = read_table(path, &TARGET_COLUMNS)?;
            check_in_box(path, &t, &bx)?;
            Some(t.vectors(0))
        }
        None => None,
    };
    let n_targets = targets.as_ref().map_or(sources.len(), Vec::len);

    let mut options = EwaldOptions::new(args.tolerance, sources.len());
    options.n_targets_hint = Some(n_targets);
    options.xi = args.xi;
    options.r_c = args.r_c;
    options.grid = args.grid;
    options.support = args.support;
    options.zero_mode = match args.zero_mode {
        ZeroModeArg::None => StressletZeroMode::None,
        ZeroModeArg::MeanDipole => StressletZeroMode::MeanDipole,
    };
    if kernel == KernelKind::Stokeslet && args.zero_mode != ZeroModeArg::None {
        return Err(CliError::BadArgument(
            "--zero-mode applies to the stresslet only; the Stokeslet's k = 0 mode is always dropped"
                .into(),
        ));
    }
    let t_plan = Instant::now();
    let mut plan = EwaldPlan::new(&bx, kernel, options).map_err(fmm_error)?;
    let plan_seconds = t_plan.elapsed().as_secs_f64();
    let p = plan.params().clone();
    let mut u = vec![[0.0; 3]; n_targets];
    let t_apply = Instant::now();
    match &normals {
        None => plan.apply_stokeslet(&sources, &forces, targets.as_deref(), &mut u),
        Some(n) => plan.apply_stresslet(&sources, &forces, n, targets.as_deref(), &mut u),
    }
    .map_err(fmm_error)?;
    let apply_seconds = t_apply.elapsed().as_secs_f64();
    let target_points = targets.as_deref().unwrap_or(&sources);
    let rows: Vec<[f64; 6]> = target_points
        .iter()
        .zip(&u)
        .map(|(x, v)| [x[0], x[1], x[2], v[0], v[1], v[2]])
        .collect();
    write_table(&args.out, &OUTPUT_COLUMNS, rows.iter().map(|r| &r[..]))?;
    println!(
        "{:?} sum: {} sources, {} targets, box {} x {} x {}, tolerance {:e}",
        kernel,
        sources.len(),
        n_targets,
        bx.lengths[0],
        bx.lengths[1],
        bx.lengths[2],
        args.tolerance
    );
    println!(
        "parameters: xi = {:.6}, r_c = {:.6}, grid {} x {} x {}, support P = {}, predicted RMS relative error {:.2e}",
        p.xi, p.r_c, p.grid[0], p.grid[1], p.grid[2], p.support, p.predicted.total
    );
    let t = plan.timings();
    println!(
        "time: plan {plan_seconds:.3} s, apply {apply_seconds:.3} s (real space {:.3}, spreading {:.3}, FFT {:.3}, \
         gathering {:.3})",
        t.real_space,
        t.weights + t.spreading,
        t.fft,
        t.gathering
    );
    println!(
        "wrote {} ({} rows: x,y,z,ux,uy,uz)",
        args.out.display(),
        n_targets
    );

    if let Some(n_check) = args.check {
        let n = n_check.min(n_targets);
        let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
        let mut picked = sample(&mut rng, n_targets, n).into_vec();
        picked.sort_unstable();
        let check_targets: Vec<[f64; 3]> = picked.iter().map(|&i| target_points[i]).collect();
        let t_ref = Instant::now();
        let reference = match &normals {
            None => ewald_stokeslet(&bx, &sources, &forces, &check_targets),
            Some(nv) => {
                let mut r = ewald_stresslet(&bx, &sources, &forces, nv, &check_targets);
                if let (Ok(v), StressletZeroMode::MeanDipole) = (&mut r, plan.options().zero_mode) {
                    add_mean_dipole(v, &bx, &sources, &forces, nv);
                }
                r
            }
        }
        .map_err(fmm_error)?;
        let ref_seconds = t_ref.elapsed().as_secs_f64();
        let fast: Vec<[f64; 3]> = picked.iter().map(|&i| u[i]).collect();
        let (rms, max) = relative_errors(&fast, &reference);
        println!(
            "check: {n} targets{} against the classical Ewald sum ({ref_seconds:.3} s): RMS relative error \
             {rms:.3e}, max pointwise error {max:.3e} relative to the RMS (tolerance {:e}: {})",
            if n < n_check {
                format!(" (all; {n_check} asked)")
            } else {
                String::new()
            },
            args.tolerance,
            if rms <= args.tolerance {
                "within"
            } else {
                "EXCEEDED"
            }
        );
    }
    Ok(())
}

/// The zero-mode term `(8 pi/V) sum_s x_s (n_s . f_s)` added to a reference (DESIGN.md section 4), so
/// that the check compares like with like under `--zero-mode mean-dipole`.
fn add_mean_dipole(
    v: &mut [[f64; 3]],
    bx: &PeriodicBox,
    sources: &[[f64; 3]],
    forces: &[[f64; 3]],
    normals: &[[f64; 3]],
) {
    let mut m = [0.0; 3];
    for ((x, f), n) in sources.iter().zip(forces).zip(normals) {
        let fn_ = f[0] * n[0] + f[1] * n[1] + f[2] * n[2];
        for d in 0..3 {
            m[d] += x[d] * fn_;
        }
    }
    let c = 8.0 * std::f64::consts::PI / bx.volume();
    for o in v {
        for d in 0..3 {
            o[d] += c * m[d];
        }
    }
}

/// The RMS relative error `sqrt(sum |u - v|^2 / sum |v|^2)` and the largest pointwise error `|u - v|`
/// relative to the RMS of `v`.
fn relative_errors(u: &[[f64; 3]], v: &[[f64; 3]]) -> (f64, f64) {
    let mut num = 0.0;
    let mut den = 0.0;
    let mut max: f64 = 0.0;
    for (a, b) in u.iter().zip(v) {
        let d2: f64 = (0..3).map(|c| (a[c] - b[c]).powi(2)).sum();
        num += d2;
        den += (0..3).map(|c| b[c] * b[c]).sum::<f64>();
        max = max.max(d2.sqrt());
    }
    let rms_ref = (den / u.len().max(1) as f64).sqrt();
    ((num / den).sqrt(), max / rms_ref)
}
