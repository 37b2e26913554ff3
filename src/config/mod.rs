//! The TOML scene schema, its validation with errors that name the field, and physical units.
//!
//! A scene file describes the domain, the objects and the walls, in physical units (lengths in
//! micrometres; see [`units`] for every unit and the nondimensionalisation). Reading is two steps: serde
//! reads the file into the raw [`schema`] (every table denies unknown fields; a wrong type, an unknown or a
//! missing field is reported with its path, `objects[2].mesh.level`, and its line), then [`validate`]
//! checks every value, builds the meshes and checks their placement ([`placement`]), giving a
//! [`SceneConfig`] in internal units. Object physics (`type`, `membrane`, `viscosity_ratio`) is described
//! in [`physics`], the run tables (`[flow]`, `[time]`, `[output]`, `tolerance`) in [`run`]. Physics that
//! does not exist yet (vesicles, rigid particles, bubbles, `[ultrasound]`, other flows) is refused with a
//! "not yet implemented" error, never ignored.
//!
//! # Reference
//!
//! ```toml
//! [units]                     # optional: reference scales of the nondimensionalisation
//! length_um = 1.0             # L0, micrometres (default 1)
//! viscosity_mpa_s = 1.0       # mu0, mPa s (default 1)
//! time_s = 1e-3               # T0, seconds (default 1e-3)
//!
//! [domain]                    # required
//! kind = "periodic"           # "periodic" (box [0,L1] x [0,L2] x [0,L3]) or "free_space"
//! lengths = [24.0, 24.0, 24.0]  # periodic only: box edge lengths, micrometres
//!
//! [[objects]]                 # any number, in order
//! name = "rbc_a"              # optional, letters/digits/_/-, default "object<i>"
//! shape = { kind = "discocyte", radius = 3.91 }   # micrometres; kinds and their parameters:
//! #   sphere: radius | ellipsoid: semi_axes = [a, b, c] (along x, y, z) | spheroid: equatorial, polar
//! #   (symmetry axis z) | discocyte: radius (Evans-Fung, symmetry axis z) | off: file = "cell.off"
//! #   (closed, outward-oriented mesh, coordinates in micrometres, path relative to this file)
//! mesh = { level = 3 }        # icosphere subdivision 0..=6 (12 .. 40962 vertices); not for "off"
//! position = [8.0, 12.0, 12.0]  # volume centroid, micrometres; inside the box when periodic
//! orientation = { axis = [1.0, 0.0, 0.0], angle_deg = 90.0 }  # optional, right-handed, about the centroid
//! # or orientation = { euler_zyz_deg = [alpha, beta, gamma] }: R = Rz(alpha) Ry(beta) Rz(gamma)
//! scale = 1.0                 # optional uniform factor about the centroid
//! mesh_motion = "material"    # optional: "material" (vertices move with the fluid; the default for RBC,
//! #   capsule, rigid, and the only choice for rigid) or "normal_relaxed" (normal velocity plus tangential
//! #   mesh relaxation; the default for drop, vesicle, bubble; for RBC and capsule an ALE mesh whose
//! #   vertices carry their material points on the analytic stress-free shape, not "off"), see
//! #   crate::scene::mesh_motion
//!
//! [[walls]]                   # any number
//! kind = "channel"            # rectangular duct, periodic along `axis` with the box length as period
//! axis = "x"
//! size = [12.0, 12.0]         # inner cross-section along the other two axes in the order x, y, z, um
//! centre = [12.0, 12.0]       # optional, default the box centre, same axes, um
//! edge_length = 1.0           # target triangle edge, um
//! # or kind = "plane", normal = "+z" (into the fluid), offset = 2.0 (um), size and centre optional (the whole
//! # box period), edge_length
//! ```
//!
//! Placement rules: in a periodic box every object's centroid lies in the box (the object itself may cross
//! the box faces), no object overlaps another, its own periodic images or a wall, objects lie inside every
//! channel, and walls fit the box (a channel strictly inside the box cross-section, a plane inside the box).

pub mod error;
pub mod overlap;
pub mod physics;
pub mod placement;
pub mod run;
pub mod scene;
pub mod schema;
pub mod units;
pub mod validate;
pub mod walls;

use std::path::Path;

pub use error::{ConfigError, Result};
pub use scene::{Domain, ObjectConfig, SceneConfig, Shape, SignedAxis, WallConfig, WallGeometry};
pub use units::Units;

/// Reads, parses and validates the scene file at `path`. Relative OFF paths are resolved against the
/// file's folder.
pub fn load_scene(path: &Path) -> Result<SceneConfig> {
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let base = path.parent().unwrap_or(Path::new("."));
    parse_scene(&text, path, base)
}

/// Parses and validates scene text. `origin` names it in messages; relative OFF paths are resolved against
/// `base_dir`.
pub fn parse_scene(text: &str, origin: &Path, base_dir: &Path) -> Result<SceneConfig> {
    let file = parse_schema(text, origin)?;
    validate::validate(file, origin, base_dir)
}

/// Reads scene text into the raw schema, turning serde and TOML errors into errors that name the field
/// path and the line.
pub fn parse_schema(text: &str, origin: &Path) -> Result<schema::SceneFile> {
    let origin_name = origin.display().to_string();
    let deserializer = toml::Deserializer::new(text);
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let location = inner.span().map(|s| line_column(text, s.start));
        let message = inner.message().trim().replace('\n', "; ");
        if path == "." || path.is_empty() {
            match location {
                Some((line, column)) if is_syntax_error(&message) => ConfigError::Syntax {
                    origin: origin_name,
                    line,
                    column,
                    message,
                },
                _ => ConfigError::Schema {
                    field: "(top level)".into(),
                    message,
                    origin: origin_name,
                    location,
                },
            }
        } else {
            ConfigError::Schema {
                field: path,
                message,
                origin: origin_name,
                location,
            }
        }
    })
}

/// Whether a top-level TOML error is a syntax error rather than a schema error (unknown or missing field).
fn is_syntax_error(message: &str) -> bool {
    !(message.contains("unknown field") || message.contains("missing field"))
}

/// 1-based line and column (in characters) of byte `offset` in `text`.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

#[cfg(test)]
mod tests;
