//! The bending study (issue 4 item 5; the static evaluation of Guckenberger et al. 2016, CPC 207, 1-23):
//! errors of H, Lap_S H and the normal force density of the five Helfrich bending methods against the
//! analytic values on a sphere, an oblate (c = 0.5) and a prolate (c = 2) spheroid and the Evans-Fung
//! discocyte, for icosphere levels 2 to 6, on icosphere-derived meshes and on jittered meshes.
//!
//! Run: `cargo run --release --example bending_study`. Writes into `validation/bending/`: `errors.csv`
//! (every measurement), `README.md` (tables, convergence orders, verdicts) and one SVG per shape and mesh
//! kind (`<shape>_<mesh>.svg`: top row RMS, bottom row max error; columns H, Lap_S H, f_n).

use std::fmt::Write as _;
use std::fs;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use hemobim::mechanics::bending::analytic::AxisymmetricShape;
use hemobim::mechanics::bending::{BendingMethod, HelfrichParams};
use hemobim::mesh::generators::{DISCOCYTE_CONFORMAL_WEIGHT, discocyte_with_weight};
use hemobim::mesh::vec3::{dot, norm, sub};
use hemobim::mesh::{TriMesh, discocyte, icosphere, spheroid};
use plotters::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Jitter amplitude: tangential displacement up to this fraction of the vertex's mean edge length.
const JITTER: f64 = 0.25;
/// Base seed of the jitter (level added).
const SEED: u64 = 20_160_901;
const LEVELS: [u32; 5] = [2, 3, 4, 5, 6];
const OUT: &str = "validation/bending";

/// A test surface.
struct Shape {
    name: &'static str,
    title: &'static str,
    exact: AxisymmetricShape,
    mesh: fn(u32) -> TriMesh,
}

fn shapes() -> Vec<Shape> {
    vec![
        Shape {
            name: "sphere",
            title: "sphere R = 1",
            exact: AxisymmetricShape::sphere(1.0).unwrap(),
            mesh: |l| icosphere(l, 1.0).unwrap(),
        },
        Shape {
            name: "oblate",
            title: "oblate spheroid a = 1, c = 0.5",
            exact: AxisymmetricShape::spheroid(1.0, 0.5).unwrap(),
            mesh: |l| spheroid(l, 1.0, 0.5).unwrap(),
        },
        Shape {
            name: "prolate",
            title: "prolate spheroid a = 1, c = 2",
            exact: AxisymmetricShape::spheroid(1.0, 2.0).unwrap(),
            mesh: |l| spheroid(l, 1.0, 2.0).unwrap(),
        },
        Shape {
            name: "discocyte",
            title: "Evans-Fung discocyte R = 1",
            exact: AxisymmetricShape::evans_fung(1.0).unwrap(),
            mesh: |l| discocyte(l, 1.0).unwrap(),
        },
        Shape {
            name: "discocyte_blend",
            title: "Evans-Fung discocyte R = 1, icosphere with blended map",
            exact: AxisymmetricShape::evans_fung(1.0).unwrap(),
            mesh: |l| discocyte_with_weight(l, 1.0, DISCOCYTE_CONFORMAL_WEIGHT).unwrap(),
        },
        Shape {
            name: "discocyte_conformal",
            title: "Evans-Fung discocyte R = 1, conformal map",
            exact: AxisymmetricShape::evans_fung(1.0).unwrap(),
            mesh: |l| discocyte_with_weight(l, 1.0, 1.0).unwrap(),
        },
    ]
}

