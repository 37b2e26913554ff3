//! The benchmark of the fast layer, as a library function that `hemobim bench ewald` prints as a table
//! and CSV: spectral Ewald plan and apply times split by phase, the plan's memory and the process's peak
//! resident memory, the achieved error against the classical sum at a few targets, the free-space direct
//! sum and FMM3D's `stfmm3d` (through `fmm/benches/fmm3d_compare.py`) at the same `N` and tolerance.
//!
//! Point sets: uniform random points in the unit cube, or points on spheres of 642 quasi-uniform
//! (Fibonacci) points each, as many spheres as `N` needs, at 20 % volume fraction on a jittered lattice
//! (what a suspension of cells looks like); strengths are random forces, normals the outward radial
//! (spheres) or random unit vectors (uniform). Runs are timed inside a rayon pool of the requested size.

use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::direct;
use crate::error::{FmmError, Result};
use crate::ewald::{EwaldOptions, EwaldPlan};
use crate::kernels::KernelKind;
use crate::periodic_box::PeriodicBox;

/// A kind of point set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointSet {
    /// Uniform random points in the box.
    Uniform,
    /// Points on spheres of `vertices` points each (module docs).
    Spheres {
        /// Points per sphere (642: an icosphere of 4 levels).
        vertices: usize,
    },
}

impl std::fmt::Display for PointSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PointSet::Uniform => write!(f, "uniform"),
            PointSet::Spheres { vertices } => write!(f, "spheres{vertices}"),
        }
    }
}

/// What to run.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchConfig {
    /// Numbers of points (sources = targets).
    pub sizes: Vec<usize>,
    /// Requested tolerances.
    pub tolerances: Vec<f64>,
    /// Kernels.
    pub kernels: Vec<KernelKind>,
    /// Thread counts.
    pub threads: Vec<usize>,
    /// Point sets.
    pub point_sets: Vec<PointSet>,
    /// Applies per configuration; the fastest is reported.
    pub repeats: usize,
    /// Targets at which the classical Ewald sum checks the result (0: no check), for `N` up to
    /// `check_max_n`.
    pub check_targets: usize,
    /// Largest `N` checked against the classical sum.
    pub check_max_n: usize,
    /// Largest `N` for the free-space direct sum (timed at up to 20 000 targets and scaled to `N`).
    pub direct_max_n: usize,
    /// The FMM3D comparison script (`None`: skipped), run with `python3`.
    pub fmm3d_script: Option<PathBuf>,
    /// Largest `N` for FMM3D.
    pub fmm3d_max_n: usize,
    /// Seed of the point sets.
    pub seed: u64,
}

impl Default for BenchConfig {
    /// The benchmark: N = 1e3..1e6, tolerances 1e-3..1e-12, both kernels, 1 and 2 threads,
    /// uniform and sphere points, direct sums to 1e5, FMM3D to 1e6.
    fn default() -> Self {
        BenchConfig {
            sizes: vec![1_000, 10_000, 100_000, 1_000_000],
            tolerances: vec![1e-3, 1e-6, 1e-9, 1e-12],
            kernels: vec![KernelKind::Stokeslet, KernelKind::Stresslet],
            threads: vec![1, 2],
            point_sets: vec![PointSet::Uniform, PointSet::Spheres { vertices: 642 }],
            repeats: 2,
            check_targets: 20,
            check_max_n: 100_000,
            direct_max_n: 100_000,
            fmm3d_script: Some(PathBuf::from(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/benches/fmm3d_compare.py"
            ))),
            fmm3d_max_n: 1_000_000,
            seed: 1,
        }
    }
}

