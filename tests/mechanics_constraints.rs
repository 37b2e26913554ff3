//! Area and volume penalties (FD gradients, invariance) and the volume-drift correction.

mod mechanics_common;

use hemobim::mechanics::constraints::{AreaPenalty, VolumePenalty, correct_volume};
use hemobim::mechanics::discrete::volume_gradient;
use hemobim::mechanics::{ForceLaw, MechanicsError};
use hemobim::mesh::{TriMesh, icosphere};
use mechanics_common::{fd_relative_error, net_force_and_torque, random_deformation, rng};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// Energies of order 1 on a unit-size mesh: central differences with h = 1e-5 have truncation error
/// ~ h^2 |W'''| ~ 1e-10 and round-off ~ eps |W| / h ~ 1e-11, far below the 1e-6 acceptance bound.
const FD_STEP: f64 = 1e-5;
const FD_TOLERANCE: f64 = 1e-6;
/// Round-off level of sums of O(N) terms, with margin.
const INVARIANCE_TOLERANCE: f64 = 1e-11;

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 6,
        rng_seed: RngSeed::Fixed(0x434f_4e53),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

fn deformed_sphere(seed: u64) -> TriMesh {
    random_deformation(&icosphere(2, 1.0).unwrap(), &mut rng(seed), 0.25, 0.03)
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn area_penalty_force_is_minus_energy_gradient(seed in any::<u64>(), k in 0.1f64..10.0, a0 in 5.0f64..20.0) {
        let mesh = deformed_sphere(seed);
        let law = AreaPenalty::new(k, a0).unwrap();
        let out = law.forces(&mesh).unwrap();
        let err = fd_relative_error(&mesh, &out.nodal, FD_STEP, |m| law.forces(m).unwrap().energy.unwrap());
        let (f, t) = net_force_and_torque(&mesh, &out.nodal);
        println!("area penalty: FD relative error {err:e}, net force {f:e}, torque {t:e}");
        prop_assert!(err < FD_TOLERANCE);
        prop_assert!(f < INVARIANCE_TOLERANCE && t < INVARIANCE_TOLERANCE);
    }

    #[test]
    fn volume_penalty_force_is_minus_energy_gradient(seed in any::<u64>(), k in 0.1f64..10.0, v0 in 2.0f64..6.0) {
        let mesh = deformed_sphere(seed);
        let law = VolumePenalty::new(k, v0).unwrap();
        let out = law.forces(&mesh).unwrap();
        let err = fd_relative_error(&mesh, &out.nodal, FD_STEP, |m| law.forces(m).unwrap().energy.unwrap());
        let (f, t) = net_force_and_torque(&mesh, &out.nodal);
        println!("volume penalty: FD relative error {err:e}, net force {f:e}, torque {t:e}");
        prop_assert!(err < FD_TOLERANCE);
        prop_assert!(f < INVARIANCE_TOLERANCE && t < INVARIANCE_TOLERANCE);
    }
}

/// The discrete volume is the exact polyhedral volume; for a cube of side 2 it is 8 to round-off.
#[test]
fn volume_of_a_cube_is_exact() {
    let v = vec![
        [0.0, 0.0, 0.0],
        [2.0, 0.0, 0.0],
        [2.0, 2.0, 0.0],
        [0.0, 2.0, 0.0],
        [0.0, 0.0, 2.0],
        [2.0, 0.0, 2.0],
        [2.0, 2.0, 2.0],
        [0.0, 2.0, 2.0],
    ];
    let f = vec![
        [0, 2, 1],
        [0, 3, 2],
        [4, 5, 6],
        [4, 6, 7],
        [0, 1, 5],
        [0, 5, 4],
        [1, 2, 6],
        [1, 6, 5],
        [2, 3, 7],
        [2, 7, 6],
        [3, 0, 4],
        [3, 4, 7],
    ];
    let (vol, _) = volume_gradient(&TriMesh::new(v, f));
    assert!((vol - 8.0).abs() < 1e-14, "{vol}");
}

/// The correction restores the target volume to the requested relative tolerance (1e-13, a few ulps of
/// the volume sum), moving all vertices by one normal distance.
#[test]
fn volume_correction_restores_the_target_volume() {
    for seed in 0..4 {
        let reference = icosphere(3, 1.0).unwrap();
        let target = volume_gradient(&reference).0;
        let mut mesh = random_deformation(&reference, &mut rng(seed), 0.1, 0.005);
        let before = volume_gradient(&mesh).0;
        let original = mesh.clone();
        let normals = mesh.vertex_normals();
        let delta = correct_volume(&mut mesh, target, 1e-13).unwrap();
        let after = volume_gradient(&mesh).0;
        println!(
            "seed {seed}: drift {:.3e} -> {:.3e}, delta {delta:.3e}",
            (before - target) / target,
            (after - target) / target
        );
        assert!(((after - target) / target).abs() <= 1e-13);
        for ((x, x0), n) in mesh.vertices.iter().zip(&original.vertices).zip(&normals) {
            for c in 0..3 {
                assert!((x[c] - x0[c] - delta * n[c]).abs() < 1e-14);
            }
        }
    }
}

#[test]
fn bad_constraint_input_is_rejected() {
    for v in [0.0, -2.0, f64::NAN] {
        assert!(matches!(
            AreaPenalty::new(v, 1.0),
            Err(MechanicsError::InvalidParameter { .. })
        ));
        assert!(matches!(
            AreaPenalty::new(1.0, v),
            Err(MechanicsError::InvalidParameter { .. })
        ));
        assert!(matches!(
            VolumePenalty::new(v, 1.0),
            Err(MechanicsError::InvalidParameter { .. })
        ));
        let e = VolumePenalty::new(1.0, v).unwrap_err();
        assert!(e.to_string().contains("target_volume"), "{e}");
    }
    // An inside-out sphere has negative volume: no correction.
    let mut mesh = icosphere(1, 1.0).unwrap();
    for f in &mut mesh.faces {
        f.swap(1, 2);
    }
    let e = correct_volume(&mut mesh, 4.0, 1e-12).unwrap_err();
    assert!(matches!(e, MechanicsError::Mesh(_)), "{e}");
    let mut nan = icosphere(1, 1.0).unwrap();
    nan.vertices[0][0] = f64::NAN;
    assert!(matches!(
        AreaPenalty::new(1.0, 1.0).unwrap().forces(&nan),
        Err(MechanicsError::NonFiniteVertex { vertex: 0, .. })
    ));
}