/// Tangential jitter with projection back onto the exact surface.
fn jitter(mesh: &TriMesh, shape: &AxisymmetricShape, seed: u64) -> TriMesh {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = mesh.vertices.len();
    let (mut len, mut cnt) = (vec![0.0; n], vec![0usize; n]);
    for f in &mesh.faces {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            let l = norm(sub(mesh.vertices[a], mesh.vertices[b]));
            len[a] += l;
            len[b] += l;
            cnt[a] += 1;
            cnt[b] += 1;
        }
    }
    let vertices = mesh
        .vertices
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            let nrm = shape.exact(x).normal;
            let r: [f64; 3] = [0, 1, 2].map(|_| rng.gen_range(-1.0..1.0));
            let t = sub(r, nrm.map(|c| c * dot(r, nrm)));
            let tl = norm(t).max(1e-300);
            let amp = JITTER * rng.gen_range(0.0..1.0) * len[i] / cnt[i] as f64;
            shape.project([0, 1, 2].map(|c| x[c] + amp * t[c] / tl))
        })
        .collect();
    TriMesh::new(vertices, mesh.faces.clone())
}

/// One measurement.
#[derive(Clone, Debug)]
struct Row {
    shape: &'static str,
    mesh: &'static str,
    level: u32,
    method: BendingMethod,
    n: usize,
    h: f64,
    /// [H, LapH, f] x [max, rms]
    err: [[f64; 2]; 3],
    /// Whether the quantity's error is absolute (exact value identically zero): H, LapH, f.
    absolute: [bool; 3],
    seconds: f64,
    min_angle: f64,
    /// Discrete energy of methods A and B.
    energy: Option<f64>,
}

/// Max and RMS error, relative to max |exact| and RMS(exact); absolute in units of `scale` when the exact
/// field vanishes identically.
fn norms(num: &[f64], exact: &[f64], scale: f64) -> ([f64; 2], bool) {
    let emax = num
        .iter()
        .zip(exact)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let erms = (num
        .iter()
        .zip(exact)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        / num.len() as f64)
        .sqrt();
    let xmax = exact.iter().map(|a| a.abs()).fold(0.0, f64::max);
    let xrms = (exact.iter().map(|a| a * a).sum::<f64>() / exact.len() as f64).sqrt();
    if xmax < 1e-9 * scale {
        ([emax / scale, erms / scale], true)
    } else {
        ([emax / xmax, erms / xrms], false)
    }
}

fn measure(
    shape: &Shape,
    kind: &'static str,
    mesh: &TriMesh,
    level: u32,
    rows: &mut Vec<Row>,
) -> Result<()> {
    let params = HelfrichParams::new(1.0, 0.0)?;
    let exact: Vec<_> = mesh
        .vertices
        .iter()
        .map(|&x| shape.exact.exact(x))
        .collect();
    let h_ex: Vec<f64> = exact.iter().map(|e| e.mean_curvature).collect();
    let l_ex: Vec<f64> = exact.iter().map(|e| e.laplacian_mean_curvature).collect();
    let f_ex: Vec<f64> = exact
        .iter()
        .map(|e| e.normal_force_density(&params))
        .collect();
    let h = mesh.edge_lengths().iter().sum::<f64>() / mesh.edge_lengths().len() as f64;
    let min_angle = mesh.quality().min_angle_deg;
    for method in BendingMethod::ALL {
        let law = method.law(params);
        let t0 = Instant::now();
        let res = law.evaluate(mesh).with_context(|| {
            format!(
                "method {} on {} {kind} level {level}",
                method.letter(),
                shape.name
            )
        })?;
        let seconds = t0.elapsed().as_secs_f64();
        let f_num: Vec<f64> = res
            .fields
            .force_density
            .iter()
            .zip(&exact)
            .map(|(f, e)| dot(*f, e.normal))
            .collect();
        let (eh, ah) = norms(&res.fields.mean_curvature, &h_ex, 1.0);
        let (el, al) = norms(&res.fields.laplacian_mean_curvature, &l_ex, 1.0);
        let (ef, af) = norms(&f_num, &f_ex, 1.0);
        rows.push(Row {
            shape: shape.name,
            mesh: kind,
            level,
            method,
            n: mesh.vertices.len(),
            h,
            err: [eh, el, ef],
            absolute: [ah, al, af],
            seconds,
            min_angle,
            energy: res.force.energy,
        });
        eprintln!(
            "{:9} {:8} L{level} {}: H {:.2e}/{:.2e}  LapH {:.2e}/{:.2e}  f {:.2e}/{:.2e}  ({seconds:.2} s)",
            shape.name,
            kind,
            method.letter(),
            eh[0],
            eh[1],
            el[0],
            el[1],
            ef[0],
            ef[1]
        );
    }
    Ok(())
}