/// One measured configuration. Times in seconds, memory in bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchRow {
    /// Kernel.
    pub kernel: KernelKind,
    /// Point set.
    pub points: PointSet,
    /// Number of points.
    pub n: usize,
    /// Requested tolerance.
    pub tolerance: f64,
    /// Threads.
    pub threads: usize,
    /// Chosen `xi`.
    pub xi: f64,
    /// Chosen `r_c`.
    pub r_c: f64,
    /// Chosen grid.
    pub grid: [usize; 3],
    /// Chosen window support.
    pub support: usize,
    /// Predicted RMS relative error.
    pub predicted_error: f64,
    /// Plan time.
    pub plan_s: f64,
    /// Fastest apply.
    pub apply_s: f64,
    /// Its real-space phase.
    pub real_s: f64,
    /// Its window-weight phase.
    pub weights_s: f64,
    /// Its spreading phase.
    pub spread_s: f64,
    /// Its FFT phase.
    pub fft_s: f64,
    /// Its k-space scaling phase.
    pub kspace_s: f64,
    /// Its gathering phase.
    pub gather_s: f64,
    /// Bytes held by the plan.
    pub plan_bytes: usize,
    /// Peak resident memory of the process so far (`VmHWM`), if readable.
    pub peak_rss_bytes: Option<usize>,
    /// Achieved RMS relative error against the classical sum at the check targets.
    pub achieved_error: Option<f64>,
    /// Free-space direct sum time (scaled from the timed targets to all `N`).
    pub direct_s: Option<f64>,
    /// FMM3D `stfmm3d` time at the same `N`, tolerance and threads.
    pub fmm3d_s: Option<f64>,
}

impl BenchRow {
    /// The header of the fixed-width table that [`Self::table_line`] fills: times in seconds of one apply
    /// (plan separately), split by phase; achieved RMS relative error; peak resident memory in MiB; the
    /// free-space direct sum and FMM3D in seconds (`-` where not measured).
    pub fn table_header() -> String {
        format!(
            "{:<10} {:<10} {:>8} {:>6} {:>3} {:>14} {:>2} {:>8} {:>8} {:>7} {:>7} {:>7} {:>7} {:>7} {:>9} {:>9} {:>8} {:>8}",
            "kernel",
            "points",
            "N",
            "tol",
            "thr",
            "grid",
            "P",
            "plan",
            "apply",
            "real",
            "spread",
            "fft",
            "gather",
            "weights",
            "achieved",
            "peakMiB",
            "direct",
            "fmm3d"
        )
    }

    /// This row as one line of the table headed by [`Self::table_header`].
    pub fn table_line(&self) -> String {
        let o = |v: Option<f64>, p: usize| v.map_or("-".to_string(), |x| format!("{x:.p$}"));
        format!(
            "{:<10} {:<10} {:>8} {:>6.0e} {:>3} {:>14} {:>2} {:>8.3} {:>8.3} {:>7.3} {:>7.3} {:>7.3} {:>7.3} {:>7.3} {:>9} {:>9} {:>8} {:>8}",
            self.kernel.to_string(),
            self.points.to_string(),
            self.n,
            self.tolerance,
            self.threads,
            format!("{}x{}x{}", self.grid[0], self.grid[1], self.grid[2]),
            self.support,
            self.plan_s,
            self.apply_s,
            self.real_s,
            self.spread_s,
            self.fft_s,
            self.gather_s,
            self.weights_s,
            self.achieved_error
                .map_or("-".into(), |e| format!("{e:.1e}")),
            self.peak_rss_bytes
                .map_or("-".into(), |b| format!("{}", b >> 20)),
            o(self.direct_s, 2),
            o(self.fmm3d_s, 3),
        )
    }

    /// The CSV header matching [`Self::csv_line`].
    pub const CSV_HEADER: &'static str = "kernel,points,n,tolerance,threads,xi,r_c,m1,m2,m3,support,\
predicted_error,plan_s,apply_s,real_s,weights_s,spread_s,fft_s,kspace_s,gather_s,plan_bytes,peak_rss_bytes,\
achieved_error,direct_s,fmm3d_s";

    /// The row as one CSV line (empty fields for absent values).
    pub fn csv_line(&self) -> String {
        let o = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x:e}"));
        format!(
            "{},{},{},{:e},{},{},{},{},{},{},{},{:e},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            self.kernel,
            self.points,
            self.n,
            self.tolerance,
            self.threads,
            self.xi,
            self.r_c,
            self.grid[0],
            self.grid[1],
            self.grid[2],
            self.support,
            self.predicted_error,
            self.plan_s,
            self.apply_s,
            self.real_s,
            self.weights_s,
            self.spread_s,
            self.fft_s,
            self.kspace_s,
            self.gather_s,
            self.plan_bytes,
            self.peak_rss_bytes.map_or(String::new(), |v| v.to_string()),
            o(self.achieved_error),
            o(self.direct_s),
            o(self.fmm3d_s),
        )
    }
}

