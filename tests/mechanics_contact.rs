//! Contact repulsion (FD gradient, invariance, range, periodic images) and the intersection check.

mod mechanics_common;

use hemobim::mechanics::MechanicsError;
use hemobim::mechanics::contact::ContactRepulsion;
use hemobim::mechanics::intersection::{
    IntersectionOptions, SurfaceId, check_no_intersection, find_intersections, triangle_triangle,
};
use hemobim::mechanics::spatial::{PeriodicBox, closest_point_on_triangle};
use hemobim::mesh::{TriMesh, icosphere};
use mechanics_common::{flat_patch, jittered, net_force_and_torque, rng};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use rand::Rng;

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 4,
        rng_seed: RngSeed::Fixed(0x434f_4e54),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

fn translated(m: &TriMesh, d: [f64; 3]) -> TriMesh {
    TriMesh::new(
        m.vertices
            .iter()
            .map(|x| [x[0] + d[0], x[1] + d[1], x[2] + d[2]])
            .collect(),
        m.faces.clone(),
    )
}

/// Two deformed unit spheres a gap of about 0.3 apart, above a flat wall about 0.25 below them.
fn scene(seed: u64) -> (TriMesh, TriMesh, TriMesh) {
    let mut r = rng(seed);
    let s = icosphere(1, 1.0).unwrap();
    let a = jittered(&s, &mut r, 0.03);
    let b = translated(&jittered(&s, &mut r, 0.03), [2.3, 0.1, 0.05]);
    let wall = translated(
        &jittered(&flat_patch(6, 4, 6.0, 4.0), &mut r, 0.03),
        [-2.0, -2.0, -1.25],
    );
    (a, b, wall)
}

/// Energy and all nodal forces (objects then wall) of the scene, flattened into one mesh for the FD helper.
fn stacked(a: &TriMesh, b: &TriMesh, w: &TriMesh) -> TriMesh {
    let mut v = a.vertices.clone();
    v.extend_from_slice(&b.vertices);
    v.extend_from_slice(&w.vertices);
    TriMesh::new(v, Vec::new())
}

fn split(m: &TriMesh, na: usize, nb: usize, faces: [&TriMesh; 3]) -> [TriMesh; 3] {
    [
        TriMesh::new(m.vertices[..na].to_vec(), faces[0].faces.clone()),
        TriMesh::new(m.vertices[na..na + nb].to_vec(), faces[1].faces.clone()),
        TriMesh::new(m.vertices[na + nb..].to_vec(), faces[2].faces.clone()),
    ]
}

proptest! {
    #![proptest_config(config())]

    /// The pair potential varies on the scale of the gaps (d ~ 0.1..0.6). With h = 1e-6 the central
    /// difference's truncation error ~ h^2 |phi'''| / 6 is below 1e-9 of the force scale and round-off
    /// ~ eps |E| / h ~ 1e-10; the distance function is only C^1 across the closest-point regions, which
    /// could cost O(h) if a pair sat within h of a region boundary (probability ~ 1e-3 per case).
    #[test]
    fn contact_force_is_minus_energy_gradient(seed in any::<u64>(), eps in 0.1f64..10.0) {
        let (a, b, w) = scene(seed);
        let law = ContactRepulsion::from_edge_length(eps, 1.0, &[&a, &b, &w], None).unwrap();
        let out = law.forces(&[&a, &b], &[&w]).unwrap();
        prop_assert!(out.pairs > 20, "scene must be in contact: {} pairs", out.pairs);
        let mut force = out.objects[0].clone();
        force.extend_from_slice(&out.objects[1]);
        force.extend_from_slice(&out.walls[0]);
        let (na, nb) = (a.vertices.len(), b.vertices.len());
        let all = stacked(&a, &b, &w);
        let err = mechanics_common::fd_relative_error(&all, &force, 1e-6, |m| {
            let [a2, b2, w2] = split(m, na, nb, [&a, &b, &w]);
            law.forces(&[&a2, &b2], &[&w2]).unwrap().energy
        });
        let (f, t) = net_force_and_torque(&all, &force);
        println!("contact: {} pairs, min distance {:.3}, FD relative error {err:e}, net force {f:e}, torque {t:e}", out.pairs, out.min_distance);
        prop_assert!(err < 1e-6);
        prop_assert!(f < 1e-11 && t < 1e-11);
    }
}

