//! The state a time integrator advances, and the arithmetic it needs.
//!
//! An explicit Runge-Kutta method only adds scaled copies of velocities to positions, and its error control
//! needs a norm of an error estimate. [`OdeVector`] is that interface; it is implemented for the layouts the
//! scene uses: one object's vertex positions (`Vec<[f64; 3]>`), every object's (`Vec<Vec<[f64; 3]>>`), plain
//! scalars (`Vec<f64>`), and the full [`SceneState`] (positions of every object plus scalar degrees of freedom
//! such as gas-law bubble radii). A velocity has the same type as the state it moves.

/// Where a single number sits inside a state: used by diagnostics (non-finite values, error norms).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Component {
    /// Coordinate `axis` (0 = x, 1 = y, 2 = z) of vertex `vertex` of object `object`.
    Vertex {
        /// Object index, in scene order.
        object: usize,
        /// Vertex index within the object.
        vertex: usize,
        /// Coordinate axis, 0..3.
        axis: usize,
    },
    /// Coordinate `axis` of the reference (material) point `X_v` of vertex `vertex` of object `object`
    /// ([`SceneState::references`], ALE meshes of elastic membranes).
    Reference {
        /// Object index, in scene order.
        object: usize,
        /// Vertex index within the object.
        vertex: usize,
        /// Coordinate axis, 0..3.
        axis: usize,
    },
    /// Scalar degree of freedom `index` (for a [`SceneState`], an entry of [`SceneState::scalars`]).
    Scalar {
        /// Index in the scalar list.
        index: usize,
    },
}

impl std::fmt::Display for Component {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Component::Vertex {
                object,
                vertex,
                axis,
            } => write!(
                f,
                "object {object}, vertex {vertex}, {} coordinate",
                ["x", "y", "z"].get(*axis).copied().unwrap_or("?")
            ),
            Component::Reference {
                object,
                vertex,
                axis,
            } => write!(
                f,
                "object {object}, reference point of vertex {vertex}, {} coordinate",
                ["x", "y", "z"].get(*axis).copied().unwrap_or("?")
            ),
            Component::Scalar { index } => write!(f, "scalar degree of freedom {index}"),
        }
    }
}

/// A vector space element that an explicit Runge-Kutta method can advance: positions (or velocities) of
/// vertices and scalars, stored in a fixed shape.
pub trait OdeVector: Clone {
    /// `true` when `other` has exactly the same shape (number of objects, vertices, scalars).
    fn same_shape(&self, other: &Self) -> bool;
    /// A short description of the shape, for error messages (e.g. `"2 objects [642, 642 vertices], 1 scalar"`).
    fn shape_description(&self) -> String;
    /// `self += a * x`, component by component. Shapes must match ([`OdeVector::same_shape`]); the
    /// integrators check this before calling.
    fn axpy(&mut self, a: f64, x: &Self);
    /// The first component that is NaN or infinite, if any.
    fn first_non_finite(&self) -> Option<Component>;
    /// The scaled maximum norm of an error estimate `self` (Hairer, Norsett and Wanner 1993, eq. II.4.11
    /// with the maximum norm): `max_i |e_i| / (atol + rtol max(|y0_i|, |y1_i|))`, with the component where
    /// the maximum sits. Components are coordinates or scalars, so `atol` has the unit of a length for
    /// positions.
    fn error_norm(&self, y0: &Self, y1: &Self, atol: f64, rtol: f64) -> (f64, Option<Component>);
}

/// Scaled error of one component (see [`OdeVector::error_norm`]).
fn scaled(e: f64, a: f64, b: f64, atol: f64, rtol: f64) -> f64 {
    e.abs() / (atol + rtol * a.abs().max(b.abs()))
}

fn points_axpy(y: &mut [[f64; 3]], a: f64, x: &[[f64; 3]]) {
    for (p, q) in y.iter_mut().zip(x) {
        p[0] += a * q[0];
        p[1] += a * q[1];
        p[2] += a * q[2];
    }
}

fn points_non_finite(object: usize, y: &[[f64; 3]]) -> Option<Component> {
    y.iter().enumerate().find_map(|(vertex, p)| {
        p.iter()
            .position(|c| !c.is_finite())
            .map(|axis| Component::Vertex {
                object,
                vertex,
                axis,
            })
    })
}

