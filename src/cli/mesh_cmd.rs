//! `hemobim mesh SCENE --out DIR`: writes the initial mesh of every object and wall as VTK PolyData with
//! a ParaView collection, and prints quality figures.

use std::fmt::Write as _;
use std::path::Path;

use super::check::{describe_shape, describe_wall};
use super::{CliError, MeshArgs, Result};
use crate::config::{SceneConfig, load_scene};
use crate::io::pvd::{PvdDataSet, write_pvd_parts};
use crate::io::vtk::{Field, VtpEncoding, write_vtp_encoded};
use crate::mesh::TriMesh;

/// Name of the collection file written into the output folder.
pub const COLLECTION_FILE: &str = "scene.pvd";

/// Validates the scene, writes `DIR/<name>.vtp` per object and wall and `DIR/scene.pvd`, and prints a
/// quality table.
pub fn run(args: &MeshArgs) -> Result<()> {
    let scene = load_scene(&args.scene)?;
    let encoding = if args.binary {
        VtpEncoding::Base64
    } else {
        VtpEncoding::Ascii
    };
    let report = write_meshes(&scene, &args.out, encoding)?;
    print!("{report}");
    Ok(())
}

fn output_error(path: &Path) -> impl Fn(std::io::Error) -> CliError + '_ {
    move |source| CliError::Output {
        path: path.to_path_buf(),
        source,
    }
}

/// The mesh in micrometres, with its vertex normals (unit, outward for objects and into the fluid for
/// walls) and Meyer mixed areas (um^2) as point data.
fn write_part(
    scene: &SceneConfig,
    mesh: &TriMesh,
    path: &Path,
    encoding: VtpEncoding,
) -> Result<()> {
    let l0 = scene.units.length_to_um(1.0);
    let mut physical = mesh.clone();
    for v in &mut physical.vertices {
        *v = v.map(|x| x * l0);
    }
    let normals = physical.vertex_normals();
    let areas = physical.mixed_areas();
    write_vtp_encoded(
        path,
        &physical,
        &[
            ("normal", Field::Vector(&normals)),
            ("mixed_area_um2", Field::Scalar(&areas)),
        ],
        &[],
        encoding,
    )
    .map_err(output_error(path))
}

/// Writes every part (in `encoding`) and the collection into `out`; returns the printed report.
pub fn write_meshes(scene: &SceneConfig, out: &Path, encoding: VtpEncoding) -> Result<String> {
    std::fs::create_dir_all(out).map_err(output_error(out))?;
    let mut datasets = Vec::new();
    let mut report = String::new();
    let l0 = scene.units.length_to_um(1.0);
    // Writing to a String cannot fail.
    let _ = writeln!(
        report,
        "{:<16} {:>8} {:>8} {:>9} {:>9} {:>10} {:>10} {:>10}  shape",
        "part", "vertices", "faces", "min_angle", "max_angle", "edge_ratio", "min_edge", "max_edge"
    );
    let _ = writeln!(
        report,
        "{:<16} {:>8} {:>8} {:>9} {:>9} {:>10} {:>10} {:>10}",
        "", "", "", "deg", "deg", "", "um", "um"
    );
    let parts = scene
        .objects
        .iter()
        .map(|o| (&o.name, &o.mesh, describe_shape(scene, &o.shape)))
        .chain(
            scene
                .walls
                .iter()
                .map(|w| (&w.name, &w.mesh, describe_wall(scene, &w.geometry))),
        );
    for (part, (name, mesh, description)) in parts.enumerate() {
        let file = format!("{name}.vtp");
        write_part(scene, mesh, &out.join(&file), encoding)?;
        let q = mesh.quality();
        let _ = writeln!(
            report,
            "{:<16} {:>8} {:>8} {:>9.2} {:>9.2} {:>10.3} {:>10.4} {:>10.4}  {description}",
            name,
            mesh.n_vertices(),
            mesh.n_faces(),
            q.min_angle_deg,
            q.max_angle_deg,
            q.edge_length_ratio,
            q.min_edge * l0,
            q.max_edge * l0
        );
        datasets.push(PvdDataSet {
            time: 0.0,
            part,
            name: name.clone(),
            file,
        });
    }
    let pvd = out.join(COLLECTION_FILE);
    write_pvd_parts(&pvd, &datasets).map_err(output_error(&pvd))?;
    let _ = writeln!(
        report,
        "wrote {} parts (coordinates in micrometres) and {}; open the .pvd in ParaView",
        datasets.len(),
        pvd.display()
    );
    Ok(report)
}
