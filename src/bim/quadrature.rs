//! Quadrature of kernels times linear shape functions over flat triangles, for one target point.
//!
//! Three cases, chosen per (target, triangle) pair:
//!
//! - **singular**: the target is a vertex of the triangle. A Duffy (collapsed) product rule with the apex at
//!   that vertex: `x = x_a + s (x_b - x_a) + s t (x_c - x_b)`, `dS = 2 A s ds dt`. The Jacobian `s` cancels the
//!   `1/r` of the Stokeslet, and the integrand is then linear in `s` and analytic in `t`; `n_s = 2` points are
//!   exact in `s`, and `n_t` Gauss points converge like `rho^(-2 n_t)` with `rho >= 2` for triangles whose
//!   height over the opposite edge is at least `3/8` (Bernstein ellipse through the complex zero of `r(t)`).
//!   So `n_t = ceil(ln(1/eps)/(2 ln 2))`.
//! - **regular**: a rule of degree `p` on a triangle whose centroid is at distance `d` from the target, `R`
//!   the largest centroid-vertex distance. Expanding `1/|x - x0|` about the centroid, the first term the
//!   rule misses is of order `p + 1` with relative size `(R/d)^(p+1)`; the stresslet's `1/r^2` has
//!   Legendre-type coefficients a few times larger. A rule is accepted at `d >= eta_p R` with
//!   `eta_p = (4/eps)^(1/(p+1))`. Three rules are tried from cheap to expensive: Radon's 7 points (degree 5),
//!   collapsed Gauss 5x5 (degree 8) and 8x8 (degree 14).
//! - **near-singular**: no rule is accepted. The triangle is split into four and each child tested again
//!   (adaptive subdivision, at most `max_depth` levels; at that depth the most accurate rule is used).
//!
//! `tests::adaptive_rule_meets_tolerance` checks the relative error against a much tighter reference.

use super::error::{BimError, Result};
use super::rules::{GaussLegendre, TriangleRule};
use crate::mesh::vec3::{add_scaled, dist, scale, sub};

/// How accurately triangles are integrated near their singularity, derived from a tolerance.
#[derive(Clone, Debug)]
pub struct NearField {
    /// Requested relative accuracy per triangle.
    pub tolerance: f64,
    /// Acceptance ratio of the cheapest rule: a triangle is "near" when `|x0 - centroid| < eta R`.
    pub eta: f64,
    /// Maximum subdivision depth for near-singular triangles.
    pub max_depth: u32,
    /// Regular rules from cheap to accurate, each with its acceptance ratio `eta_p`.
    tiers: Vec<(TriangleRule, f64)>,
    singular: TriangleRule,
}

impl NearField {
    /// The quadrature policy for a relative `tolerance` in `[1e-12, 1e-2]` (see the module docs).
    pub fn from_tolerance(tolerance: f64) -> Result<Self> {
        if !(1e-12..=1e-2).contains(&tolerance) {
            return Err(BimError::invalid(
                "tolerance",
                tolerance,
                "a relative tolerance in [1e-12, 1e-2]",
            ));
        }
        let tiers: Vec<(TriangleRule, f64)> = [
            TriangleRule::radon7(),
            TriangleRule::collapsed(5),
            TriangleRule::collapsed(8),
        ]
        .into_iter()
        .map(|rule| {
            let eta = (4.0 / tolerance).powf(1.0 / f64::from(rule.degree + 1));
            (rule, eta)
        })
        .collect();
        let n_t = ((1.0 / tolerance).ln() / (2.0 * 2f64.ln())).ceil() as usize;
        Ok(Self {
            tolerance,
            eta: tiers[0].1,
            max_depth: 14,
            tiers,
            singular: duffy_rule(2, n_t.max(4)),
        })
    }

    /// Whether the target `x0` needs more than the regular rule on triangle `tri`.
    pub fn is_near(&self, tri: &[[f64; 3]; 3], x0: [f64; 3]) -> bool {
        let (c, r) = centroid_radius(tri);
        dist(x0, c) < self.eta * r
    }

    /// Whether a target at `x0` is near a triangle with the given centroid and centroid-vertex radius.
    #[inline]
    pub fn is_near_centroid(&self, centroid: [f64; 3], radius: f64, x0: [f64; 3]) -> bool {
        dist(x0, centroid) < self.eta * radius
    }

