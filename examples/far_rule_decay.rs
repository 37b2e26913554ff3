//! Measures how the far-field point-quadrature error of the single and double layer decays with the radius
//! `D` of the near-field correction zone, for vertex point sources (`q_j = A_j f_j`, degree 1) and Radon's
//! 7-point rule (degree 5), on two 642-vertex discocytes (rim radius 1) 0.1 apart, free-space kernels.
//!
//! `cargo run --release --example far_rule_decay`: prints, per `D/h` (`h` the mean edge length), the RMS over
//! the targets of cell 0 of `|sum_{far triangles} (point rule - accurate)|`, relative to the RMS of the
//! accurate total.

#![allow(clippy::needless_range_loop)]

use hemobim::bim::green::{stokeslet_free, stresslet_n_free};
use hemobim::bim::quadrature::point;
use hemobim::bim::rules::TriangleRule;
use hemobim::bim::{Geometry, NearField};
use hemobim::mesh::discocyte;
use hemobim::mesh::vec3::{dist, sub};
use rayon::prelude::*;

fn main() {
    let a = discocyte(3, 1.0).unwrap();
    let mut b = a.clone();
    for v in &mut b.vertices {
        v[0] += 2.1;
    }
    let g = Geometry::new(&[&a, &b]).unwrap();
    let h = {
        let f = &g.faces[0];
        let s: f64 = f
            .iter()
            .map(|t| {
                dist(t.corners[0], t.corners[1])
                    + dist(t.corners[1], t.corners[2])
                    + dist(t.corners[2], t.corners[0])
            })
            .sum();
        s / (3.0 * f.len() as f64)
    };
    let density: Vec<[f64; 3]> = g
        .positions
        .iter()
        .map(|x| {
            [
                1.0 + 0.3 * (2.0 * x[1]).sin(),
                0.2 * (1.5 * x[2] + x[0]).cos(),
                0.5 + 0.25 * (x[0] - x[1]).sin(),
            ]
        })
        .collect();
    let accurate = NearField::from_tolerance(1e-11).unwrap();
    let radon = TriangleRule::radon7();
    let ratios = [0.0, 1.0, 2.0, 4.0, 8.0, 12.0, 16.0, 24.0, 32.0];
    // per target: totals (sl, dl) and per ratio, per rule: far error vectors
    let rows: Vec<_> = g.ranges[0]
        .clone()
        .into_par_iter()
        .map(|t| {
            let x0 = g.positions[t];
            let mut tot = [[0.0; 3]; 2];
            let mut err = vec![[[[0.0; 3]; 2]; 2]; ratios.len()];
            for faces in &g.faces {
                for face in faces {
                    let vertex = face.vertices.iter().position(|&v| v == t);
                    let d = dist(face.centroid, x0);
                    let mut acc = [[0.0; 3]; 2];
                    accurate.visit(&face.corners, face.area, x0, vertex, &mut |x, phi, w| {
                        let f: [f64; 3] = std::array::from_fn(|c| {
                            (0..3).map(|k| phi[k] * density[face.vertices[k]][c]).sum()
                        });
                        let r = sub(x, x0);
                        let s = stokeslet_free(r);
                        let tn = if vertex.is_none() {
                            stresslet_n_free(r, face.normal)
                        } else {
                            [[0.0; 3]; 3]
                        };
                        for i in 0..3 {
                            for j in 0..3 {
                                acc[0][j] += w * s[i][j] * f[i];
                                acc[1][j] += w * tn[i][j] * f[i];
                            }
                        }
                    });
                    let mut rule = [[[0.0; 3]; 2]; 2];
                    // Vertex rule.
                    for k in 0..3 {
                        let v = face.vertices[k];
                        if v == t {
                            continue;
                        }
                        let r = sub(face.corners[k], x0);
                        let s = stokeslet_free(r);
                        let tn = stresslet_n_free(r, face.normal);
                        for i in 0..3 {
                            for j in 0..3 {
                                rule[0][0][j] += face.area / 3.0 * s[i][j] * density[v][i];
                                rule[0][1][j] += face.area / 3.0 * tn[i][j] * density[v][i];
                            }
                        }
                    }
                    for (p, &wq) in radon.points.iter().zip(&radon.weights) {
                        let x = point(&face.corners, *p);
                        let f: [f64; 3] = std::array::from_fn(|c| {
                            (0..3).map(|k| p[k] * density[face.vertices[k]][c]).sum()
                        });
                        let r = sub(x, x0);
                        let s = stokeslet_free(r);
                        let tn = stresslet_n_free(r, face.normal);
                        for i in 0..3 {
                            for j in 0..3 {
                                rule[1][0][j] += wq * face.area * s[i][j] * f[i];
                                rule[1][1][j] += wq * face.area * tn[i][j] * f[i];
                            }
                        }
                    }
                    for l in 0..2 {
                        for j in 0..3 {
                            tot[l][j] += acc[l][j];
                        }
                    }
                    for (ri, &ratio) in ratios.iter().enumerate() {
                        if d >= ratio * h && vertex.is_none() {
                            for q in 0..2 {
                                for l in 0..2 {
                                    for j in 0..3 {
                                        err[ri][q][l][j] += rule[q][l][j] - acc[l][j];
                                    }
                                }
                            }
                        }
                    }
                }
            }
            (tot, err)
        })
        .collect();
    let n2 = |v: &[f64; 3]| v.iter().map(|c| c * c).sum::<f64>();
    let den: [f64; 2] = std::array::from_fn(|l| rows.iter().map(|(t, _)| n2(&t[l])).sum::<f64>());
    println!("h = {h:.4}");
    println!("D/h  vertex_SL  vertex_DL  radon7_SL  radon7_DL");
    for (ri, ratio) in ratios.iter().enumerate() {
        let e = |q: usize, l: usize| {
            (rows.iter().map(|(_, e)| n2(&e[ri][q][l])).sum::<f64>() / den[l]).sqrt()
        };
        println!(
            "{ratio:5.1} {:.3e} {:.3e} {:.3e} {:.3e}",
            e(0, 0),
            e(0, 1),
            e(1, 0),
            e(1, 1)
        );
    }
}