/// Least-squares slope of `-log(err)` against `log(h)` over the rows (the convergence order).
fn order(points: &[(f64, f64)]) -> f64 {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(_, e)| *e > 0.0)
        .map(|(h, e)| (h.ln(), e.ln()))
        .collect();
    let n = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (mx, my) = (sx / n, sy / n);
    let (mut num, mut den) = (0.0, 0.0);
    for (x, y) in &pts {
        num += (x - mx) * (y - my);
        den += (x - mx) * (x - mx);
    }
    num / den
}

const QNAMES: [&str; 3] = ["H", "Lap_S H", "f_n"];

fn color(m: BendingMethod) -> RGBColor {
    match m {
        BendingMethod::DihedralA => RGBColor(214, 39, 40),
        BendingMethod::CotangentEnergyB => RGBColor(31, 119, 180),
        BendingMethod::CotangentStrongC => RGBColor(44, 160, 44),
        BendingMethod::BelkinD => RGBColor(148, 103, 189),
        BendingMethod::FittingE => RGBColor(0, 0, 0),
    }
}

fn plot(path: &Path, title: &str, rows: &[&Row]) -> Result<()> {
    let root = SVGBackend::new(path, (1200, 720)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    let panels = root.split_evenly((2, 3));
    for (p, area) in panels.iter().enumerate() {
        let (norm_i, q) = (p / 3, p % 3);
        let norm_name = if norm_i == 0 { "RMS" } else { "max" };
        let vals: Vec<f64> = rows
            .iter()
            .map(|r| r.err[q][1 - norm_i].max(1e-12))
            .collect();
        let (lo, hi) = vals
            .iter()
            .fold((f64::INFINITY, 0.0_f64), |(a, b), v| (a.min(*v), b.max(*v)));
        let hs: Vec<f64> = rows.iter().map(|r| r.h).collect();
        let (hlo, hhi) = hs
            .iter()
            .fold((f64::INFINITY, 0.0_f64), |(a, b), v| (a.min(*v), b.max(*v)));
        let abs = rows.first().map(|r| r.absolute[q]).unwrap_or(false);
        let cap = format!(
            "{norm_name} error of {} ({})",
            QNAMES[q],
            if abs { "absolute" } else { "relative" }
        );
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .caption(cap, ("sans-serif", 15))
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d(
                (hlo / 1.2..hhi * 1.2).log_scale(),
                (lo / 2.0..hi * 2.0).log_scale(),
            )?;
        chart
            .configure_mesh()
            .x_desc("mean edge length h")
            .y_desc("error")
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .x_label_formatter(&|v| format!("{v:.3}"))
            .draw()?;
        for m in BendingMethod::ALL {
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.method == m)
                .map(|r| (r.h, r.err[q][1 - norm_i].max(1e-12)))
                .collect();
            let c = color(m);
            chart
                .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))?
                .label(format!("{} {}", m.letter(), m.description()))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
            chart.draw_series(pts.iter().map(|&(x, y)| Circle::new((x, y), 3, c.filled())))?;
        }
        if p == 0 {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 11))
                .position(SeriesLabelPosition::LowerLeft)
                .draw()?;
        }
    }
    root.present()?;
    Ok(())
}

