//! Methods A and B: the nodal force is minus the exact gradient of the discrete energy. Held against a
//! central finite difference of the energy on random deformed meshes (issue 4 acceptance).

use hemobim::mechanics::bending::{
    BendingLaw, CotangentEnergyBending, DihedralBending, HelfrichParams,
};
use hemobim::mesh::{TriMesh, icosphere};
use proptest::prelude::{Strategy, prop};
use proptest::test_runner::{Config, TestRunner};

/// A level-1 icosphere (42 vertices) stretched by `axes` and with every vertex displaced by `d`
/// (components below 0.08, edge length about 0.55): a random closed mesh with valid triangles.
fn deformed(axes: [f64; 3], d: &[[f64; 3]]) -> TriMesh {
    let u = icosphere(1, 1.0).unwrap();
    let vertices = u
        .vertices
        .iter()
        .zip(d)
        .map(|(x, e)| [0, 1, 2].map(|c| axes[c] * x[c] + e[c]))
        .collect();
    TriMesh::new(vertices, u.faces.clone())
}

/// Max over all coordinates of `|F_fd - F|`, relative to `max |F|`.
///
/// Step `delta = 1e-5` (lengths are O(1), edges ~0.5): the central difference has truncation error
/// `delta^2 |E'''| / 6 ~ 1e-10 |F| / l^2 ~ 1e-9 |F|` and round-off `eps |E| / delta ~ 1e-11 |E|`, both far
/// below the 1e-6 acceptance tolerance, so a failure means a wrong gradient, not a bad step.
fn fd_error(mesh: &TriMesh, energy: &dyn Fn(&TriMesh) -> f64, nodal: &[[f64; 3]]) -> f64 {
    let delta = 1e-5;
    let fmax = nodal
        .iter()
        .flat_map(|f| f.iter())
        .fold(0.0_f64, |m, c| m.max(c.abs()));
    let mut worst = 0.0_f64;
    let mut m = mesh.clone();
    for (i, fi) in nodal.iter().enumerate() {
        for (c, fic) in fi.iter().enumerate() {
            let x0 = mesh.vertices[i][c];
            m.vertices[i][c] = x0 + delta;
            let ep = energy(&m);
            m.vertices[i][c] = x0 - delta;
            let em = energy(&m);
            m.vertices[i][c] = x0;
            let fd = -(ep - em) / (2.0 * delta);
            worst = worst.max((fd - fic).abs() / fmax);
        }
    }
    worst
}

fn strategy() -> impl Strategy<Value = ([f64; 3], Vec<[f64; 3]>, f64, f64)> {
    (
        prop::array::uniform3(0.7..1.4_f64),
        prop::collection::vec(prop::array::uniform3(-0.08..0.08_f64), 42),
        0.5..2.0_f64,
        -2.0..2.0_f64,
    )
}

fn check(method: &str) {
    let mut runner = TestRunner::new_with_rng(
        Config {
            cases: 12,
            ..Config::default()
        },
        proptest::test_runner::TestRng::deterministic_rng(
            proptest::test_runner::RngAlgorithm::ChaCha,
        ),
    );
    runner
        .run(&strategy(), |(axes, d, kappa, h0)| {
            let mesh = deformed(axes, &d);
            let p = HelfrichParams::new(kappa, h0).unwrap();
            let (err, e_eval, e_direct) = match method {
                "A" => {
                    let law = DihedralBending::new(p);
                    let r = law.evaluate(&mesh).unwrap();
                    let err = fd_error(&mesh, &|m| law.energy(m).unwrap(), &r.force.nodal);
                    (err, r.force.energy.unwrap(), law.energy(&mesh).unwrap())
                }
                _ => {
                    let law = CotangentEnergyBending::new(p);
                    let r = law.evaluate(&mesh).unwrap();
                    let err = fd_error(&mesh, &|m| law.energy(m).unwrap(), &r.force.nodal);
                    (err, r.force.energy.unwrap(), law.energy(&mesh).unwrap())
                }
            };
            assert!(
                err < 1e-6,
                "method {method}: FD mismatch {err:e} (kappa {kappa}, H0 {h0})"
            );
            assert!((e_eval - e_direct).abs() <= 1e-12 * e_direct.abs());
            Ok(())
        })
        .unwrap();
}

#[test]
fn dihedral_force_is_minus_energy_gradient() {
    check("A");
}

#[test]
fn cotangent_energy_force_is_minus_energy_gradient() {
    check("B");
}
