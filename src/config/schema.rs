//! The raw TOML scene schema: what serde reads from the file, before validation.
//!
//! Every table denies unknown fields. Physical units are stated on every field (see [`super::units`] for
//! the nondimensionalisation). Shapes, walls and the domain are tables with a `kind` and the parameters of
//! that kind; [`super::validate`] checks that exactly the parameters of the chosen kind are given. The
//! physics and run tables (object `type`, `membrane`, `viscosity_ratio`, `[flow]`, `[time]`, `[output]`,
//! `tolerance`) are read as raw TOML values here and validated by [`super::physics`] and [`super::run`];
//! `[ultrasound]` is still refused with a "not yet implemented" message, never ignored.

use std::path::PathBuf;

use serde::Deserialize;

/// A whole scene file.
#[derive(Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a scene: tables [units], [domain], [[objects]], [[walls]]"
)]
pub struct SceneFile {
    /// Reference scales of the nondimensionalisation; defaults `L0 = 1 um`, `mu0 = 1 mPa s`, `T0 = 1 ms`.
    pub units: Option<UnitsSpec>,
    /// The domain: a triply periodic box, or free space. Required.
    pub domain: Option<DomainSpec>,
    /// The deformable or rigid objects (`[[objects]]`), in order; their index is their id.
    #[serde(default)]
    pub objects: Vec<ObjectSpec>,
    /// The walls (`[[walls]]`), meshed surfaces of prescribed velocity.
    #[serde(default)]
    pub walls: Vec<WallSpec>,
    /// `[flow]`: the imposed flow, validated by [`super::run`].
    pub flow: Option<toml::Value>,
    /// `[time]`: time integration, validated by [`super::run`].
    pub time: Option<toml::Value>,
    /// `[output]`: outputs of a run, validated by [`super::run`].
    pub output: Option<toml::Value>,
    /// `tolerance`: the solver's relative accuracy, validated by [`super::run`].
    pub tolerance: Option<toml::Value>,
    /// Reserved: the ultrasound drive of bubbles. Not yet implemented; refused when present.
    pub ultrasound: Option<toml::Value>,
}

/// `[units]`: the reference scales `L0`, `mu0`, `T0`.
#[derive(Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a table with length_um, viscosity_mpa_s and time_s"
)]
pub struct UnitsSpec {
    /// Reference length `L0` in micrometres (default 1).
    pub length_um: Option<f64>,
    /// Reference dynamic viscosity `mu0` in mPa s (default 1).
    pub viscosity_mpa_s: Option<f64>,
    /// Reference time `T0` in seconds (default 1e-3).
    pub time_s: Option<f64>,
}

/// The kind of domain.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum DomainKind {
    /// A triply periodic rectangular box `[0, L1] x [0, L2] x [0, L3]`.
    Periodic,
    /// Unbounded free space (no periodic images).
    FreeSpace,
}

/// `[domain]`.
#[derive(Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a table like { kind = \"periodic\", lengths = [L1, L2, L3] }"
)]
pub struct DomainSpec {
    /// `"periodic"` or `"free_space"`.
    pub kind: DomainKind,
    /// Box edge lengths `[L1, L2, L3]` in micrometres; periodic domains only. The box is
    /// `[0, L1] x [0, L2] x [0, L3]`.
    pub lengths: Option<[f64; 3]>,
}