fn points_error(
    object: usize,
    e: &[[f64; 3]],
    y0: &[[f64; 3]],
    y1: &[[f64; 3]],
    atol: f64,
    rtol: f64,
    best: &mut (f64, Option<Component>),
) {
    for (vertex, ((ei, ai), bi)) in e.iter().zip(y0).zip(y1).enumerate() {
        for axis in 0..3 {
            let s = scaled(ei[axis], ai[axis], bi[axis], atol, rtol);
            // `!(s <= best)` also catches NaN, which must win.
            if s.is_nan() || s > best.0 {
                *best = (
                    s,
                    Some(Component::Vertex {
                        object,
                        vertex,
                        axis,
                    }),
                );
            }
        }
    }
}

fn scalars_error(
    e: &[f64],
    y0: &[f64],
    y1: &[f64],
    atol: f64,
    rtol: f64,
    best: &mut (f64, Option<Component>),
) {
    for (index, ((ei, ai), bi)) in e.iter().zip(y0).zip(y1).enumerate() {
        let s = scaled(*ei, *ai, *bi, atol, rtol);
        if s.is_nan() || s > best.0 {
            *best = (s, Some(Component::Scalar { index }));
        }
    }
}

impl OdeVector for Vec<f64> {
    fn same_shape(&self, other: &Self) -> bool {
        self.len() == other.len()
    }
    fn shape_description(&self) -> String {
        format!("{} scalars", self.len())
    }
    fn axpy(&mut self, a: f64, x: &Self) {
        for (p, q) in self.iter_mut().zip(x) {
            *p += a * q;
        }
    }
    fn first_non_finite(&self) -> Option<Component> {
        self.iter()
            .position(|c| !c.is_finite())
            .map(|index| Component::Scalar { index })
    }
    fn error_norm(&self, y0: &Self, y1: &Self, atol: f64, rtol: f64) -> (f64, Option<Component>) {
        let mut best = (0.0, None);
        scalars_error(self, y0, y1, atol, rtol, &mut best);
        best
    }
}

impl OdeVector for Vec<[f64; 3]> {
    fn same_shape(&self, other: &Self) -> bool {
        self.len() == other.len()
    }
    fn shape_description(&self) -> String {
        format!("1 object of {} vertices", self.len())
    }
    fn axpy(&mut self, a: f64, x: &Self) {
        points_axpy(self, a, x);
    }
    fn first_non_finite(&self) -> Option<Component> {
        points_non_finite(0, self)
    }
    fn error_norm(&self, y0: &Self, y1: &Self, atol: f64, rtol: f64) -> (f64, Option<Component>) {
        let mut best = (0.0, None);
        points_error(0, self, y0, y1, atol, rtol, &mut best);
        best
    }
}

fn objects_description(objects: &[Vec<[f64; 3]>]) -> String {
    let counts: Vec<String> = objects.iter().map(|o| o.len().to_string()).collect();
    format!("{} objects [{} vertices]", objects.len(), counts.join(", "))
}

impl OdeVector for Vec<Vec<[f64; 3]>> {
    fn same_shape(&self, other: &Self) -> bool {
        self.len() == other.len() && self.iter().zip(other).all(|(a, b)| a.len() == b.len())
    }
    fn shape_description(&self) -> String {
        objects_description(self)
    }
    fn axpy(&mut self, a: f64, x: &Self) {
        for (p, q) in self.iter_mut().zip(x) {
            points_axpy(p, a, q);
        }
    }
    fn first_non_finite(&self) -> Option<Component> {
        self.iter()
            .enumerate()
            .find_map(|(object, p)| points_non_finite(object, p))
    }
    fn error_norm(&self, y0: &Self, y1: &Self, atol: f64, rtol: f64) -> (f64, Option<Component>) {
        let mut best = (0.0, None);
        for (object, ((e, a), b)) in self.iter().zip(y0).zip(y1).enumerate() {
            points_error(object, e, a, b, atol, rtol, &mut best);
        }
        best
    }
}

