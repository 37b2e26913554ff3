//! Bad input to the boundary integral solver gets a clear error naming what is wrong and where.

// Tensor components are indexed as in the formulas.
#![allow(clippy::needless_range_loop)]

use hemobim::bim::{
    BackgroundFlow, BimError, Domain, FreeSpace, Geometry, Object, ObjectKind, Scene,
    SolverOptions, solve_dense, velocity_at_points,
};
use hemobim::mesh::{TriMesh, icosphere};

fn capsule(mesh: &TriMesh, lambda: f64) -> Object<'_> {
    Object {
        mesh,
        kind: ObjectKind::Capsule {
            viscosity_ratio: lambda,
        },
        traction_jump: vec![[0.0, 0.0, 1.0]; mesh.vertices.len()],
    }
}

fn scene(objects: Vec<Object<'_>>) -> Scene<'_> {
    Scene {
        objects,
        viscosity: 1.0,
        background: BackgroundFlow::None,
        domain: Domain::FreeSpace,
    }
}

fn opts() -> SolverOptions {
    SolverOptions {
        tolerance: 1e-4,
        ..Default::default()
    }
}

#[test]
fn overlapping_surfaces_are_refused() {
    let a = icosphere(1, 1.0).unwrap();
    let mut b = icosphere(1, 1.0).unwrap();
    for v in &mut b.vertices {
        v[0] += 1.2;
    }
    let err = solve_dense(&scene(vec![capsule(&a, 2.0), capsule(&b, 2.0)]), &opts()).unwrap_err();
    assert!(matches!(err, BimError::Overlap { .. }), "{err}");
    assert!(err.to_string().contains("overlap"), "{err}");
}

#[test]
fn bubble_without_volume_is_refused() {
    // An open cap (the icosphere without its upper triangles) encloses no volume.
    let s = icosphere(2, 1.0).unwrap();
    let faces: Vec<[usize; 3]> = s
        .faces
        .iter()
        .copied()
        .filter(|f| f.iter().map(|&v| s.vertices[v][2]).sum::<f64>() < 0.0)
        .collect();
    let mut used = vec![usize::MAX; s.vertices.len()];
    let mut verts = Vec::new();
    let faces: Vec<[usize; 3]> = faces
        .iter()
        .map(|f| {
            f.map(|v| {
                if used[v] == usize::MAX {
                    used[v] = verts.len();
                    verts.push(s.vertices[v]);
                }
                used[v]
            })
        })
        .collect();
    let cap = TriMesh::new(verts, faces);
    let obj = Object {
        mesh: &cap,
        kind: ObjectKind::Bubble { flux: 0.1 },
        traction_jump: vec![[0.0; 3]; cap.vertices.len()],
    };
    let err = solve_dense(&scene(vec![obj]), &opts()).unwrap_err();
    assert!(
        matches!(err, BimError::BubbleWithoutVolume { object: 0, .. }),
        "{err}"
    );
}

#[test]
fn gmres_not_converging_is_reported() {
    let a = icosphere(1, 1.0).unwrap();
    let o = SolverOptions {
        tolerance: 1e-10,
        max_iterations: 1,
        ..Default::default()
    };
    let err = solve_dense(&scene(vec![capsule(&a, 20.0)]), &o).unwrap_err();
    assert!(
        matches!(err, BimError::NotConverged { iterations: 1, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("GMRES did not converge"), "{err}");
}

#[test]
fn bad_fields_and_parameters_are_named() {
    let a = icosphere(1, 1.0).unwrap();
    let mut short = capsule(&a, 1.0);
    short.traction_jump.pop();
    let err = solve_dense(&scene(vec![short]), &opts()).unwrap_err();
    assert!(err.to_string().contains("traction_jump"), "{err}");
    let mut nan = capsule(&a, 1.0);
    nan.traction_jump[3][1] = f64::NAN;
    let err = solve_dense(&scene(vec![nan]), &opts()).unwrap_err();
    assert!(err.to_string().contains("vertex 3"), "{err}");
    let err = solve_dense(&scene(vec![capsule(&a, -1.0)]), &opts()).unwrap_err();
    assert!(err.to_string().contains("viscosity_ratio"), "{err}");
    let mut s = scene(vec![capsule(&a, 1.0)]);
    s.viscosity = 0.0;
    assert!(
        solve_dense(&s, &opts())
            .unwrap_err()
            .to_string()
            .contains("viscosity")
    );
    let s = scene(vec![capsule(&a, 1.0)]);
    let bad = SolverOptions {
        tolerance: 0.5,
        ..Default::default()
    };
    assert!(
        solve_dense(&s, &bad)
            .unwrap_err()
            .to_string()
            .contains("tolerance")
    );
    let mut s = scene(vec![capsule(&a, 1.0)]);
    s.background = BackgroundFlow::Linear {
        gradient: [[1.0, 0.0, 0.0], [0.0; 3], [0.0; 3]],
    };
    assert!(
        solve_dense(&s, &opts())
            .unwrap_err()
            .to_string()
            .contains("traceless")
    );
    // Inverted orientation (clockwise triangles) is refused by its negative volume.
    let mut inv = a.clone();
    for f in &mut inv.faces {
        f.swap(1, 2);
    }
    let err = solve_dense(&scene(vec![capsule(&inv, 1.0)]), &opts()).unwrap_err();
    assert!(err.to_string().contains("counter-clockwise"), "{err}");
}

#[test]
fn velocity_points_inside_objects_are_refused() {
    let a = icosphere(1, 1.0).unwrap();
    let s = scene(vec![capsule(&a, 1.0)]);
    let sol = solve_dense(&s, &opts()).unwrap();
    let g = Geometry::new(&[&a]).unwrap();
    let err = velocity_at_points(
        &s,
        &g,
        &FreeSpace,
        &sol,
        &[[3.0, 0.0, 0.0], [0.1, 0.0, 0.0]],
        1e-4,
    )
    .unwrap_err();
    assert!(err.to_string().contains("point 1"), "{err}");
}

#[test]
fn wall_not_matching_the_box_period_is_refused() {
    // A duct of length 1 is periodic only in a box of side 1 along its axis.
    use hemobim::mesh::channel;
    let mesh = channel(1.0, 1.0, 0.8, [0.0, 0.0], 0.25).unwrap();
    let scene = Scene {
        objects: vec![Object {
            mesh: &mesh,
            kind: ObjectKind::Wall {
                velocity: vec![[0.0; 3]; mesh.vertices.len()],
            },
            traction_jump: vec![],
        }],
        viscosity: 1.0,
        background: BackgroundFlow::None,
        domain: Domain::Periodic {
            bx: hemobim_fmm::PeriodicBox::new([1.2, 2.0, 2.0]).unwrap(),
            mean_velocity: [1.0, 0.0, 0.0],
        },
    };
    let err = solve_dense(&scene, &opts()).unwrap_err();
    assert!(
        err.to_string().contains("does not match the box period"),
        "{err}"
    );
}
