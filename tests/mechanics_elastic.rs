//! Skalak and neo-Hookean membranes: forces against finite differences of the energy, invariance, the
//! analytic uniaxial tension-stretch curves on a flat patch, and bad-input errors.

mod mechanics_common;

use hemobim::mechanics::elastic::{ElasticMembrane, NeoHookean, Skalak};
use hemobim::mechanics::{ForceLaw, MechanicsError};
use hemobim::mesh::{TriMesh, icosphere};
use mechanics_common::{
    apply, fd_relative_error, flat_patch, net_force_and_torque, random_deformation,
    random_rotation, rng,
};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// Central-difference step. With an energy of order 1 and lengths of order 1 (unit icosphere), the
/// truncation error is ~ h^2 |W'''| / 6 ~ 1e-11 and the round-off error ~ eps |W| / h ~ 1e-11, so the
/// difference to the exact derivative is ~ 1e-10 of the force scale, far below the 1e-6 acceptance bound.
const FD_STEP: f64 = 1e-5;
/// Acceptance bound of the finite-difference check (issue 4).
const FD_TOLERANCE: f64 = 1e-6;
/// Net force and torque are sums of O(N) round-off-level terms: ~ N eps ~ 1e-13 relative; 1e-11 leaves margin.
const INVARIANCE_TOLERANCE: f64 = 1e-11;

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 6,
        rng_seed: RngSeed::Fixed(0x4d45_4348),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// A stress-free reference (a jittered level-1 icosphere, so not a sphere) and a large random deformation.
fn reference_and_deformed(seed: u64) -> (TriMesh, TriMesh) {
    let mut r = rng(seed);
    let sphere = icosphere(1, 1.0).unwrap();
    let reference = random_deformation(&sphere, &mut r, 0.05, 0.03);
    let deformed = random_deformation(&reference, &mut r, 0.3, 0.05);
    (reference, deformed)
}

fn energy_of<L: hemobim::mechanics::elastic::StrainEnergy>(
    m: &ElasticMembrane<L>,
) -> impl Fn(&TriMesh) -> f64 + '_ {
    move |x| m.forces(x).unwrap().energy.unwrap()
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn skalak_force_is_minus_energy_gradient(seed in any::<u64>(), c in 0.0f64..20.0, ks in 0.1f64..10.0) {
        let (reference, deformed) = reference_and_deformed(seed);
        let membrane = ElasticMembrane::skalak(&reference, ks, c).unwrap();
        let out = membrane.forces(&deformed).unwrap();
        let err = fd_relative_error(&deformed, &out.nodal, FD_STEP, energy_of(&membrane));
        println!("FD relative error {err:e}");
        prop_assert!(err < FD_TOLERANCE, "FD relative error {err:e}");
        let (f, t) = net_force_and_torque(&deformed, &out.nodal);
        println!("net force {f:e}, net torque {t:e}");
        prop_assert!(f < INVARIANCE_TOLERANCE && t < INVARIANCE_TOLERANCE, "net force {f:e}, torque {t:e}");
    }

    #[test]
    fn neo_hookean_force_is_minus_energy_gradient(seed in any::<u64>(), gs in 0.1f64..10.0) {
        let (reference, deformed) = reference_and_deformed(seed);
        let membrane = ElasticMembrane::neo_hookean(&reference, gs).unwrap();
        let out = membrane.forces(&deformed).unwrap();
        let err = fd_relative_error(&deformed, &out.nodal, FD_STEP, energy_of(&membrane));
        println!("FD relative error {err:e}");
        prop_assert!(err < FD_TOLERANCE, "FD relative error {err:e}");
        let (f, t) = net_force_and_torque(&deformed, &out.nodal);
        println!("net force {f:e}, net torque {t:e}");
        prop_assert!(f < INVARIANCE_TOLERANCE && t < INVARIANCE_TOLERANCE, "net force {f:e}, torque {t:e}");
    }
}

