//! Frames of a run in one HDF5 file with an XDMF 3 sidecar (feature `hdf5`), instead of one `.vtp` file per
//! object and frame: readable by h5py and, through the sidecar, by ParaView as a time series.
//!
//! # Layout (format `hemobim-frames`, version [`FORMAT_VERSION`])
//!
//! ```text
//! /                                   attributes: format = "hemobim-frames", format_version = 1 (u32),
//!                                     and the caller's string attributes (hemobim run: units, scene)
//! /time                               f64 (n_frames,), extendible: the time of each frame
//! /objects/<name>/                    one group per object; attribute part_index (u64), its order
//! /objects/<name>/connectivity        i64 (n_triangles, 3), 0-based vertex indices, written once
//! /objects/<name>/frames/<k>/         k = 000000, 000001, ... the frame index (six digits or more)
//!                       positions     f64 (n_vertices, 3)
//!                       <field>       f64 (n_vertices, 3) or (n_vertices,): the point fields
//!                       connectivity  only if the triangles differ from the last ones written
//! ```
//!
//! All values are written bit for bit as given (no compression, no conversion). The sidecar `<stem>.xmf`
//! beside the file lists, for every frame, every object's mesh and fields ([`super::xdmf`]); it names the HDF5
//! file by its bare file name, so the folder can be moved. Fields are listed in alphabetical order and parts
//! in the order they first appeared.
//!
//! # Appending and resuming
//!
//! [`FrameFile::create`] starts a new file (replacing one that exists). [`FrameFile::write_frame`] opens the
//! file, writes the frame's datasets, extends `/time` last, flushes and closes the file, then rewrites the
//! sidecar atomically, so between frames the file is closed and consistent: h5py can read it while a run
//! goes on, and a run killed mid-frame leaves at most an unlisted partial frame group, which the next write
//! or resume removes. A frame belongs to the file once its time is in `/time`.
//!
//! [`FrameFile::resume`] reopens a file for a run resumed from a checkpoint at time `t_max`: frames after
//! `t_max` (written by the interrupted run after its checkpoint) are deleted, `/time` is shortened, and
//! appending continues at the next frame index. A run resumed this way leaves the same datasets and the same
//! sidecar as one run straight through (HDF5 does not give back the space of deleted groups; `h5repack`
//! does).

use std::path::{Path, PathBuf};

use hdf5::types::VarLenUnicode;

use super::vtk::Field;
use super::xdmf::{XdmfAttribute, XdmfError, XdmfFrame, XdmfPart, write_xdmf};
use crate::mesh::TriMesh;

/// The `format` attribute of the root group.
pub const FORMAT_NAME: &str = "hemobim-frames";
/// The `format_version` attribute of the root group; increased on any change of the layout.
pub const FORMAT_VERSION: u32 = 1;

/// Dataset names inside a frame group that are not point fields.
const RESERVED: [&str; 2] = ["positions", "connectivity"];