#[test]
fn closest_point_satisfies_the_projection_inequality() {
    // p is the projection of x onto the convex triangle iff (x - p) . (q - p) <= 0 for every corner q.
    let mut r = rng(3);
    for _ in 0..2000 {
        let mut pt = || {
            [
                r.gen_range(-1.0..1.0),
                r.gen_range(-1.0..1.0),
                r.gen_range(-1.0..1.0),
            ]
        };
        let (a, b, c, x) = (pt(), pt(), pt(), pt());
        let (p, w) = closest_point_on_triangle(x, a, b, c);
        let s: f64 = w.iter().sum();
        assert!((s - 1.0).abs() < 1e-12 && w.iter().all(|&v| v >= -1e-12));
        for k in 0..3 {
            assert!((w[0] * a[k] + w[1] * b[k] + w[2] * c[k] - p[k]).abs() < 1e-12);
        }
        for q in [a, b, c] {
            let d: f64 = (0..3).map(|k| (x[k] - p[k]) * (q[k] - p[k])).sum();
            assert!(d <= 1e-12, "{d}");
        }
    }
}

#[test]
fn contact_vanishes_beyond_range_and_repels_within() {
    let s = icosphere(2, 1.0).unwrap();
    let law = ContactRepulsion::new(1.0, 0.2).unwrap();
    let far = translated(&s, [2.25, 0.0, 0.0]);
    let out = law.forces(&[&s, &far], &[]).unwrap();
    assert_eq!(out.pairs, 0);
    assert_eq!(out.energy, 0.0);
    let near = translated(&s, [2.1, 0.0, 0.0]);
    let out = law.forces(&[&s, &near], &[]).unwrap();
    assert!(out.pairs > 0);
    let fx: f64 = out.objects[0].iter().map(|f| f[0]).sum();
    assert!(fx < 0.0, "the left sphere is pushed to -x: {fx}");
}

/// In a periodic box, a sphere near x = L and one near x = 0 interact through the boundary exactly as if the
/// second were shifted by L in free space.
#[test]
fn periodic_minimum_image_matches_shifted_free_space() {
    let l = 10.0;
    let s = icosphere(2, 1.0).unwrap();
    let a = translated(&s, [l - 1.05, 5.0, 5.0]);
    let b = translated(&s, [1.05, 5.2, 5.0]);
    let b_shifted = translated(&b, [l, 0.0, 0.0]);
    let free = ContactRepulsion::new(1.0, 0.3).unwrap();
    let periodic = free.with_periodic_box(PeriodicBox::new([l, l, l]).unwrap());
    let p = periodic.forces(&[&a, &b], &[]).unwrap();
    let f = free.forces(&[&a, &b_shifted], &[]).unwrap();
    assert!(p.pairs > 0 && p.pairs == f.pairs);
    assert!((p.energy - f.energy).abs() <= 1e-12 * f.energy);
    for (x, y) in p.objects.iter().flatten().zip(f.objects.iter().flatten()) {
        for k in 0..3 {
            assert!((x[k] - y[k]).abs() <= 1e-12 * (1.0 + y[k].abs()));
        }
    }
    assert_eq!(free.forces(&[&a, &b], &[]).unwrap().pairs, 0);
}

