//! Failure checks after a step: non-finite values, inverted and collapsed faces, the intersection hook.

use hemobim::mesh::{icosphere, rotation_from_axis_angle};
use hemobim::scene::checks::{IntersectionCheck, StepGuard};
use hemobim::scene::{Component, SceneError, SceneState};

fn two_spheres() -> (StepGuard, SceneState) {
    let a = icosphere(2, 1.0).unwrap();
    let mut b = icosphere(2, 0.8).unwrap();
    b.translate([3.0, 0.0, 0.0]);
    let guard = StepGuard::new(
        vec![a.faces.clone(), b.faces.clone()],
        vec![a.vertices.clone(), b.vertices.clone()],
    )
    .unwrap();
    let state = SceneState {
        objects: vec![a.vertices, b.vertices],
        references: vec![],
        scalars: vec![],
    };
    (guard, state)
}

#[test]
fn a_vertex_pushed_through_the_surface_inverts_its_faces() {
    let (mut guard, before) = two_spheres();
    let mut after = before.clone();
    // Move vertex 7 of object 1 through its sphere: its ring of faces turns inside out.
    let c = [3.0, 0.0, 0.0];
    let p = after.objects[1][7];
    after.objects[1][7] = [c[0] - 0.9 * (p[0] - c[0]), -0.9 * p[1], -0.9 * p[2]];
    let err = guard.check_step(1.25, &before, &after, None).unwrap_err();
    match err {
        SceneError::InvertedFace {
            time,
            object,
            vertices,
            cos,
            ..
        } => {
            assert_eq!((time, object), (1.25, 1));
            assert!(vertices.contains(&7));
            assert!(cos <= 0.0);
        }
        other => panic!("unexpected {other}"),
    }
    // A small, resolved motion passes.
    let mut small = before.clone();
    small.objects[0][3][0] += 1e-3;
    guard.check_step(1.25, &before, &small, None).unwrap();
}

#[test]
fn collapsed_faces_and_non_finite_values_are_reported() {
    let (mut guard, before) = two_spheres();
    let mut after = before.clone();
    after.objects[0][5][2] = f64::NAN;
    let err = guard.check_step(0.5, &before, &after, None).unwrap_err();
    match err {
        SceneError::NonFinite {
            time,
            what,
            component,
        } => {
            assert_eq!((time, what), (0.5, "position"));
            assert_eq!(
                component,
                Component::Vertex {
                    object: 0,
                    vertex: 5,
                    axis: 2
                }
            );
        }
        other => panic!("unexpected {other}"),
    }
    let mut velocity = before.clone();
    velocity.objects[1][0][0] = f64::INFINITY;
    let err = guard
        .check_step(0.5, &before, &before, Some(&velocity))
        .unwrap_err();
    assert!(
        matches!(
            err,
            SceneError::NonFinite {
                what: "velocity",
                ..
            }
        ),
        "{err}"
    );
    // Collapse a face: put one vertex of face 0 onto another.
    let sphere = icosphere(2, 1.0).unwrap();
    let f = sphere.faces[0];
    let mut after = before.clone();
    after.objects[0][f[1]] = after.objects[0][f[0]];
    let err = guard.check_step(0.5, &before, &after, None).unwrap_err();
    assert!(
        matches!(err, SceneError::CollapsedFace { object: 0, .. }),
        "{err}"
    );
}

/// A rigid rotation by 120 degrees in one step turns some faces by more than 90 degrees (caught against the
/// previous step); done in small steps it passes that check, and only the optional reference check sees it.
#[test]
fn reference_check_is_optional() {
    let (mut guard, start) = two_spheres();
    let rotate = |s: &SceneState, angle: f64| {
        let r = rotation_from_axis_angle([0.0, 0.0, 1.0], angle);
        let mut t = s.clone();
        for p in &mut t.objects[0] {
            *p = [
                r[0][0] * p[0] + r[0][1] * p[1],
                r[1][0] * p[0] + r[1][1] * p[1],
                p[2],
            ];
        }
        t
    };
    let big = rotate(&start, 2.1);
    assert!(matches!(
        guard.check_step(1.0, &start, &big, None),
        Err(SceneError::InvertedFace { .. })
    ));
    let mut state = start.clone();
    for _ in 0..21 {
        let next = rotate(&state, 0.1);
        guard.check_step(1.0, &state, &next, None).unwrap();
        state = next;
    }
    guard.min_cos_reference = Some(0.0);
    let err = guard
        .check_step(1.0, &state, &rotate(&state, 0.01), None)
        .unwrap_err();
    assert!(err.to_string().contains("reference"), "{err}");
}

struct AlwaysTouching;

impl IntersectionCheck for AlwaysTouching {
    fn check(
        &mut self,
        _t: f64,
        objects: &[Vec<[f64; 3]>],
    ) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        Err(format!("objects 0 and 1 of {} touch", objects.len()).into())
    }
}

#[test]
fn the_intersection_hook_stops_the_step() {
    let (guard, state) = two_spheres();
    let mut guard = guard.with_intersection_check(Box::new(AlwaysTouching));
    let err = guard.check_step(2.0, &state, &state, None).unwrap_err();
    match err {
        SceneError::Intersection { time, message } => {
            assert_eq!(time, 2.0);
            assert!(message.contains("objects 0 and 1 of 2 touch"));
        }
        other => panic!("unexpected {other}"),
    }
    let e = StepGuard::new(vec![vec![[0, 1, 5]]], vec![vec![[0.0; 3]; 3]]).unwrap_err();
    assert!(e.to_string().contains("reference positions"), "{e}");
}

/// The mechanics module's intersection search through the hook: two spheres of radii 1 and 0.8 at distance
/// 3 are apart; moved to distance 1.5 (< 1.8) their surfaces cross.
#[test]
fn mesh_intersection_check_finds_overlapping_spheres() {
    use hemobim::mechanics::intersection::IntersectionOptions;
    use hemobim::scene::checks::MeshIntersectionCheck;
    let (guard, state) = two_spheres();
    let faces = vec![
        icosphere(2, 1.0).unwrap().faces,
        icosphere(2, 0.8).unwrap().faces,
    ];
    let check = MeshIntersectionCheck::new(faces, vec![], IntersectionOptions::default());
    let mut guard = guard.with_intersection_check(Box::new(check));
    guard.check_step(0.1, &state, &state, None).unwrap();
    let mut close = state.clone();
    for p in &mut close.objects[1] {
        p[0] -= 1.5;
    }
    let err = guard.check_step(0.2, &state, &close, None).unwrap_err();
    match err {
        SceneError::Intersection { time, message } => {
            assert_eq!(time, 0.2);
            assert!(message.contains("object"), "{message}");
        }
        other => panic!("unexpected {other}"),
    }
}
