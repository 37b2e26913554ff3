//! From the raw schema to a validated [`SceneConfig`]: every field checked, with its path in the error;
//! physics that does not exist yet refused; the meshes built; their placement checked by
//! [`super::placement`].

use std::path::Path;

use nalgebra::{Rotation3, Unit, Vector3};

use super::error::{ConfigError, Result, num};
use super::placement::check_placement;
use super::scene::{
    Domain, ObjectConfig, SceneConfig, Shape, SignedAxis, WallConfig, WallGeometry, transverse_axes,
};
use super::schema::{
    DomainKind, DomainSpec, ObjectSpec, OrientationSpec, SceneFile, ShapeKind, ShapeSpec,
    UnitsSpec, WallKind, WallSpec,
};
use super::units::Units;
use super::walls::wall_mesh;
use crate::mesh::vec3::mat_vec;
use crate::mesh::{self, MeshError, TriMesh};

/// The largest icosphere subdivision level of a generated object.
pub const MAX_MESH_LEVEL: i64 = 6;

/// Smallest face area allowed in an OFF mesh, relative to its mean face area.
const OFF_MIN_AREA_RATIO: f64 = 1e-6;

/// Validates a parsed scene file. `origin` names the file in messages; relative OFF paths are resolved
/// against `base_dir`.
pub fn validate(file: SceneFile, origin: &Path, base_dir: &Path) -> Result<SceneConfig> {
    refuse_reserved(&file)?;
    let units = units(file.units.as_ref())?;
    let run = super::run::run_settings(
        file.flow.as_ref(),
        file.time.as_ref(),
        file.output.as_ref(),
        file.tolerance.as_ref(),
        &units,
    )?;
    let domain = domain(file.domain.as_ref(), &units)?;
    if file.objects.is_empty() && file.walls.is_empty() {
        return Err(ConfigError::conflict(
            "objects",
            "the scene has no objects and no walls; give at least one [[objects]] or [[walls]] entry",
        ));
    }
    let mut objects = Vec::with_capacity(file.objects.len());
    for (i, spec) in file.objects.iter().enumerate() {
        objects.push(object(i, spec, &units, base_dir)?);
    }
    let mut walls = Vec::with_capacity(file.walls.len());
    for (i, spec) in file.walls.iter().enumerate() {
        walls.push(wall(i, spec, &units, &domain)?);
    }
    unique_names(
        objects
            .iter()
            .enumerate()
            .map(|(i, o)| (format!("objects[{i}].name"), o.name.as_str()))
            .chain(
                walls
                    .iter()
                    .enumerate()
                    .map(|(i, w)| (format!("walls[{i}].name"), w.name.as_str())),
            ),
    )?;
    let scene = SceneConfig {
        origin: origin.to_path_buf(),
        units,
        domain,
        objects,
        walls,
        run,
    };
    check_placement(&scene)?;
    check_drive_periods(&scene)?;
    check_flow_domain(&scene)?;
    Ok(scene)
}

/// Free-space background flows need free space; the imposed mean velocity is a periodic box's.
fn check_flow_domain(scene: &SceneConfig) -> Result<()> {
    use super::run::FlowConfig;
    let Some(flow) = scene.run.flow else {
        return Ok(());
    };
    match (flow, scene.domain) {
        (
            FlowConfig::Shear { .. }
            | FlowConfig::Extensional { .. }
            | FlowConfig::Quadratic { .. },
            super::Domain::Periodic { .. },
        ) => Err(ConfigError::conflict(
            "flow.kind",
            "shear, extensional and quadratic flows are free-space background flows; a periodic box takes \
                 kind = \"mean_velocity\" (the imposed box average <u>, e.g. the pressure-driven flow through \
                 a channel) or \"none\" (a sheared periodic box needs Lees-Edwards conditions, which hemobim \
                 does not have)",
        )),
        (FlowConfig::MeanVelocity { .. }, super::Domain::FreeSpace) => Err(ConfigError::conflict(
            "flow.kind",
            "\"mean_velocity\" is the imposed box average of a periodic box; in free space use \"shear\", \
             \"extensional\", \"quadratic\" or \"none\"",
        )),
        _ => Ok(()),
    }
}

