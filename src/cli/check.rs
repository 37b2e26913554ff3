//! `hemobim check SCENE`: validates a scene and prints what it contains and what would be computed.

use std::fmt::Write as _;

use super::{Result, SceneArgs};
use crate::config::error::num;
use crate::config::{Domain, SceneConfig, Shape, WallGeometry, load_scene};

/// Validates the scene of `args` and prints its summary to standard output.
pub fn run(args: &SceneArgs) -> Result<()> {
    let scene = load_scene(&args.scene)?;
    print!("{}", summary(&scene));
    Ok(())
}

/// A length in micrometres to six significant digits, compactly (`3.91`, `1e-6`).
fn um(scene: &SceneConfig, x: f64) -> String {
    let rounded: f64 = format!("{:.5e}", scene.units.length_to_um(x))
        .parse()
        .unwrap_or(f64::NAN);
    num(rounded)
}

fn um3(scene: &SceneConfig, v: [f64; 3]) -> String {
    format!(
        "[{}, {}, {}]",
        um(scene, v[0]),
        um(scene, v[1]),
        um(scene, v[2])
    )
}

/// The shape and its parameters in micrometres.
pub fn describe_shape(scene: &SceneConfig, shape: &Shape) -> String {
    match shape {
        Shape::Sphere { radius } => format!("sphere radius {} um", um(scene, *radius)),
        Shape::Ellipsoid { semi_axes } => {
            format!("ellipsoid semi-axes {} um", um3(scene, *semi_axes))
        }
        Shape::Spheroid { equatorial, polar } => format!(
            "spheroid equatorial {} um, polar {} um",
            um(scene, *equatorial),
            um(scene, *polar)
        ),
        Shape::Discocyte { radius } => {
            format!("Evans-Fung discocyte radius {} um", um(scene, *radius))
        }
        Shape::OffFile { path } => format!("OFF mesh {}", path.display()),
    }
}

/// The wall geometry in micrometres.
pub fn describe_wall(scene: &SceneConfig, g: &WallGeometry) -> String {
    const AXES: [&str; 3] = ["x", "y", "z"];
    match g {
        WallGeometry::Channel {
            axis,
            size,
            centre,
            edge_length,
        } => format!(
            "channel along {}, cross-section {} x {} um centred at [{}, {}] um, edge {} um",
            AXES[*axis],
            um(scene, size[0]),
            um(scene, size[1]),
            um(scene, centre[0]),
            um(scene, centre[1]),
            um(scene, *edge_length)
        ),
        WallGeometry::Plane {
            normal,
            offset,
            size,
            centre,
            spans_period,
            edge_length,
        } => format!(
            "plane {} = {} um, normal {}, {} {} x {} um centred at [{}, {}] um, edge {} um",
            AXES[normal.axis],
            um(scene, *offset),
            normal.name(),
            if *spans_period {
                "spanning the box,"
            } else {
                "patch"
            },
            um(scene, size[0]),
            um(scene, size[1]),
            um(scene, centre[0]),
            um(scene, centre[1]),
            um(scene, *edge_length)
        ),
    }
}

/// The text that `hemobim check` prints.
pub fn summary(scene: &SceneConfig) -> String {
    let mut s = String::new();
    let u = &scene.units;
    let l3 = u.length_to_um(1.0).powi(3);
    // Writing to a String cannot fail.
    let _ = writeln!(s, "scene {}: valid", scene.origin.display());
    let _ = writeln!(
        s,
        "units: L0 = {} um, mu0 = {} mPa s, T0 = {} s (internal quantities are divided by these scales)",
        u.length_um(),
        u.viscosity_pa_s * 1e3,
        u.time_s
    );
    let box_volume = match scene.domain {
        Domain::FreeSpace => {
            let _ = writeln!(s, "domain: free space");
            None
        }
        Domain::Periodic { lengths } => {
            let v = lengths[0] * lengths[1] * lengths[2];
            let _ = writeln!(
                s,
                "domain: periodic box {} x {} x {} um (volume {:.1} um^3)",
                um(scene, lengths[0]),
                um(scene, lengths[1]),
                um(scene, lengths[2]),
                v * l3
            );
            Some(v)
        }
    };
    let _ = writeln!(s, "objects: {}", scene.objects.len());
    let mut n_object_vertices = 0;
    let mut object_volume = 0.0;
    for (i, o) in scene.objects.iter().enumerate() {
        let m = &o.mesh;
        n_object_vertices += m.n_vertices();
        object_volume += m.volume();
        let level = o
            .level
            .map_or(String::from("from file"), |l| format!("level {l}"));
        let _ = writeln!(
            s,
            "  [{i}] {}: {}, scale {}, {level}: {} vertices, {} faces; area {:.3} um^2, volume {:.3} um^3, \
             centroid {} um",
            o.name,
            describe_shape(scene, &o.shape),
            o.scale,
            m.n_vertices(),
            m.n_faces(),
            m.area() * u.length_to_um(1.0).powi(2),
            m.volume() * l3,
            um3(scene, o.position),
        );
    }
    let _ = writeln!(s, "walls: {}", scene.walls.len());
    let mut n_wall_vertices = 0;
    for (i, w) in scene.walls.iter().enumerate() {
        n_wall_vertices += w.mesh.n_vertices();
        let _ = writeln!(
            s,
            "  [{i}] {}: {}: {} vertices, {} faces",
            w.name,
            describe_wall(scene, &w.geometry),
            w.mesh.n_vertices(),
            w.mesh.n_faces()
        );
    }
    let _ = writeln!(
        s,
        "total: {} object vertices, {} wall vertices",
        n_object_vertices, n_wall_vertices
    );
    if let Some(v) = box_volume {
        let _ = writeln!(
            s,
            "volume fraction of the objects in the box: {:.3} %",
            100.0 * object_volume / v
        );
    }
    let _ = writeln!(s, "{}", would_compute(scene));
    s
}

/// What `hemobim run` would compute for this scene, in one line, from the run's own plan
/// ([`crate::scene::run::RunPlan`]): the physics of each object, the flow, the backend, the solver path and
/// the mesh motion of each object; or that the scene is geometry only.
fn would_compute(scene: &SceneConfig) -> String {
    let physics: Vec<_> = scene
        .objects
        .iter()
        .filter_map(|o| o.physics.as_ref())
        .collect();
    if physics.is_empty() {
        return format!(
            "would compute: the initial meshes only (no object has physics, so `hemobim run` has nothing \
             to move); `hemobim mesh {} --out DIR` writes them for ParaView.",
            scene.origin.display()
        );
    }
    let mut kinds: Vec<&str> = physics.iter().map(|p| p.type_name()).collect();
    kinds.sort_unstable();
    kinds.dedup();
    let plan = match crate::scene::run::RunPlan::of(scene) {
        Ok(p) => p,
        Err(e) => return format!("would compute: nothing; `hemobim run` refuses the scene: {e}"),
    };
    let motions: Vec<String> = scene
        .objects
        .iter()
        .zip(&plan.mesh_motion)
        .filter(|(o, _)| o.physics.is_some())
        .map(|(o, m)| format!("{} {}", o.name, m.name()))
        .collect();
    format!(
        "would compute: `hemobim run` with {} object(s) with physics ({}), {}; backend: {}; {}; vertices: {}.",
        physics.len(),
        kinds.join(", "),
        plan.flow,
        plan.backend,
        if plan.explicit {
            "explicit velocity (every viscosity ratio is 1, no walls, bubbles or rigid particles; no GMRES)"
        } else {
            "a GMRES solve of eq. (3.5) per velocity evaluation"
        },
        motions.join(", ")
    )
}