fn main() -> Result<()> {
    let out = Path::new(OUT);
    fs::create_dir_all(out)?;
    let t_all = Instant::now();
    let mut rows = Vec::new();
    for shape in shapes() {
        for &level in &LEVELS {
            let regular = (shape.mesh)(level);
            let resid = regular
                .vertices
                .iter()
                .map(|&x| shape.exact.residual(x))
                .fold(0.0, f64::max);
            anyhow::ensure!(
                resid < 1e-12,
                "{} level {level}: vertices off the surface by {resid:e}",
                shape.name
            );
            measure(&shape, "regular", &regular, level, &mut rows)?;
            let jit = jitter(&regular, &shape.exact, SEED + level as u64);
            measure(&shape, "jittered", &jit, level, &mut rows)?;
        }
    }

    // CSV of every measurement.
    let mut csv = String::from(
        "shape,mesh,level,method,vertices,mean_edge,min_angle_deg,H_max,H_rms,LapH_max,LapH_rms,fn_max,fn_rms,H_abs,LapH_abs,fn_abs,seconds\n",
    );
    for r in &rows {
        writeln!(
            csv,
            "{},{},{},{},{},{:.6e},{:.3},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{},{},{},{:.4}",
            r.shape,
            r.mesh,
            r.level,
            r.method.letter(),
            r.n,
            r.h,
            r.min_angle,
            r.err[0][0],
            r.err[0][1],
            r.err[1][0],
            r.err[1][1],
            r.err[2][0],
            r.err[2][1],
            r.absolute[0],
            r.absolute[1],
            r.absolute[2],
            r.seconds
        )?;
    }
    fs::write(out.join("errors.csv"), csv)?;

    // Plots.
    for shape in shapes() {
        for kind in ["regular", "jittered"] {
            let sel: Vec<&Row> = rows
                .iter()
                .filter(|r| r.shape == shape.name && r.mesh == kind)
                .collect();
            plot(
                &out.join(format!("{}_{kind}.svg", shape.name)),
                &format!("{} ({kind} mesh)", shape.title),
                &sel,
            )?;
        }
    }

    // README.
    let mut md = String::new();
    md.push_str(README_HEAD);
    // Orders.
    md.push_str("\n## Measured convergence orders\n\n");
    md.push_str(
        "Least-squares slope `p` of `log(error)` against `log(h)` over levels 3 to 6 (`error ~ h^p`; \
         positive = converging, near zero = stagnating, negative = diverging), RMS norm, and in brackets the \
         local order of the last refinement (level 5 to 6).\n\n",
    );
    md.push_str("| shape | mesh | method | H | Lap_S H | f_n |\n|---|---|---|---|---|---|\n");
    let mut verdict_data: Vec<(BendingMethod, [f64; 3])> = Vec::new();
    for shape in shapes() {
        for kind in ["regular", "jittered"] {
            for m in BendingMethod::ALL {
                let sel: Vec<&Row> = rows
                    .iter()
                    .filter(|r| r.shape == shape.name && r.mesh == kind && r.method == m)
                    .collect();
                let mut cells = Vec::new();
                let mut ps = [0.0; 3];
                for (q, p_out) in ps.iter_mut().enumerate() {
                    let pts: Vec<(f64, f64)> = sel
                        .iter()
                        .filter(|r| r.level >= 3)
                        .map(|r| (r.h, r.err[q][1]))
                        .collect();
                    let p = order(&pts);
                    let last = order(&pts[pts.len() - 2..]);
                    *p_out = p;
                    cells.push(format!("{p:.2} ({last:.2})"));
                }
                verdict_data.push((m, ps));
                writeln!(
                    md,
                    "| {} | {kind} | {} | {} | {} | {} |",
                    shape.name,
                    m.letter(),
                    cells[0],
                    cells[1],
                    cells[2]
                )?;
            }
        }
    }
    // Data-driven verdicts.
    md.push_str("\n## Verdict per method (from the orders above)\n\n");
    let n_shapes = shapes().len();
    writeln!(
        md,
        "A quantity counts as converging on a case when its fitted RMS order over levels 3-6 exceeds 0.5, \
         stagnating between -0.5 and 0.5 and diverging below -0.5. Counted over the {} cases ({n_shapes} \
         surface meshes x 2 mesh kinds).\n",
        2 * n_shapes
    )?;
    md.push_str("| method | H conv/stag/div | Lap_S H conv/stag/div | f_n conv/stag/div |\n|---|---|---|---|\n");
    for m in BendingMethod::ALL {
        let mut cells = Vec::new();
        for q in 0..3 {
            let (mut c, mut s, mut d) = (0, 0, 0);
            for (mm, ps) in &verdict_data {
                if *mm == m {
                    if ps[q] > 0.5 {
                        c += 1;
                    } else if ps[q] >= -0.5 {
                        s += 1;
                    } else {
                        d += 1;
                    }
                }
            }
            cells.push(format!("{c}/{s}/{d}"));
        }
        writeln!(
            md,
            "| {} {} | {} | {} | {} |",
            m.letter(),
            m.description(),
            cells[0],
            cells[1],
            cells[2]
        )?;
    }
    md.push_str(README_VERDICTS);
    // Energies of A and B.
    md.push_str(
        "\n## Energies of the energy methods A and B\n\nThe discrete energies on the regular meshes against the \
         Helfrich energy `2 kappa_B int H^2 dA` of the exact surface (`AxisymmetricShape::helfrich_energy`). \
         The dihedral energy of method A contains, besides `2 kappa_B H^2`, the Gaussian term \
         `-(2 kappa_B/3) K` of its lattice limit (see `mechanics::bending::dihedral`), which integrates to \
         `-8 pi kappa_B/3` on a closed genus-0 surface; the table shows `E_A + 8 pi kappa_B/3`.\n\n\
         | shape | level | exact | E_B | rel. error | E_A + 8 pi/3 | rel. error |\n|---|---|---|---|---|---|---|\n",
    );
    let params = HelfrichParams::new(1.0, 0.0)?;
    for shape in shapes() {
        let exact = shape.exact.helfrich_energy(&params, 4000);
        for &level in &LEVELS {
            let pick = |m: BendingMethod| {
                rows.iter()
                    .find(|r| {
                        r.shape == shape.name
                            && r.mesh == "regular"
                            && r.level == level
                            && r.method == m
                    })
                    .and_then(|r| r.energy)
                    .unwrap_or(f64::NAN)
            };
            let eb = pick(BendingMethod::CotangentEnergyB);
            let ea = pick(BendingMethod::DihedralA) + 8.0 * std::f64::consts::PI / 3.0;
            writeln!(
                md,
                "| {} | {level} | {exact:.5} | {eb:.5} | {:.2e} | {ea:.5} | {:.2e} |",
                shape.name,
                (eb - exact) / exact,
                (ea - exact) / exact
            )?;
        }
    }
    // Tables.
    md.push_str("\n## Error tables\n\n");
    md.push_str(
        "Relative errors: max norm `max|e| / max|exact|`, RMS norm `sqrt(sum e^2 / sum exact^2)`. Where the exact \
         field vanishes identically (sphere with H0 = 0: Lap_S H and f_n) the error is absolute, in units of \
         `1/R^3` and `kappa_B/R^3`, marked `abs`. `h` is the mean edge length, `min angle` the smallest \
         triangle angle of the mesh, `t` the wall time of one evaluation (noisy: measured on a shared 2-core \
         machine while others compiled).\n",
    );
    for shape in shapes() {
        for kind in ["regular", "jittered"] {
            writeln!(
                md,
                "\n### {} ({kind} mesh)\n\n![{} {kind}]({}_{kind}.svg)\n",
                shape.title, shape.name, shape.name
            )?;
            md.push_str("| method | level | N | h | min angle | H max | H rms | Lap_S H max | Lap_S H rms | f_n max | f_n rms | t (s) |\n");
            md.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
            for m in BendingMethod::ALL {
                for r in rows
                    .iter()
                    .filter(|r| r.shape == shape.name && r.mesh == kind && r.method == m)
                {
                    let a = |q: usize| if r.absolute[q] { " abs" } else { "" };
                    writeln!(
                        md,
                        "| {} | {} | {} | {:.4} | {:.1} | {:.2e} | {:.2e} | {:.2e}{} | {:.2e}{} | {:.2e}{} | {:.2e}{} | {:.3} |",
                        m.letter(),
                        r.level,
                        r.n,
                        r.h,
                        r.min_angle,
                        r.err[0][0],
                        r.err[0][1],
                        r.err[1][0],
                        a(1),
                        r.err[1][1],
                        a(1),
                        r.err[2][0],
                        a(2),
                        r.err[2][1],
                        a(2),
                        r.seconds
                    )?;
                }
            }
        }
    }
    writeln!(
        md,
        "\nTotal run time of the study: {:.0} s.",
        t_all.elapsed().as_secs_f64()
    )?;
    fs::write(out.join("README.md"), md)?;
    eprintln!(
        "wrote {OUT}/README.md, errors.csv and {} SVG plots",
        shapes().len() * 2
    );
    Ok(())
}