/// Positions, forces and normals of a benchmark point set.
pub type Points = (Vec<[f64; 3]>, Vec<[f64; 3]>, Vec<[f64; 3]>);

/// Points, forces and normals of a point set in the unit cube.
pub fn point_set(set: PointSet, n: usize, seed: u64) -> Points {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut x = Vec::with_capacity(n);
    let mut nr = Vec::with_capacity(n);
    match set {
        PointSet::Uniform => {
            for _ in 0..n {
                x.push(std::array::from_fn(|_| rng.gen_range(0.0..1.0)));
                let v: [f64; 3] = std::array::from_fn(|_| rng.gen_range(-1.0..1.0));
                let s = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt().max(1e-12);
                nr.push(v.map(|c| c / s));
            }
        }
        PointSet::Spheres { vertices } => {
            let count = n.div_ceil(vertices.max(1));
            let side = (count as f64).cbrt().ceil() as usize;
            let radius = (0.2 * 3.0 / (4.0 * std::f64::consts::PI * count as f64)).cbrt();
            let cell = 1.0 / side as f64;
            let jitter = (0.5 * cell - radius).max(0.0);
            let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
            'outer: for s in 0..count {
                let c = [s % side, (s / side) % side, s / (side * side)];
                let centre: [f64; 3] = std::array::from_fn(|d| {
                    (c[d] as f64 + 0.5) * cell + rng.gen_range(-jitter..=jitter)
                });
                for i in 0..vertices {
                    if x.len() == n {
                        break 'outer;
                    }
                    let z = 1.0 - 2.0 * (i as f64 + 0.5) / vertices as f64;
                    let r = (1.0 - z * z).sqrt();
                    let ph = golden * i as f64;
                    let u = [r * ph.cos(), r * ph.sin(), z];
                    x.push(std::array::from_fn(|d| {
                        (centre[d] + radius * u[d]).rem_euclid(1.0)
                    }));
                    nr.push(u);
                }
            }
        }
    }
    let f = (0..n)
        .map(|_| std::array::from_fn(|_| rng.gen_range(-1.0..1.0)))
        .collect();
    (x, f, nr)
}

