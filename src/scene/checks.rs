//! Failure checks run after every accepted time step (DESIGN.md section 7): non-finite positions or
//! velocities, inverted triangles, and surface intersections (through a hook that the mechanics module's
//! intersection test fills). A failure is a typed [`SceneError`] naming the object, vertex or face and the
//! time, so that the run stops with a diagnostic and a last checkpoint instead of a garbage frame.
//! [`MeshIntersectionCheck`] plugs the mechanics module's triangle-triangle intersection search into the
//! hook. Steps
//! below the minimum step are refused by the integrator itself
//! ([`crate::scene::integrate::IntegrateError::StepBelowMinimum`]).
//!
//! # Inversion
//!
//! A face is inverted when its unit normal `n = (x1 - x0) x (x2 - x0) / |...|` turns against the normal
//! `n_prev` it had at the previous accepted step: `n . n_prev <= min_cos_previous` (default 0, a turn of
//! 90 degrees or more within one step, which no resolved motion does). Optionally it is also compared with
//! the reference (initial) normal, `n . n_ref <= min_cos_reference`; that test only suits objects that do not
//! tumble or tank-tread far from their reference orientation (walls, rigid-like particles at small angles),
//! so it is off by default. A face whose area vanishes is reported as collapsed.

use crate::mechanics::intersection::{IntersectionOptions, check_no_intersection};
use crate::mesh::TriMesh;
use crate::mesh::vec3::{cross, dot, norm, scale, sub};
use crate::scene::error::{Result, SceneError};
use crate::scene::state::{OdeVector, SceneState};

/// A surface-intersection test run after each step (implemented on top of the mechanics module's
/// intersection search). `objects[k]` are the current vertex positions of object `k`; the implementor knows
/// the faces and the walls. Return an error describing the first intersection found.
pub trait IntersectionCheck {
    /// Checks the surfaces at time `t` for intersections.
    fn check(
        &mut self,
        t: f64,
        objects: &[Vec<[f64; 3]>],
    ) -> std::result::Result<(), Box<dyn std::error::Error + Send + Sync>>;
}

/// The intersection check of the mechanics module ([`find_intersections`](crate::mechanics::intersection::find_intersections)):
/// triangles of different objects, and of objects with walls, that cross or touch (optionally also an
/// object with itself), in free space or a periodic box.
#[derive(Clone, Debug)]
pub struct MeshIntersectionCheck {
    faces: Vec<Vec<[usize; 3]>>,
    walls: Vec<TriMesh>,
    options: IntersectionOptions,
}

impl MeshIntersectionCheck {
    /// The check for objects with the given faces (per object, in the order of the state), fixed walls and
    /// the mechanics module's options (self-intersections, periodic box).
    pub fn new(
        faces: Vec<Vec<[usize; 3]>>,
        walls: Vec<TriMesh>,
        options: IntersectionOptions,
    ) -> Self {
        Self {
            faces,
            walls,
            options,
        }
    }
}

impl IntersectionCheck for MeshIntersectionCheck {
    fn check(
        &mut self,
        _t: f64,
        objects: &[Vec<[f64; 3]>],
    ) -> std::result::Result<(), Box<dyn std::error::Error + Send + Sync>> {
        if objects.len() != self.faces.len() {
            return Err(format!(
                "the state has {} objects, the intersection check knows {}",
                objects.len(),
                self.faces.len()
            )
            .into());
        }
        let meshes: Vec<TriMesh> = objects
            .iter()
            .zip(&self.faces)
            .map(|(p, f)| TriMesh::new(p.clone(), f.clone()))
            .collect();
        let object_refs: Vec<&TriMesh> = meshes.iter().collect();
        let wall_refs: Vec<&TriMesh> = self.walls.iter().collect();
        check_no_intersection(&object_refs, &wall_refs, &self.options)?;
        Ok(())
    }
}

/// Unit normal of the triangle `(a, b, c)` with counter-clockwise (outward) order, or `None` when its area
/// vanishes (or is not finite).
fn unit_normal(p: &[[f64; 3]], face: [usize; 3]) -> Option<[f64; 3]> {
    let n = cross(sub(p[face[1]], p[face[0]]), sub(p[face[2]], p[face[0]]));
    let l = norm(n);
    (l > 0.0 && l.is_finite()).then(|| scale(n, 1.0 / l))
}

/// Checks that every component of `state` is finite; `what` is `"position"` or `"velocity"` for the message.
pub fn check_finite(t: f64, what: &'static str, state: &SceneState) -> Result<()> {
    match state.first_non_finite() {
        Some(component) => Err(SceneError::NonFinite {
            time: t,
            what,
            component,
        }),
        None => Ok(()),
    }
}

