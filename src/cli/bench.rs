//! `hemobim bench ewald`: the fast layer's benchmark ([`hemobim_fmm::bench`]) as a table on standard
//! output and, with `--csv`, one CSV row per configuration. Times are wall-clock seconds of the fastest
//! of `--repeats` applies, split into phases; memory is the plan's bytes and the process's peak resident
//! set. The benchmark itself (point sets, the classical-sum check, the free-space direct sum, FMM3D) is
//! documented in `hemobim_fmm::bench`. With `--csv PATH`, a plot of the error against the apply time
//! (`hemobim_fmm::bench::svg_plot`) is written next to it, as `PATH` with the extension `.svg`.

use std::path::PathBuf;

use clap::{Args, Subcommand, ValueEnum};
use hemobim_fmm::KernelKind;
use hemobim_fmm::bench::{BenchConfig, BenchRow, PointSet, run, svg_plot};

use super::ewald::{KernelArg, fmm_error};
use super::{CliError, Result};

/// What to benchmark.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// The spectral Ewald sums of `hemobim-fmm` (defaults: the full benchmark of issue 3; it takes long).
    Ewald(BenchEwaldArgs),
    /// The boundary integral operator (Fast against Dense) on discocytes in a periodic box, issue 5's
    /// benchmark ([`crate::bim::bench`]): setup, apply and solve times, GMRES iterations, error against Dense.
    Bim(BenchBimArgs),
}

/// Arguments of `bench bim`. Every list is comma-separated; one row is run for each combination, so a
/// sweep is one list with several entries (cells: scaling; `--lambda` and `--level`: GMRES iterations;
/// `--tol`: error against Dense against time).
#[derive(Debug, Args)]
pub struct BenchBimArgs {
    /// Numbers of cells.
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "N,N,..",
        default_value = "2,10"
    )]
    pub cells: Vec<usize>,
    /// Icosphere levels of each discocyte (3: 642 vertices).
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "L,L,..",
        default_value = "3"
    )]
    pub level: Vec<u32>,
    /// Volume fraction of the cells (hematocrit), in (0, 0.3].
    #[arg(long, default_value_t = 0.15)]
    pub hematocrit: f64,
    /// Viscosity ratios of the cells.
    #[arg(
        long = "lambda",
        value_delimiter = ',',
        value_name = "LAMBDA,..",
        default_value = "5"
    )]
    pub viscosity_ratio: Vec<f64>,
    /// Requested tolerances of the Ewald sums, the quadrature and GMRES.
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "EPS,EPS,..",
        default_value = "1e-6"
    )]
    pub tol: Vec<f64>,
    /// Largest scene, in vertices, that is also solved with the Dense backend for the error column.
    #[arg(long, default_value_t = 1400)]
    pub dense_max_vertices: usize,
    /// Inexact GMRES (relaxed Ewald accuracy in later iterations): `true`, `false` or both.
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "BOOL,..",
        default_value = "true"
    )]
    pub relax: Vec<bool>,
    /// Assemble the Dense reference with pointwise lattice sums (~1e-13) instead of the tabulated periodic
    /// kernel: for tolerances below 1e-6, on coarse meshes (level 1 or 2).
    #[arg(long)]
    pub pointwise_reference: bool,
    /// The reference from the dense discretisation with classical Ewald kernels (~1e-13, assembled real
    /// space, matrix-free k space): for tolerances below 1e-6 at level 3 (minutes per row at 1284 vertices).
    #[arg(long, conflicts_with = "pointwise_reference")]
    pub ewald_reference: bool,
    /// Also write the rows to this CSV file.
    #[arg(long, value_name = "PATH")]
    pub csv: Option<PathBuf>,
}

/// A point set of the benchmark.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PointSetArg {
    /// Uniform random points in the unit cube.
    Uniform,
    /// Points on spheres of 642 points each at 20 % volume fraction (a cell suspension).
    Spheres,
}

/// Arguments of `bench ewald`; every list is comma-separated and defaults to the full benchmark.
#[derive(Debug, Args)]
pub struct BenchEwaldArgs {
    /// Numbers of points N (sources = targets).
    #[arg(long, value_delimiter = ',', value_name = "N,N,..")]
    pub sizes: Option<Vec<usize>>,
    /// Requested tolerances.
    #[arg(long = "tols", value_delimiter = ',', value_name = "EPS,EPS,..")]
    pub tolerances: Option<Vec<f64>>,
    /// Kernels.
    #[arg(long, value_delimiter = ',', value_enum)]
    pub kernels: Option<Vec<KernelArg>>,
    /// Thread counts to time (each run inside its own rayon pool).
    #[arg(long = "thread-counts", value_delimiter = ',', value_name = "T,T,..")]
    pub thread_counts: Option<Vec<usize>>,
    /// Point sets.
    #[arg(long = "point-sets", value_delimiter = ',', value_enum)]
    pub point_sets: Option<Vec<PointSetArg>>,
    /// Applies per configuration; the fastest is reported.
    #[arg(long)]
    pub repeats: Option<usize>,
    /// Largest N checked against the classical Ewald sum.
    #[arg(long)]
    pub check_max_n: Option<usize>,
    /// Largest N of the free-space direct sum.
    #[arg(long)]
    pub direct_max_n: Option<usize>,
    /// Skip the FMM3D comparison (which needs `python3` with `fmm3dpy`).
    #[arg(long)]
    pub no_fmm3d: bool,
    /// Write the rows to this CSV file, and the plot of error against time next to it (`.svg`).
    #[arg(long, value_name = "PATH")]
    pub csv: Option<PathBuf>,
}