/// The full dynamical state of a scene: the vertex positions of every moving object (in scene order, in
/// internal length units), the reference points of ALE meshes (below) and the scalar degrees of freedom integrated alongside them (in the order the
/// scene assigns; for example the radius `R` of each bubble driven by the gas-pressure law of
/// [`crate::scene::drive::GasPressureBubble`]). Its time derivative has the same type: vertex velocities and
/// scalar rates.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneState {
    /// Vertex positions (or velocities) per object.
    pub objects: Vec<Vec<[f64; 3]>>,
    /// Per object, the reference points `X_v` (or their rates `dX_v/dt`): for an elastic membrane whose
    /// vertices are not material points (`mesh_motion = "normal_relaxed"`, [`crate::scene::mesh_motion`]),
    /// the point of the stress-free surface that sits under vertex `v`, one per vertex, internal length
    /// units; empty for every other object. An empty list (no object with ALE) is the same as one empty
    /// list per object.
    pub references: Vec<Vec<[f64; 3]>>,
    /// Scalar degrees of freedom (or their rates).
    pub scalars: Vec<f64>,
}

impl SceneState {
    /// The reference points of object `k` (empty when it has none).
    pub fn reference(&self, k: usize) -> &[[f64; 3]] {
        self.references.get(k).map_or(&[], Vec::as_slice)
    }
}

/// Whether two reference lists have the same shape; an empty list equals a list of empty lists.
/// The component of an ALE reference point that the point helpers, written for vertices, name as a
/// vertex.
fn as_reference(c: Component) -> Component {
    match c {
        Component::Vertex {
            object,
            vertex,
            axis,
        } => Component::Reference {
            object,
            vertex,
            axis,
        },
        other => other,
    }
}

fn references_same_shape(a: &[Vec<[f64; 3]>], b: &[Vec<[f64; 3]>]) -> bool {
    let n = a.len().max(b.len());
    let len = |r: &[Vec<[f64; 3]>], k: usize| r.get(k).map_or(0, Vec::len);
    (0..n).all(|k| len(a, k) == len(b, k))
}

impl OdeVector for SceneState {
    fn same_shape(&self, other: &Self) -> bool {
        self.objects.same_shape(&other.objects)
            && references_same_shape(&self.references, &other.references)
            && self.scalars.len() == other.scalars.len()
    }
    fn shape_description(&self) -> String {
        let refs: usize = self.references.iter().map(Vec::len).sum();
        format!(
            "{}, {refs} reference points, {} scalars",
            objects_description(&self.objects),
            self.scalars.len()
        )
    }
    fn axpy(&mut self, a: f64, x: &Self) {
        self.objects.axpy(a, &x.objects);
        if self.references.len() < x.references.len() {
            self.references.resize(x.references.len(), Vec::new());
        }
        for (p, q) in self.references.iter_mut().zip(&x.references) {
            points_axpy(p, a, q);
        }
        self.scalars.axpy(a, &x.scalars);
    }
    fn first_non_finite(&self) -> Option<Component> {
        self.objects
            .first_non_finite()
            .or_else(|| {
                self.references
                    .iter()
                    .enumerate()
                    .find_map(|(object, r)| points_non_finite(object, r).map(as_reference))
            })
            .or_else(|| self.scalars.first_non_finite())
    }
    /// Positions and reference points are lengths, so both take `atol` as it is.
    fn error_norm(&self, y0: &Self, y1: &Self, atol: f64, rtol: f64) -> (f64, Option<Component>) {
        let mut best = self
            .objects
            .error_norm(&y0.objects, &y1.objects, atol, rtol);
        for (object, e) in self.references.iter().enumerate() {
            let (a, b) = (y0.reference(object), y1.reference(object));
            if e.is_empty() || a.len() != e.len() || b.len() != e.len() {
                continue;
            }
            let mut r = (0.0, None);
            points_error(object, e, a, b, atol, rtol, &mut r);
            if r.0.is_nan() || r.0 > best.0 {
                best = (r.0, r.1.map(as_reference));
            }
        }
        scalars_error(
            &self.scalars,
            &y0.scalars,
            &y1.scalars,
            atol,
            rtol,
            &mut best,
        );
        best
    }
}