/// Errors of the HDF5 frame writer.
#[derive(Debug, thiserror::Error)]
pub enum Hdf5Error {
    /// The HDF5 library failed.
    #[error("{}: {context}: {source}", path.display())]
    Library {
        /// The file.
        path: PathBuf,
        /// What was being done.
        context: String,
        /// The library's error.
        source: hdf5::Error,
    },
    /// A frame, part or field is not valid input.
    #[error("hdf5 frame {what}: {message}")]
    Invalid {
        /// Which frame, part or field.
        what: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// An existing file is not a frame file this version can append to.
    #[error("{} is not a {FORMAT_NAME} file version {FORMAT_VERSION}: {message}", path.display())]
    NotAFrameFile {
        /// The file.
        path: PathBuf,
        /// What does not match.
        message: String,
    },
    /// The sidecar could not be written.
    #[error("{0}")]
    Xdmf(#[from] XdmfError),
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, Hdf5Error>;

/// One object of a frame: its name (`[A-Za-z0-9_-]`, the group name), mesh and point fields (one entry per
/// vertex, finite; names `[A-Za-z0-9_-]`, not `positions` or `connectivity`). Units are the caller's: say
/// them in the field names and the file's attributes.
#[derive(Clone, Copy, Debug)]
pub struct FramePart<'a> {
    /// The object's name.
    pub name: &'a str,
    /// Its mesh: vertex positions and triangles.
    pub mesh: &'a TriMesh,
    /// Its point fields.
    pub point_data: &'a [(&'a str, Field<'a>)],
}

/// What the writer keeps of an object between frames.
#[derive(Clone, Debug)]
struct PartState {
    name: String,
    /// Dataset path of the connectivity in force and its triangles.
    topology: String,
    faces: Vec<[usize; 3]>,
}

/// An HDF5 frame file being appended to (module docs).
#[derive(Debug)]
pub struct FrameFile {
    path: PathBuf,
    xdmf_path: PathBuf,
    h5_name: String,
    parts: Vec<PartState>,
    index: Vec<XdmfFrame>,
}

fn check_name(what: &str, name: &str) -> Result<()> {
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        return Err(Hdf5Error::Invalid {
            what: what.to_string(),
            message: format!(
                "name {name:?}: allowed are non-empty names of ASCII letters, digits, '_' and '-'"
            ),
        });
    }
    Ok(())
}

/// How the writer opens the file: without HDF5's file locks, so that a reader holding the file open (h5py,
/// ParaView) cannot make a run fail; such a reader may see a frame half-written, until the next frame.
fn writer() -> hdf5::FileBuilder {
    let mut b = hdf5::File::with_options();
    b.with_fapl(|p| p.file_locking(false));
    b
}

fn frame_key(k: usize) -> String {
    format!("{k:06}")
}

fn flat_faces(faces: &[[usize; 3]]) -> Vec<i64> {
    faces.as_flattened().iter().map(|&i| i as i64).collect()
}

impl FrameFile {
    /// Creates the frame file `path` (replacing an existing one) and its sidecar `path` with extension `xmf`,
    /// with string attributes `attributes` on the root group (say the units there, e.g. `("time_unit", "s")`).
    /// The folder must exist.
    pub fn create(path: impl AsRef<Path>, attributes: &[(&str, &str)]) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let mut this = Self::unopened(&path)?;
        for (name, _) in attributes {
            check_name("root attribute", name)?;
            if matches!(*name, "format" | "format_version") {
                return Err(Hdf5Error::Invalid {
                    what: "root attribute".into(),
                    message: format!("{name:?} is written by the writer itself"),
                });
            }
        }
        let values = std::iter::once(&("format", FORMAT_NAME))
            .chain(attributes)
            .map(|(n, v)| {
                v.parse::<VarLenUnicode>()
                    .map_err(|e| Hdf5Error::Invalid {
                        what: format!("root attribute {n:?}"),
                        message: format!("value {v:?}: {e}"),
                    })
                    .map(|v| (*n, v))
            })
            .collect::<Result<Vec<_>>>()?;
        let lib = this.library("creating the file");
        let file = writer().create(&path).map_err(&lib)?;
        file.new_attr::<u32>()
            .shape(())
            .create("format_version")
            .and_then(|a| a.write_scalar(&FORMAT_VERSION))
            .map_err(&lib)?;
        for (n, v) in &values {
            file.new_attr::<VarLenUnicode>()
                .shape(())
                .create(*n)
                .and_then(|a| a.write_scalar(v))
                .map_err(&lib)?;
        }
        file.new_dataset::<f64>()
            .chunk(256)
            .shape(0..)
            .create("time")
            .map_err(&lib)?;
        file.create_group("objects").map_err(&lib)?;
        file.flush().map_err(&lib)?;
        file.close().map_err(&lib)?;
        this.index.clear();
        this.write_sidecar()?;
        Ok(this)
    }