    /// Visit the quadrature points `(x, phi, w)` for `int_T k(x, x0) phi_a(x) dS`: position, the three linear
    /// shape functions (barycentric coordinates) and the weight including the area. `vertex` is `Some(a)` when
    /// the target is vertex `a` of the triangle (singular rule), `None` otherwise (regular or adaptive).
    pub fn visit<F: FnMut([f64; 3], [f64; 3], f64)>(
        &self,
        tri: &[[f64; 3]; 3],
        area: f64,
        x0: [f64; 3],
        vertex: Option<usize>,
        f: &mut F,
    ) {
        match vertex {
            Some(a) => {
                // Reorder so that the apex (barycentric slot 0 of the rule) is vertex a.
                let b = (a + 1) % 3;
                let c = (a + 2) % 3;
                for (p, &w) in self.singular.points.iter().zip(&self.singular.weights) {
                    let mut phi = [0.0; 3];
                    phi[a] = p[0];
                    phi[b] = p[1];
                    phi[c] = p[2];
                    f(point(tri, phi), phi, w * area);
                }
            }
            None => {
                let root = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
                self.adaptive(tri, area, x0, &root, 0, f);
            }
        }
    }

    /// Visit the regular rule's points on the whole triangle (for smooth kernels).
    pub fn visit_regular<F: FnMut([f64; 3], [f64; 3], f64)>(
        &self,
        tri: &[[f64; 3]; 3],
        area: f64,
        f: &mut F,
    ) {
        let rule = &self.tiers[0].0;
        for (p, &w) in rule.points.iter().zip(&rule.weights) {
            f(point(tri, *p), *p, w * area);
        }
    }

    /// Recursive subdivision; `sub_tri` holds the barycentric coordinates (in the parent) of the child's corners.
    fn adaptive<F: FnMut([f64; 3], [f64; 3], f64)>(
        &self,
        tri: &[[f64; 3]; 3],
        area: f64,
        x0: [f64; 3],
        sub_tri: &[[f64; 3]; 3],
        depth: u32,
        f: &mut F,
    ) {
        let corners = [
            point(tri, sub_tri[0]),
            point(tri, sub_tri[1]),
            point(tri, sub_tri[2]),
        ];
        let (c, r) = centroid_radius(&corners);
        let sub_area = area / f64::from(1u32 << (2 * depth));
        let d = dist(x0, c);
        let accepted = self.tiers.iter().find(|(_, eta)| d >= eta * r);
        let rule = match accepted {
            Some((rule, _)) => Some(rule),
            None if depth >= self.max_depth => self.tiers.last().map(|(rule, _)| rule),
            None => None,
        };
        if let Some(rule) = rule {
            for (p, &w) in rule.points.iter().zip(&rule.weights) {
                let phi = combine(sub_tri, *p);
                f(point(tri, phi), phi, w * sub_area);
            }
            return;
        }
        let m01 = mid(sub_tri[0], sub_tri[1]);
        let m12 = mid(sub_tri[1], sub_tri[2]);
        let m20 = mid(sub_tri[2], sub_tri[0]);
        for child in [
            [sub_tri[0], m01, m20],
            [m01, sub_tri[1], m12],
            [m20, m12, sub_tri[2]],
            [m12, m20, m01],
        ] {
            self.adaptive(tri, area, x0, &child, depth + 1, f);
        }
    }
}

/// A Duffy rule with apex at barycentric vertex 0: `n_s` Gauss points along the ray, `n_t` across.
fn duffy_rule(n_s: usize, n_t: usize) -> TriangleRule {
    let gs = GaussLegendre::new(n_s);
    let gt = GaussLegendre::new(n_t);
    let mut points = Vec::with_capacity(n_s * n_t);
    let mut weights = Vec::with_capacity(n_s * n_t);
    for (&s, &ws) in gs.nodes.iter().zip(&gs.weights) {
        for (&t, &wt) in gt.nodes.iter().zip(&gt.weights) {
            let l1 = s * (1.0 - t);
            let l2 = s * t;
            points.push([1.0 - l1 - l2, l1, l2]);
            weights.push(2.0 * s * ws * wt);
        }
    }
    TriangleRule {
        points,
        weights,
        degree: (2 * n_s - 2).min(2 * n_t - 2) as u32,
    }
}

/// The point with barycentric coordinates `l` in triangle `tri`.
#[inline]
pub fn point(tri: &[[f64; 3]; 3], l: [f64; 3]) -> [f64; 3] {
    let p = scale(tri[0], l[0]);
    let p = add_scaled(p, l[1], tri[1]);
    add_scaled(p, l[2], tri[2])
}

/// One point of the regular rule ([`TriangleRule::radon7`]) on one triangle, as a point source of the far
/// field: its strength is `weight * sum_a phi_a q_a` for vertex densities `q` (a traction jump, or a velocity
/// with `normal` for the double layer), `weight = w_q A_T`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct QPoint {
    /// The object the triangle belongs to.
    pub object: usize,
    /// The triangle's vertices (global indices).
    pub vertices: [usize; 3],
    /// The point's barycentric coordinates, the hat functions' values there.
    pub phi: [f64; 3],
    /// Rule weight times triangle area (um^2 in the run's units).
    pub weight: f64,
    /// The triangle's outward unit normal.
    pub normal: [f64; 3],
}