#[test]
fn undeformed_membrane_is_stress_free() {
    let reference = icosphere(2, 1.0).unwrap();
    for out in [
        ElasticMembrane::skalak(&reference, 1.0, 5.0)
            .unwrap()
            .forces(&reference)
            .unwrap(),
        ElasticMembrane::neo_hookean(&reference, 1.0)
            .unwrap()
            .forces(&reference)
            .unwrap(),
    ] {
        assert!(out.energy.unwrap().abs() < 1e-14);
        assert!(out.nodal.iter().flatten().all(|f| f.abs() < 1e-14));
    }
}

/// Skalak principal tensions (force per deformed length) for principal stretches `(l1, l2)`, derived from
/// `w = (G/4)(I1^2 + 2 I1 - 2 I2 + C I2^2)` as `T_1 = (1/l2) dw/dl1` (Barthes-Biesel 2016, Annu. Rev. Fluid
/// Mech. 48, 25, eq. for the Skalak law): `T_1 = G (l1/l2) (l1^2 - 1 + C l2^2 (l1^2 l2^2 - 1))`.
fn skalak_tensions(g: f64, c: f64, l1: f64, l2: f64) -> [f64; 2] {
    let i2 = l1 * l1 * l2 * l2 - 1.0;
    [
        g * l1 / l2 * (l1 * l1 - 1.0 + c * l2 * l2 * i2),
        g * l2 / l1 * (l2 * l2 - 1.0 + c * l1 * l1 * i2),
    ]
}

/// Neo-Hookean principal tensions for `w = (G/2)(l1^2 + l2^2 + 1/(l1 l2)^2 - 3)`:
/// `T_1 = (G/(l1 l2)) (l1^2 - 1/(l1 l2)^2)` (Barthes-Biesel and Rallison 1981).
fn neo_hookean_tensions(g: f64, l1: f64, l2: f64) -> [f64; 2] {
    let j2 = (l1 * l2).powi(2);
    [
        g / (l1 * l2) * (l1 * l1 - 1.0 / j2),
        g / (l1 * l2) * (l2 * l2 - 1.0 / j2),
    ]
}

/// Stretches a flat `lx x ly` patch homogeneously by `(l1, l2)` along its sides, after rotating the whole
/// set-up by a random rotation `q` (reference and deformed alike), and returns the total force on the fluid
/// from the nodes of the right edge (along the rotated x axis), that of the top edge (along the rotated y axis),
/// and the largest interior nodal force.
fn stretch_patch<L: hemobim::mechanics::elastic::StrainEnergy>(
    law: L,
    l1: f64,
    l2: f64,
    q: [[f64; 3]; 3],
) -> (f64, f64, f64) {
    let (nx, ny, lx, ly) = (7, 5, 1.3, 0.9);
    let flat = flat_patch(nx, ny, lx, ly);
    let reference = TriMesh::new(
        flat.vertices.iter().map(|&x| apply(q, x)).collect(),
        flat.faces.clone(),
    );
    let deformed = TriMesh::new(
        flat.vertices
            .iter()
            .map(|&x| apply(q, [l1 * x[0], l2 * x[1], 0.0]))
            .collect(),
        flat.faces.clone(),
    );
    let out = ElasticMembrane::new(&reference, law)
        .unwrap()
        .forces(&deformed)
        .unwrap();
    let ex = apply(q, [1.0, 0.0, 0.0]);
    let ey = apply(q, [0.0, 1.0, 0.0]);
    let d = |f: [f64; 3], e: [f64; 3]| f[0] * e[0] + f[1] * e[1] + f[2] * e[2];
    let (mut right, mut top, mut interior) = (0.0, 0.0, 0.0f64);
    for (v, f) in out.nodal.iter().enumerate() {
        let (i, j) = (v % (nx + 1), v / (nx + 1));
        if i == nx {
            right += d(*f, ex);
        }
        if j == ny {
            top += d(*f, ey);
        }
        if i > 0 && i < nx && j > 0 && j < ny {
            interior = interior.max(f.iter().fold(0.0f64, |a, c| a.max(c.abs())));
        }
    }
    (right, top, interior)
}

/// Transverse stretch, analytic tensions `[T_1, T_2]`, and the patch's (right, top, interior) forces.
type StretchCase = (f64, [f64; 2], (f64, f64, f64));

