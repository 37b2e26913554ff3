//! Moving a run's state onto other meshes of the same objects: `hemobim run SCENE --start-from CHECKPOINT
//! --start-scene OLD_SCENE` continues a run of `OLD_SCENE` (say at mesh level 4) on the meshes of `SCENE`
//! (say level 5), for mesh-continuation studies in which a finer mesh starts from the converged state of a
//! coarser one instead of from rest.
//!
//! # The transfer
//!
//! A material mesh's vertices are material points: vertex `v` of the old mesh sits at `x_v` and has its
//! stress-free (reference) position `X_v` on the old reference mesh, the object's initial mesh in
//! `OLD_SCENE`. The deformation map `phi: X -> x` is known at the old vertices. A vertex of the new reference
//! mesh, at `Y` (the object's initial mesh in `SCENE`), is mapped as follows:
//!
//! 1. `P`, the point of the old reference mesh closest to `Y`, on old triangle `(a, b, c)` with barycentric
//!    weights `w` ([`crate::mechanics::spatial::closest_point_on_triangle`]), and the offset `d = Y - P`
//!    (the chord offset of the finer mesh, about `h^2 kappa/8` at an edge midpoint of a curved surface);
//! 2. `phi` linear over the triangle, `phi(P) = sum_i w_i x_i`, and the offset carried by the triangle's
//!    frame (unit first edge `t1 = (b - a)/|b - a|`, unit normal `n`, `t2 = n x t1`) from the reference
//!    triangle to the deformed one: `y = sum_i w_i x_i + (d.t1) t1' + (d.t2) t2' + (d.n) n'`.
//!
//! A new vertex that coincides with an old one (the icosphere of level `l + 1` keeps the vertices of level
//! `l`) takes its position exactly, and a rigid motion is carried exactly. Otherwise the error is that of
//! linear interpolation, `O(h^2)` times the second derivative of `phi`, plus `|d|` times the stretch of the
//! triangle, which the frame rotation ignores: a perturbation on the scale of the old mesh that the bending
//! and elastic forces relax on their fastest time scales, the ones the stable step resolves. The new reference state is the new scene's initial mesh, as in any run, so the elastic strain is
//! measured against the finer stress-free shape.
//!
//! # What is refused
//!
//! The two scenes must have the same domain and the same objects (count, names and kinds of physics; the
//! moduli may differ). Every object must use material vertices in both scenes (the transfer of ALE reference
//! points is not implemented), must not be a rigid particle (its rigid motion would be better carried by a
//! rigid fit than by the linear map), and its new reference mesh must lie on the old one to within a quarter
//! of the old mean edge length (the same shape and placement at another resolution).

use rayon::prelude::*;

use crate::config::SceneConfig;
use crate::config::physics::ObjectPhysics;
use crate::mechanics::spatial::closest_point_on_triangle;
use crate::mesh::TriMesh;
use crate::mesh::vec3::{add_scaled, cross, dist, dot, norm2, normalize, sub};
use crate::scene::mesh_motion::MeshMotion;

/// Largest distance from a new reference vertex to the old reference mesh, in old mean edge lengths.
pub const MAX_REFERENCE_GAP_EDGES: f64 = 0.25;

/// Why a state could not be moved onto the new meshes: the field or object concerned and what differs.
#[derive(Debug, thiserror::Error)]
#[error("{field}: {message}")]
pub struct RemeshError {
    /// The scene field or object concerned, as `objects[k]` of the new scene.
    pub field: String,
    /// What differs and what is allowed.
    pub message: String,
}

fn refuse(field: impl Into<String>, message: impl Into<String>) -> RemeshError {
    RemeshError {
        field: field.into(),
        message: message.into(),
    }
}

