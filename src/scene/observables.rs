//! Observables of a scene, per object and for the suspension (DESIGN.md section 7).
//!
//! All quantities are in the units of their inputs: lengths `L` (internal `L0`), velocities `L/T`, traction
//! jumps `Delta f` in stress units `mu0/T0`, viscosity `mu`; they are computed on the flat-triangle mesh with
//! the vertex fields linear on each triangle (DESIGN.md section 5).
//!
//! # Shape
//!
//! - **Centroid** `c = (1/V) int_V x dV` and volume `V` of the polyhedron (divergence theorem,
//!   [`TriMesh::try_centroid`], [`TriMesh::volume`]).
//! - **Centroid velocity** `dc/dt = (1/V) int_S (x - c)(u . n) dS`: Reynolds' transport theorem for
//!   `int_V x dV` with `dV/dt = int_S u . n dS`. On a flat-triangle mesh whose vertices move with velocities
//!   `u_k`, the surface moves with the linear interpolant of `u_k` and `n` is constant per face, so the
//!   integral, a product of two linear functions per face, is taken exactly with the P1 mass matrix
//!   `int_T phi_a phi_b dS = A_T (1 + delta_ab)/12`. The result is the exact time derivative of the discrete
//!   centroid.
//! - **Mean surface velocity** `(1/A) int_S u dS` (exact for linear `u`: vertex weights `A_T/3` per face).
//! - **Equivalent ellipsoid** (Ramanujan and Pozrikidis 1998, J. Fluid Mech. 361, 117): the ellipsoid with
//!   the same volume-second-moment tensor `M = int_V (x - c)(x - c)^T dV`. A solid ellipsoid of semi-axes
//!   `a_k` has `M = (V/5) diag(a_k^2)` in its axes, so `a_k = sqrt(5 m_k / V)` with `m_k` the eigenvalues of
//!   `M` ([`TriMesh::second_moment`]).
//! - **Taylor deformation** `D = (L - B)/(L + B)` (Taylor 1934), in two forms: in three dimensions with
//!   `L`, `B` the largest and smallest semi-axes, and in the shear plane (spanned by the flow direction `e1`
//!   and the gradient direction `e2`, default x and y) with `L >= B` the semi-axes of the two ellipsoid axes
//!   that lie closest to the plane (the axis most aligned with the vorticity direction `e1 x e2` is left out).
//! - **Inclination** `theta`: the angle from `e1` towards `e2` of the major principal axis of the
//!   shear-plane block `M2 = [[e1.M.e1, e1.M.e2], [e2.M.e1, e2.M.e2]]` of the second-moment tensor,
//!   `theta = (1/2) atan2(2 M2_12, M2_11 - M2_22)`, folded into (-pi/2, pi/2] (an axis has no sign). For an
//!   ellipsoid with one axis along the vorticity it is the angle of `L`'s axis. Its conditioning is set by
//!   the **in-plane anisotropy** `alpha = (m1 - m2)/(m1 + m2)` of the eigenvalues `m1 >= m2` of `M2`
//!   (reported beside it): a perturbation `dM2` turns the axis by at most `|dM2|/(m1 - m2)`, so a relative
//!   round-off `eps` of `M` moves `theta` by about `eps/alpha` rad. The angle is meaningful only where
//!   `alpha` is well above the noise of `M` (for an axisymmetric discocyte seen along its axis, `alpha = 0`
//!   and `theta` is arbitrary). Up to session 3 the inclination was the angle of the 3-D ellipsoid's longest
//!   axis; for a discocyte (two equal long axes) that axis is any direction of a degenerate plane, so
//!   round-off could turn it by 1e-3 rad; the section's tensor has no such degeneracy unless the section
//!   itself is isotropic.
//! - **Area and volume drift** `(A - A_ref)/A_ref`, `(V - V_ref)/V_ref` against a reference.
//! - **Equivalent radius** `R = (3 V/(4 pi))^(1/3)` (bubbles).
//!
//! # Particle stresslet and effective viscosity
//!
//! Batchelor (1970, J. Fluid Mech. 41, 545) writes the bulk stress of a suspension in a volume `V_box` as
//! `Sigma = -P I + 2 mu E + Sigma^p` with the particle stress `Sigma^p = (1/V_box) sum_k S^(k)`, where for a
//! particle bounded by `S_k` with outward normal `n`
//!
//! ```text
//! S_ij = int_{S_k} [ sigma^out_il n_l x_j - mu (u_i n_j + u_j n_i) ] dS.
//! ```
//!
//! Write `sigma^out . n = Delta f + sigma^in . n` (DESIGN.md section 3: `Delta f = (sigma_out - sigma_in) . n`)
//! and use the interior Stokes flow of viscosity `lambda mu`: `int_S sigma^in_il n_l x_j dS =
//! int_V sigma^in_ij dV = -delta_ij int_V p_in dV + lambda mu int_S (u_i n_j + u_j n_i) dS`. Dropping the
//! isotropic part (a pressure, no effect on viscosity) and symmetrizing (the antisymmetric part is the net
//! torque, zero for a free particle) gives (Pozrikidis 1992, *Boundary Integral and Singularity Methods*,
//! section 7.3)
//!
//! ```text
//! S_ij = int_S (1/2) [ (x_i - c_i) Delta f_j + (x_j - c_j) Delta f_i ] dS
//!        + (lambda - 1) mu int_S (u_i n_j + u_j n_i) dS.
//! ```
//!
//! With the membrane force density on the fluid `f_m = -Delta f`, the first term is `-int x f_m dS`. The
//! position is taken from the centroid `c`, which changes nothing for a force-free particle and removes the
//! dependence on the origin otherwise. Discretely the first term is the virial of the nodal membrane forces,
//! `sum_k w_k (x_k - c) (x) Delta f_k` with the vertex weights `w_k` that turned forces into traction jumps
//! (`Delta f_k = -F_k/w_k`, Meyer mixed areas by default), and the second is exact for linear `u` on flat
//! faces: `sum_T A_T (ubar_T n_T^T + n_T ubar_T^T)`, with `ubar_T` the mean of the face's vertex velocities.
//! A stresslet has the unit force x length.
//!
//! In simple shear `u = gamma_dot (x . e2) e1` the suspension's relative effective viscosity is
//! `mu_eff/mu = 1 + Sigma^p_12/(mu gamma_dot)` with `Sigma^p_12 = e1 . Sigma^p . e2`. Dilute rigid spheres,
//! `S = (20/3) pi mu a^3 E`, give Einstein's `1 + (5/2) phi`.

