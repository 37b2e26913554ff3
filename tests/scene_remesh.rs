//! Mesh continuation (`hemobim run --start-from CHECKPOINT --start-scene OLD_SCENE`,
//! [`hemobim::scene::remesh`]): the transfer of a deformed state onto a finer mesh is exact for rigid
//! motions, second order for smooth deformations, refuses meshes of another shape, and a run started from a
//! coarser run's checkpoint continues from its time and state.

use std::path::Path;

use hemobim::config::parse_scene;
use hemobim::mesh::icosphere;
use hemobim::mesh::vec3::{add, dist, mat_vec};
use hemobim::scene::remesh::transfer_object;
use hemobim::scene::run::{RunOptions, StartFrom, run_scene};

mod run_common;

/// A rotation about the axis (1, 2, 3)/|.| by 0.7 rad (Rodrigues).
fn rotation() -> [[f64; 3]; 3] {
    let n = (14.0f64).sqrt();
    let k = [1.0 / n, 2.0 / n, 3.0 / n];
    let (s, c) = 0.7f64.sin_cos();
    let mut r = [[0.0; 3]; 3];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            let kx = [[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]][i][j];
            let d = if i == j { 1.0 } else { 0.0 };
            *v = c * d + s * kx + (1.0 - c) * k[i] * k[j];
        }
    }
    r
}

#[test]
fn rigid_motions_are_carried_exactly() {
    let (r, b) = (rotation(), [0.3, -1.2, 2.5]);
    let phi = |x: [f64; 3]| add(mat_vec(r, x), b);
    let old = icosphere(2, 2.0).unwrap();
    let new = icosphere(3, 2.0).unwrap();
    let x: Vec<[f64; 3]> = old.vertices.iter().map(|&p| phi(p)).collect();
    let y = transfer_object(&old, &x, &new).unwrap();
    let err = new
        .vertices
        .iter()
        .zip(&y)
        .map(|(&p, &q)| dist(phi(p), q))
        .fold(0.0, f64::max);
    // Rounding only: a few operations on coordinates of size 5, each with relative error 2^-53.
    assert!(err < 1e-13, "largest error {err:e}");
}

/// The largest transfer error from level `l` to `l + 1` of the smooth deformation
/// `phi(X) = X + eps (X_1 X_2, X_3^2, X_1)/R` of a sphere of radius `R = 2`, and the old mesh's longest edge.
fn smooth_error(level: u32, eps: f64) -> (f64, f64) {
    let r0 = 2.0;
    let phi = |p: [f64; 3]| {
        [
            p[0] + eps * p[0] * p[1] / r0,
            p[1] + eps * p[2] * p[2] / r0,
            p[2] + eps * p[0],
        ]
    };
    let old = icosphere(level, r0).unwrap();
    let new = icosphere(level + 1, r0).unwrap();
    let x: Vec<[f64; 3]> = old.vertices.iter().map(|&p| phi(p)).collect();
    let y = transfer_object(&old, &x, &new).unwrap();
    let err = new
        .vertices
        .iter()
        .zip(&y)
        .map(|(&p, &q)| dist(phi(p), q))
        .fold(0.0, f64::max);
    let h = old.edge_lengths().into_iter().fold(0.0, f64::max);
    (err, h)
}

#[test]
fn smooth_deformations_are_transferred_to_second_order() {
    let eps = 0.2;
    let (e2, h2) = smooth_error(2, eps);
    let (e3, h3) = smooth_error(3, eps);
    // Error estimate (module docs): linear interpolation over a triangle of diameter h misses phi by at most
    // h^2/8 max|D^2 phi| = h^2/8 (2 eps/R); the chord offset |d| <= h^2/(8 R) carried without the stretch
    // adds at most |d| |D phi - Q| <= h^2/(8 R) 2 eps. Together h^2 eps/(2 R) with R = 2.
    for (e, h) in [(e2, h2), (e3, h3)] {
        let bound = h * h * eps / 4.0;
        assert!(
            e <= bound,
            "error {e:e} above the bound {bound:e} at h = {h}"
        );
    }
    // Measured: 1.30e-2 (bound 2.1e-2) and 3.36e-3 (bound 5.4e-3).
    // Second order: halving h divides the error by about 4 (3.88 measured; at least 3 asked).
    assert!(e2 / e3 > 3.0, "errors {e2:e} and {e3:e}: ratio {}", e2 / e3);
}