/// The positions (internal lengths) of every object of `new_scene` for the state `old_positions` of a run
/// of `old_scene`, by the transfer of the module docs. `old_positions[k]` are object `k`'s vertex positions
/// (a checkpoint's `objects[k]`).
pub fn transfer_positions(
    old_scene: &SceneConfig,
    old_positions: &[Vec<[f64; 3]>],
    new_scene: &SceneConfig,
) -> Result<Vec<Vec<[f64; 3]>>, RemeshError> {
    if old_scene.domain != new_scene.domain {
        return Err(refuse(
            "domain",
            format!(
                "the start scene's domain is {:?}, this scene's {:?}; --start-from needs the same domain",
                old_scene.domain, new_scene.domain
            ),
        ));
    }
    if old_scene.objects.len() != new_scene.objects.len()
        || old_positions.len() != old_scene.objects.len()
    {
        return Err(refuse(
            "objects",
            format!(
                "the start scene has {} objects and its checkpoint {}, this scene {}; they must agree",
                old_scene.objects.len(),
                old_positions.len(),
                new_scene.objects.len()
            ),
        ));
    }
    let mut out = Vec::with_capacity(new_scene.objects.len());
    for (k, ((old, new), x)) in old_scene
        .objects
        .iter()
        .zip(&new_scene.objects)
        .zip(old_positions)
        .enumerate()
    {
        let field = format!("objects[{k}] ({})", new.name);
        if old.name != new.name {
            return Err(refuse(
                &field,
                format!(
                    "is called {:?} in the start scene; the objects must be the same",
                    old.name
                ),
            ));
        }
        let kind = |p: &Option<ObjectPhysics>| p.as_ref().map(std::mem::discriminant);
        if kind(&old.physics) != kind(&new.physics) {
            return Err(refuse(
                &field,
                "has another kind of physics in the start scene; the objects must be the same",
            ));
        }
        if matches!(new.physics, Some(ObjectPhysics::Rigid { .. })) {
            return Err(refuse(
                &field,
                "is a rigid particle: --start-from moves deformable objects only",
            ));
        }
        for (which, m) in [
            ("start scene", old.mesh_motion),
            ("this scene", new.mesh_motion),
        ] {
            if m != MeshMotion::Material {
                return Err(refuse(
                    format!("{field}.mesh_motion"),
                    format!(
                        "is not \"material\" in {which}: --start-from moves material meshes only (the \
                         transfer of ALE reference points is not implemented)"
                    ),
                ));
            }
        }
        if x.len() != old.mesh.n_vertices() {
            return Err(refuse(
                &field,
                format!(
                    "the checkpoint holds {} vertices, the start scene's mesh has {}",
                    x.len(),
                    old.mesh.n_vertices()
                ),
            ));
        }
        out.push(transfer_object(&old.mesh, x, &new.mesh).map_err(|m| refuse(&field, m))?);
    }
    Ok(out)
}

/// One object's transfer (module docs): `reference` is the old stress-free mesh, `positions` its deformed
/// vertices, `target` the new stress-free mesh. Errors (as a message) when a target vertex is farther than
/// [`MAX_REFERENCE_GAP_EDGES`] old mean edges from the old reference mesh.
pub fn transfer_object(
    reference: &TriMesh,
    positions: &[[f64; 3]],
    target: &TriMesh,
) -> Result<Vec<[f64; 3]>, String> {
    let lengths = reference.edge_lengths();
    if lengths.is_empty() || positions.len() != reference.n_vertices() {
        return Err("the start scene's mesh has no edges or does not match its checkpoint".into());
    }
    let mean_edge = lengths.iter().sum::<f64>() / lengths.len() as f64;
    let deformed = TriMesh::new(positions.to_vec(), reference.faces.clone());
    let ref_frames = triangle_frames(reference);
    let def_frames = triangle_frames(&deformed);
    // Bounding spheres of the old triangles, to skip those that cannot hold the closest point.
    let spheres: Vec<([f64; 3], f64)> = reference
        .faces
        .iter()
        .map(|f| {
            let p = f.map(|v| reference.vertices[v]);
            let c = [0, 1, 2].map(|i| (p[0][i] + p[1][i] + p[2][i]) / 3.0);
            let r = p.iter().map(|q| dist(*q, c)).fold(0.0, f64::max);
            (c, r)
        })
        .collect();
    target
        .vertices
        .par_iter()
        .enumerate()
        .map(|(i, &y)| {
            let mut best = (f64::INFINITY, 0usize, [0.0; 3], [0.0; 3]);
            for (f, face) in reference.faces.iter().enumerate() {
                let (c, r) = spheres[f];
                let lower = dist(y, c) - r;
                if lower > 0.0 && lower * lower >= best.0 {
                    continue;
                }
                let [a, b, cc] = face.map(|v| reference.vertices[v]);
                let (p, w) = closest_point_on_triangle(y, a, b, cc);
                let d2 = norm2(sub(y, p));
                if d2 < best.0 {
                    best = (d2, f, p, w);
                }
            }
            let (d2, f, p, w) = best;
            if d2.sqrt() > MAX_REFERENCE_GAP_EDGES * mean_edge {
                return Err(format!(
                    "new reference vertex {i} at {y:?} is {:.3e} from the start scene's reference mesh, more \
                     than {MAX_REFERENCE_GAP_EDGES} of its mean edge {mean_edge:.3e}: the shapes or their \
                     placements differ",
                    d2.sqrt()
                ));
            }
            let (Some(from), Some(to)) = (ref_frames[f], def_frames[f]) else {
                return Err(format!(
                    "triangle {f} of the start scene's mesh is degenerate (in its reference or its \
                     checkpoint state)"
                ));
            };
            let d = sub(y, p);
            let mut x = [0.0; 3];
            for (k, &v) in reference.faces[f].iter().enumerate() {
                x = add_scaled(x, w[k], positions[v]);
            }
            for (e, e_def) in from.iter().zip(&to) {
                x = add_scaled(x, dot(d, *e), *e_def);
            }
            Ok(x)
        })
        .collect()
}

/// The orthonormal frame `[t1, t2, n]` of every face of `mesh` (module docs), `None` for a degenerate face.
fn triangle_frames(mesh: &TriMesh) -> Vec<Option<[[f64; 3]; 3]>> {
    mesh.faces
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|v| mesh.vertices[v]);
            let t1 = normalize(sub(b, a))?;
            let n = normalize(cross(t1, sub(c, a)))?;
            Some([t1, cross(n, t1), n])
        })
        .collect()
}