use nalgebra::{Matrix3, SymmetricEigen};

use crate::mesh::TriMesh;
use crate::mesh::vec3::{add, cross, dot, norm, scale, sub};
use crate::scene::error::{Result, SceneError, non_negative, positive};

/// A symmetric 3x3 tensor stored as its full matrix (row-major).
pub type Tensor3 = [[f64; 3]; 3];

/// The shear plane: flow direction `e1` and velocity-gradient direction `e2`, orthonormal. The vorticity
/// axis is `e1 x e2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShearPlane {
    /// Unit flow direction `e1`.
    pub flow: [f64; 3],
    /// Unit gradient direction `e2`, orthogonal to `e1`.
    pub gradient: [f64; 3],
}

impl Default for ShearPlane {
    /// The x-y plane: flow along x, gradient along y, vorticity along z.
    fn default() -> Self {
        Self {
            flow: [1.0, 0.0, 0.0],
            gradient: [0.0, 1.0, 0.0],
        }
    }
}

impl ShearPlane {
    /// A plane from a flow and a gradient direction; both are normalized, and they must be orthogonal
    /// (`|e1 . e2| <= 1e-12`).
    pub fn new(flow: [f64; 3], gradient: [f64; 3]) -> Result<Self> {
        let nf = positive("shear plane flow direction length", norm(flow))?;
        let ng = positive("shear plane gradient direction length", norm(gradient))?;
        let e1 = scale(flow, 1.0 / nf);
        let e2 = scale(gradient, 1.0 / ng);
        let c = dot(e1, e2);
        if c.abs() > 1e-12 {
            return Err(SceneError::InvalidParameter {
                name: "shear plane (flow . gradient)",
                value: c,
                allowed: "flow and gradient directions must be orthogonal".into(),
            });
        }
        Ok(Self {
            flow: e1,
            gradient: e2,
        })
    }