/// One `[[objects]]` entry: a closed surface with shape, mesh, placement and (later) physics.
#[derive(Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "an object table with shape, mesh, position (and optionally name, orientation, scale)"
)]
pub struct ObjectSpec {
    /// A name for outputs (letters, digits, `_`, `-`); default `object<i>` with `i` the index.
    pub name: Option<String>,
    /// The shape before scaling, rotation and translation.
    pub shape: ShapeSpec,
    /// Mesh resolution of generated shapes; not allowed for `kind = "off"`.
    pub mesh: Option<MeshSpec>,
    /// Position of the object's volume centroid in micrometres.
    pub position: [f64; 3],
    /// Rotation about the volume centroid; default none.
    pub orientation: Option<OrientationSpec>,
    /// Uniform scale factor about the volume centroid (dimensionless, > 0); default 1.
    pub scale: Option<f64>,
    /// The physics of the object (`rbc`, `capsule`, `drop`), validated by [`super::physics`].
    #[serde(rename = "type")]
    pub physics: Option<toml::Value>,
    /// The membrane moduli, validated by [`super::physics`].
    pub membrane: Option<toml::Value>,
    /// The inner/outer viscosity ratio, validated by [`super::physics`].
    pub viscosity_ratio: Option<toml::Value>,
    /// The prescribed motion of a rigid particle (`type = "rigid"`), validated by [`super::physics`].
    pub motion: Option<toml::Value>,
    /// The volume drive of a bubble (`type = "bubble"`), validated by [`super::physics`].
    pub drive: Option<toml::Value>,
    /// How the vertices move, `"material"` or `"normal_relaxed"` ([`crate::scene::mesh_motion`]); default
    /// by type, validated by [`super::physics::mesh_motion`].
    pub mesh_motion: Option<String>,
}

/// The kind of an object's shape.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ShapeKind {
    /// A sphere of `radius`, meshed as an icosphere.
    Sphere,
    /// An ellipsoid with `semi_axes = [a, b, c]` along x, y, z.
    Ellipsoid,
    /// A spheroid with `equatorial` radius (in x and y) and `polar` semi-axis (along z).
    Spheroid,
    /// The Evans-Fung biconcave discocyte of `radius` (symmetry axis z).
    Discocyte,
    /// A closed triangle mesh read from an OFF `file` (coordinates in micrometres).
    Off,
}

impl ShapeKind {
    /// The name as written in the scene file.
    pub fn name(self) -> &'static str {
        match self {
            ShapeKind::Sphere => "sphere",
            ShapeKind::Ellipsoid => "ellipsoid",
            ShapeKind::Spheroid => "spheroid",
            ShapeKind::Discocyte => "discocyte",
            ShapeKind::Off => "off",
        }
    }
}

/// `shape = { kind = ..., ... }`: the kind and the parameters of that kind (lengths in micrometres).
#[derive(Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a table like { kind = \"sphere\", radius = 4.0 }"
)]
pub struct ShapeSpec {
    /// Which shape.
    pub kind: ShapeKind,
    /// Radius in micrometres (`sphere`, `discocyte`).
    pub radius: Option<f64>,
    /// Semi-axes `[a, b, c]` along x, y, z in micrometres (`ellipsoid`).
    pub semi_axes: Option<[f64; 3]>,
    /// Equatorial radius (in the x-y plane) in micrometres (`spheroid`).
    pub equatorial: Option<f64>,
    /// Polar semi-axis (along z) in micrometres (`spheroid`).
    pub polar: Option<f64>,
    /// Path of an OFF file, relative to the scene file's folder (`off`).
    pub file: Option<PathBuf>,
}

/// `mesh = { level = ... }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a table like { level = 3 }")]
pub struct MeshSpec {
    /// Icosphere subdivision level 0..=6 (12, 42, 162, 642, 2562, 10242, 40962 vertices).
    pub level: i64,
}

/// `orientation = { ... }`: either `axis` with `angle_deg`, or `euler_zyz_deg`.
///
/// `euler_zyz_deg = [alpha, beta, gamma]` (degrees) is the rotation `R = Rz(alpha) Ry(beta) Rz(gamma)`:
/// intrinsic z-y'-z'' angles, or equivalently rotate by `gamma` about z, then by `beta` about the fixed y
/// axis, then by `alpha` about the fixed z axis. All rotations are right-handed (counter-clockwise seen
/// from the tip of the axis).
#[derive(Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a table like { axis = [0.0, 0.0, 1.0], angle_deg = 30.0 } or { euler_zyz_deg = [a, b, c] }"
)]
pub struct OrientationSpec {
    /// Rotation axis (any nonzero length; normalised).
    pub axis: Option<[f64; 3]>,
    /// Rotation angle about `axis` in degrees, right-handed.
    pub angle_deg: Option<f64>,
    /// Euler angles `[alpha, beta, gamma]` in degrees, z-y-z convention (see the type's docs).
    pub euler_zyz_deg: Option<[f64; 3]>,
}

