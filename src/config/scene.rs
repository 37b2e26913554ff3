//! The validated scene: what a scene file describes, in internal (dimensionless) units, with the initial
//! mesh of every object and wall built and checked.

use std::path::PathBuf;

use super::units::Units;
use crate::mesh::TriMesh;

/// A validated scene. Lengths are dimensionless (divided by `units.length_m`); see [`super::units`].
#[derive(Clone, Debug)]
pub struct SceneConfig {
    /// The file the scene was read from (`<string>` for text).
    pub origin: PathBuf,
    /// The reference scales.
    pub units: Units,
    /// The domain.
    pub domain: Domain,
    /// The objects in file order.
    pub objects: Vec<ObjectConfig>,
    /// The walls in file order.
    pub walls: Vec<WallConfig>,
    /// Flow, time integration, outputs and tolerance for `hemobim run` ([`super::run`]).
    pub run: super::run::RunSettings,
}

/// The domain of the flow.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Domain {
    /// Unbounded free space.
    FreeSpace,
    /// The triply periodic box `[0, L1] x [0, L2] x [0, L3]` (dimensionless lengths).
    Periodic {
        /// The box edge lengths.
        lengths: [f64; 3],
    },
}

impl Domain {
    /// The box lengths of a periodic domain, `None` in free space.
    pub fn lengths(&self) -> Option<[f64; 3]> {
        match self {
            Domain::FreeSpace => None,
            Domain::Periodic { lengths } => Some(*lengths),
        }
    }
}

/// The shape of an object before scaling, rotation and translation (dimensionless lengths).
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// Sphere of `radius`.
    Sphere {
        /// Radius.
        radius: f64,
    },
    /// Ellipsoid with semi-axes along x, y, z.
    Ellipsoid {
        /// Semi-axes.
        semi_axes: [f64; 3],
    },
    /// Spheroid, symmetry axis z.
    Spheroid {
        /// Equatorial radius (x-y plane).
        equatorial: f64,
        /// Polar semi-axis (z).
        polar: f64,
    },
    /// Evans-Fung discocyte of `radius`, symmetry axis z.
    Discocyte {
        /// The discocyte's radius `R` of ../shared/reference/formulas.md.
        radius: f64,
    },
    /// A closed mesh read from an OFF file.
    OffFile {
        /// The file, resolved against the scene file's folder.
        path: PathBuf,
    },
}

impl Shape {
    /// The shape's name as written in the scene file.
    pub fn kind_name(&self) -> &'static str {
        match self {
            Shape::Sphere { .. } => "sphere",
            Shape::Ellipsoid { .. } => "ellipsoid",
            Shape::Spheroid { .. } => "spheroid",
            Shape::Discocyte { .. } => "discocyte",
            Shape::OffFile { .. } => "off",
        }
    }
}

/// One validated object: its description and its initial mesh, placed in the domain.
#[derive(Clone, Debug)]
pub struct ObjectConfig {
    /// Unique name, safe as a file name.
    pub name: String,
    /// The shape.
    pub shape: Shape,
    /// The icosphere subdivision level of generated shapes; `None` for OFF files.
    pub level: Option<u32>,
    /// Position of the volume centroid (dimensionless).
    pub position: [f64; 3],
    /// Rotation matrix (row-major, `x' = R x`) applied about the centroid.
    pub rotation: [[f64; 3]; 3],
    /// Uniform scale factor applied about the centroid.
    pub scale: f64,
    /// The initial mesh: scaled, rotated and translated (dimensionless coordinates).
    pub mesh: TriMesh,
    /// The object's physics ([`super::physics`]); `None` for geometry only.
    pub physics: Option<super::physics::ObjectPhysics>,
    /// How the vertices move in a run ([`crate::scene::mesh_motion`]).
    pub mesh_motion: crate::scene::mesh_motion::MeshMotion,
}

/// The geometry of a wall (dimensionless lengths).
#[derive(Clone, Debug, PartialEq)]
pub enum WallGeometry {
    /// The plane `x[normal.axis] = offset`, a patch of `size` centred at `centre` along the two other axes
    /// (in the order x, y, z), with its mesh normal along `normal`.
    Plane {
        /// The normal direction (into the fluid).
        normal: SignedAxis,
        /// Coordinate of the plane along the normal axis.
        offset: f64,
        /// Extent along the two in-plane axes.
        size: [f64; 2],
        /// Centre along the two in-plane axes.
        centre: [f64; 2],
        /// Whether the patch spans the whole box period (a periodic wall) rather than a finite patch.
        spans_period: bool,
        /// Target edge length.
        edge_length: f64,
    },
    /// A rectangular duct along `axis`, periodic along it with the box length as period; inner
    /// cross-section `size` centred at `centre` along the two other axes (in the order x, y, z).
    Channel {
        /// Index 0, 1, 2 of the duct axis.
        axis: usize,
        /// Inner cross-section.
        size: [f64; 2],
        /// Centre of the cross-section.
        centre: [f64; 2],
        /// Target edge length.
        edge_length: f64,
    },
}

impl WallGeometry {
    /// The wall kind's name as written in the scene file.
    pub fn kind_name(&self) -> &'static str {
        match self {
            WallGeometry::Plane { .. } => "plane",
            WallGeometry::Channel { .. } => "channel",
        }
    }
}

/// A coordinate direction with a sign.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SignedAxis {
    /// Axis index 0, 1, 2.
    pub axis: usize,
    /// Whether the direction is `+` (else `-`).
    pub positive: bool,
}

impl SignedAxis {
    /// The direction as written in the scene file, `"+z"`.
    pub fn name(&self) -> String {
        format!(
            "{}{}",
            if self.positive { "+" } else { "-" },
            ["x", "y", "z"][self.axis]
        )
    }
}

/// One validated wall with its mesh.
#[derive(Clone, Debug)]
pub struct WallConfig {
    /// Unique name, safe as a file name.
    pub name: String,
    /// The geometry.
    pub geometry: WallGeometry,
    /// The wall mesh (dimensionless coordinates).
    pub mesh: TriMesh,
}

/// The two axes other than `axis`, in increasing order.
pub fn transverse_axes(axis: usize) -> [usize; 2] {
    match axis {
        0 => [1, 2],
        1 => [0, 2],
        _ => [0, 1],
    }
}