    /// The vorticity axis `e1 x e2`.
    pub fn normal(&self) -> [f64; 3] {
        cross(self.flow, self.gradient)
    }
}

/// The equivalent ellipsoid of a closed mesh and its Taylor deformation (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Deformation {
    /// Semi-axes of the equivalent ellipsoid, descending (length).
    pub semi_axes: [f64; 3],
    /// Unit directions of the semi-axes, `axes[k]` for `semi_axes[k]`.
    pub axes: [[f64; 3]; 3],
    /// `(a_max - a_min)/(a_max + a_min)`.
    pub taylor_3d: f64,
    /// `(L - B)/(L + B)` in the shear plane.
    pub taylor_plane: f64,
    /// Inclination of the major principal axis of the shear-plane block of the second-moment tensor, from
    /// the flow towards the gradient direction (rad), in (-pi/2, pi/2] (module docs).
    pub inclination: f64,
    /// In-plane anisotropy `(m1 - m2)/(m1 + m2)` of that block (dimensionless, in [0, 1]): the
    /// inclination's round-off is about `eps/anisotropy` rad for a relative round-off `eps` of the moments.
    pub plane_anisotropy: f64,
}

/// The equivalent ellipsoid, Taylor deformation and inclination of a closed, outward-oriented mesh in the
/// shear plane `plane` (module docs). Errors when the mesh encloses no positive volume.
pub fn deformation(mesh: &TriMesh, plane: &ShearPlane) -> Result<Deformation> {
    let m = mesh.second_moment()?;
    let volume = mesh.volume();
    positive("enclosed volume", volume)?;
    let eig = SymmetricEigen::new(Matrix3::from_fn(|i, j| m[i][j]));
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let mut semi_axes = [0.0; 3];
    let mut axes = [[0.0; 3]; 3];
    for (k, &i) in idx.iter().enumerate() {
        semi_axes[k] = (5.0 * eig.eigenvalues[i].max(0.0) / volume).sqrt();
        let c = eig.eigenvectors.column(i);
        axes[k] = [c[0], c[1], c[2]];
    }
    let taylor_3d = (semi_axes[0] - semi_axes[2]) / (semi_axes[0] + semi_axes[2]);
    let normal = plane.normal();
    let out_of_plane = (0..3)
        .max_by(|&a, &b| {
            dot(axes[a], normal)
                .abs()
                .total_cmp(&dot(axes[b], normal).abs())
        })
        .unwrap_or(2);
    // The remaining two keep the descending order, so the first is L.
    let in_plane: Vec<usize> = (0..3).filter(|&k| k != out_of_plane).collect();
    let (l, b) = (in_plane[0], in_plane[1]);
    let taylor_plane = (semi_axes[l] - semi_axes[b]) / (semi_axes[l] + semi_axes[b]);
    // The shear-plane block of M: its major axis is at theta = atan2(2 m12, m11 - m22)/2.
    let quad = |a: [f64; 3], b: [f64; 3]| -> f64 {
        (0..3)
            .map(|i| (0..3).map(|j| a[i] * m[i][j] * b[j]).sum::<f64>())
            .sum()
    };
    let m11 = quad(plane.flow, plane.flow);
    let m22 = quad(plane.gradient, plane.gradient);
    let m12 = quad(plane.flow, plane.gradient);
    let spread = (m11 - m22).hypot(2.0 * m12);
    let plane_anisotropy = if m11 + m22 > 0.0 {
        spread / (m11 + m22)
    } else {
        0.0
    };
    let mut inclination = 0.5 * (2.0 * m12).atan2(m11 - m22);
    let half_pi = std::f64::consts::FRAC_PI_2;
    if inclination > half_pi {
        inclination -= std::f64::consts::PI;
    } else if inclination <= -half_pi {
        inclination += std::f64::consts::PI;
    }
    Ok(Deformation {
        semi_axes,
        axes,
        taylor_3d,
        taylor_plane,
        inclination,
        plane_anisotropy,
    })
}