/// A sphere across the seam of a periodic channel feels the walls through the seam exactly as it feels the
/// free-space tiling of the channel by its periods (copies at -L, 0, +L), to round-off.
#[test]
fn periodic_channel_matches_its_free_space_tiling() {
    let l = 8.0;
    let duct = hemobim::mesh::channel(l, 4.0, 4.0, [5.0, 5.0], 0.5).unwrap();
    let sphere = translated(&icosphere(3, 1.0).unwrap(), [0.3, 5.0, 3.0 + 1.0 + 0.2]);
    let pb = PeriodicBox::new([l, 10.0, 10.0]).unwrap();
    let law = ContactRepulsion::new(1.0, 0.5).unwrap();
    let periodic = law
        .with_periodic_box(pb)
        .forces(&[&sphere], &[&duct])
        .unwrap();
    let left = translated(&duct, [-l, 0.0, 0.0]);
    let right = translated(&duct, [l, 0.0, 0.0]);
    let tiled = law.forces(&[&sphere], &[&left, &duct, &right]).unwrap();
    println!(
        "channel: {} pairs, energy {:.6e}",
        periodic.pairs, periodic.energy
    );
    assert!(periodic.pairs > 0 && periodic.pairs == tiled.pairs);
    assert!((periodic.energy - tiled.energy).abs() <= 1e-12 * tiled.energy);
    let scale = tiled.objects[0]
        .iter()
        .flatten()
        .fold(0.0f64, |a, f| a.max(f.abs()));
    for (x, y) in periodic.objects[0].iter().zip(&tiled.objects[0]) {
        for k in 0..3 {
            assert!((x[k] - y[k]).abs() <= 1e-12 * scale);
        }
    }
    // The bottom wall pushes the sphere up (+z): the net force on the fluid at its vertices is along +z.
    let fz: f64 = periodic.objects[0].iter().map(|f| f[2]).sum();
    assert!(fz > 0.0);
}

#[test]
fn bad_contact_input_is_rejected() {
    for v in [0.0, -1.0, f64::NAN] {
        assert!(matches!(
            ContactRepulsion::new(v, 1.0),
            Err(MechanicsError::InvalidParameter { .. })
        ));
        let e = ContactRepulsion::new(1.0, v).unwrap_err();
        assert!(e.to_string().contains("range"), "{e}");
    }
    // A vertex exactly on another surface's triangle.
    let s = icosphere(1, 1.0).unwrap();
    let law = ContactRepulsion::new(1.0, 0.5).unwrap();
    let v0 = s.vertices[0];
    let touching = translated(&s, [2.0 * v0[0], 2.0 * v0[1], 2.0 * v0[2]]);
    let e = law.forces(&[&s, &touching], &[]).unwrap_err();
    assert!(e.to_string().contains("touch"), "{e}");
    // A wall triangle far larger than every other triangle, and coordinates too far out for the hash: errors,
    // no panic, no memory blow-up.
    let huge_wall = TriMesh::new(
        vec![[-1e8, -1e8, -2.0], [1e8, -1e8, -2.0], [0.0, 1e8, -2.0]],
        vec![[0, 1, 2]],
    );
    let fine = icosphere(4, 1.0).unwrap();
    let e = law.forces(&[&fine], &[&huge_wall]).unwrap_err();
    assert!(e.to_string().contains("cells"), "{e}");
    let far = translated(&s, [1e300, 0.0, 0.0]);
    let e = law.forces(&[&s, &far], &[]).unwrap_err();
    assert!(e.to_string().contains("too far out"), "{e}");
    assert!(find_intersections(&[&s, &far], &[], &IntersectionOptions::default()).is_err());
    // Range too large for the minimum image.
    let big = law.with_periodic_box(PeriodicBox::new([2.0, 2.0, 2.0]).unwrap());
    assert!(matches!(
        big.forces(&[&s], &[]),
        Err(MechanicsError::InvalidParameter { .. })
    ));
}

fn point_to_triangle_distance(x: [f64; 3], t: &[[f64; 3]; 3]) -> f64 {
    let (p, _) = closest_point_on_triangle(x, t[0], t[1], t[2]);
    (0..3).map(|k| (x[k] - p[k]).powi(2)).sum::<f64>().sqrt()
}