/// A homogeneous stretch is represented exactly by linear triangles, so the edge forces equal the analytic
/// tension times the deformed edge length up to round-off (~1e-14 relative); the acceptance bound is 1e-6.
/// The membrane pulls the fluid inwards: the force on the fluid at the right edge is `-T_1 l2 ly`.
#[test]
fn uniaxial_and_biaxial_stretch_match_analytic_tensions() {
    let (lx, ly): (f64, f64) = (1.3, 0.9);
    let mut r = rng(11);
    let (g, c) = (2.5, 3.0);
    for &l1 in &[0.6f64, 0.9, 1.0 + 1e-3, 1.2, 1.5, 2.0, 3.0] {
        let q = random_rotation(&mut r);
        // Uniaxial tension, transverse direction free (T_2 = 0):
        // Skalak: l2^2 - 1 + C l1^2 (l1^2 l2^2 - 1) = 0  =>  l2^2 = (1 + C l1^2)/(1 + C l1^4);
        // neo-Hookean: l2^2 = 1/(l1 l2)^2  =>  l2 = l1^(-1/2).
        let cases: [StretchCase; 4] = {
            let l2s = ((1.0 + c * l1 * l1) / (1.0 + c * l1.powi(4))).sqrt();
            let l2n = l1.powf(-0.5);
            let l2b = 0.8 + 0.3 * l1; // both stretches prescribed (biaxial)
            [
                (
                    l2s,
                    skalak_tensions(g, c, l1, l2s),
                    stretch_patch(Skalak::new(g, c).unwrap(), l1, l2s, q),
                ),
                (
                    l2n,
                    neo_hookean_tensions(g, l1, l2n),
                    stretch_patch(NeoHookean::new(g).unwrap(), l1, l2n, q),
                ),
                (
                    l2b,
                    skalak_tensions(g, c, l1, l2b),
                    stretch_patch(Skalak::new(g, c).unwrap(), l1, l2b, q),
                ),
                (
                    l2b,
                    neo_hookean_tensions(g, l1, l2b),
                    stretch_patch(NeoHookean::new(g).unwrap(), l1, l2b, q),
                ),
            ]
        };
        for (l2, [t1, t2], (right, top, interior)) in cases {
            let scale = t1.abs().max(t2.abs()) * ly.max(lx) * l1.max(l2);
            println!(
                "l1 {l1:.4} l2 {l2:.4}: T1 = {t1:.6}, T2 = {t2:.3e}; edge-force errors / scale: {:.2e}, {:.2e}",
                (right + t1 * l2 * ly).abs() / scale,
                (top + t2 * l1 * lx).abs() / scale
            );
            assert!(
                (right + t1 * l2 * ly).abs() <= 1e-6 * scale,
                "l1 {l1} l2 {l2}: right {right} vs {}",
                -t1 * l2 * ly
            );
            assert!(
                (top + t2 * l1 * lx).abs() <= 1e-6 * scale,
                "l1 {l1} l2 {l2}: top {top} vs {}",
                -t2 * l1 * lx
            );
            assert!(interior <= 1e-12 * scale, "interior force {interior}");
        }
    }
}

/// Krüger's form (k_S/12)(I1^2 + 2 I1 - 2 I2) + (k_A/12) I2^2, evaluated here directly, equals the law built by
/// `Skalak::from_kruger`; and in pure shear (l1 = 1 + e, l2 = 1/(1 + e)) w -> 2 G e^2 with G = kappa_S.
#[test]
fn skalak_conventions_agree() {
    use hemobim::mechanics::elastic::StrainEnergy;
    let (ks, ka) = (6.0, 240.0);
    let law = Skalak::from_kruger(ks, ka).unwrap();
    for &(i1, i2) in &[(0.1, 0.05), (1.3, -0.2), (0.0, 0.7)] {
        let kruger = ks / 12.0 * (i1 * i1 + 2.0 * i1 - 2.0 * i2) + ka / 12.0 * i2 * i2;
        assert!((law.density(i1, i2) - kruger).abs() < 1e-13 * kruger.abs());
    }
    let g = 2.0;
    let skalak = Skalak::new(g, 50.0).unwrap();
    let e: f64 = 1e-4;
    let (l1, l2) = (1.0 + e, 1.0 / (1.0 + e));
    let w = skalak.density(l1 * l1 + l2 * l2 - 2.0, (l1 * l2).powi(2) - 1.0);
    // Pure shear with engineering strain ~ 2e: w = 2 G e^2 (1 + O(e)).
    assert!((w / (2.0 * g * e * e) - 1.0).abs() < 10.0 * e);
}