const README_HEAD: &str = r#"# Bending study: Helfrich force by five methods

Reproduces the static evaluation of Guckenberger et al. 2016 ("On the bending algorithms for soft objects in
flows", CPC 207, 1-23; seed thesis chapter 4.3.3): for each bending method of `hemobim::mechanics::bending`
and icosphere levels 2 to 6 (162 to 40962 vertices), the errors of the mean curvature H, of Lap_S H and of the
normal force density f_n = 2 kappa_B [Lap_S H + 2 H (H^2 - K)] (H0 = 0, kappa_B = 1) against the analytic
values (`mechanics::bending::analytic`, exact derivatives of the axisymmetric formulas in
reference/formulas.md) on

- a sphere (R = 1),
- an oblate spheroid (equatorial radius 1, polar half-axis c = 0.5),
- a prolate spheroid (c = 2),
- the Evans-Fung discocyte (R = 1), on the default mesh and on two icosphere maps (below).

Generated by one command, `cargo run --release --example bending_study`, which writes this file,
`errors.csv` and the plots. Nothing here is edited by hand.

Meshes:
- **regular**: the mesh module's generators (`icosphere`, `spheroid` = icosphere scaled per axis,
  `discocyte` = the default mesh of `mesh::discocyte`: the flat-face subdivision of an icosahedron with a
  vertex on the symmetry axis, projected to the sphere and mapped onto the exact surface by a polar map that
  is conformal up to 66 degrees of polar angle, where all twelve valence-5 vertices lie, and refines the
  rim). Two earlier maps of the icosphere for comparison: `discocyte_blend`, the polar map blending the
  plain map `rho = R sin u` and the conformal one with weight 0.5 (the default before), and
  `discocyte_conformal`, the purely conformal map (`mesh::generators::discocyte_with_weight(level, R, w)`
  with w = 0.5 and 1). All vertices lie on the exact surface (checked to 1e-12).
