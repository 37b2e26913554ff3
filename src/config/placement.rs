//! Placement checks of a scene: objects in the box, no object overlapping another, its own periodic
//! images or a wall, objects inside the channels, walls not crossing each other.
//!
//! In a periodic box an object may cross the box faces (its periodic images fill in), but its volume
//! centroid must lie in `[0, L1) x [0, L2) x [0, L3)`. Overlap tests are exact on the meshes (see
//! [`super::overlap`]) and cover all 26 neighbouring images: with every centroid in the box and every
//! object smaller than the box, no farther image can reach.

use super::error::{ConfigError, Result};
use super::overlap::{MeshIndex, Overlap, closed_overlap};
use super::scene::{Domain, SceneConfig, WallGeometry, transverse_axes};
use super::units::Units;

/// The image shifts to test, the zero shift first: the 27 combinations of `{-1, 0, 1}` periods in a
/// periodic box, only the zero shift in free space.
fn image_shifts(domain: &Domain) -> Vec<[f64; 3]> {
    match domain {
        Domain::FreeSpace => vec![[0.0; 3]],
        Domain::Periodic { lengths } => {
            let mut shifts = vec![[0.0; 3]];
            for i in -1..=1 {
                for j in -1..=1 {
                    for k in -1..=1 {
                        if (i, j, k) == (0, 0, 0) {
                            continue;
                        }
                        shifts.push([
                            f64::from(i) * lengths[0],
                            f64::from(j) * lengths[1],
                            f64::from(k) * lengths[2],
                        ]);
                    }
                }
            }
            shifts
        }
    }
}

fn um3(units: &Units, v: [f64; 3]) -> String {
    let u = v.map(|x| units.length_to_um(x));
    format!("[{}, {}, {}]", u[0], u[1], u[2])
}

fn describe_shift(units: &Units, s: [f64; 3]) -> String {
    if s == [0.0; 3] {
        String::new()
    } else {
        format!(" (its periodic image shifted by {} um)", um3(units, s))
    }
}

/// Runs every placement check of the module docs.
pub fn check_placement(scene: &SceneConfig) -> Result<()> {
    let units = &scene.units;
    let shifts = image_shifts(&scene.domain);
    if let Domain::Periodic { lengths } = scene.domain {
        for (i, o) in scene.objects.iter().enumerate() {
            if (0..3).any(|k| !(0.0..lengths[k]).contains(&o.position[k])) {
                return Err(ConfigError::invalid(
                    format!("objects[{i}].position"),
                    um3(units, o.position),
                    format!(
                        "the centroid of objects[{i}] ({:?}) is outside the periodic box; it must lie in \
                         [0, {}) x [0, {}) x [0, {}) um",
                        o.name,
                        units.length_to_um(lengths[0]),
                        units.length_to_um(lengths[1]),
                        units.length_to_um(lengths[2])
                    ),
                ));
            }
        }
    }
    let objects: Vec<MeshIndex<'_>> = scene
        .objects
        .iter()
        .map(|o| MeshIndex::new(&o.mesh))
        .collect();
    // An object and its own periodic images.
    for (i, a) in objects.iter().enumerate() {
        for s in shifts.iter().filter(|s| **s != [0.0; 3]) {
            if closed_overlap(a, a, *s).is_some() {
                let b = a.bbox();
                return Err(ConfigError::conflict(
                    format!("objects[{i}]"),
                    format!(
                        "{:?} overlaps its own periodic image shifted by {} um: the object (extent {} um) \
                         does not fit in the box; make the box larger or the object smaller",
                        scene.objects[i].name,
                        um3(units, *s),
                        um3(units, [0, 1, 2].map(|k| b.hi[k] - b.lo[k]))
                    ),
                ));
            }
        }
    }
    // Pairs of objects, with images.
    for i in 0..objects.len() {
        for j in i + 1..objects.len() {
            for s in &shifts {
                if let Some(how) = closed_overlap(&objects[i], &objects[j], *s) {
                    let (a, b) = (&scene.objects[i].name, &scene.objects[j].name);
                    let relation = match how {
                        Overlap::SurfacesMeet => "their surfaces cross or touch",
                        Overlap::FirstInsideSecond => "the first lies inside the second",
                        Overlap::SecondInsideFirst => "the second lies inside the first",
                    };
                    return Err(ConfigError::conflict(
                        format!("objects[{j}]"),
                        format!(
                            "objects[{i}] ({a:?}) and objects[{j}] ({b:?}){} overlap: {relation}; move them \
                             apart (positions are volume centroids in micrometres)",
                            describe_shift(units, *s)
                        ),
                    ));
                }
            }
        }
    }
    let walls: Vec<MeshIndex<'_>> = scene
        .walls
        .iter()
        .map(|w| MeshIndex::new(&w.mesh))
        .collect();
    // Objects against walls: inside every channel, surfaces apart, no wall inside an object.
    for (i, o) in scene.objects.iter().enumerate() {
        for (j, w) in scene.walls.iter().enumerate() {
            if let WallGeometry::Channel {
                axis, size, centre, ..
            } = w.geometry
            {
                let axes = transverse_axes(axis);
                let inside =
                    (0..2).all(|k| (o.position[axes[k]] - centre[k]).abs() < 0.5 * size[k]);
                if !inside {
                    return Err(ConfigError::conflict(
                        format!("objects[{i}].position"),
                        format!(
                            "objects[{i}] ({:?}) at {} um lies outside the channel walls[{j}] ({:?}); objects \
                             must be inside the duct",
                            o.name,
                            um3(units, o.position),
                            w.name
                        ),
                    ));
                }
            }
            for s in &shifts {
                if walls[j].surfaces_meet(&objects[i], *s) {
                    return Err(ConfigError::conflict(
                        format!("objects[{i}]"),
                        format!(
                            "objects[{i}] ({:?}){} crosses or touches the wall walls[{j}] ({:?}); move it away \
                             from the wall",
                            o.name,
                            describe_shift(units, *s),
                            w.name
                        ),
                    ));
                }
                if let Some(&v) = w.mesh.vertices.first() {
                    let p = [v[0] - s[0], v[1] - s[1], v[2] - s[2]];
                    if objects[i].encloses(p) {
                        return Err(ConfigError::conflict(
                            format!("walls[{j}]"),
                            format!(
                                "the wall walls[{j}] ({:?}) lies inside objects[{i}] ({:?}){}",
                                w.name,
                                o.name,
                                describe_shift(units, *s)
                            ),
                        ));
                    }
                }
            }
        }
    }
    // Walls against each other: distinct walls may neither cross nor touch.
    for i in 0..walls.len() {
        for j in i + 1..walls.len() {
            for s in &shifts {
                if walls[i].surfaces_meet(&walls[j], *s) {
                    return Err(ConfigError::conflict(
                        format!("walls[{j}]"),
                        format!(
                            "walls[{i}] ({:?}) and walls[{j}] ({:?}){} cross or touch each other; walls must be apart",
                            scene.walls[i].name,
                            scene.walls[j].name,
                            describe_shift(units, *s)
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}
