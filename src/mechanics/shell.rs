//! Bubble interfaces: Young-Laplace traction jump `Delta f = 2 sigma H n` with a constant surface tension or
//! the Marmottant lipid-shell tension, and optional shell dilatational viscosity (DESIGN.md section 6).
//!
//! # Tension laws
//!
//! Marmottant et al. (2005, J. Acoust. Soc. Am. 118, 3499), with the radius taken from the discrete area,
//! `R = sqrt(A / (4 pi))`:
//!
//! ```text
//! sigma(R) = 0                        R <= R_b            (buckled)
//!          = chi (R^2/R_b^2 - 1)      R_b <= R <= R_r     (elastic)
//!          = sigma_water              R >= R_r            (ruptured),    R_r = R_b sqrt(1 + sigma_water/chi),
//! ```
//!
//! `R_r` making the tension continuous. In terms of the area, `sigma = chi (A/A_b - 1)` on the elastic branch,
//! so the surface free energy `E(A) = int_0^A sigma dA'` is `0`, `chi (A - A_b)^2 / (2 A_b)`, and
//! `E(A_r) + sigma_water (A - A_r)` on the three branches, and `dE/dA = sigma`.
//!
//! # Shell viscosity
//!
//! Marmottant's pressure balance for a spherical bubble,
//!
//! ```text
//! p_g - p_inf = 2 sigma(R)/R + 4 mu R'/R + 4 kappa_s R'/R^2,
//! ```
//!
//! carries the shell's surface dilatational viscosity `kappa_s` (unit kg/s = N s/m) in
//! the last term. It is the normal stress of the isotropic viscous surface tension
//! `sigma_v = kappa_s div_S u` of a Boussinesq-Scriven interface (Scriven 1960): for a uniformly dilating
//! sphere `div_S u = 2 R'/R = A'/A`, and `2 sigma_v / R = 4 kappa_s R'/R^2`. hemobim applies it as the extra
//! isotropic tension `sigma_v = kappa_s (dA/dt)/A` with the rate of the total area supplied by the time
//! integrator, so `Delta f = 2 (sigma(A) + kappa_s A'/A) H n`. The `4 mu R'/R` term is the liquid's own
//! viscous stress, which the boundary integral solution supplies.
//!
//! # Discrete curvature
//!
//! `2 H n` at a vertex is Meyer et al.'s (2003) cotangent mean-curvature normal,
//! `K(x_i) = (1/(2 A_i)) sum_j (cot alpha_ij + cot beta_ij)(x_i - x_j)`, with `A_i` the mixed area. Its
//! numerator is exactly the area gradient `dA/dx_i` (Pinkall and Polthier 1993), which
//! [`crate::mechanics::discrete::area_gradient`] computes. So the nodal force on the fluid is
//! `F_i = -sigma dA/dx_i = -dE/dx_i` (exact gradient of the surface energy for a quasi-static tension) and
//! `Delta f_i = -F_i/A_i = 2 sigma H_i n_i`, consistent with the other laws' traction-jump convention.
//!
//! Accuracy (tests/mechanics_shell.rs): on a sphere meshed without obtuse triangles the normal part of
//! `Delta f` is exactly `2 sigma/R` (round-off), since `x_i . (x_i - x_j) = |x_i - x_j|^2/2` there. The
//! cotangent normal carries a small tangential error that converges only at first order pointwise on meshes
//! with irregular valences (Xu 2004): about 0.2 % of `2 sigma/R` at icosphere level 5. This form is kept
//! because it is the exact gradient of the surface energy (zero net force and torque, energy-consistent).

use std::f64::consts::PI;

use crate::mechanics::discrete::area_gradient;
use crate::mechanics::elastic::reference::check_indices_and_coordinates;
use crate::mechanics::{ForceLaw, MechanicsError, Result, SurfaceForce, traction_jump};
use crate::mesh::TriMesh;
use crate::mesh::vec3::{dot, norm, scale};

fn finite_positive(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(MechanicsError::InvalidParameter {
            name,
            value,
            allowed: "must be finite and > 0",
        })
    }
}

/// The three states of a Marmottant lipid shell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShellRegime {
    /// `R <= R_b`: zero tension.
    Buckled,
    /// `R_b < R < R_r`: `sigma = chi (R^2/R_b^2 - 1)`.
    Elastic,
    /// `R >= R_r`: `sigma = sigma_water`.
    Ruptured,
}