/// The peak resident memory of this process (`VmHWM` of `/proc/self/status`), if readable.
pub fn peak_rss_bytes() -> Option<usize> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: usize = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Runs the benchmark, calling `progress` with each row as it is measured.
pub fn run(cfg: &BenchConfig, mut progress: impl FnMut(&BenchRow)) -> Result<Vec<BenchRow>> {
    let bx = PeriodicBox::cube(1.0)?;
    let mut rows = Vec::new();
    for &set in &cfg.point_sets {
        for &n in &cfg.sizes {
            let (x, f, nr) = point_set(set, n, cfg.seed);
            for &kind in &cfg.kernels {
                for &tol in &cfg.tolerances {
                    let mut check: Option<Vec<[f64; 3]>> = None;
                    let mut direct_done: Option<f64> = None;
                    for &threads in &cfg.threads {
                        let pool = rayon::ThreadPoolBuilder::new()
                            .num_threads(threads)
                            .build()
                            .map_err(|e| {
                                FmmError::Unsupported(format!("thread pool of {threads}: {e}"))
                            })?;
                        let row = pool.install(|| -> Result<BenchRow> {
                            let t = Instant::now();
                            let mut plan = EwaldPlan::new(&bx, kind, EwaldOptions::new(tol, n))?;
                            let plan_s = t.elapsed().as_secs_f64();
                            let mut out = vec![[0.0; 3]; n];
                            let mut best: Option<crate::ewald::PhaseTimings> = None;
                            for _ in 0..cfg.repeats.max(1) {
                                match kind {
                                    KernelKind::Stokeslet => {
                                        plan.apply_stokeslet(&x, &f, None, &mut out)?
                                    }
                                    KernelKind::Stresslet => {
                                        plan.apply_stresslet(&x, &f, &nr, None, &mut out)?
                                    }
                                }
                                let tm = plan.timings();
                                if best.is_none_or(|b| tm.total < b.total) {
                                    best = Some(tm);
                                }
                            }
                            let tm = best.unwrap_or_default();
                            let nt = cfg.check_targets.min(n);
                            let achieved = if nt > 0 && n <= cfg.check_max_n {
                                if check.is_none() {
                                    let tg = &x[..nt];
                                    check = Some(match kind {
                                        KernelKind::Stokeslet => {
                                            direct::ewald_stokeslet(&bx, &x, &f, tg)?
                                        }
                                        KernelKind::Stresslet => {
                                            direct::ewald_stresslet(&bx, &x, &f, &nr, tg)?
                                        }
                                    });
                                }
                                check
                                    .as_ref()
                                    .map(|r| direct::rms_relative_error(&out[..nt], r))
                            } else {
                                None
                            };
                            let direct_s = if n <= cfg.direct_max_n
                                && (threads == 1 || direct_done.is_none())
                            {
                                let nt = n.min(20_000);
                                let t = Instant::now();
                                match kind {
                                    KernelKind::Stokeslet => {
                                        direct::free_space_stokeslet(&x, &f, &x[..nt])?;
                                    }
                                    KernelKind::Stresslet => {
                                        direct::free_space_stresslet(&x, &f, &nr, &x[..nt])?;
                                    }
                                }
                                Some(t.elapsed().as_secs_f64() * n as f64 / nt as f64)
                            } else {
                                None
                            };
                            let p = plan.params().clone();
                            Ok(BenchRow {
                                kernel: kind,
                                points: set,
                                n,
                                tolerance: tol,
                                threads,
                                xi: p.xi,
                                r_c: p.r_c,
                                grid: p.grid,
                                support: p.support,
                                predicted_error: p.predicted.total,
                                plan_s,
                                apply_s: tm.total,
                                real_s: tm.real_space,
                                weights_s: tm.weights,
                                spread_s: tm.spreading,
                                fft_s: tm.fft,
                                kspace_s: tm.kspace,
                                gather_s: tm.gathering,
                                plan_bytes: plan.memory_bytes(),
                                peak_rss_bytes: peak_rss_bytes(),
                                achieved_error: achieved,
                                direct_s,
                                fmm3d_s: None,
                            })
                        })?;
                        direct_done = direct_done.or(row.direct_s);
                        let mut row = row;
                        if set == PointSet::Uniform
                            && n <= cfg.fmm3d_max_n
                            && let Some(script) = &cfg.fmm3d_script
                        {
                            row.fmm3d_s = fmm3d_time(script, kind, n, tol, threads, cfg.seed);
                        }
                        progress(&row);
                        rows.push(row);
                    }
                }
            }
        }
    }
    Ok(rows)
}

/// Runs the FMM3D script and reads the time of `stfmm3d` from its output line `time <seconds>`; `None`
/// when Python or fmm3dpy is missing or the run fails (a warning is logged).
pub fn fmm3d_time(
    script: &std::path::Path,
    kind: KernelKind,
    n: usize,
    tol: f64,
    threads: usize,
    seed: u64,
) -> Option<f64> {
    let out = Command::new("python3")
        .arg(script)
        .args([
            "--kernel",
            &kind.to_string(),
            "--n",
            &n.to_string(),
            "--eps",
            &format!("{tol:e}"),
        ])
        .args(["--seed", &seed.to_string()])
        .env("OMP_NUM_THREADS", threads.to_string())
        .output();
    match out {
        Ok(o) if o.status.success() => {
            let s = String::from_utf8_lossy(&o.stdout);
            s.lines()
                .find_map(|l| l.strip_prefix("time ").and_then(|v| v.trim().parse().ok()))
        }
        Ok(o) => {
            tracing::warn!(stderr = %String::from_utf8_lossy(&o.stderr), "fmm3d comparison failed");
            None
        }
        Err(e) => {
            tracing::warn!(error = %e, "python3 not runnable; fmm3d comparison skipped");
            None
        }
    }
}