/// A closed membrane inflated uniformly, x -> lambda x, has every triangle stretched isotropically by lambda,
/// so W = sum_T A^0_T w(lambda_T) with lambda_T^2 = A_T/A^0_T, and dW/dx = T(lambda) dA/dx exactly, with the
/// isotropic Cauchy tension T = (1/(2 lambda)) dw(lambda, lambda)/dlambda: the membrane acts as a uniform
/// surface tension (Laplace's law). Analytic tensions (from the Barthes-Biesel principal tensions with
/// l1 = l2 = lambda): Skalak T = G (lambda^2 - 1)(1 + C lambda^2 (lambda^2 + 1)); neo-Hookean
/// T = G (1 - lambda^-6). Holds for any reference shape, to round-off.
#[test]
fn uniform_inflation_acts_as_the_analytic_isotropic_tension() {
    use hemobim::mechanics::discrete::area_gradient;
    let (g, c) = (1.7, 4.0);
    let reference = random_deformation(&icosphere(2, 1.0).unwrap(), &mut rng(21), 0.2, 0.02);
    for &lambda in &[0.8f64, 1.05, 1.3, 2.0] {
        let inflated = TriMesh::new(
            reference
                .vertices
                .iter()
                .map(|x| [lambda * x[0], lambda * x[1], lambda * x[2]])
                .collect(),
            reference.faces.clone(),
        );
        let (_, grad) = area_gradient(&inflated);
        let t_skalak =
            g * (lambda * lambda - 1.0) * (1.0 + c * lambda * lambda * (lambda * lambda + 1.0));
        let t_nh = g * (1.0 - lambda.powi(-6));
        for (out, t) in [
            (
                ElasticMembrane::skalak(&reference, g, c)
                    .unwrap()
                    .forces(&inflated)
                    .unwrap(),
                t_skalak,
            ),
            (
                ElasticMembrane::neo_hookean(&reference, g)
                    .unwrap()
                    .forces(&inflated)
                    .unwrap(),
                t_nh,
            ),
        ] {
            let scale = grad.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs())) * t.abs();
            let err = out
                .nodal
                .iter()
                .zip(&grad)
                .flat_map(|(f, g)| (0..3).map(move |k| (f[k] + t * g[k]).abs()))
                .fold(0.0f64, f64::max);
            println!(
                "lambda {lambda}: T = {t:.6}, max |F + T dA/dx| / scale = {:.2e}",
                err / scale
            );
            assert!(err <= 1e-12 * scale);
        }
    }
}

#[test]
fn bad_moduli_are_rejected_with_the_parameter_name() {
    for g in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = Skalak::new(g, 1.0).unwrap_err();
        assert!(matches!(e, MechanicsError::InvalidParameter { .. }));
        assert!(e.to_string().contains("kappa_S"), "{e}");
        let e = NeoHookean::new(g).unwrap_err();
        assert!(e.to_string().contains("G_s"), "{e}");
    }
    for c in [-0.1, f64::NAN] {
        let e = Skalak::new(1.0, c).unwrap_err();
        assert!(e.to_string().contains("area_ratio"), "{e}");
    }
}

