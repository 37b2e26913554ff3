//! `hemobim render SCENE.pvd`: a picture (SVG) of one frame of a run's output, read back from the `.pvd`
//! collection and its `.vtp` files, coloured by a point field (see [`crate::io::render`]).

use std::path::PathBuf;

use clap::Args;

use super::{CliError, Result};
use crate::io::render::{PartStyle, RenderPart, View, render_svg};
use crate::io::vtp_read::{VtpReadError, VtpSurface, read_pvd, read_vtp};

/// Arguments of `render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The collection file of a run or of `hemobim mesh` (scene.pvd).
    pub pvd: PathBuf,
    /// The frame time to draw (the collection's unit, seconds for `hemobim run`); the nearest frame is
    /// taken. Default: the last frame.
    #[arg(long, value_name = "T")]
    pub time: Option<f64>,
    /// Point field to colour the objects by (a scalar, or the norm of a vector field such as velocity).
    /// Default: a uniform colour.
    #[arg(long, value_name = "NAME")]
    pub field: Option<String>,
    /// The SVG file to write. Default: the collection's name with .svg, next to it.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Camera azimuth and elevation in degrees.
    #[arg(long, value_name = "AZ,EL", allow_hyphen_values = true, value_delimiter = ',', default_values_t = [-60.0, 25.0])]
    pub view: Vec<f64>,
    /// Picture width and height in pixels.
    #[arg(long, value_name = "W,H", value_delimiter = ',', default_values_t = [900, 600])]
    pub size: Vec<u32>,
}

fn input(e: VtpReadError) -> CliError {
    CliError::BadArgument(e.to_string())
}

/// Reads the chosen frame, draws it and writes the SVG; prints the file written.
pub fn run(args: &RenderArgs) -> Result<()> {
    if args.view.len() != 2 {
        return Err(CliError::BadArgument(format!(
            "--view {:?}: give two numbers AZ,EL (degrees)",
            args.view
        )));
    }
    if args.size.len() != 2 {
        return Err(CliError::BadArgument(format!(
            "--size {:?}: give two numbers W,H (pixels)",
            args.size
        )));
    }
    let entries = read_pvd(&args.pvd).map_err(input)?;
    let time = match args.time {
        None => entries
            .iter()
            .map(|e| e.time)
            .fold(f64::NEG_INFINITY, f64::max),
        Some(t) if t.is_finite() => entries
            .iter()
            .map(|e| e.time)
            .min_by(|a, b| (a - t).abs().total_cmp(&(b - t).abs()))
            .unwrap_or(t),
        Some(t) => {
            return Err(CliError::BadArgument(format!(
                "--time {t}: must be a finite frame time"
            )));
        }
    };
    let mut surfaces: Vec<(VtpSurface, PartStyle)> = Vec::new();
    for e in entries.iter().filter(|e| e.time == time) {
        let s = read_vtp(&e.file).map_err(input)?;
        let style = if s.mesh.check_closed_manifold().is_ok() {
            PartStyle::Object
        } else {
            PartStyle::Wall
        };
        surfaces.push((s, style));
    }
    let values: Vec<Option<Vec<f64>>> = surfaces
        .iter()
        .map(|(s, style)| match (&args.field, style) {
            (Some(name), PartStyle::Object) => s.scalar_or_norm(name),
            _ => None,
        })
        .collect();
    if let Some(name) = &args.field
        && values.iter().all(Option::is_none)
    {
        let mut known: Vec<String> = surfaces
            .iter()
            .filter(|(_, style)| *style == PartStyle::Object)
            .flat_map(|(s, _)| s.field_names())
            .collect();
        known.sort();
        known.dedup();
        let known = known.join(", ");
        return Err(CliError::BadArgument(format!(
            "--field {name}: no object of the frame at t = {time} has it; fields: {known}"
        )));
    }
    let parts: Vec<RenderPart> = surfaces
        .iter()
        .zip(&values)
        .map(|((s, style), v)| RenderPart {
            mesh: &s.mesh,
            values: v.as_deref(),
            style: *style,
        })
        .collect();
    let view = View {
        azimuth_deg: args.view[0],
        elevation_deg: args.view[1],
        width: args.size[0],
        height: args.size[1],
        title: format!(
            "{}  t = {time:.4e}",
            args.pvd
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        ),
        field: args.field.clone().unwrap_or_default(),
    };
    let svg = render_svg(&parts, &view).map_err(|e| CliError::BadArgument(e.to_string()))?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.pvd.with_extension("svg"));
    std::fs::write(&out, svg).map_err(|source| CliError::Output {
        path: out.clone(),
        source,
    })?;
    println!("{}: {} parts at t = {time:e}", out.display(), parts.len());
    Ok(())
}