/// An SVG plot (written by hand, no font or system library) of the error against the apply time, one
/// marker per row: the achieved RMS relative error where it was measured, else the predicted one (open
/// marker); log-log axes; colour by `N`, shape by kernel (circle: Stokeslet, square: stresslet), rows of
/// one kernel, `N`, point set and thread count joined in order of tolerance.
pub fn svg_plot(rows: &[BenchRow]) -> String {
    let (w, h) = (760.0, 520.0);
    let (x0, x1, y0, y1) = (80.0, w - 220.0, 30.0, h - 60.0);
    let pts: Vec<(f64, f64, bool)> = rows
        .iter()
        .map(|r| {
            let (e, measured) = match r.achieved_error {
                Some(e) if e > 0.0 => (e, true),
                _ => (r.predicted_error, false),
            };
            (r.apply_s.max(1e-6), e.max(1e-16), measured)
        })
        .collect();
    let decades = |v: &mut dyn Iterator<Item = f64>| -> (f64, f64) {
        let (lo, hi) = v.fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x), b.max(x)));
        if lo > hi {
            (0.0, 1.0)
        } else {
            let (a, b) = (lo.log10().floor(), hi.log10().ceil());
            (a, if b > a { b } else { a + 1.0 })
        }
    };
    let (tx0, tx1) = decades(&mut pts.iter().map(|p| p.0));
    let (ey0, ey1) = decades(&mut pts.iter().map(|p| p.1));
    let px = |t: f64| x0 + (t.log10() - tx0) / (tx1 - tx0) * (x1 - x0);
    let py = |e: f64| y1 - (e.log10() - ey0) / (ey1 - ey0) * (y1 - y0);
    let palette = [
        "#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e", "#e6ab02", "#a6761d", "#666666",
    ];
    let mut sizes: Vec<usize> = rows.iter().map(|r| r.n).collect();
    sizes.sort_unstable();
    sizes.dedup();
    let colour =
        |n: usize| palette[sizes.iter().position(|&s| s == n).unwrap_or(0) % palette.len()];
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" \
         font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    );
    s += &format!(
        "<rect x=\"{x0}\" y=\"{y0}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"black\"/>\n",
        x1 - x0,
        y1 - y0
    );
    for d in (tx0 as i64)..=(tx1 as i64) {
        let x = px(10f64.powi(d as i32));
        s += &format!(
            "<line x1=\"{x:.1}\" y1=\"{y0}\" x2=\"{x:.1}\" y2=\"{y1}\" stroke=\"#ddd\"/>\
             <text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">1e{d}</text>\n",
            y1 + 16.0
        );
    }
    for d in (ey0 as i64)..=(ey1 as i64) {
        let y = py(10f64.powi(d as i32));
        s += &format!(
            "<line x1=\"{x0}\" y1=\"{y:.1}\" x2=\"{x1}\" y2=\"{y:.1}\" stroke=\"#ddd\"/>\
             <text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">1e{d}</text>\n",
            x0 - 6.0,
            y + 4.0
        );
    }
    s += &format!(
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">apply time (s)</text>\n\
         <text x=\"20\" y=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 20 {})\">RMS relative error</text>\n",
        0.5 * (x0 + x1),
        h - 20.0,
        0.5 * (y0 + y1),
        0.5 * (y0 + y1)
    );
    // series: same kernel, points, N, threads, in order of tolerance
    let mut keys: Vec<(String, String, usize, usize)> = Vec::new();
    for r in rows {
        let k = (r.kernel.to_string(), r.points.to_string(), r.n, r.threads);
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    for k in &keys {
        let mut idx: Vec<usize> = (0..rows.len())
            .filter(|&i| {
                let r = &rows[i];
                (r.kernel.to_string(), r.points.to_string(), r.n, r.threads) == *k
            })
            .collect();
        idx.sort_by(|&a, &b| rows[b].tolerance.total_cmp(&rows[a].tolerance));
        let c = colour(k.2);
        let dash = if k.3 > 1 {
            ""
        } else {
            " stroke-dasharray=\"4 3\""
        };
        let path: Vec<String> = idx
            .iter()
            .map(|&i| format!("{:.1},{:.1}", px(pts[i].0), py(pts[i].1)))
            .collect();
        s += &format!(
            "<polyline points=\"{}\" fill=\"none\" stroke=\"{c}\"{dash}/>\n",
            path.join(" ")
        );
        for &i in &idx {
            let (x, y) = (px(pts[i].0), py(pts[i].1));
            let fill = if pts[i].2 { c } else { "white" };
            s += &match rows[i].kernel {
                KernelKind::Stokeslet => format!(
                    "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"4\" fill=\"{fill}\" stroke=\"{c}\"><title>{} {} N={} tol={:e} thr={}: {:.3} s</title></circle>\n",
                    k.0, k.1, k.2, rows[i].tolerance, k.3, rows[i].apply_s
                ),
                KernelKind::Stresslet => format!(
                    "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"8\" height=\"8\" fill=\"{fill}\" stroke=\"{c}\"><title>{} {} N={} tol={:e} thr={}: {:.3} s</title></rect>\n",
                    x - 4.0,
                    y - 4.0,
                    k.0,
                    k.1,
                    k.2,
                    rows[i].tolerance,
                    k.3,
                    rows[i].apply_s
                ),
            };
        }
    }
    // legend
    let mut ly = y0 + 10.0;
    for &n in &sizes {
        s += &format!(
            "<line x1=\"{}\" y1=\"{ly}\" x2=\"{}\" y2=\"{ly}\" stroke=\"{}\" stroke-width=\"3\"/>\
             <text x=\"{}\" y=\"{}\">N = {n}</text>\n",
            x1 + 15.0,
            x1 + 35.0,
            colour(n),
            x1 + 42.0,
            ly + 4.0
        );
        ly += 18.0;
    }
    s += &format!(
        "<circle cx=\"{}\" cy=\"{}\" r=\"4\" fill=\"black\"/><text x=\"{}\" y=\"{}\">Stokeslet</text>\n\
         <rect x=\"{}\" y=\"{}\" width=\"8\" height=\"8\" fill=\"black\"/><text x=\"{}\" y=\"{}\">stresslet</text>\n\
         <text x=\"{}\" y=\"{}\">filled: achieved, open: predicted</text>\n\
         <text x=\"{}\" y=\"{}\">solid: 2+ threads, dashed: 1</text>\n",
        x1 + 25.0,
        ly + 6.0,
        x1 + 42.0,
        ly + 10.0,
        x1 + 21.0,
        ly + 20.0,
        x1 + 42.0,
        ly + 28.0,
        x1 + 15.0,
        ly + 50.0,
        x1 + 15.0,
        ly + 68.0
    );
    s += "</svg>\n";
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(
        kernel: KernelKind,
        n: usize,
        tol: f64,
        apply_s: f64,
        achieved: Option<f64>,
    ) -> BenchRow {
        BenchRow {
            kernel,
            points: PointSet::Uniform,
            n,
            tolerance: tol,
            threads: 2,
            xi: 10.0,
            r_c: 0.3,
            grid: [32, 32, 32],
            support: 8,
            predicted_error: tol / 3.0,
            plan_s: 0.1,
            apply_s,
            real_s: 0.0,
            weights_s: 0.0,
            spread_s: 0.0,
            fft_s: 0.0,
            kspace_s: 0.0,
            gather_s: 0.0,
            plan_bytes: 0,
            peak_rss_bytes: None,
            achieved_error: achieved,
            direct_s: None,
            fmm3d_s: None,
        }
    }

    /// The plot is one SVG document with a marker per row (circles for the Stokeslet, squares for the
    /// stresslet), a line per series and finite coordinates.
    #[test]
    fn svg_plot_has_a_marker_per_row() {
        let rows = vec![
            row(KernelKind::Stokeslet, 1000, 1e-3, 0.01, Some(2e-4)),
            row(KernelKind::Stokeslet, 1000, 1e-6, 0.03, Some(3e-7)),
            row(KernelKind::Stresslet, 100_000, 1e-6, 1.5, None),
        ];
        let s = svg_plot(&rows);
        assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"));
        assert_eq!(s.matches("<circle cx").count(), 2 + 1); // two rows and the legend
        assert_eq!(s.matches("<rect x").count(), 1 + 1 + 1); // frame, one row, legend
        assert_eq!(s.matches("<polyline").count(), 2);
        assert!(!s.contains("NaN") && !s.contains("inf"));
    }
}