fn check_len<T>(name: &'static str, v: &[T], n: usize) -> Result<()> {
    if v.len() == n {
        Ok(())
    } else {
        Err(SceneError::LengthMismatch {
            name,
            got: v.len(),
            expected: n,
            what: "one per mesh vertex",
        })
    }
}

/// The centroid velocity `dc/dt = (1/V) int_S (x - c)(u . n) dS` (module docs) of a closed mesh whose
/// vertices move with `velocity` (length/time). Exact time derivative of the discrete volume centroid.
pub fn centroid_velocity(mesh: &TriMesh, velocity: &[[f64; 3]]) -> Result<[f64; 3]> {
    check_len("velocity", velocity, mesh.n_vertices())?;
    mesh.check_indices()?;
    let c = mesh.try_centroid()?;
    let volume = positive("enclosed volume", mesh.volume())?;
    let mut sum = [0.0; 3];
    for &face in &mesh.faces {
        let p = face.map(|v| sub(mesh.vertices[v], c));
        // Area vector A_T n_T; u . n linear per face.
        let an = scale(cross(sub(p[1], p[0]), sub(p[2], p[0])), 0.5);
        let un = face.map(|v| dot(velocity[v], an));
        // int_T phi_a phi_b = A (1 + delta_ab)/12, with A folded into `an`.
        for (a, &pa) in p.iter().enumerate() {
            for (b, &unb) in un.iter().enumerate() {
                let w = if a == b { 2.0 } else { 1.0 } / 12.0;
                sum = add(sum, scale(pa, w * unb));
            }
        }
    }
    Ok(scale(sum, 1.0 / volume))
}

/// The mean surface velocity `(1/A) int_S u dS` (length/time), exact for `u` linear on each face.
pub fn mean_surface_velocity(mesh: &TriMesh, velocity: &[[f64; 3]]) -> Result<[f64; 3]> {
    check_len("velocity", velocity, mesh.n_vertices())?;
    mesh.check_indices()?;
    let mut sum = [0.0; 3];
    let mut area = 0.0;
    for (&face, a) in mesh.faces.iter().zip(mesh.face_areas()) {
        area += a;
        for v in face {
            sum = add(sum, scale(velocity[v], a / 3.0));
        }
    }
    positive("surface area", area)?;
    Ok(scale(sum, 1.0 / area))
}

/// The equivalent-sphere radius `(3 V/(4 pi))^(1/3)` of a closed mesh (length).
pub fn equivalent_radius(mesh: &TriMesh) -> Result<f64> {
    let v = positive("enclosed volume", mesh.volume())?;
    Ok((3.0 * v / (4.0 * std::f64::consts::PI)).cbrt())
}

/// Relative drift `(value - reference)/reference` of an area or volume; the reference must be `> 0`.
pub fn relative_drift(value: f64, reference: f64) -> Result<f64> {
    positive("reference (area or volume)", reference)?;
    Ok((value - reference) / reference)
}

/// The particle stresslet of one object (module docs; force x length): the symmetric tensor
/// `sum_k w_k sym((x_k - c) (x) Delta f_k) + (lambda - 1) mu int_S (u n^T + n u^T) dS`. `traction_jump` is
/// `Delta f` per vertex (stress), `weights` the vertex areas that define it (length^2), `velocity` the
/// vertex velocities (needed when `lambda != 1`), `lambda >= 0` the viscosity ratio, `mu > 0` the outer
/// viscosity.
pub fn particle_stresslet(
    mesh: &TriMesh,
    traction_jump: &[[f64; 3]],
    weights: &[f64],
    velocity: Option<&[[f64; 3]]>,
    lambda: f64,
    mu: f64,
) -> Result<Tensor3> {
    let n = mesh.n_vertices();
    check_len("traction_jump", traction_jump, n)?;
    check_len("weights", weights, n)?;
    non_negative("lambda (viscosity ratio)", lambda)?;
    positive("mu (viscosity)", mu)?;
    mesh.check_indices()?;
    let c = mesh.try_centroid()?;
    let mut s = [[0.0; 3]; 3];
    for ((x, f), &w) in mesh.vertices.iter().zip(traction_jump).zip(weights) {
        let r = sub(*x, c);
        for i in 0..3 {
            for j in 0..3 {
                s[i][j] += 0.5 * w * (r[i] * f[j] + r[j] * f[i]);
            }
        }
    }
    if lambda != 1.0 {
        let Some(u) = velocity else {
            return Err(SceneError::InvalidParameter {
                name: "velocity",
                value: lambda,
                allowed: "the surface velocity is needed for the stresslet when lambda != 1".into(),
            });
        };
        check_len("velocity", u, n)?;
        let factor = (lambda - 1.0) * mu;
        for &face in &mesh.faces {
            let p = face.map(|v| mesh.vertices[v]);
            let an = scale(cross(sub(p[1], p[0]), sub(p[2], p[0])), 0.5);
            let ubar = scale(add(add(u[face[0]], u[face[1]]), u[face[2]]), 1.0 / 3.0);
            for i in 0..3 {
                for j in 0..3 {
                    s[i][j] += factor * (ubar[i] * an[j] + an[i] * ubar[j]);
                }
            }
        }
    }
    Ok(s)
}