- **jittered**: the regular mesh with every vertex moved tangentially by a random vector of length up to 0.25
  of its mean edge length (ChaCha8, seed 20160901 + level), then projected back onto the exact surface by
  Newton's method on the meridian parameter.

The methods (defaults of `BendingMethod::law`; C, D and E remove their small net force and torque, which
changes f_n by far less than the errors shown):
- **A** dihedral angles, E = (4 kappa_B/sqrt 3) sum_e (1 - cos theta_e) (+ H0 terms), force = -grad E exactly;
  H shown is the Steiner value (1/4) sum_e l_e theta_e / A_i, Lap_S H its cotangent Laplacian (diagnostics:
  the force does not use them).
- **B** cotangent energy sum_i 2 kappa_B (H_i - H0)^2 A_i, force = -grad E exactly; Lap_S H is the cotangent
  Laplacian of H_i (diagnostic).
- **C** strong form, cotangent Laplace-Beltrami for H, n and Lap_S H, angle-deficit K.
- **D** strong form, Belkin heat-kernel Laplace-Beltrami with t_i = A_i (mixed area).
- **E** strong form, cubic least-squares height fits on the two-ring for n, H, K, quadratic fit of H for
  Lap_S H.

For the energy methods A and B, f_n is the nodal force divided by the Meyer mixed area, projected on the exact
normal, as for the others.
"#;

const README_VERDICTS: &str = r#"
Reading of the orders, tables and plots (hand-written summary of this run; the data are below):

