//! The shear-plane inclination and its anisotropy (`hemobim::scene::observables::deformation`): the angle
//! of the major axis of the shear-plane block of the second-moment tensor, well defined for a discocyte
//! whose 3-D ellipsoid has two equal long axes.

use hemobim::mesh::{discocyte, ellipsoid, rotation_from_axis_angle};
use hemobim::scene::observables::{ShearPlane, deformation};

/// A solid ellipsoid of semi-axes `a`, `b` in the shear plane (turned by `t` about the vorticity) has
/// the block eigenvalues `(V/5) a^2`, `(V/5) b^2`, so the anisotropy is `(a^2 - b^2)/(a^2 + b^2)` and the
/// inclination `t`; the mesh's discretisation scales every moment by one factor (the test of
/// `tests/scene_observables.rs`), which cancels in both, so they hold to round-off (1e-12).
#[test]
fn anisotropy_and_inclination_of_a_rotated_ellipsoid() {
    let (a, b) = (2.0, 1.2);
    for t in [0.4_f64, -1.2] {
        let mut m = ellipsoid(3, [a, b, 0.7]).unwrap();
        m.rotate(rotation_from_axis_angle([0.0, 0.0, 1.0], t));
        let d = deformation(&m, &ShearPlane::default()).unwrap();
        let want = (a * a - b * b) / (a * a + b * b);
        assert!(
            (d.plane_anisotropy - want).abs() < 1e-12,
            "{}",
            d.plane_anisotropy
        );
        assert!((d.inclination - t).abs() < 1e-12, "{}", d.inclination);
    }
}

/// A discocyte (axis z, two equal long axes) tilted by 30 degrees about x: its 3-D longest axis is
/// any direction of the degenerate plane, but the shear-plane (x-y) block is diag(m_long, m_long cos^2 +
/// m_short sin^2) with no degeneracy, so the inclination is 0 (along x) to round-off and the anisotropy
/// is `(m_long - m_y)/(m_long + m_y)` > 0.
#[test]
fn tilted_discocyte_has_a_well_defined_inclination() {
    let mut m = discocyte(3, 3.0).unwrap();
    let flat = deformation(&m, &ShearPlane::default()).unwrap();
    let (l, s) = (flat.semi_axes[0].powi(2), flat.semi_axes[2].powi(2));
    let tilt = 30f64.to_radians();
    m.rotate(rotation_from_axis_angle([1.0, 0.0, 0.0], tilt));
    let d = deformation(&m, &ShearPlane::default()).unwrap();
    let my = l * tilt.cos().powi(2) + s * tilt.sin().powi(2);
    let want = (l - my) / (l + my);
    // The level-3 discocyte is symmetric to round-off about its axis only up to the icosahedral
    // mesh's 5-fold symmetry, which keeps the x-y block of M isotropic in the disc plane to round-off.
    assert!(
        (d.plane_anisotropy - want).abs() < 1e-9,
        "{} vs {want}",
        d.plane_anisotropy
    );
    assert!(d.inclination.abs() < 1e-9, "{}", d.inclination);
}