/// The deviatoric (traceless) part `S - (tr S/3) I` of a tensor.
pub fn deviatoric(s: &Tensor3) -> Tensor3 {
    let t = (s[0][0] + s[1][1] + s[2][2]) / 3.0;
    let mut d = *s;
    for (i, row) in d.iter_mut().enumerate() {
        row[i] -= t;
    }
    d
}

/// The particle stress `Sigma^p = (1/V_box) sum_k S^(k)` (stress) of the stresslets of every object in a
/// periodic box of volume `box_volume > 0`.
pub fn particle_stress(stresslets: &[Tensor3], box_volume: f64) -> Result<Tensor3> {
    positive("box volume", box_volume)?;
    let mut s = [[0.0; 3]; 3];
    for t in stresslets {
        for i in 0..3 {
            for j in 0..3 {
                s[i][j] += t[i][j] / box_volume;
            }
        }
    }
    Ok(s)
}

/// The relative effective viscosity `mu_eff/mu = 1 + (e1 . Sigma^p . e2)/(mu gamma_dot)` of a suspension in
/// simple shear of rate `gamma_dot != 0` (1/time) in `plane`, with outer viscosity `mu > 0` (module docs).
pub fn relative_viscosity(
    particle_stress: &Tensor3,
    plane: &ShearPlane,
    mu: f64,
    shear_rate: f64,
) -> Result<f64> {
    positive("mu (viscosity)", mu)?;
    if !(shear_rate.is_finite() && shear_rate != 0.0) {
        return Err(SceneError::InvalidParameter {
            name: "shear_rate",
            value: shear_rate,
            allowed: "must be finite and nonzero".into(),
        });
    }
    let (e1, e2) = (plane.flow, plane.gradient);
    let mut s12 = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            s12 += e1[i] * particle_stress[i][j] * e2[j];
        }
    }
    Ok(1.0 + s12 / (mu * shear_rate))
}

/// Reference measures of an object, for the drifts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceMeasures {
    /// Reference surface area (length^2), `> 0`.
    pub area: f64,
    /// Reference enclosed volume (length^3), `> 0`.
    pub volume: f64,
}

impl ReferenceMeasures {
    /// The area and volume of a closed mesh (typically the initial or stress-free shape).
    pub fn of(mesh: &TriMesh) -> Result<Self> {
        Ok(Self {
            area: positive("reference area", mesh.area())?,
            volume: positive("reference volume", mesh.volume())?,
        })
    }
}

/// The per-object row of the observables output (module docs for each quantity).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectObservables {
    /// Volume centroid (length).
    pub centroid: [f64; 3],
    /// Centroid velocity (length/time); zero when no velocity was given.
    pub centroid_velocity: [f64; 3],
    /// Equivalent ellipsoid and Taylor deformation.
    pub deformation: Deformation,
    /// Surface area (length^2).
    pub area: f64,
    /// Enclosed volume (length^3).
    pub volume: f64,
    /// `(A - A_ref)/A_ref`.
    pub area_drift: f64,
    /// `(V - V_ref)/V_ref`.
    pub volume_drift: f64,
    /// `(3 V/(4 pi))^(1/3)` (length).
    pub equivalent_radius: f64,
}

