//! Exact gradients of the total area and enclosed volume of a triangle mesh with respect to its vertices.
//!
//! The area gradient at vertex `i` is `sum_T (1/2) n_T x (x_k - x_j)` over its triangles `T = (i, j, k)`
//! (counter-clockwise). It equals the cotangent formula `(1/2) sum_j (cot alpha_ij + cot beta_ij)(x_i - x_j)`,
//! i.e. `2 H_i n_i A_i` with the Meyer et al. (2003) mean-curvature normal and mixed area `A_i`.
//! The volume is `V = (1/6) sum_T (x_0 - c) . ((x_1 - c) x (x_2 - c))` (divergence theorem; `c` the vertex
//! mean, which only reduces round-off on closed meshes), with gradient `(1/6) (x_j - c) x (x_k - c)` per
//! triangle at vertex `i`.

use crate::mesh::TriMesh;
use crate::mesh::vec3::{add, cross, dot, norm, scale, sub};

/// Total area `A` and its gradient `dA/dx_i` (one vector per vertex). Units: length^2 and length.
pub fn area_gradient(mesh: &TriMesh) -> (f64, Vec<[f64; 3]>) {
    let mut grad = vec![[0.0; 3]; mesh.vertices.len()];
    let mut area = 0.0;
    for f in &mesh.faces {
        let x = [
            mesh.vertices[f[0]],
            mesh.vertices[f[1]],
            mesh.vertices[f[2]],
        ];
        let c = cross(sub(x[1], x[0]), sub(x[2], x[0]));
        let cn = norm(c);
        area += 0.5 * cn;
        if cn == 0.0 {
            continue;
        }
        let n = scale(c, 1.0 / cn);
        for k in 0..3 {
            let opposite = sub(x[(k + 2) % 3], x[(k + 1) % 3]);
            grad[f[k]] = add(grad[f[k]], scale(cross(n, opposite), 0.5));
        }
    }
    (area, grad)
}

/// Enclosed volume `V` (divergence theorem, closed meshes) and its gradient `dV/dx_i`. Units: length^3 and
/// length^2.
pub fn volume_gradient(mesh: &TriMesh) -> (f64, Vec<[f64; 3]>) {
    let c = vertex_mean(mesh);
    let mut grad = vec![[0.0; 3]; mesh.vertices.len()];
    let mut volume = 0.0;
    for f in &mesh.faces {
        let x = [
            sub(mesh.vertices[f[0]], c),
            sub(mesh.vertices[f[1]], c),
            sub(mesh.vertices[f[2]], c),
        ];
        volume += dot(x[0], cross(x[1], x[2])) / 6.0;
        for k in 0..3 {
            let g = cross(x[(k + 1) % 3], x[(k + 2) % 3]);
            grad[f[k]] = add(grad[f[k]], scale(g, 1.0 / 6.0));
        }
    }
    (volume, grad)
}

/// The arithmetic mean of the vertex positions (zero for an empty mesh).
pub fn vertex_mean(mesh: &TriMesh) -> [f64; 3] {
    if mesh.vertices.is_empty() {
        return [0.0; 3];
    }
    let s = mesh.vertices.iter().fold([0.0; 3], |acc, &x| add(acc, x));
    scale(s, 1.0 / mesh.vertices.len() as f64)
}