- **A (dihedral)**: its diagnostic H (Steiner, (1/4) sum l theta / A) converges on the icosphere-derived
  meshes (order 2 on the sphere, 1-1.6 on the others) and stagnates on the jittered ones. Its force density
  does not converge on any case: f_n = F/A diverges, about like h^-1 in the RMS norm on the regular meshes and
  h^-2 on the jittered ones (the max norm grows faster). This is the increase of error with resolution the
  seed reports.
- **B (cotangent energy)**: the most accurate H on the regular sphere (order 2.4), but its force density
  stagnates on the sphere (about 0.23 kappa_B/R^3 from level 3 on) and diverges on the spheroids and the
  discocyte (order about -1 on regular meshes, -2 on jittered ones). The exact gradient of this discrete
  energy is not a consistent approximation of the Helfrich force density.
- **C (cotangent strong form, the production default)**: converges on the regular sphere (f_n order about 1;
  below 1 % of kappa_B/R^3 at level 5). On the icosphere-derived spheroids and the two icosphere maps of the
  discocyte H converges at order 1.1-1.6 in the RMS norm and Lap_S H and f_n diverge (order about -1), on all
  jittered meshes H stalls near 3e-2 and f_n diverges like h^-2: Lap_S H is a second difference of an H
  whose error is not smooth. Two mesh properties decide this (measured per vertex ring, see
  `mesh::discocyte`): the icosphere's recursive projection of midpoints makes the lattice non-smooth, and at
  the twelve valence-5 vertices the cotangent H keeps an O(1) error unless the map onto the surface is
  conformal there. The default discocyte mesh is built for both (flat-face icosahedral lattice, polar map
  conformal at every valence-5 vertex): there H converges at order 1.9 in the RMS norm, and the RMS error of
  f_n falls from 0.81 (level 2) to 0.36, 0.14 and 0.13 (level 5) before rising to 0.18 at level 6; the max
  norm goes 0.41, 0.25, 0.41, 0.79 (levels 3-6), against 0.77 -> 23 on the old blended map. So C's f_n
  error falls from level 3 to 5 on this mesh, but C does not converge: what is left grows near the
  neighbours of the valence-5 vertices (their one-rings are not point-symmetric, and the cotangent H there
  keeps an error that does not vanish where kappa_m != kappa_p) and along the icosahedron's edges, where
  the central projection of the flat lattice has a kink.
- **D (Belkin, t_i = A_i)**: with the time parameter tied to the local area (t ~ h^2) the heat-kernel
  quadrature error does not vanish: H improves over the coarse levels and then stalls or deteriorates (last
  refinement order negative on every case), Lap_S H and f_n diverge. A larger time factor (t = c A_i, c > 1)
  trades this for a larger O(t) bias; see `BelkinBending::with_time_factor`.
- **E (fitting)**: the only method that converges for f_n on every shape: order 1.5-1.7 on the
  icosphere-derived spheroids and discocytes (default discocyte: 0.76, 0.34, 0.11, 0.030 over levels 3-6)
  and 1.2-1.4 on their jittered versions, with H at order 2 everywhere, jittered meshes
  included. On the sphere with H0 = 0, where the exact force vanishes, its absolute error falls slowly
  (order 0.55, about 0.1 kappa_B/R^3 at level 5) and stagnates on the jittered sphere.

- **Energies** (table below): the cotangent energy E_B converges to the Helfrich energy at second order
  (relative error 1e-4 to 4e-4 at level 6), so B's trouble is its force, not its energy. The dihedral
  energy E_A (with its Gaussian offset added back) keeps a bias that does not vanish under refinement and
  depends on the shape and the mesh: about +2.5 % on the sphere, -16 % and -11 % on the oblate and prolate
  spheroids, +40 % on the default discocyte mesh and +18 % and +52 % on the two icosphere maps of it. Its
  calibration `4 kappa_B/sqrt 3` is exact only
  for lattices of equilateral triangles; stretched triangles change the effective modulus.

No method converges in the max norm of f_n on every case, in line with the seed's finding that "no algorithm
provides proper convergence"; only the fitting method E converges in the RMS norm on general shapes.
"#;