/// A bubble drive must be resolved by the time step: its period `1/f` may not be shorter than a fixed
/// `[time] dt_s` (the adaptive step resolves it by itself, see [`crate::scene::run`]).
fn check_drive_periods(scene: &SceneConfig) -> Result<()> {
    let Some(time) = scene.run.time else {
        return Ok(());
    };
    let super::run::TimeStep::Fixed(dt) = time.step else {
        return Ok(());
    };
    for (i, o) in scene.objects.iter().enumerate() {
        let Some(super::physics::ObjectPhysics::Bubble { drive, .. }) = &o.physics else {
            continue;
        };
        if let Some(f) = drive.frequency() {
            let period = 1.0 / f;
            if period < dt {
                let t0 = scene.units.time_s;
                return Err(ConfigError::invalid(
                    format!("objects[{i}].drive.frequency_hz"),
                    f / t0,
                    format!(
                        "the drive period 1/f = {:e} s is shorter than the time step time.dt_s = {:e} s, so \
                         the oscillation cannot be resolved; give dt_s at most a small fraction of the period \
                         (e.g. {:e} s for 32 steps per period) or use the adaptive step (no dt_s)",
                        period * t0,
                        dt * t0,
                        period * t0 / 32.0
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Refuses the top-level tables reserved for physics that later issues add.
fn refuse_reserved(file: &SceneFile) -> Result<()> {
    let reserved = [(
        "ultrasound",
        &file.ultrasound,
        "the ultrasound drive of bubbles",
        "remove the [ultrasound] table",
    )];
    for (field, value, what, hint) in reserved {
        if value.is_some() {
            return Err(ConfigError::not_implemented(field, what, hint));
        }
    }
    Ok(())
}

fn units(spec: Option<&UnitsSpec>) -> Result<Units> {
    let d = Units::default();
    match spec {
        None => Ok(d),
        Some(s) => Units::from_scene(
            s.length_um.unwrap_or(d.length_um()),
            s.viscosity_mpa_s.unwrap_or(d.viscosity_pa_s * 1e3),
            s.time_s.unwrap_or(d.time_s),
        ),
    }
}

/// The range of magnitudes allowed for lengths in micrometres and for scale factors: from 1 pm to 1 m,
/// so that areas and volumes of meshes (up to the cube of a length) stay far from overflow and underflow.
pub const MAGNITUDE_RANGE: (f64, f64) = (1e-6, 1e6);

/// A finite number in [`MAGNITUDE_RANGE`], or an error naming `field` with the unit.
fn positive(field: &str, value: f64, unit: &str) -> Result<f64> {
    let (lo, hi) = MAGNITUDE_RANGE;
    if !(value.is_finite() && value > 0.0) {
        Err(ConfigError::invalid(
            field,
            num(value),
            format!("must be a finite number > 0 ({unit})"),
        ))
    } else if !(lo..=hi).contains(&value) {
        Err(ConfigError::invalid(
            field,
            num(value),
            format!(
                "must lie in [{lo:e}, {hi:e}] ({unit}); lengths from 1 pm to 1 m are supported"
            ),
        ))
    } else {
        Ok(value)
    }
}

/// A finite coordinate of magnitude at most the largest supported length, or an error naming `field`.
fn coordinate(field: &str, x: f64, unit: &str) -> Result<f64> {
    let hi = MAGNITUDE_RANGE.1;
    if !x.is_finite() {
        Err(ConfigError::invalid(
            field,
            num(x),
            format!("must be a finite number ({unit})"),
        ))
    } else if x.abs() > hi {
        Err(ConfigError::invalid(
            field,
            num(x),
            format!("must lie in [-{hi:e}, {hi:e}] ({unit})"),
        ))
    } else {
        Ok(x)
    }
}

/// Finite components, or an error naming `field[k]`.
fn finite3(field: &str, v: [f64; 3], unit: &str) -> Result<[f64; 3]> {
    for (k, x) in v.iter().enumerate() {
        coordinate(&format!("{field}[{k}]"), *x, unit)?;
    }
    Ok(v)
}

fn domain(spec: Option<&DomainSpec>, units: &Units) -> Result<Domain> {
    let Some(spec) = spec else {
        return Err(ConfigError::conflict(
            "domain",
            "missing; give [domain] with kind = \"periodic\" and lengths = [L1, L2, L3] (micrometres), \
             or kind = \"free_space\"",
        ));
    };
    match (spec.kind, spec.lengths) {
        (DomainKind::Periodic, Some(lengths)) => {
            let mut l = [0.0; 3];
            for k in 0..3 {
                l[k] = units.length_from_um(positive(
                    &format!("domain.lengths[{k}]"),
                    lengths[k],
                    "a box edge length in micrometres",
                )?);
            }
            Ok(Domain::Periodic { lengths: l })
        }
        (DomainKind::Periodic, None) => Err(ConfigError::conflict(
            "domain.lengths",
            "required for kind = \"periodic\": the box edge lengths [L1, L2, L3] in micrometres",
        )),
        (DomainKind::FreeSpace, None) => Ok(Domain::FreeSpace),
        (DomainKind::FreeSpace, Some(_)) => Err(ConfigError::conflict(
            "domain.lengths",
            "not a parameter of kind = \"free_space\" (free space has no box); remove it or use kind = \"periodic\"",
        )),
    }
}

/// Checks a name for outputs: non-empty, letters, digits, `_` and `-` only.
fn checked_name(field: &str, name: &Option<String>, default: String) -> Result<String> {
    match name {
        None => Ok(default),
        Some(n) => {
            if !n.is_empty()
                && n.len() <= 64
                && n.chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            {
                Ok(n.clone())
            } else {
                Err(ConfigError::invalid(
                    field,
                    format!("{n:?}"),
                    "a name is 1 to 64 characters: ASCII letters, digits, `_` and `-` (it names output files)",
                ))
            }
        }
    }
}

fn unique_names<'a>(names: impl Iterator<Item = (String, &'a str)>) -> Result<()> {
    let mut seen: Vec<(String, &str)> = Vec::new();
    for (field, name) in names {
        if let Some((first, _)) = seen.iter().find(|(_, n)| *n == name) {
            return Err(ConfigError::conflict(
                field,
                format!("the name {name:?} is already used by {first}; names must be unique"),
            ));
        }
        seen.push((field, name));
    }
    Ok(())
}

fn object(i: usize, spec: &ObjectSpec, units: &Units, base_dir: &Path) -> Result<ObjectConfig> {
    let path = format!("objects[{i}]");
    let physics = super::physics::object_physics(&path, spec, units)?;
    let mesh_motion = super::physics::mesh_motion(&path, spec, physics.as_ref())?;
    let name = checked_name(&format!("{path}.name"), &spec.name, format!("object{i}"))?;
    let shape = shape(&format!("{path}.shape"), &spec.shape, units, base_dir)?;
    let elastic = matches!(
        physics,
        Some(
            super::physics::ObjectPhysics::RedBloodCell { .. }
                | super::physics::ObjectPhysics::Capsule { .. }
        )
    );
    if elastic
        && mesh_motion == crate::scene::mesh_motion::MeshMotion::NormalRelaxed
        && matches!(shape, Shape::OffFile { .. })
    {
        return Err(ConfigError::invalid(
            format!("{path}.mesh_motion"),
            "\"normal_relaxed\"",
            "an elastic membrane with an ALE mesh needs an analytic stress-free surface to keep its \
             material points on: shape kind \"sphere\", \"ellipsoid\", \"spheroid\" or \"discocyte\"; \
             a shape read from an OFF file has none, so use mesh_motion = \"material\"",
        ));
    }
    let level = match (&shape, &spec.mesh) {
        (Shape::OffFile { .. }, Some(_)) => {
            return Err(ConfigError::conflict(
                format!("{path}.mesh"),
                "not allowed for shape kind = \"off\": the file's mesh is used as it is; remove `mesh`",
            ));
        }
        (Shape::OffFile { .. }, None) => None,
        (_, None) => {
            return Err(ConfigError::conflict(
                format!("{path}.mesh.level"),
                format!(
                    "required for shape kind = \"{}\": the icosphere subdivision level 0..={MAX_MESH_LEVEL}",
                    shape.kind_name()
                ),
            ));
        }
        (_, Some(m)) => {
            if !(0..=MAX_MESH_LEVEL).contains(&m.level) {
                return Err(ConfigError::invalid(
                    format!("{path}.mesh.level"),
                    m.level,
                    format!(
                        "the icosphere subdivision level must be 0..={MAX_MESH_LEVEL} \
                         (12, 42, 162, 642, 2562, 10242 or 40962 vertices)"
                    ),
                ));
            }
            Some(m.level as u32)
        }
    };
    let scale = match spec.scale {
        None => 1.0,
        Some(s) => positive(&format!("{path}.scale"), s, "a dimensionless scale factor")?,
    };
    let rotation = orientation(&format!("{path}.orientation"), spec.orientation.as_ref())?;
    let position_um = finite3(&format!("{path}.position"), spec.position, "micrometres")?;
    let position = position_um.map(|x| units.length_from_um(x));

    let field_of_mesh = match shape {
        Shape::OffFile { .. } => format!("{path}.shape.file"),
        _ => format!("{path}.shape"),
    };
    let mesh_err = |source: MeshError| ConfigError::Mesh {
        field: field_of_mesh.clone(),
        source,
    };
    let mut m = build_shape(&shape, level, units).map_err(mesh_err)?;
    // Centre on the volume centroid, then scale, rotate and translate: `x' = position + R (s (x - c))`.
    let c = m.try_centroid().map_err(mesh_err)?;
    for v in &mut m.vertices {
        let local = [
            scale * (v[0] - c[0]),
            scale * (v[1] - c[1]),
            scale * (v[2] - c[2]),
        ];
        let r = mat_vec(rotation, local);
        *v = [r[0] + position[0], r[1] + position[1], r[2] + position[2]];
    }
    Ok(ObjectConfig {
        name,
        shape,
        level,
        position,
        rotation,
        scale,
        mesh: m,
        physics,
        mesh_motion,
    })
}

/// The parameters each shape kind takes.
fn shape_parameters(kind: ShapeKind) -> &'static [&'static str] {
    match kind {
        ShapeKind::Sphere | ShapeKind::Discocyte => &["radius"],
        ShapeKind::Ellipsoid => &["semi_axes"],
        ShapeKind::Spheroid => &["equatorial", "polar"],
        ShapeKind::Off => &["file"],
    }
}

fn shape(path: &str, spec: &ShapeSpec, units: &Units, base_dir: &Path) -> Result<Shape> {
    let allowed = shape_parameters(spec.kind);
    let given = [
        ("radius", spec.radius.is_some()),
        ("semi_axes", spec.semi_axes.is_some()),
        ("equatorial", spec.equatorial.is_some()),
        ("polar", spec.polar.is_some()),
        ("file", spec.file.is_some()),
    ];
    let list = allowed.join(", ");
    // Parameters of another kind first (the likelier mistake), then missing ones.
    for (name, present) in given {
        if present && !allowed.contains(&name) {
            return Err(ConfigError::conflict(
                format!("{path}.{name}"),
                format!(
                    "not a parameter of kind = \"{}\" (its parameters: {list})",
                    spec.kind.name()
                ),
            ));
        }
    }
    for (name, present) in given {
        if !present && allowed.contains(&name) {
            return Err(ConfigError::conflict(
                format!("{path}.{name}"),
                format!(
                    "required for kind = \"{}\" (its parameters: {list})",
                    spec.kind.name()
                ),
            ));
        }
    }
    let len = |name: &str, v: Option<f64>| -> Result<f64> {
        let v = v.unwrap_or(f64::NAN);
        Ok(units.length_from_um(positive(
            &format!("{path}.{name}"),
            v,
            "a length in micrometres",
        )?))
    };
    Ok(match spec.kind {
        ShapeKind::Sphere => Shape::Sphere {
            radius: len("radius", spec.radius)?,
        },
        ShapeKind::Discocyte => Shape::Discocyte {
            radius: len("radius", spec.radius)?,
        },
        ShapeKind::Spheroid => Shape::Spheroid {
            equatorial: len("equatorial", spec.equatorial)?,
            polar: len("polar", spec.polar)?,
        },
        ShapeKind::Ellipsoid => {
            let a = spec.semi_axes.unwrap_or([f64::NAN; 3]);
            let mut s = [0.0; 3];
            for k in 0..3 {
                s[k] = len(&format!("semi_axes[{k}]"), Some(a[k]))?;
            }
            Shape::Ellipsoid { semi_axes: s }
        }
        ShapeKind::Off => {
            let file = spec.file.clone().unwrap_or_default();
            let resolved = if file.is_absolute() {
                file
            } else {
                base_dir.join(file)
            };
            if !resolved.is_file() {
                return Err(ConfigError::invalid(
                    format!("{path}.file"),
                    resolved.display(),
                    "no such file: give the path of an OFF mesh file, relative to the scene file's folder",
                ));
            }
            Shape::OffFile { path: resolved }
        }
    })
}

/// The shape's mesh centred near the origin, in internal units.
fn build_shape(shape: &Shape, level: Option<u32>, units: &Units) -> mesh::Result<TriMesh> {
    let level = level.unwrap_or(0);
    match shape {
        Shape::Sphere { radius } => mesh::icosphere(level, *radius),
        Shape::Ellipsoid { semi_axes } => mesh::ellipsoid(level, *semi_axes),
        Shape::Spheroid { equatorial, polar } => mesh::spheroid(level, *equatorial, *polar),
        Shape::Discocyte { radius } => mesh::discocyte(level, *radius),
        Shape::OffFile { path } => {
            let mut m = mesh::read_off(path)?;
            m.check_closed_manifold()?;
            m.check_orientation()?;
            m.check_nondegenerate(OFF_MIN_AREA_RATIO)?;
            let s = units.length_from_um(1.0);
            for v in &mut m.vertices {
                *v = v.map(|x| x * s);
            }
            Ok(m)
        }
    }
}

/// The rotation matrix of an orientation table (see [`super::schema::OrientationSpec`]).
fn orientation(path: &str, spec: Option<&OrientationSpec>) -> Result<[[f64; 3]; 3]> {
    let identity = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let Some(spec) = spec else {
        return Ok(identity);
    };
    let rotation = match (spec.axis, spec.angle_deg, spec.euler_zyz_deg) {
        (Some(axis), Some(angle), None) => {
            let axis = finite3(&format!("{path}.axis"), axis, "a direction")?;
            let angle = finite_angle(&format!("{path}.angle_deg"), angle)?;
            let Some(unit) = Unit::try_new(Vector3::from(axis), 1e-300) else {
                return Err(ConfigError::invalid(
                    format!("{path}.axis"),
                    format!("{axis:?}"),
                    "the rotation axis must be a nonzero vector",
                ));
            };
            Rotation3::from_axis_angle(&unit, angle.to_radians())
        }
        (None, None, Some(e)) => {
            let mut a = [0.0; 3];
            for k in 0..3 {
                a[k] = finite_angle(&format!("{path}.euler_zyz_deg[{k}]"), e[k])?.to_radians();
            }
            Rotation3::from_axis_angle(&Vector3::z_axis(), a[0])
                * Rotation3::from_axis_angle(&Vector3::y_axis(), a[1])
                * Rotation3::from_axis_angle(&Vector3::z_axis(), a[2])
        }
        (None, None, None) => return Ok(identity),
        (Some(_), None, None) => {
            return Err(ConfigError::conflict(
                format!("{path}.angle_deg"),
                "required with `axis`: the rotation angle in degrees",
            ));
        }
        (None, Some(_), None) => {
            return Err(ConfigError::conflict(
                format!("{path}.axis"),
                "required with `angle_deg`: the rotation axis [x, y, z]",
            ));
        }
        (_, _, Some(_)) => {
            return Err(ConfigError::conflict(
                format!("{path}.euler_zyz_deg"),
                "give either `axis` with `angle_deg`, or `euler_zyz_deg`, not both",
            ));
        }
    };
    let m = rotation.matrix();
    Ok([0, 1, 2].map(|i| [0, 1, 2].map(|j| m[(i, j)])))
}

fn finite_angle(field: &str, angle: f64) -> Result<f64> {
    if angle.is_finite() {
        Ok(angle)
    } else {
        Err(ConfigError::invalid(
            field,
            angle,
            "must be a finite angle in degrees",
        ))
    }
}

fn wall(i: usize, spec: &WallSpec, units: &Units, domain: &Domain) -> Result<WallConfig> {
    let path = format!("walls[{i}]");
    if spec.velocity.is_some() {
        return Err(ConfigError::not_implemented(
            format!("{path}.velocity"),
            "a prescribed wall velocity",
            "remove `velocity`: walls are geometry only for now",
        ));
    }
    let name = checked_name(&format!("{path}.name"), &spec.name, format!("wall{i}"))?;
    let kind = spec.kind.name();
    let refuse = |field: &str, present: bool| -> Result<()> {
        if present {
            Err(ConfigError::conflict(
                format!("{path}.{field}"),
                format!(
                    "not a parameter of kind = \"{kind}\" (its parameters: {})",
                    match spec.kind {
                        WallKind::Plane => "normal, offset, size, centre, edge_length",
                        WallKind::Channel => "axis, size, centre, edge_length",
                    }
                ),
            ))
        } else {
            Ok(())
        }
    };
    let edge_length = units.length_from_um(positive(
        &format!("{path}.edge_length"),
        spec.edge_length,
        "a target edge length in micrometres",
    )?);
    let lengths = domain.lengths();
    let pair = |field: &str, v: [f64; 2]| -> Result<[f64; 2]> {
        let mut out = [0.0; 2];
        for k in 0..2 {
            coordinate(&format!("{path}.{field}[{k}]"), v[k], "micrometres")?;
            out[k] = units.length_from_um(v[k]);
        }
        Ok(out)
    };
    let sizes = |v: [f64; 2]| -> Result<[f64; 2]> {
        let mut out = [0.0; 2];
        for k in 0..2 {
            out[k] = units.length_from_um(positive(
                &format!("{path}.size[{k}]"),
                v[k],
                "a length in micrometres",
            )?);
        }
        Ok(out)
    };
    let box_centre = |axes: [usize; 2], field: &str| -> Result<[f64; 2]> {
        match lengths {
            Some(l) => Ok([0.5 * l[axes[0]], 0.5 * l[axes[1]]]),
            None => Err(ConfigError::conflict(
                format!("{path}.{field}"),
                "required in free space (there is no box to centre on)",
            )),
        }
    };
    let geometry = match spec.kind {
        WallKind::Channel => {
            refuse("normal", spec.normal.is_some())?;
            refuse("offset", spec.offset.is_some())?;
            let Some(axis) = spec.axis else {
                return Err(ConfigError::conflict(
                    format!("{path}.axis"),
                    "required for kind = \"channel\": the duct axis \"x\", \"y\" or \"z\"",
                ));
            };
            let axis = axis.index();
            let Some(size) = spec.size else {
                return Err(ConfigError::conflict(
                    format!("{path}.size"),
                    "required for kind = \"channel\": the inner cross-section [w1, w2] in micrometres \
                     along the two axes other than `axis`, in the order x, y, z",
                ));
            };
            let size = sizes(size)?;
            let axes = transverse_axes(axis);
            let centre = match spec.centre {
                Some(c) => pair("centre", c)?,
                None => box_centre(axes, "centre")?,
            };
            WallGeometry::Channel {
                axis,
                size,
                centre,
                edge_length,
            }
        }
        WallKind::Plane => {
            refuse("axis", spec.axis.is_some())?;
            let Some(normal) = spec.normal else {
                return Err(ConfigError::conflict(
                    format!("{path}.normal"),
                    "required for kind = \"plane\": the direction of the wall's normal (into the fluid), \
                     \"+x\", \"-x\", \"+y\", \"-y\", \"+z\" or \"-z\"",
                ));
            };
            let (axis, positive) = normal.split();
            let normal = SignedAxis { axis, positive };
            let Some(offset) = spec.offset else {
                return Err(ConfigError::conflict(
                    format!("{path}.offset"),
                    "required for kind = \"plane\": the plane's coordinate along `normal` in micrometres",
                ));
            };
            coordinate(&format!("{path}.offset"), offset, "micrometres")?;
            let offset = units.length_from_um(offset);
            let axes = transverse_axes(normal.axis);
            let (size, spans_period) = match (spec.size, lengths) {
                (Some(s), _) => {
                    let s = sizes(s)?;
                    let spans = lengths.is_some_and(|l| {
                        (0..2).all(|k| (s[k] - l[axes[k]]).abs() <= 1e-12 * l[axes[k]])
                    });
                    (s, spans)
                }
                (None, Some(l)) => ([l[axes[0]], l[axes[1]]], true),
                (None, None) => {
                    return Err(ConfigError::conflict(
                        format!("{path}.size"),
                        "required in free space: the patch extent along the two in-plane axes in micrometres",
                    ));
                }
            };
            let centre = match spec.centre {
                Some(c) => pair("centre", c)?,
                None => box_centre(axes, "centre")?,
            };
            WallGeometry::Plane {
                normal,
                offset,
                size,
                centre,
                spans_period,
                edge_length,
            }
        }
    };
    let mesh = wall_mesh(&path, &geometry, domain, units)?;
    Ok(WallConfig {
        name,
        geometry,
        mesh,
    })
}