fn config(args: &BenchEwaldArgs) -> Result<BenchConfig> {
    let mut cfg = BenchConfig::default();
    if let Some(v) = &args.sizes {
        if v.contains(&0) {
            return Err(CliError::BadArgument(
                "--sizes: every N must be at least 1".into(),
            ));
        }
        cfg.sizes = v.clone();
    }
    if let Some(v) = &args.tolerances {
        if let Some(t) = v.iter().find(|t| !(t.is_finite() && **t > 0.0)) {
            return Err(CliError::BadArgument(format!(
                "--tols: {t} is not a tolerance; give finite numbers in [1e-14, 1e-1]"
            )));
        }
        cfg.tolerances = v.clone();
    }
    if let Some(v) = &args.kernels {
        cfg.kernels = v
            .iter()
            .map(|k| match k {
                KernelArg::Stokeslet => KernelKind::Stokeslet,
                KernelArg::Stresslet => KernelKind::Stresslet,
            })
            .collect();
    }
    if let Some(v) = &args.thread_counts {
        if v.contains(&0) {
            return Err(CliError::BadArgument(
                "--thread-counts: every count must be at least 1".into(),
            ));
        }
        cfg.threads = v.clone();
    }
    if let Some(v) = &args.point_sets {
        cfg.point_sets = v
            .iter()
            .map(|p| match p {
                PointSetArg::Uniform => PointSet::Uniform,
                PointSetArg::Spheres => PointSet::Spheres { vertices: 642 },
            })
            .collect();
    }
    if let Some(r) = args.repeats {
        if r == 0 {
            return Err(CliError::BadArgument("--repeats must be at least 1".into()));
        }
        cfg.repeats = r;
    }
    if let Some(n) = args.check_max_n {
        cfg.check_max_n = n;
    }
    if let Some(n) = args.direct_max_n {
        cfg.direct_max_n = n;
    }
    if args.no_fmm3d {
        cfg.fmm3d_script = None;
    }
    Ok(cfg)
}

/// Runs `hemobim bench ...`.
pub fn run_bench(command: &BenchCommand) -> Result<()> {
    let args = match command {
        BenchCommand::Ewald(args) => args,
        BenchCommand::Bim(args) => return run_bench_bim(args),
    };
    let cfg = config(args)?;
    println!("{}", BenchRow::table_header());
    let mut lines = vec![BenchRow::CSV_HEADER.to_string()];
    let rows = run(&cfg, |r| {
        println!("{}", r.table_line());
        lines.push(r.csv_line());
    })
    .map_err(fmm_error)?;
    if let Some(path) = &args.csv {
        std::fs::write(path, lines.join("\n") + "\n").map_err(|source| CliError::Output {
            path: path.clone(),
            source,
        })?;
        println!("wrote {}", path.display());
        let svg = path.with_extension("svg");
        std::fs::write(&svg, svg_plot(&rows)).map_err(|source| CliError::Output {
            path: svg.clone(),
            source,
        })?;
        println!("wrote {}", svg.display());
    }
    Ok(())
}

/// `bench bim`: runs [`crate::bim::bench::run`], prints its table and optionally writes the CSV.
fn run_bench_bim(args: &BenchBimArgs) -> Result<()> {
    use crate::bim::BimError;
    let cfg = crate::bim::bench::BenchConfig {
        cells: args.cells.clone(),
        levels: args.level.clone(),
        hematocrit: args.hematocrit,
        viscosity_ratios: args.viscosity_ratio.clone(),
        tolerances: args.tol.clone(),
        dense_max_vertices: args.dense_max_vertices,
        relaxation: args.relax.clone(),
        pointwise_reference: args.pointwise_reference,
        ewald_reference: args.ewald_reference,
    };
    let rows = crate::bim::bench::run(&cfg).map_err(|e| match e {
        BimError::InvalidParameter { .. } | BimError::InvalidField { .. } => {
            CliError::BadArgument(e.to_string())
        }
        other => CliError::Internal(other.to_string()),
    })?;
    print!("{}", crate::bim::bench::format_rows(&rows));
    print!("{}", crate::bim::bench::split_rows(&rows));
    if let Some(path) = &args.csv {
        std::fs::write(path, crate::bim::bench::csv_rows(&rows)).map_err(|source| {
            CliError::Output {
                path: path.clone(),
                source,
            }
        })?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