#[test]
fn triangle_pairs() {
    let t = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    // Piercing: a vertical triangle through the interior.
    let s = [[0.2, 0.2, -1.0], [0.3, 0.2, 1.0], [0.2, 0.3, 1.0]];
    let p = triangle_triangle(&t, &s).unwrap();
    assert!(point_to_triangle_distance(p, &t) < 1e-14 && point_to_triangle_distance(p, &s) < 1e-14);
    // Above the plane: disjoint.
    let s_up = [[0.2, 0.2, 0.1], [0.3, 0.2, 1.0], [0.2, 0.3, 1.0]];
    assert!(triangle_triangle(&t, &s_up).is_none());
    // Crossing the plane but outside the triangle.
    let s_out = [[2.0, 2.0, -1.0], [2.1, 2.0, 1.0], [2.0, 2.1, 1.0]];
    assert!(triangle_triangle(&t, &s_out).is_none());
    // Coplanar overlapping and coplanar disjoint.
    let c_in = [[0.5, 0.5, 0.0], [-0.5, 0.5, 0.0], [0.5, -0.5, 0.0]];
    assert!(triangle_triangle(&t, &c_in).is_some());
    let c_out = [[2.0, 2.0, 0.0], [3.0, 2.0, 0.0], [2.0, 3.0, 0.0]];
    assert!(triangle_triangle(&t, &c_out).is_none());
    // Coplanar, one inside the other (no edge crossings).
    let c_small = [[0.1, 0.1, 0.0], [0.2, 0.1, 0.0], [0.1, 0.2, 0.0]];
    assert!(triangle_triangle(&t, &c_small).is_some());
    // Two triangles whose intersection segment has both ends on edges of the second only (the second's
    // edges pierce the first).
    let s2 = [[-1.0, 0.25, -0.5], [2.0, 0.25, -0.5], [0.25, 0.25, 3.0]];
    assert!(triangle_triangle(&t, &s2).is_some());
}

#[test]
fn intersections_between_and_within_surfaces_are_found() {
    let s = icosphere(2, 1.0).unwrap();
    let apart = translated(&s, [2.2, 0.0, 0.0]);
    let opts = IntersectionOptions {
        self_intersections: true,
        ..Default::default()
    };
    assert!(
        find_intersections(&[&s, &apart], &[], &opts)
            .unwrap()
            .is_empty()
    );
    check_no_intersection(&[&s, &apart], &[], &opts).unwrap();

    let overlapping = translated(&s, [1.5, 0.0, 0.0]);
    let found = find_intersections(&[&s, &overlapping], &[], &opts).unwrap();
    assert!(!found.is_empty());
    for i in &found {
        assert_eq!(
            (i.surface_a, i.surface_b),
            (SurfaceId::Object(0), SurfaceId::Object(1))
        );
        let ta = [0, 1, 2].map(|k| s.vertices[s.faces[i.face_a][k]]);
        let tb = [0, 1, 2].map(|k| overlapping.vertices[overlapping.faces[i.face_b][k]]);
        assert!(point_to_triangle_distance(i.point, &ta) < 1e-12);
        assert!(point_to_triangle_distance(i.point, &tb) < 1e-12);
        // The two unit spheres meet on the plane x = 0.75.
        assert!((i.point[0] - 0.75).abs() < 0.05, "{:?}", i.point);
    }
    let e = check_no_intersection(&[&s, &overlapping], &[], &opts).unwrap_err();
    assert!(
        matches!(
            e,
            MechanicsError::SurfaceIntersection {
                surface_a: SurfaceId::Object(0),
                surface_b: SurfaceId::Object(1),
                ..
            }
        ),
        "{e}"
    );

    // Self-intersection: pull the north pole through the south side.
    let mut folded = s.clone();
    let top = (0..folded.vertices.len())
        .max_by(|&i, &j| folded.vertices[i][2].total_cmp(&folded.vertices[j][2]))
        .unwrap();
    folded.vertices[top] = [0.0, 0.0, -1.5];
    let found = find_intersections(&[&folded], &[], &opts).unwrap();
    assert!(!found.is_empty() && found.iter().all(|i| i.surface_a == SurfaceId::Object(0) && i.surface_b == SurfaceId::Object(0)));
    let no_self = IntersectionOptions::default();
    assert!(
        find_intersections(&[&folded], &[], &no_self)
            .unwrap()
            .is_empty()
    );

    // Periodic: overlap only through the boundary.
    let l = 6.0;
    let a = translated(&s, [l - 0.8, 3.0, 3.0]);
    let b = translated(&s, [0.8, 3.0, 3.0]);
    assert!(
        find_intersections(&[&a, &b], &[], &opts)
            .unwrap()
            .is_empty()
    );
    let per = IntersectionOptions {
        periodic: Some(PeriodicBox::new([l; 3]).unwrap()),
        ..opts
    };
    assert!(!find_intersections(&[&a, &b], &[], &per).unwrap().is_empty());

    // A wall through an object is found and named; wall-wall overlaps are not tested.
    let wall = translated(&flat_patch(4, 4, 4.0, 4.0), [-2.0, -2.0, 0.3]);
    let wall2 = translated(&flat_patch(4, 4, 4.0, 4.0), [-1.5, -2.0, 0.3]);
    let found = find_intersections(&[&s], &[&wall, &wall2], &opts).unwrap();
    assert!(!found.is_empty());
    assert!(
        found
            .iter()
            .all(|i| i.surface_a == SurfaceId::Object(0)
                && matches!(i.surface_b, SurfaceId::Wall(_)))
    );
    for i in &found {
        assert!((i.point[2] - 0.3).abs() < 1e-12, "{:?}", i.point);
    }
    let e = check_no_intersection(&[&s], &[&wall], &opts).unwrap_err();
    assert!(
        e.to_string().contains("object 0") && e.to_string().contains("wall 0"),
        "{e}"
    );
}