/// A coordinate axis.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum AxisName {
    /// The x axis.
    X,
    /// The y axis.
    Y,
    /// The z axis.
    Z,
}

impl AxisName {
    /// The index 0, 1 or 2.
    pub fn index(self) -> usize {
        match self {
            AxisName::X => 0,
            AxisName::Y => 1,
            AxisName::Z => 2,
        }
    }

    /// The name as written in the scene file.
    pub fn name(self) -> &'static str {
        ["x", "y", "z"][self.index()]
    }
}

/// A coordinate direction with a sign, written `"+x"`, `"-x"`, `"+y"`, `"-y"`, `"+z"` or `"-z"`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
pub enum SignedAxisName {
    /// +x.
    #[serde(rename = "+x")]
    PlusX,
    /// -x.
    #[serde(rename = "-x")]
    MinusX,
    /// +y.
    #[serde(rename = "+y")]
    PlusY,
    /// -y.
    #[serde(rename = "-y")]
    MinusY,
    /// +z.
    #[serde(rename = "+z")]
    PlusZ,
    /// -z.
    #[serde(rename = "-z")]
    MinusZ,
}

impl SignedAxisName {
    /// The axis index 0, 1, 2 and whether the direction is positive.
    pub fn split(self) -> (usize, bool) {
        match self {
            SignedAxisName::PlusX => (0, true),
            SignedAxisName::MinusX => (0, false),
            SignedAxisName::PlusY => (1, true),
            SignedAxisName::MinusY => (1, false),
            SignedAxisName::PlusZ => (2, true),
            SignedAxisName::MinusZ => (2, false),
        }
    }
}

/// The kind of a wall.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum WallKind {
    /// A planar wall perpendicular to a coordinate axis.
    Plane,
    /// A rectangular duct (four walls) along a coordinate axis, periodic along it.
    Channel,
}

impl WallKind {
    /// The name as written in the scene file.
    pub fn name(self) -> &'static str {
        match self {
            WallKind::Plane => "plane",
            WallKind::Channel => "channel",
        }
    }
}

/// One `[[walls]]` entry (lengths in micrometres).
#[derive(Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a wall table with kind, edge_length and the parameters of the kind"
)]
pub struct WallSpec {
    /// A name for outputs (letters, digits, `_`, `-`); default `wall<i>`.
    pub name: Option<String>,
    /// `"plane"` or `"channel"`.
    pub kind: WallKind,
    /// `channel`: the duct's axis, along which it is periodic with the box length as its period.
    pub axis: Option<AxisName>,
    /// `plane`: the direction of the wall's normal, `"+z"`, `"-x"`, ...: the plane is perpendicular to that
    /// axis and its mesh normal points that way, into the fluid the wall bounds (the same rule as for the
    /// outward normal of a cell: every normal points into the suspending fluid).
    pub normal: Option<SignedAxisName>,
    /// `plane`: the plane's coordinate along `normal`, in micrometres.
    pub offset: Option<f64>,
    /// `channel`: inner cross-section `[w1, w2]` in micrometres, along the two axes other than `axis` in
    /// the order x, y, z (for `axis = "y"`: `[w_x, w_z]`). `plane`: the patch extent along the two in-plane
    /// axes, in the same order; default the whole box period (a wall spanning the box).
    pub size: Option<[f64; 2]>,
    /// Centre of the cross-section (`channel`) or of the patch (`plane`) along the same two axes as `size`,
    /// in micrometres; default the box centre.
    pub centre: Option<[f64; 2]>,
    /// Target triangle edge length in micrometres.
    pub edge_length: f64,
    /// Reserved: the wall velocity. Not yet implemented; refused when present.
    pub velocity: Option<toml::Value>,
}