/// Checks every face of object `object` for inversion between positions `before` and `after` (module docs):
/// an error when `n_after . n_before <= min_cos` or when the face collapsed. `against` names the comparison
/// for the message.
pub fn check_face_orientation(
    t: f64,
    object: usize,
    faces: &[[usize; 3]],
    before: &[[f64; 3]],
    after: &[[f64; 3]],
    min_cos: f64,
    against: &'static str,
) -> Result<()> {
    for (f, &face) in faces.iter().enumerate() {
        if face.iter().any(|&v| v >= before.len() || v >= after.len()) {
            return Err(SceneError::LengthMismatch {
                name: "vertex positions",
                got: before.len().min(after.len()),
                expected: face.iter().copied().max().unwrap_or(0) + 1,
                what: "the faces of the object refer to these vertices",
            });
        }
        let Some(n1) = unit_normal(after, face) else {
            return Err(SceneError::CollapsedFace {
                time: t,
                object,
                face: f,
                vertices: face,
            });
        };
        // A face that was already degenerate before has no direction to compare with.
        if let Some(n0) = unit_normal(before, face) {
            let cos = dot(n0, n1);
            if cos <= min_cos {
                return Err(SceneError::InvertedFace {
                    time: t,
                    object,
                    face: f,
                    vertices: face,
                    cos,
                    against,
                    min_cos,
                });
            }
        }
    }
    Ok(())
}

/// The checks a step runs, configured once per scene.
pub struct StepGuard {
    faces: Vec<Vec<[usize; 3]>>,
    reference: Vec<Vec<[f64; 3]>>,
    /// Smallest cosine allowed between a face normal and its previous-step normal (default 0).
    pub min_cos_previous: f64,
    /// Smallest cosine allowed between a face normal and its reference normal; `None` (default) skips the
    /// reference comparison.
    pub min_cos_reference: Option<f64>,
    intersection: Option<Box<dyn IntersectionCheck>>,
}

impl std::fmt::Debug for StepGuard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StepGuard")
            .field("objects", &self.faces.len())
            .field("min_cos_previous", &self.min_cos_previous)
            .field("min_cos_reference", &self.min_cos_reference)
            .field("intersection", &self.intersection.is_some())
            .finish()
    }
}

impl StepGuard {
    /// Checks for objects with the given faces (per object) and reference positions (per object, the
    /// stress-free or initial shape). Errors when the counts disagree or a face refers to a missing vertex.
    pub fn new(faces: Vec<Vec<[usize; 3]>>, reference: Vec<Vec<[f64; 3]>>) -> Result<Self> {
        if faces.len() != reference.len() {
            return Err(SceneError::LengthMismatch {
                name: "reference positions",
                got: reference.len(),
                expected: faces.len(),
                what: "one entry per object with faces",
            });
        }
        for (fs, r) in faces.iter().zip(&reference) {
            if let Some(&bad) = fs.iter().flatten().find(|&&v| v >= r.len()) {
                return Err(SceneError::LengthMismatch {
                    name: "reference positions",
                    got: r.len(),
                    expected: bad + 1,
                    what: "a face refers to this vertex",
                });
            }
        }
        Ok(Self {
            faces,
            reference,
            min_cos_previous: 0.0,
            min_cos_reference: None,
            intersection: None,
        })
    }

    /// Installs the surface-intersection test run after every step.
    pub fn with_intersection_check(mut self, check: Box<dyn IntersectionCheck>) -> Self {
        self.intersection = Some(check);
        self
    }

    /// Runs every check on the step that led from `previous` to `next` at time `t` (the end of the step),
    /// with the velocity at `next` if known: finite positions and velocities, no inverted or collapsed face
    /// (against the previous step and, if enabled, the reference), no intersection.
    pub fn check_step(
        &mut self,
        t: f64,
        previous: &SceneState,
        next: &SceneState,
        velocity: Option<&SceneState>,
    ) -> Result<()> {
        check_finite(t, "position", next)?;
        if let Some(v) = velocity {
            check_finite(t, "velocity", v)?;
        }
        for (name, state) in [("previous positions", previous), ("new positions", next)] {
            if state.objects.len() != self.faces.len() {
                return Err(SceneError::LengthMismatch {
                    name,
                    got: state.objects.len(),
                    expected: self.faces.len(),
                    what: "one entry per object with faces",
                });
            }
        }
        for (k, faces) in self.faces.iter().enumerate() {
            check_face_orientation(
                t,
                k,
                faces,
                &previous.objects[k],
                &next.objects[k],
                self.min_cos_previous,
                "previous step's",
            )?;
            if let Some(min_cos) = self.min_cos_reference {
                check_face_orientation(
                    t,
                    k,
                    faces,
                    &self.reference[k],
                    &next.objects[k],
                    min_cos,
                    "reference",
                )?;
            }
        }
        if let Some(check) = self.intersection.as_mut() {
            check
                .check(t, &next.objects)
                .map_err(|e| SceneError::Intersection {
                    time: t,
                    message: e.to_string(),
                })?;
        }
        Ok(())
    }
}