impl ObjectObservables {
    /// Computes every per-object observable of a closed mesh against its reference measures, with vertex
    /// velocities if known.
    pub fn compute(
        mesh: &TriMesh,
        reference: &ReferenceMeasures,
        velocity: Option<&[[f64; 3]]>,
        plane: &ShearPlane,
    ) -> Result<Self> {
        let area = mesh.area();
        let volume = mesh.volume();
        Ok(Self {
            centroid: mesh.try_centroid()?,
            centroid_velocity: match velocity {
                Some(u) => centroid_velocity(mesh, u)?,
                None => [0.0; 3],
            },
            deformation: deformation(mesh, plane)?,
            area,
            volume,
            area_drift: relative_drift(area, reference.area)?,
            volume_drift: relative_drift(volume, reference.volume)?,
            equivalent_radius: equivalent_radius(mesh)?,
        })
    }

    /// Column names (with `prefix`, e.g. `"obj0_"`) and their unit dimension (`"L"`, `"L/T"`, `"L^2"`,
    /// `"L^3"`, `"rad"`, `"1"`), in the order of [`ObjectObservables::values`]. The names are stable;
    /// `inclination` is the shear-plane section's major axis since session 4 (module docs), and
    /// `inclination_anisotropy`, its conditioning, was added then as the last column (the others keep
    /// their positions).
    pub fn columns(prefix: &str) -> Vec<(String, &'static str)> {
        let names: [(&str, &'static str); 16] = [
            ("centroid_x", "L"),
            ("centroid_y", "L"),
            ("centroid_z", "L"),
            ("velocity_x", "L/T"),
            ("velocity_y", "L/T"),
            ("velocity_z", "L/T"),
            ("taylor_d", "1"),
            ("taylor_d_3d", "1"),
            ("inclination", "rad"),
            ("area", "L^2"),
            ("volume", "L^3"),
            ("area_drift", "1"),
            ("volume_drift", "1"),
            ("equivalent_radius", "L"),
            ("semi_axis_max", "L"),
            ("inclination_anisotropy", "1"),
        ];
        names
            .iter()
            .map(|(n, u)| (format!("{prefix}{n}"), *u))
            .collect()
    }

    /// The values in the order of [`ObjectObservables::columns`].
    pub fn values(&self) -> Vec<f64> {
        let c = self.centroid;
        let u = self.centroid_velocity;
        let d = &self.deformation;
        vec![
            c[0],
            c[1],
            c[2],
            u[0],
            u[1],
            u[2],
            d.taylor_plane,
            d.taylor_3d,
            d.inclination,
            self.area,
            self.volume,
            self.area_drift,
            self.volume_drift,
            self.equivalent_radius,
            d.semi_axes[0],
            d.plane_anisotropy,
        ]
    }
}

/// The unit names of a run's output, for the CSV header (e.g. `"um"` and `"s"` for physical output, `"L0"`
/// and `"T0"` for internal units).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnitNames<'a> {
    /// Length unit.
    pub length: &'a str,
    /// Time unit.
    pub time: &'a str,
}

impl UnitNames<'_> {
    /// The unit of a dimension as [`ObjectObservables::columns`] spells it (`"L"`, `"L/T"`, `"L^2"`,
    /// `"L^3"`, `"rad"`, `"1"`).
    pub fn of(&self, dimension: &str) -> String {
        match dimension {
            "L" => self.length.to_string(),
            "L/T" => format!("{}/{}", self.length, self.time),
            "L^2" => format!("{}^2", self.length),
            "L^3" => format!("{}^3", self.length),
            "T" => self.time.to_string(),
            other => other.to_string(),
        }
    }
}

impl ObjectObservables {
    /// The CSV columns of [`ObjectObservables::columns`] with their units spelled in `units`.
    pub fn csv_columns(prefix: &str, units: &UnitNames<'_>) -> Vec<crate::io::observables::Column> {
        Self::columns(prefix)
            .into_iter()
            .map(|(name, dim)| crate::io::observables::Column::new(name, units.of(dim)))
            .collect()
    }
}
