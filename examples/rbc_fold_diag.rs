//! Diagnostic of mesh quality over the frames of an RBC run (issue 6): per frame the worst edge-neighbour
//! normal product, the smallest and largest triangle angles, the largest principal stretch, and at the worst
//! pair the reference radius of its vertices and the traction jumps of Skalak and bending (C and E).
//!
//! `cargo run --release --example rbc_fold_diag -- RUN_DIR [G_s C kappa_B]` (frames in um, SI moduli).

use hemobim::io::vtp_read::{read_pvd, read_vtp};
use hemobim::mechanics::bending::{BendingMethod, HelfrichParams};
use hemobim::mechanics::elastic::ElasticMembrane;
use hemobim::mechanics::{ForceLaw, traction_jump};
use hemobim::mesh::TriMesh;

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

fn si(m: &TriMesh) -> TriMesh {
    TriMesh::new(
        m.vertices.iter().map(|v| v.map(|c| c * 1e-6)).collect(),
        m.faces.clone(),
    )
}

/// Largest and smallest principal stretch of face `f` between `r` and `m`.
fn stretches(r: &TriMesh, m: &TriMesh, f: usize) -> (f64, f64) {
    let [a, b, c] = r.faces[f];
    let (e1, e2) = (
        sub(r.vertices[b], r.vertices[a]),
        sub(r.vertices[c], r.vertices[a]),
    );
    let (d1, d2) = (
        sub(m.vertices[b], m.vertices[a]),
        sub(m.vertices[c], m.vertices[a]),
    );
    let (g11, g12, g22) = (dot(e1, e1), dot(e1, e2), dot(e2, e2));
    let (h11, h12, h22) = (dot(d1, d1), dot(d1, d2), dot(d2, d2));
    let det = g11 * g22 - g12 * g12;
    let (i11, i12, i22) = (g22 / det, -g12 / det, g11 / det);
    // invariants of G^-1 H
    let tr = i11 * h11 + 2.0 * i12 * h12 + i22 * h22;
    let dt = (h11 * h22 - h12 * h12) / det;
    let disc = (0.25 * tr * tr - dt).max(0.0).sqrt();
    ((0.5 * tr + disc).sqrt(), (0.5 * tr - disc).max(0.0).sqrt())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let dir = std::path::PathBuf::from(&args[1]);
    let gs: f64 = args.get(2).map_or(Ok(5e-6), |s| s.parse())?;
    let c: f64 = args.get(3).map_or(Ok(10.0), |s| s.parse())?;
    let kb: f64 = args.get(4).map_or(Ok(2e-19), |s| s.parse())?;
    let entries = read_pvd(dir.join("scene.pvd"))?;
    let r_um = read_vtp(&entries[0].file)?.mesh;
    let reference = si(&r_um);
    let skalak = ElasticMembrane::skalak(&reference, gs, c)?;
    let params = HelfrichParams::new(kb, 0.0)?;
    let law_c = BendingMethod::CotangentStrongC.law(params);
    let law_e = BendingMethod::FittingE.law(params);
    let nf = reference.faces.len();
    let mut pairs = Vec::new();
    for t in 0..nf {
        for g in t + 1..nf {
            let shared = reference.faces[t]
                .iter()
                .filter(|v| reference.faces[g].contains(v))
                .count();
            if shared == 2 {
                pairs.push((t, g));
            }
        }
    }
    // symmetry axis: y (orientation 90 deg about x); reference radius from it, and side (sign of y)
    let rho = |v: usize| {
        let p = r_um.vertices[v];
        (p[0] * p[0] + p[2] * p[2]).sqrt()
    };
    println!(
        "time_ms min_nn pair min_angle_deg max_angle_deg max_stretch min_stretch | worst pair: rho(um) y(um) | rms/max |df| skalak, C, E (Pa) | at pair vertices skalak C E"
    );
    for e in &entries {
        let m_um = read_vtp(&e.file)?.mesh;
        let m = si(&m_um);
        let an = m.face_area_vectors();
        let mut worst = (f64::INFINITY, 0, 0);
        for &(t, g) in &pairs {
            let s = dot(an[t], an[g]) / (norm(an[t]) * norm(an[g]));
            if s < worst.0 {
                worst = (s, t, g);
            }
        }
        let angles = m.face_angles();
        let (mut amin, mut amax) = (f64::INFINITY, 0.0f64);
        for a in &angles {
            for &x in a {
                amin = amin.min(x);
                amax = amax.max(x);
            }
        }
        let (mut smax, mut smin) = (0.0f64, f64::INFINITY);
        for f in 0..nf {
            let (l1, l2) = stretches(&reference, &m, f);
            smax = smax.max(l1);
            smin = smin.min(l2);
        }
        let areas = m.mixed_areas();
        let fs = traction_jump(&skalak.forces(&m)?.nodal, &areas)?;
        let fc = law_c
            .evaluate(&m)
            .map(|r| traction_jump(&r.force.nodal, &areas));
        let fe = law_e
            .evaluate(&m)
            .map(|r| traction_jump(&r.force.nodal, &areas));
        let stat = |v: &[[f64; 3]]| {
            let n = v.len() as f64;
            let rms = (v.iter().map(|x| dot(*x, *x)).sum::<f64>() / n).sqrt();
            let mx = v.iter().map(|x| norm(*x)).fold(0.0, f64::max);
            (rms, mx)
        };
        let (t, g) = (worst.1, worst.2);
        let mut verts: Vec<usize> = m.faces[t].iter().chain(&m.faces[g]).copied().collect();
        verts.sort_unstable();
        verts.dedup();
        let sk = stat(&fs);
        let cs = match &fc {
            Ok(Ok(v)) => stat(v),
            _ => (f64::NAN, f64::NAN),
        };
        let es = match &fe {
            Ok(Ok(v)) => stat(v),
            _ => (f64::NAN, f64::NAN),
        };
        let at = |v: &Result<Result<Vec<[f64; 3]>, _>, _>, i: usize| match v {
            Ok(Ok(x)) => norm(x[i]),
            _ => f64::NAN,
        };
        let (l1t, l2t) = stretches(&reference, &m, t);
        println!(
            "{:.3} {:.4} ({},{}) {:.1} {:.1} {:.3} {:.3} | t-stretch {:.3}/{:.3} rho {:?} y {:?} | {:.3e}/{:.3e} {:.3e}/{:.3e} {:.3e}/{:.3e} | {:?}",
            e.time * 1e3,
            worst.0,
            t,
            g,
            amin.to_degrees(),
            amax.to_degrees(),
            smax,
            smin,
            l1t,
            l2t,
            verts
                .iter()
                .map(|&v| (rho(v) * 100.0).round() / 100.0)
                .collect::<Vec<_>>(),
            verts
                .iter()
                .map(|&v| (r_um.vertices[v][1] * 100.0).round() / 100.0)
                .collect::<Vec<_>>(),
            sk.0,
            sk.1,
            cs.0,
            cs.1,
            es.0,
            es.1,
            verts
                .iter()
                .map(|&v| {
                    (
                        v,
                        norm(fs[v]).round(),
                        at(&fc, v).round(),
                        at(&fe, v).round(),
                    )
                })
                .collect::<Vec<_>>()
        );
    }
    Ok(())
}