#[test]
fn a_mesh_of_another_shape_is_refused() {
    let old = icosphere(2, 2.0).unwrap();
    let new = icosphere(3, 2.3).unwrap();
    let e = transfer_object(&old, &old.vertices, &new).unwrap_err();
    assert!(e.contains("from the start scene's reference mesh"), "{e}");
}

/// A neo-Hookean capsule of radius 2 um at `level` in shear at Ca_G 0.2, `steps` RK2 steps.
fn capsule_scene(level: u32, steps: u64, motion: &str) -> String {
    format!(
        r#"
tolerance = 1e-3
[domain]
kind = "free_space"
[flow]
kind = "shear"
shear_rate_per_s = 100.0
[time]
integrator = "rk2"
safety = 0.5
steps = {steps}
[output]
folder = "unused"
frame_every = 1000
observables_every = 1
checkpoint_every = {steps}
[[objects]]
name = "capsule"
type = "capsule"
shape = {{ kind = "sphere", radius = 2.0 }}
mesh = {{ level = {level} }}
position = [0.0, 0.0, 0.0]
viscosity_ratio = 1.0
mesh_motion = "{motion}"
membrane = {{ law = "neo_hookean", shear_modulus_n_per_m = 1e-6 }}
"#
    )
}

#[test]
fn a_finer_run_continues_from_a_coarser_checkpoint() {
    let parse = |t: &str| parse_scene(t, Path::new("<remesh test>"), Path::new(".")).unwrap();
    let coarse = parse(&capsule_scene(1, 40, "material"));
    let out1 = run_common::fresh_out("remesh_coarse");
    let s1 = run_scene(
        &coarse,
        &RunOptions {
            out: Some(out1.clone()),
            ..RunOptions::default()
        },
    )
    .unwrap();
    let rows1 = run_common::observables_rows(&out1.join("observables.csv"));
    let d1 = rows1.last().unwrap()["capsule_taylor_d"];

    let fine = parse(&capsule_scene(2, 2, "material"));
    let out2 = run_common::fresh_out("remesh_fine");
    let s2 = run_scene(
        &fine,
        &RunOptions {
            out: Some(out2.clone()),
            start_from: Some(StartFrom {
                checkpoint: out1.join("checkpoint.hcp"),
                scene: coarse.clone(),
            }),
            ..RunOptions::default()
        },
    )
    .unwrap();
    let rows2 = run_common::observables_rows(&out2.join("observables.csv"));
    // The new run starts at the coarse run's end (same time, bitwise: the checkpoint stores it exactly)...
    assert_eq!(rows2[0]["time"], rows1.last().unwrap()["time"]);
    assert_eq!(s2.positions[0].len(), 162);
    assert!(s2.time_s > s1.time_s);
    // ... from its shape: the level-2 mesh carries the level-1 deformation (D = 0.260 after 40 steps). The
    // Taylor D of the level-2 mesh differs by the second moments of the two polyhedra of one surface, the
    // level-1 one being coarse (42 vertices): 0.251 measured, 3 %; 10 % asked.
    let d2 = rows2[0]["capsule_taylor_d"];
    assert!(
        d1 > 0.02,
        "the coarse run should have deformed the capsule (D = {d1})"
    );
    assert!(
        (d2 - d1).abs() < 0.1 * d1,
        "D {d1} at the end of level 1, {d2} at the start of level 2"
    );

    // An ALE scene is refused, naming the field.
    let ale = parse(&capsule_scene(2, 2, "normal_relaxed"));
    let e = run_scene(
        &ale,
        &RunOptions {
            out: Some(run_common::fresh_out("remesh_ale")),
            start_from: Some(StartFrom {
                checkpoint: out1.join("checkpoint.hcp"),
                scene: coarse,
            }),
            ..RunOptions::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("mesh_motion"), "{e}");
}