/// The Marmottant (2005) lipid-shell tension law `sigma(R)` (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MarmottantShell {
    buckling_radius: f64,
    elasticity: f64,
    water_tension: f64,
}

impl MarmottantShell {
    /// A shell with buckling radius `R_b > 0` (length), shell elasticity `chi > 0` (N/m) and the tension of
    /// the bare gas-water interface `sigma_water > 0` (N/m; 0.072 N/m for water at 20 C).
    pub fn new(buckling_radius: f64, elasticity: f64, water_tension: f64) -> Result<Self> {
        Ok(Self {
            buckling_radius: finite_positive("buckling_radius (R_b)", buckling_radius)?,
            elasticity: finite_positive("shell elasticity (chi)", elasticity)?,
            water_tension: finite_positive("water surface tension (sigma_water)", water_tension)?,
        })
    }

    /// The buckling radius `R_b`.
    pub fn buckling_radius(&self) -> f64 {
        self.buckling_radius
    }

    /// The rupture radius `R_r = R_b sqrt(1 + sigma_water/chi)`.
    pub fn rupture_radius(&self) -> f64 {
        self.buckling_radius * (1.0 + self.water_tension / self.elasticity).sqrt()
    }

    /// The regime at radius `r`.
    pub fn regime(&self, r: f64) -> ShellRegime {
        if r <= self.buckling_radius {
            ShellRegime::Buckled
        } else if r < self.rupture_radius() {
            ShellRegime::Elastic
        } else {
            ShellRegime::Ruptured
        }
    }

    /// The tension `sigma(R)` (N/m) at radius `r` (module docs).
    pub fn tension(&self, r: f64) -> f64 {
        match self.regime(r) {
            ShellRegime::Buckled => 0.0,
            ShellRegime::Elastic => {
                self.elasticity * (r * r / (self.buckling_radius * self.buckling_radius) - 1.0)
            }
            ShellRegime::Ruptured => self.water_tension,
        }
    }

    /// The surface free energy `E(A) = int_0^A sigma dA'` of a shell of area `area` (module docs).
    pub fn surface_energy(&self, area: f64) -> f64 {
        let ab = 4.0 * PI * self.buckling_radius * self.buckling_radius;
        let rr = self.rupture_radius();
        let ar = 4.0 * PI * rr * rr;
        let elastic = |a: f64| self.elasticity * (a - ab) * (a - ab) / (2.0 * ab);
        if area <= ab {
            0.0
        } else if area < ar {
            elastic(area)
        } else {
            elastic(ar) + self.water_tension * (area - ar)
        }
    }
}

/// The radius `R = sqrt(A / (4 pi))` of the sphere with the area `A` of the mesh.
pub fn area_radius(area: f64) -> f64 {
    (area / (4.0 * PI)).sqrt()
}

/// How the tension of a bubble interface depends on its state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TensionLaw {
    /// A clean interface of constant tension `sigma` (N/m).
    Constant(f64),
    /// A Marmottant lipid shell.
    Marmottant(MarmottantShell),
}

/// A bubble interface: tension law plus optional shell dilatational viscosity `kappa_s` (kg/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BubbleShell {
    law: TensionLaw,
    shell_viscosity: f64,
}

/// Result of a bubble-interface evaluation, with the discrete curvature fields for output.
#[derive(Clone, Debug, PartialEq)]
pub struct BubbleForce {
    /// Nodal force on the fluid, `F_i = -sigma_eff dA/dx_i`. Its energy is the surface free energy when the
    /// viscous tension is zero, and `None` otherwise (the viscous part is dissipative).
    pub force: SurfaceForce,
    /// Traction jump `Delta f_i = 2 sigma_eff H_i n_i` (force per area).
    pub traction_jump: Vec<[f64; 3]>,
    /// Discrete mean curvature `H_i` (Meyer cotangent formula, sign from the angle-weighted vertex normal).
    pub mean_curvature: Vec<f64>,
    /// Unit mean-curvature normal `n_i` (direction of the cotangent Laplacian; falls back to the vertex
    /// normal where `H_i = 0`).
    pub normals: Vec<[f64; 3]>,
    /// Total area `A`.
    pub area: f64,
    /// Area radius `R = sqrt(A/(4 pi))`.
    pub radius: f64,
    /// Elastic tension `sigma(R)` (N/m).
    pub tension: f64,
    /// Viscous tension `kappa_s A'/A` (N/m).
    pub viscous_tension: f64,
    /// The shell regime (`None` for a constant-tension interface).
    pub regime: Option<ShellRegime>,
}