/// The regular rule's points on every face of the objects `objects` of `geometry`, object by object and face
/// by face: their positions and their sources. Shared by every far-field sum over the quadrature points
/// (Fast, the distributed layers, the Ewald reference, the free-space run operator).
pub(crate) fn regular_points(
    geometry: &super::Geometry,
    objects: impl IntoIterator<Item = usize>,
) -> (Vec<[f64; 3]>, Vec<QPoint>) {
    let rule = TriangleRule::radon7();
    let mut q_pos = Vec::new();
    let mut q = Vec::new();
    for k in objects {
        for f in &geometry.faces[k] {
            for (p, &w) in rule.points.iter().zip(&rule.weights) {
                q_pos.push(point(&f.corners, *p));
                q.push(QPoint {
                    object: k,
                    vertices: f.vertices,
                    phi: *p,
                    weight: w * f.area,
                    normal: f.normal,
                });
            }
        }
    }
    (q_pos, q)
}

/// Centroid of a triangle and the largest centroid-vertex distance.
#[inline]
pub fn centroid_radius(tri: &[[f64; 3]; 3]) -> ([f64; 3], f64) {
    let c = point(tri, [1.0 / 3.0; 3]);
    let r = dist(tri[0], c).max(dist(tri[1], c)).max(dist(tri[2], c));
    (c, r)
}

#[inline]
fn mid(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    scale(add_scaled(a, 1.0, b), 0.5)
}

/// Barycentric coordinates in the parent of the point with coordinates `p` in the child `sub_tri`.
#[inline]
fn combine(sub_tri: &[[f64; 3]; 3], p: [f64; 3]) -> [f64; 3] {
    let mut l = [0.0; 3];
    for (corner, &w) in sub_tri.iter().zip(&p) {
        for (li, ci) in l.iter_mut().zip(corner) {
            *li += w * ci;
        }
    }
    l
}

/// The displacement `x - x0` (source minus target, the double layer's convention of DESIGN.md section 3).
#[inline]
pub fn source_minus_target(x: [f64; 3], x0: [f64; 3]) -> [f64; 3] {
    sub(x, x0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::vec3::norm;

    /// Integral of `phi_a / |x - x0|` over the triangle for each `a`.
    fn integrate(
        nf: &NearField,
        tri: &[[f64; 3]; 3],
        x0: [f64; 3],
        vertex: Option<usize>,
    ) -> [f64; 3] {
        let area = 0.5
            * norm(crate::mesh::vec3::cross(
                sub(tri[1], tri[0]),
                sub(tri[2], tri[0]),
            ));
        let mut acc = [0.0; 3];
        nf.visit(tri, area, x0, vertex, &mut |x, phi, w| {
            let r = norm(sub(x, x0));
            for a in 0..3 {
                acc[a] += w * phi[a] / r;
            }
        });
        acc
    }

    #[test]
    fn singular_rule_matches_analytic_vertex_integral() {
        // For 1/r with the target at vertex 0 of the right isosceles triangle (0,0),(1,0),(0,1), the integral of
        // 1/r is sqrt(2) asinh(1) (polar coordinates: int_0^{pi/2} dtheta/(cos theta + sin theta)).
        let tri = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        for tol in [1e-4, 1e-8] {
            let nf = NearField::from_tolerance(tol).unwrap();
            let i = integrate(&nf, &tri, tri[0], Some(0));
            let total: f64 = i.iter().sum();
            let exact = 2f64.sqrt() * 1f64.asinh();
            assert!(
                (total - exact).abs() < tol * exact,
                "tol {tol}: {total} vs {exact}"
            );
        }
    }

    #[test]
    fn adaptive_rule_meets_tolerance() {
        // Reference: the same target with a much tighter policy. Targets range from far to very near,
        // above the triangle and in its plane beside it.
        let tri = [[0.0, 0.0, 0.0], [1.0, 0.1, 0.0], [0.3, 0.9, 0.05]];
        let reference = NearField::from_tolerance(1e-12).unwrap();
        for tol in [1e-4, 1e-6, 1e-8] {
            let nf = NearField::from_tolerance(tol).unwrap();
            for x0 in [
                [0.4, 0.3, 0.02],
                [0.4, 0.3, 0.3],
                [1.3, 0.2, 0.0],
                [2.0, 2.0, 1.0],
                [-0.05, -0.05, 0.0],
            ] {
                let a = integrate(&nf, &tri, x0, None);
                let b = integrate(&reference, &tri, x0, None);
                for k in 0..3 {
                    assert!(
                        (a[k] - b[k]).abs() <= tol * b[k].abs(),
                        "tol {tol} x0 {x0:?}: {a:?} vs {b:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn bad_tolerance_is_refused() {
        assert!(NearField::from_tolerance(0.0).is_err());
        assert!(NearField::from_tolerance(f64::NAN).is_err());
        assert!(NearField::from_tolerance(0.5).is_err());
    }
}