    /// Reopens the frame file `path` for a run resumed at time `t_max` (the checkpoint's time, same unit as
    /// the frames): deletes the frames after `t_max` and any partial frame, shortens `/time`, rewrites the
    /// sidecar, and continues appending after the last frame kept.
    pub fn resume(path: impl AsRef<Path>, t_max: f64) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let mut this = Self::unopened(&path)?;
        if !t_max.is_finite() {
            return Err(Hdf5Error::Invalid {
                what: "resume".into(),
                message: format!("t_max = {t_max} must be finite"),
            });
        }
        let not_ours = |message: String| Hdf5Error::NotAFrameFile {
            path: path.clone(),
            message,
        };
        if !path.is_file() {
            return Err(not_ours("there is no such file to resume".into()));
        }
        let lib = this.library("resuming");
        let file = writer().open_rw(&path).map_err(&lib)?;
        let format = file
            .attr("format")
            .and_then(|a| a.read_scalar::<VarLenUnicode>())
            .map_err(|e| not_ours(format!("no readable `format` attribute ({e})")))?;
        let version = file
            .attr("format_version")
            .and_then(|a| a.read_scalar::<u32>())
            .map_err(|e| not_ours(format!("no readable `format_version` attribute ({e})")))?;
        if format.as_str() != FORMAT_NAME || version != FORMAT_VERSION {
            return Err(not_ours(format!(
                "format {:?} version {version}",
                format.as_str()
            )));
        }
        let time_ds = file.dataset("time").map_err(&lib)?;
        let times: Vec<f64> = time_ds.read_raw().map_err(&lib)?;
        if let Some(k) = (1..times.len()).find(|&k| times[k] <= times[k - 1]) {
            return Err(not_ours(format!(
                "/time is not increasing at frame {k} ({:?} after {:?})",
                times[k],
                times[k - 1]
            )));
        }
        let keep = times.iter().take_while(|&&t| t <= t_max).count();
        let objects = file.group("objects").map_err(&lib)?;
        let mut groups = Vec::new();
        for name in objects.member_names().map_err(&lib)? {
            let g = objects.group(&name).map_err(&lib)?;
            let part_index = g
                .attr("part_index")
                .and_then(|a| a.read_scalar::<u64>())
                .map_err(|e| not_ours(format!("/objects/{name} has no part_index ({e})")))?;
            let frames = g.group("frames").map_err(&lib)?;
            for key in frames.member_names().map_err(&lib)? {
                let k: usize = key.parse().map_err(|_| {
                    not_ours(format!("/objects/{name}/frames/{key} is not a frame index"))
                })?;
                if k >= keep {
                    frames.unlink(&key).map_err(&lib)?;
                }
            }
            groups.push((part_index, name, g));
        }
        groups.sort_by_key(|(i, _, _)| *i);
        time_ds.resize(keep).map_err(&lib)?;

