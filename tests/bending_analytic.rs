//! Bending forces against analytic Helfrich force densities (formulas.md section 3; issue 4 acceptance).

use hemobim::mechanics::bending::analytic::AxisymmetricShape;
use hemobim::mechanics::bending::stencil::{CotanLaplacian, angle_deficit_curvature};
use hemobim::mechanics::bending::{
    BendingLaw, CotangentStrongBending, FittingBending, HelfrichParams,
};
use hemobim::mesh::vec3::{dot, norm};
use hemobim::mesh::{discocyte, icosphere};

/// Method C on a level-5 sphere with H0 = 0: the exact force density is zero; require it below 2 % of
/// kappa_B / R^3 everywhere (the acceptance bound).
#[test]
fn strong_form_sphere_without_spontaneous_curvature_is_force_free() {
    let (r, kappa) = (2.0, 1.7);
    let law = CotangentStrongBending::new(HelfrichParams::new(kappa, 0.0).unwrap());
    let mesh = icosphere(5, r).unwrap();
    let res = law.evaluate(&mesh).unwrap();
    let worst = res
        .fields
        .force_density
        .iter()
        .map(|f| norm(*f))
        .fold(0.0, f64::max);
    let scale = kappa / r.powi(3);
    assert!(
        worst < 0.02 * scale,
        "max |f| = {:.3e} kappa/R^3",
        worst / scale
    );
}

/// Method C on a level-5 sphere with H0 != 0 against `f_n = 4 kappa_B H0 (1 - H0 R) / R^2`, to 2 % at
/// every vertex, for a positive and a negative H0.
#[test]
fn strong_form_sphere_with_spontaneous_curvature_matches_analytic() {
    let (r, kappa) = (1.5, 0.8);
    let mesh = icosphere(5, r).unwrap();
    for h0 in [0.5 / r, -1.0 / r] {
        let law = CotangentStrongBending::new(HelfrichParams::new(kappa, h0).unwrap());
        let res = law.evaluate(&mesh).unwrap();
        let exact = 4.0 * kappa * h0 * (1.0 - h0 * r) / (r * r);
        for (x, f) in mesh.vertices.iter().zip(&res.fields.force_density) {
            let n = x.map(|c| c / r);
            let rel = (dot(*f, n) - exact).abs() / exact.abs();
            assert!(
                rel < 0.02,
                "H0 = {h0}: f_n = {} vs {exact} ({rel:.3e})",
                dot(*f, n)
            );
        }
    }
}

/// `sqrt(sum (f_n - f_exact)^2 / sum f_exact^2)` of a method on the mesh module's default level-`level`
/// Evans-Fung discocyte of radius 1.
fn discocyte_rms(law: &dyn BendingLaw, level: u32) -> f64 {
    let shape = AxisymmetricShape::evans_fung(1.0).unwrap();
    let mesh = discocyte(level, 1.0).unwrap();
    let res = law.evaluate(&mesh).unwrap();
    let p = law.params();
    let (mut num, mut den) = (0.0, 0.0);
    for (x, f) in mesh.vertices.iter().zip(&res.fields.force_density) {
        let e = shape.exact(*x);
        let fe = e.normal_force_density(&p);
        num += (dot(*f, e.normal) - fe).powi(2);
        den += fe * fe;
    }
    (num / den).sqrt()
}

/// Methods C and E: the RMS relative error of the normal force density on the default discocyte mesh
/// decreases from level 3 to level 5 (values in validation/bending/README.md, case `discocyte`).
///
/// Tolerance: the RMS error of an order-p method falls by 4^p from level 3 to 5 (h halves twice). E is
/// second order in H and about order 1.5 in f_n on this mesh (study), so it must fall by more than a factor
/// 2 (order > 0.5); measured 0.76 -> 0.11. Method C converges at order 2 away from the twelve valence-5
/// vertices of the mesh but its error at their neighbours stalls (see `mesh::discocyte`), so for C only a
/// decrease is required, with a 20 % margin: measured 0.36 -> 0.13. Beyond level 5 C's error grows again
/// (0.18 at level 6, in the study): that is reported there, not hidden here.
#[test]
fn discocyte_rms_error_decreases_for_c_and_e() {
    let p = HelfrichParams::new(1.0, 0.0).unwrap();
    let laws: [(&str, Box<dyn BendingLaw>); 2] = [
        ("C", Box::new(CotangentStrongBending::new(p))),
        ("E", Box::new(FittingBending::new(p))),
    ];
    for (name, law) in &laws {
        let e3 = discocyte_rms(law.as_ref(), 3);
        let e5 = discocyte_rms(law.as_ref(), 5);
        eprintln!("method {name}: discocyte RMS f_n error level 3 {e3:.4}, level 5 {e5:.4}");
        let factor = if *name == "E" { 0.5 } else { 0.8 };
        assert!(
            e5 < factor * e3,
            "method {name}: RMS error {e3:.3e} (level 3) -> {e5:.3e} (level 5)"
        );
    }
}

/// The stencil's Meyer mixed areas equal the mesh module's, and the angle-deficit Gaussian curvature
/// satisfies the discrete Gauss-Bonnet theorem `sum K_i A_i = 4 pi` exactly on a closed genus-0 mesh.
#[test]
fn mixed_areas_and_gauss_bonnet() {
    let shape = AxisymmetricShape::evans_fung(1.0).unwrap();
    let mesh = shape.map_mesh(&icosphere(3, 1.0).unwrap());
    let lap = CotanLaplacian::new(&mesh);
    for (a, b) in lap.mixed_areas.iter().zip(mesh.mixed_areas()) {
        assert!((a - b).abs() <= 1e-14 * b);
    }
    let k = angle_deficit_curvature(&mesh, &lap.mixed_areas);
    let total: f64 = k.iter().zip(&lap.mixed_areas).map(|(k, a)| k * a).sum();
    assert!((total - 4.0 * std::f64::consts::PI).abs() < 1e-10);
}

/// The nodal force and the force density are tied by the Meyer mixed area exactly as the mechanics module's
/// `traction_jump` expects: `Delta f = -F / A = -f_m`, for every method.
#[test]
fn traction_jump_is_minus_force_density() {
    let p = HelfrichParams::new(1.0, 0.4).unwrap();
    let mesh = AxisymmetricShape::spheroid(1.0, 0.7)
        .unwrap()
        .map_mesh(&icosphere(2, 1.0).unwrap());
    let areas = mesh.mixed_areas();
    for m in hemobim::mechanics::bending::BendingMethod::ALL {
        let r = m.law(p).evaluate(&mesh).unwrap();
        let jump = r.force.traction_jump(&areas).unwrap();
        for (j, f) in jump.iter().zip(&r.fields.force_density) {
            for c in 0..3 {
                assert!(
                    (j[c] + f[c]).abs() <= 1e-12 * norm(*f).max(1e-300),
                    "method {}",
                    m.letter()
                );
            }
        }
    }
}