impl BubbleShell {
    /// A bubble interface with tension law `law` and shell viscosity `kappa_s >= 0` (kg/s).
    pub fn new(law: TensionLaw, shell_viscosity: f64) -> Result<Self> {
        if let TensionLaw::Constant(s) = law
            && !(s.is_finite() && s >= 0.0)
        {
            return Err(MechanicsError::InvalidParameter {
                name: "surface tension (sigma)",
                value: s,
                allowed: "must be finite and >= 0",
            });
        }
        if !(shell_viscosity.is_finite() && shell_viscosity >= 0.0) {
            return Err(MechanicsError::InvalidParameter {
                name: "shell dilatational viscosity (kappa_s)",
                value: shell_viscosity,
                allowed: "must be finite and >= 0",
            });
        }
        Ok(Self {
            law,
            shell_viscosity,
        })
    }

    /// The tension law.
    pub fn law(&self) -> TensionLaw {
        self.law
    }

    /// The shell viscosity `kappa_s`.
    pub fn shell_viscosity(&self) -> f64 {
        self.shell_viscosity
    }

    /// Evaluates the interface on `mesh` (closed, outward-oriented) with the rate `area_rate = dA/dt` of its
    /// total area (area per time; ignored when `kappa_s = 0`).
    pub fn evaluate(&self, mesh: &TriMesh, area_rate: f64) -> Result<BubbleForce> {
        check_indices_and_coordinates(mesh)?;
        if !area_rate.is_finite() {
            return Err(MechanicsError::InvalidParameter {
                name: "area_rate (dA/dt)",
                value: area_rate,
                allowed: "must be finite",
            });
        }
        let (area, grad) = area_gradient(mesh);
        if area.is_nan() || area <= 0.0 {
            return Err(MechanicsError::Mesh(format!(
                "bubble mesh has area {area:e}; needs > 0"
            )));
        }
        let radius = area_radius(area);
        let (tension, energy, regime) = match self.law {
            TensionLaw::Constant(s) => (s, s * area, None),
            TensionLaw::Marmottant(m) => (
                m.tension(radius),
                m.surface_energy(area),
                Some(m.regime(radius)),
            ),
        };
        let viscous_tension = self.shell_viscosity * area_rate / area;
        let sigma = tension + viscous_tension;
        let nodal: Vec<[f64; 3]> = grad.iter().map(|&g| scale(g, -sigma)).collect();
        let mixed = mesh.mixed_areas();
        let vertex_normals = mesh.vertex_normals();
        let mut mean_curvature = Vec::with_capacity(grad.len());
        let mut normals = Vec::with_capacity(grad.len());
        for (i, (&g, &a)) in grad.iter().zip(&mixed).enumerate() {
            if !(a.is_finite() && a > 0.0) {
                return Err(MechanicsError::NonPositiveVertexArea { vertex: i, area: a });
            }
            let l = norm(g);
            let sign = if dot(g, vertex_normals[i]) < 0.0 {
                -1.0
            } else {
                1.0
            };
            mean_curvature.push(sign * l / (2.0 * a));
            normals.push(if l > 0.0 {
                scale(g, sign / l)
            } else {
                vertex_normals[i]
            });
        }
        let traction = traction_jump(&nodal, &mixed)?;
        let energy = (viscous_tension == 0.0).then_some(energy);
        Ok(BubbleForce {
            force: SurfaceForce { nodal, energy },
            traction_jump: traction,
            mean_curvature,
            normals,
            area,
            radius,
            tension,
            viscous_tension,
            regime,
        })
    }
}

/// The quasi-static interface (no viscous tension): `F_i = -sigma(A) dA/dx_i`, energy `E(A)`.
impl ForceLaw for BubbleShell {
    fn forces(&self, mesh: &TriMesh) -> Result<SurfaceForce> {
        if self.shell_viscosity > 0.0 {
            return Err(MechanicsError::InvalidParameter {
                name: "shell dilatational viscosity (kappa_s)",
                value: self.shell_viscosity,
                allowed: "must be 0 for ForceLaw::forces, which has no area rate; use BubbleShell::evaluate",
            });
        }
        Ok(self.evaluate(mesh, 0.0)?.force)
    }
}