        // Rebuild the index and each object's connectivity in force from what is kept.
        let shape = |ds: &hdf5::Dataset| ds.shape();
        let mut index: Vec<XdmfFrame> = times[..keep]
            .iter()
            .map(|&time| XdmfFrame {
                time,
                parts: Vec::new(),
            })
            .collect();
        let mut parts = Vec::new();
        for (_, name, g) in &groups {
            let base = format!("/objects/{name}");
            let mut topology = format!("{base}/connectivity");
            for (k, frame) in index.iter_mut().enumerate() {
                let key = frame_key(k);
                let fpath = format!("{base}/frames/{key}");
                let Ok(fg) = g.group(&format!("frames/{key}")) else {
                    continue;
                };
                let mut attributes = Vec::new();
                let mut vertices = 0;
                for member in fg.member_names().map_err(&lib)? {
                    let ds = fg.dataset(&member).map_err(&lib)?;
                    let s = shape(&ds);
                    match member.as_str() {
                        "positions" => vertices = s.first().copied().unwrap_or(0),
                        "connectivity" => topology = format!("{fpath}/connectivity"),
                        _ => attributes.push(XdmfAttribute {
                            components: match s[..] {
                                [_] => 1,
                                [_, c] => c,
                                _ => {
                                    return Err(not_ours(format!(
                                        "{fpath}/{member} has shape {s:?}, not (n,) or (n, 3)"
                                    )));
                                }
                            },
                            dataset: format!("{fpath}/{member}"),
                            name: member,
                        }),
                    }
                }
                let triangles = file
                    .dataset(&topology)
                    .map(|d| shape(&d).first().copied().unwrap_or(0))
                    .map_err(&lib)?;
                frame.parts.push(XdmfPart {
                    name: name.clone(),
                    vertices,
                    triangles,
                    geometry: format!("{fpath}/positions"),
                    topology: topology.clone(),
                    topology_precision: 8,
                    attributes,
                });
            }
            let faces: Vec<i64> = file
                .dataset(&topology)
                .and_then(|d| d.read_raw())
                .map_err(&lib)?;
            parts.push(PartState {
                name: name.clone(),
                topology,
                faces: faces
                    .chunks_exact(3)
                    .map(|c| [c[0] as usize, c[1] as usize, c[2] as usize])
                    .collect(),
            });
        }
        drop(groups);
        drop(objects);
        drop(time_ds);
        file.flush().map_err(&lib)?;
        file.close().map_err(&lib)?;
        tracing::info!(
            kept = keep,
            dropped = times.len() - keep,
            "hdf5: resuming {}",
            path.display()
        );
        this.parts = parts;
        this.index = index;
        this.write_sidecar()?;
        Ok(this)
    }

    fn unopened(path: &Path) -> Result<Self> {
        let Some(h5_name) = path.file_name().and_then(|n| n.to_str()) else {
            return Err(Hdf5Error::Invalid {
                what: "file".into(),
                message: format!("{} has no UTF-8 file name", path.display()),
            });
        };
        Ok(Self {
            path: path.to_path_buf(),
            xdmf_path: path.with_extension("xmf"),
            h5_name: h5_name.to_string(),
            parts: Vec::new(),
            index: Vec::new(),
        })
    }

    fn library(&self, context: &str) -> impl Fn(hdf5::Error) -> Hdf5Error + use<> {
        let (path, context) = (self.path.clone(), context.to_string());
        move |source| Hdf5Error::Library {
            path: path.clone(),
            context: context.clone(),
            source,
        }
    }

    fn write_sidecar(&self) -> Result<()> {
        Ok(write_xdmf(&self.xdmf_path, &self.h5_name, &self.index)?)
    }

    /// Checks a frame before anything is written.
    fn check_frame(&self, time: f64, parts: &[FramePart]) -> Result<()> {
        let k = self.index.len();
        let bad = |what: String, message: String| Err(Hdf5Error::Invalid { what, message });
        if !time.is_finite() {
            return bad(format!("{k}"), format!("time {time} must be finite"));
        }
        if let Some(last) = self.index.last()
            && time <= last.time
        {
            return bad(
                format!("{k}"),
                format!(
                    "time {time:?} must be after the last frame's {:?}",
                    last.time
                ),
            );
        }
        if parts.is_empty() {
            return bad(format!("{k}"), "a frame needs at least one part".into());
        }
        for (j, p) in parts.iter().enumerate() {
            let what = format!("{k}, part {:?}", p.name);
            check_name(&what, p.name)?;
            if parts[..j].iter().any(|q| q.name == p.name) {
                return bad(what, "the name appears twice in the frame".into());
            }
            let nv = p.mesh.vertices.len();
            if nv == 0 || p.mesh.faces.is_empty() {
                return bad(
                    what,
                    format!(
                        "{nv} vertices and {} triangles: a part needs at least one of each",
                        p.mesh.faces.len()
                    ),
                );
            }
            if let Some(i) = p
                .mesh
                .vertices
                .iter()
                .position(|v| !v.iter().all(|c| c.is_finite()))
            {
                return bad(
                    what,
                    format!(
                        "vertex {i} has non-finite coordinates {:?}",
                        p.mesh.vertices[i]
                    ),
                );
            }
            if let Some(f) = p.mesh.faces.iter().position(|f| f.iter().any(|&i| i >= nv)) {
                return bad(
                    what,
                    format!(
                        "face {f} = {:?} refers to a vertex beyond {nv}",
                        p.mesh.faces[f]
                    ),
                );
            }
            for (i, (name, field)) in p.point_data.iter().enumerate() {
                let what = format!("{what}, field {name:?}");
                check_name(&what, name)?;
                if RESERVED.contains(name) || p.point_data[..i].iter().any(|(n, _)| n == name) {
                    return bad(
                        what,
                        "the name is reserved (positions, connectivity) or appears twice".into(),
                    );
                }
                let (len, finite) = match field {
                    Field::Scalar(s) => (s.len(), s.iter().position(|x| !x.is_finite())),
                    Field::Vector(v) => (
                        v.len(),
                        v.iter().position(|x| !x.iter().all(|c| c.is_finite())),
                    ),
                };
                if len != nv {
                    return bad(
                        what,
                        format!("{len} entries; the mesh needs {nv} (one per vertex)"),
                    );
                }
                if let Some(e) = finite {
                    return bad(
                        what,
                        format!("non-finite value at entry {e}; only finite values are written"),
                    );
                }
            }
        }
        Ok(())
    }

    /// Appends one frame at `time` (the unit of the file's other times; strictly after the last frame):
    /// writes every part's positions and point fields, and its triangles if they are new or changed, extends
    /// `/time`, flushes and closes the file, and rewrites the sidecar. Bad input is refused before anything
    /// is written. Returns the frame's index.
    pub fn write_frame(&mut self, time: f64, parts: &[FramePart]) -> Result<usize> {
        self.check_frame(time, parts)?;
        let k = self.index.len();
        let key = frame_key(k);
        let lib = self.library(&format!("writing frame {k}"));
        let file = writer().open_rw(&self.path).map_err(&lib)?;
        let objects = file.group("objects").map_err(&lib)?;
        let mut states = self.parts.clone();
        let mut frame = XdmfFrame {
            time,
            parts: Vec::with_capacity(parts.len()),
        };
        for p in parts {
            let base = format!("/objects/{}", p.name);
            let fpath = format!("{base}/frames/{key}");
            let (si, g) = match states.iter().position(|s| s.name == p.name) {
                Some(si) => (si, objects.group(p.name).map_err(&lib)?),
                None => {
                    let g = objects.create_group(p.name).map_err(&lib)?;
                    g.new_attr::<u64>()
                        .shape(())
                        .create("part_index")
                        .and_then(|a| a.write_scalar(&(states.len() as u64)))
                        .map_err(&lib)?;
                    g.new_dataset::<i64>()
                        .shape([p.mesh.faces.len(), 3])
                        .create("connectivity")
                        .and_then(|d| d.write_raw(&flat_faces(&p.mesh.faces)[..]))
                        .map_err(&lib)?;
                    g.create_group("frames").map_err(&lib)?;
                    states.push(PartState {
                        name: p.name.to_string(),
                        topology: format!("{base}/connectivity"),
                        faces: p.mesh.faces.clone(),
                    });
                    (states.len() - 1, g)
                }
            };
            let frames = g.group("frames").map_err(&lib)?;
            if frames.link_exists(&key) {
                // A partial frame left by a write that failed: it was never listed in /time.
                frames.unlink(&key).map_err(&lib)?;
            }
            let fg = frames.create_group(&key).map_err(&lib)?;
            let nv = p.mesh.vertices.len();
            fg.new_dataset::<f64>()
                .shape([nv, 3])
                .create("positions")
                .and_then(|d| d.write_raw(p.mesh.vertices.as_flattened()))
                .map_err(&lib)?;
            let s = &mut states[si];
            if s.faces != p.mesh.faces {
                fg.new_dataset::<i64>()
                    .shape([p.mesh.faces.len(), 3])
                    .create("connectivity")
                    .and_then(|d| d.write_raw(&flat_faces(&p.mesh.faces)[..]))
                    .map_err(&lib)?;
                s.topology = format!("{fpath}/connectivity");
                s.faces = p.mesh.faces.clone();
            }
            let mut attributes = Vec::with_capacity(p.point_data.len());
            for (name, field) in p.point_data {
                let (data, components) = match field {
                    Field::Scalar(v) => (*v, 1),
                    Field::Vector(v) => (v.as_flattened(), 3),
                };
                let builder = fg.new_dataset::<f64>();
                let ds = if components == 1 {
                    builder.shape([nv]).create(*name)
                } else {
                    builder.shape([nv, 3]).create(*name)
                };
                ds.and_then(|d| d.write_raw(data)).map_err(&lib)?;
                attributes.push(XdmfAttribute {
                    name: name.to_string(),
                    components,
                    dataset: format!("{fpath}/{name}"),
                });
            }
            attributes.sort_by(|a, b| a.name.cmp(&b.name));
            frame.parts.push(XdmfPart {
                name: p.name.to_string(),
                vertices: nv,
                triangles: p.mesh.faces.len(),
                geometry: format!("{fpath}/positions"),
                topology: s.topology.clone(),
                topology_precision: 8,
                attributes,
            });
        }
        // Parts in the order they first appeared, as `resume` rebuilds them.
        frame
            .parts
            .sort_by_key(|p| states.iter().position(|s| s.name == p.name));
        let time_ds = file.dataset("time").map_err(&lib)?;
        time_ds.resize(k + 1).map_err(&lib)?;
        time_ds.write_slice(&[time][..], k..k + 1).map_err(&lib)?;
        drop(time_ds);
        drop(objects);
        file.flush().map_err(&lib)?;
        file.close().map_err(&lib)?;
        self.parts = states;
        self.index.push(frame);
        self.write_sidecar()?;
        Ok(k)
    }

    /// The HDF5 file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The XDMF sidecar.
    pub fn xdmf_path(&self) -> &Path {
        &self.xdmf_path
    }

    /// Number of frames in the file.
    pub fn frames(&self) -> usize {
        self.index.len()
    }

    /// The frames as the sidecar lists them: times, parts, dataset paths and shapes.
    pub fn index(&self) -> &[XdmfFrame] {
        &self.index
    }
}