#[test]
fn reference_with_other_connectivity_is_rejected() {
    let reference = icosphere(1, 1.0).unwrap();
    let membrane = ElasticMembrane::skalak(&reference, 1.0, 1.0).unwrap();
    let other = icosphere(2, 1.0).unwrap();
    let e = membrane.forces(&other).unwrap_err();
    assert!(
        matches!(e, MechanicsError::ConnectivityMismatch { .. }),
        "{e}"
    );
    let mut reordered = reference.clone();
    reordered.faces.swap(3, 7);
    let e = membrane.forces(&reordered).unwrap_err();
    assert!(
        matches!(e, MechanicsError::ConnectivityMismatch { .. })
            && e.to_string().contains("face 3"),
        "{e}"
    );
    let mut rotated = reference.clone();
    let f = rotated.faces[5];
    rotated.faces[5] = [f[1], f[2], f[0]];
    assert!(matches!(
        membrane.forces(&rotated).unwrap_err(),
        MechanicsError::ConnectivityMismatch { .. }
    ));
}

#[test]
fn degenerate_and_inverted_triangles_are_rejected() {
    // Degenerate reference: a face whose three vertices are collinear.
    let mut reference = icosphere(1, 1.0).unwrap();
    let [a, b, c] = reference.faces[0];
    reference.vertices[c] = [
        0.5 * (reference.vertices[a][0] + reference.vertices[b][0]),
        0.5 * (reference.vertices[a][1] + reference.vertices[b][1]),
        0.5 * (reference.vertices[a][2] + reference.vertices[b][2]),
    ];
    let e = ElasticMembrane::neo_hookean(&reference, 1.0).unwrap_err();
    assert!(
        matches!(
            e,
            MechanicsError::DegenerateTriangle {
                which: "reference",
                ..
            }
        ),
        "{e}"
    );

    // Degenerate deformed triangle: collapse one face of a good reference.
    let reference = icosphere(1, 1.0).unwrap();
    let membrane = ElasticMembrane::neo_hookean(&reference, 1.0).unwrap();
    let mut collapsed = reference.clone();
    let [a, b, _] = collapsed.faces[0];
    collapsed.vertices[b] = collapsed.vertices[a];
    let e = membrane.forces(&collapsed).unwrap_err();
    assert!(
        matches!(
            e,
            MechanicsError::DegenerateTriangle {
                which: "deformed",
                ..
            }
        ),
        "{e}"
    );

    // Inverted triangle: push an interior vertex of a flat patch through the opposite edge of its triangles.
    let patch = flat_patch(4, 4, 1.0, 1.0);
    let membrane = ElasticMembrane::skalak(&patch, 1.0, 1.0).unwrap();
    let mut folded = patch.clone();
    let v = 2 * 5 + 2; // interior vertex (2, 2) at (0.5, 0.5)
    folded.vertices[v] = [1.1, 0.55, 0.0];
    let e = membrane.forces(&folded).unwrap_err();
    assert!(matches!(e, MechanicsError::InvertedTriangle { .. }), "{e}");

    // Inverted triangle on a closed mesh: slide a vertex of a sphere tangentially past a neighbour, so
    // that the triangles on the far side of that neighbour are folded over.
    let sphere = icosphere(2, 1.0).unwrap();
    let membrane = ElasticMembrane::neo_hookean(&sphere, 1.0).unwrap();
    let (v, w) = (sphere.faces[0][0], sphere.faces[0][1]);
    let (xv, xw) = (sphere.vertices[v], sphere.vertices[w]);
    let mut slid = sphere.clone();
    slid.vertices[v] = [
        xw[0] + 0.8 * (xw[0] - xv[0]),
        xw[1] + 0.8 * (xw[1] - xv[1]),
        xw[2] + 0.8 * (xw[2] - xv[2]),
    ];
    let e = membrane.forces(&slid).unwrap_err();
    assert!(matches!(e, MechanicsError::InvertedTriangle { .. }), "{e}");
    println!("{e}");

    // Non-finite coordinates.
    let mut bad = reference.clone();
    bad.vertices[4][1] = f64::NAN;
    let e = membrane_on(&reference).forces(&bad).unwrap_err();
    assert!(
        matches!(e, MechanicsError::NonFiniteVertex { vertex: 4, .. }),
        "{e}"
    );
}

fn membrane_on(reference: &TriMesh) -> ElasticMembrane<Skalak> {
    ElasticMembrane::skalak(reference, 1.0, 1.0).unwrap()
}