/// Contact and elastic forces are found on rayon threads but applied in a fixed order: bit-for-bit the same
/// with one thread and with three.
#[test]
fn forces_do_not_depend_on_the_thread_count() {
    use hemobim::mechanics::ForceLaw;
    use hemobim::mechanics::elastic::ElasticMembrane;
    let (a, b, w) = scene(9);
    let law = ContactRepulsion::from_edge_length(1.0, 1.0, &[&a, &b, &w], None).unwrap();
    let reference = icosphere(1, 1.0).unwrap();
    let membrane = ElasticMembrane::skalak(&reference, 1.0, 2.0).unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            (
                law.forces(&[&a, &b], &[&w]).unwrap(),
                membrane.forces(&a).unwrap(),
            )
        })
    };
    let (c1, e1) = run(1);
    let (c3, e3) = run(3);
    assert_eq!(c1, c3);
    assert_eq!(e1, e3);
}

/// The per-object contact force (what the owner of an object computes alone) is the all-pairs force on that
/// object: the same pairs and the same terms, added to that object's vertices in the same order (pairs by
/// object, then vertex, then candidate), so equal bit for bit; `hemobim run` computes the all-pairs force
/// once per evaluation and takes each object's part.
#[test]
fn per_object_contact_force_equals_the_all_pairs_one() {
    let (a, b, wall) = scene(11);
    let c = translated(&icosphere(1, 1.0).unwrap(), [1.15, 2.25, 0.0]);
    let law = ContactRepulsion::new(1.0, 0.4).unwrap();
    let objects = [&a, &b, &c];
    let all = law.forces(&objects, &[&wall]).unwrap();
    let scale = all
        .objects
        .iter()
        .flatten()
        .flatten()
        .fold(0.0f64, |m, f| m.max(f.abs()));
    assert!(scale > 0.0, "the scene has pairs in range");
    for k in 0..3 {
        let one = law.forces_on(k, &objects, &[&wall]).unwrap();
        for (f, g) in one.objects[k].iter().zip(&all.objects[k]) {
            for d in 0..3 {
                assert_eq!(f[d].to_bits(), g[d].to_bits(), "object {k}: {f:?} vs {g:?}");
            }
        }
    }
    assert!(law.forces_on(3, &objects, &[&wall]).is_err());
}

/// The pair stiffness is the derivative of the pair force: `phi''` against a central difference of `phi'`
/// (step `1e-5 d`, truncation `O(step^2 phi'''')` about `1e-10` relative), `2 eps/r_c^2` at the cut-off and
/// zero beyond it.
#[test]
fn contact_stiffness_is_the_second_derivative() {
    let law = ContactRepulsion::new(2.5, 0.4).unwrap();
    for d in [0.05, 0.1, 0.2, 0.3, 0.39] {
        let e = 1e-5 * d;
        let fd = (law.potential(d + e).1 - law.potential(d - e).1) / (2.0 * e);
        let k = law.stiffness(d);
        assert!((k - fd).abs() <= 1e-8 * k, "d = {d}: {k} vs {fd}");
    }
    assert!((law.stiffness(0.4 * (1.0 - 1e-12)) - 2.0 * 2.5 / 0.16).abs() < 1e-9);
    assert_eq!(law.stiffness(0.4), 0.0);
    assert_eq!(law.stiffness(1.0), 0.0);
}
