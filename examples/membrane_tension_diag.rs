//! Compression and wrinkling of an elastic membrane over the frames of a run (issue 6, validation/NOTES.md
//! finding 4).
//!
//! Per frame it prints the smallest minor principal tension over the triangles (in units of the shear
//! modulus `G_s`), the fraction of the reference area whose minor tension is below `-1e-6 G_s` (compressed; the margin
//! ignores the round-off of a stress-free triangle, whose stretches differ by about sqrt(eps)), the
//! range of the mean curvature `H` written in the frame, and the RMS over edges of the jump of `H` between
//! the two vertices of an edge, divided by the mean `|H|`. A smooth shape has a small jump (it scales
//! with the edge length); wrinkles on the scale of the mesh make it of order one, and make `H` change sign
//! on a convex capsule.
//!
//! The principal tensions (force per deformed length) of an isotropic law `w(I_1, I_2)` per reference area
//! are (Skalak et al. 1973; Barthes-Biesel 2016) `T_1 = (2 lambda_1/lambda_2) w_1 + 2 lambda_1 lambda_2 w_2`
//! and the same with 1 and 2 exchanged, `w_k = dw/dI_k`; for the neo-Hookean law this is
//! `T_1 = G_s/(lambda_1 lambda_2) (lambda_1^2 - 1/(lambda_1 lambda_2)^2)`. A membrane without bending
//! stiffness has no resistance to a compressive tension: on the continuum its shape problem is ill posed
//! there, and on a mesh the shortest waves it can carry grow fastest (Lac et al. 2004, J. Fluid Mech. 516,
//! 303, who find that a spherical capsule buckles near its equator in shear at small capillary numbers).
//!
//! `cargo run --release --example membrane_tension_diag -- RUN_DIR LAW G_S [C]` with `LAW` `neo_hookean` or
//! `skalak` (`C` its area ratio), `G_S` in N/m, frames in um. Frame 0 must be the stress-free shape
//! (a capsule started from rest; not an RBC, whose first frame is the discocyte it starts from only if its
//! stress-free shape is the discocyte).

use hemobim::io::vtp_read::{read_pvd, read_vtp};
use hemobim::mechanics::elastic::{ElasticMembrane, StrainEnergy};
use hemobim::mesh::TriMesh;

/// The mesh in SI units (frames are in um).
fn si(m: &TriMesh) -> TriMesh {
    let mut s = m.clone();
    for v in &mut s.vertices {
        *v = [v[0] * 1e-6, v[1] * 1e-6, v[2] * 1e-6];
    }
    s
}

/// Per triangle the minor principal tension (N/m) of `law` from the invariants `[I_1, I_2]`.
fn minor_tensions<L: StrainEnergy>(law: &L, invariants: &[[f64; 2]]) -> Vec<f64> {
    invariants
        .iter()
        .map(|&[i1, i2]| {
            let sum = i1 + 2.0; // lambda_1^2 + lambda_2^2
            let prod = (i2 + 1.0).sqrt(); // lambda_1 lambda_2
            let disc = (sum * sum - 4.0 * prod * prod).max(0.0).sqrt();
            let l1 = (0.5 * (sum + disc)).sqrt();
            let l2 = (0.5 * (sum - disc)).max(0.0).sqrt();
            let [w1, w2] = law.density_gradient(i1, i2);
            let t = |a: f64, b: f64| 2.0 * a / b * w1 + 2.0 * a * b * w2;
            t(l1, l2).min(t(l2, l1))
        })
        .collect()
}

fn report<L: StrainEnergy>(
    dir: &std::path::Path,
    membrane: &ElasticMembrane<L>,
    gs: f64,
) -> Result<(), Box<dyn std::error::Error>> {
    let entries = read_pvd(dir.join("scene.pvd"))?;
    let areas = membrane.reference().areas();
    let total: f64 = areas.iter().sum();
    println!("time_s min_tension/G_s compressed_area H_min H_max rms_edge_jump_H/mean_|H|");
    for e in &entries {
        let frame = read_vtp(&e.file)?;
        let mesh = si(&frame.mesh);
        let t2 = minor_tensions(membrane.law(), &membrane.invariants(&mesh)?);
        let tmin = t2.iter().cloned().fold(f64::INFINITY, f64::min);
        let compressed: f64 = t2
            .iter()
            .zip(&areas)
            .filter(|(t, _)| **t < -1e-6 * gs) // below the round-off of a stress-free triangle (lambda_1 - lambda_2 ~ sqrt(eps))
            .map(|(_, a)| a)
            .sum::<f64>()
            + 0.0; // an empty sum is -0.0
        let h = frame
            .scalar_or_norm("mean_curvature_per_um")
            .ok_or("the frame has no mean_curvature_per_um field")?;
        let (mut hmin, mut hmax, mut habs) = (f64::INFINITY, f64::NEG_INFINITY, 0.0);
        for &x in &h {
            hmin = hmin.min(x);
            hmax = hmax.max(x);
            habs += x.abs();
        }
        habs /= h.len() as f64;
        let (mut jump2, mut n_edges) = (0.0, 0usize);
        for f in &mesh.faces {
            for k in 0..3 {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                if a < b {
                    jump2 += (h[a] - h[b]).powi(2);
                    n_edges += 1;
                }
            }
        }
        // every interior edge appears once with a < b in one of its two triangles
        let rms_jump = (jump2 / n_edges.max(1) as f64).sqrt() / habs.max(f64::MIN_POSITIVE);
        println!(
            "{:.6e} {:.4} {:.3} {:.3} {:.3} {:.3}",
            e.time,
            tmin / gs,
            compressed / total,
            hmin,
            hmax,
            rms_jump
        );
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 {
        return Err("usage: membrane_tension_diag RUN_DIR neo_hookean|skalak G_S [C]".into());
    }
    let dir = std::path::PathBuf::from(&args[1]);
    let gs: f64 = args[3].parse()?;
    let entries = read_pvd(dir.join("scene.pvd"))?;
    let reference = si(&read_vtp(&entries[0].file)?.mesh);
    match args[2].as_str() {
        "neo_hookean" => report(&dir, &ElasticMembrane::neo_hookean(&reference, gs)?, gs),
        "skalak" => {
            let c: f64 = args
                .get(4)
                .ok_or("skalak needs its area ratio C")?
                .parse()?;
            report(&dir, &ElasticMembrane::skalak(&reference, gs, c)?, gs)
        }
        other => Err(format!("LAW {other:?}: expected neo_hookean or skalak").into()),
    }
}
