//! Checkpoints: the full dynamical state of a run, written atomically and read back bit for bit.
//!
//! # Format, version 2
//!
//! A UTF-8 text file of lines separated by `\n`. Every `f64` is written exactly as the 16 hexadecimal digits
//! of its IEEE 754 bit pattern (`f64::to_bits`, lower case), so a round trip is bitwise identical, NaN
//! payloads and signed zeros included. Integers are decimal. The lines are, in this order:
//!
//! ```text
//! hemobim-checkpoint 2                     magic word and format version
//! time <f64>                               simulation time (internal units T0)
//! step <u64>                               accepted steps so far
//! dt <f64>                                 size of the last accepted step
//! controller <f64> <u64> <u64> <f64>       step controller: next proposed dt, accepted, rejected, last error norm
//! objects <n>                              number of moving objects, then for each object k = 0..n:
//! object <k> <m>                             its index and vertex count, then m lines
//! <f64> <f64> <f64>                          vertex position x y z (internal units L0)
//! references <n>                           the same number of objects, then for each object k = 0..n:
//! reference <k> <m>                          its index and count of ALE reference points (0, or the vertex
//! <f64> <f64> <f64>                          count), then m lines: the material point X_v on the stress-free
//!                                            surface under vertex v (internal units L0)
//! scalars <n>                              scalar degrees of freedom (e.g. gas-law bubble radii), then n lines
//! <f64>
//! rng <n> <u64 hex> ...                    random generator state as n 64-bit words (n = 0: none)
//! checksum <16 hex digits>                 FNV-1a 64 of every byte before this line
//! ```
//!
//! The file is written to a temporary file in the same directory, synced, and renamed over the target
//! (atomic on POSIX file systems), so a crash leaves either the old or the new checkpoint, never a partial
//! one; the checksum still catches a file damaged later. Reading checks the magic word, the version (only
//! versions 1 and [`CHECKPOINT_VERSION`] are read), every field's syntax and count, and the checksum; each error
//! names the line.
//!
//! # Versions
//!
//! - 1: without the `references` block.
//! - 2 (current): the `references` block, for elastic membranes with an ALE mesh (`mesh_motion =
//!   "normal_relaxed"`, [`crate::scene::mesh_motion`]), whose vertices are not material points. A version 1
//!   checkpoint is still read, as one with no reference points (every object material, which is all
//!   version 1 could hold); resuming an ALE scene from it is refused by the run, which names the
//!   objects whose mesh motion differs. Other versions get [`CheckpointError::UnsupportedVersion`].

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::io::observables::temporary_path;

/// The format version this code writes and reads.
pub const CHECKPOINT_VERSION: u32 = 2;

const MAGIC: &str = "hemobim-checkpoint";

/// Errors of writing or reading a checkpoint.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// A file operation failed.
    #[error("cannot {action} checkpoint {}: {source}", path.display())]
    Io {
        /// `"create"`, `"write"`, `"sync"`, `"rename"` or `"read"`.
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file does not start with the magic word.
    #[error("{} is not a hemobim checkpoint: its first line is {first_line:?}, expected \"{MAGIC} <version>\"", path.display())]
    NotACheckpoint {
        /// The file.
        path: PathBuf,
        /// Its first line.
        first_line: String,
    },
    /// The version is not the one this code reads.
    #[error("{}: checkpoint format version {found} is not supported; this build reads versions 1 and {supported}",
             path.display())]
    UnsupportedVersion {
        /// The file.
        path: PathBuf,
        /// Version found.
        found: String,
        /// Version supported.
        supported: u32,
    },
    /// A line is malformed or missing.
    #[error("{}:{line}: {message}", path.display())]
    Malformed {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What was expected and found.
        message: String,
    },
    /// The checksum does not match the content.
    #[error("{}: checksum {found} does not match the content ({computed}); the file is damaged", path.display())]
    Checksum {
        /// The file.
        path: PathBuf,
        /// Checksum in the file.
        found: String,
        /// Checksum of the content.
        computed: String,
    },
}

/// Result alias of the checkpoint module.
pub type Result<T> = std::result::Result<T, CheckpointError>;

/// The step controller's state as stored in a checkpoint (see
/// [`crate::scene::integrate::ControllerState`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerRecord {
    /// Next proposed step.
    pub dt: f64,
    /// Accepted steps.
    pub accepted: u64,
    /// Rejected attempts.
    pub rejected: u64,
    /// Error norm of the last accepted step.
    pub last_error_norm: f64,
}

/// The full dynamical state of a run (module docs for the file format).
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// Simulation time (internal units).
    pub time: f64,
    /// Accepted steps so far.
    pub step: u64,
    /// Size of the last accepted step.
    pub dt: f64,
    /// The step controller.
    pub controller: ControllerRecord,
    /// Vertex positions of every moving object.
    pub objects: Vec<Vec<[f64; 3]>>,
    /// Per object, the ALE reference points (empty for objects whose vertices are material points); an
    /// empty list is written as one empty list per object.
    pub references: Vec<Vec<[f64; 3]>>,
    /// Scalar degrees of freedom (gas-law bubble radii, in scene order).
    pub scalars: Vec<f64>,
    /// Random generator state words (empty when the run uses none).
    pub rng: Vec<u64>,
}

fn hex(x: f64) -> String {
    format!("{:016x}", x.to_bits())
}

/// FNV-1a, 64 bit (Fowler, Noll and Vo): a checksum against damage, not against tampering.
fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

impl Checkpoint {
    /// The checkpoint as the text of the format (module docs).
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        s.push_str(&format!("{MAGIC} {CHECKPOINT_VERSION}\n"));
        s.push_str(&format!("time {}\n", hex(self.time)));
        s.push_str(&format!("step {}\n", self.step));
        s.push_str(&format!("dt {}\n", hex(self.dt)));
        let c = &self.controller;
        s.push_str(&format!(
            "controller {} {} {} {}\n",
            hex(c.dt),
            c.accepted,
            c.rejected,
            hex(c.last_error_norm)
        ));
        s.push_str(&format!("objects {}\n", self.objects.len()));
        for (k, o) in self.objects.iter().enumerate() {
            s.push_str(&format!("object {k} {}\n", o.len()));
            for p in o {
                s.push_str(&format!("{} {} {}\n", hex(p[0]), hex(p[1]), hex(p[2])));
            }
        }
        s.push_str(&format!("references {}\n", self.objects.len()));
        for k in 0..self.objects.len() {
            let r = self.references.get(k).map_or(&[][..], Vec::as_slice);
            s.push_str(&format!("reference {k} {}\n", r.len()));
            for p in r {
                s.push_str(&format!("{} {} {}\n", hex(p[0]), hex(p[1]), hex(p[2])));
            }
        }
        s.push_str(&format!("scalars {}\n", self.scalars.len()));
        for x in &self.scalars {
            s.push_str(&hex(*x));
            s.push('\n');
        }
        s.push_str(&format!("rng {}", self.rng.len()));
        for w in &self.rng {
            s.push_str(&format!(" {w:016x}"));
        }
        s.push('\n');
        let sum = fnv1a64(s.as_bytes());
        s.push_str(&format!("checksum {sum:016x}\n"));
        s
    }

    /// Parses the text of a checkpoint; `path` is only used in error messages.
    pub fn from_text(text: &str, path: &Path) -> Result<Self> {
        let mut p = Parser {
            path,
            lines: text.split_inclusive('\n').collect(),
            next: 0,
            consumed: 0,
        };
        let first = p
            .lines
            .first()
            .copied()
            .unwrap_or("")
            .trim_end_matches('\n');
        let mut head = first.split(' ');
        if head.next() != Some(MAGIC) {
            return Err(CheckpointError::NotACheckpoint {
                path: path.to_path_buf(),
                first_line: first.to_string(),
            });
        }
        let version = head.next().unwrap_or("").to_string();
        // Version 1 has no references block: every object's vertices were material points.
        let with_references = version == CHECKPOINT_VERSION.to_string();
        if !(with_references || version == "1") || head.next().is_some() {
            return Err(CheckpointError::UnsupportedVersion {
                path: path.to_path_buf(),
                found: version,
                supported: CHECKPOINT_VERSION,
            });
        }
        p.line()?;
        let time = p.keyed_float("time")?;
        let step = p.keyed_int("step")?;
        let dt = p.keyed_float("dt")?;
        let c = p.keyed("controller", 4)?;
        let controller = ControllerRecord {
            dt: p.float(&c[0])?,
            accepted: p.int(&c[1])?,
            rejected: p.int(&c[2])?,
            last_error_norm: p.float(&c[3])?,
        };
        let n_objects = p.keyed_count("objects")?;
        let mut objects = Vec::with_capacity(n_objects.min(1 << 20));
        for k in 0..n_objects {
            let h = p.keyed("object", 2)?;
            let index = p.count(&h[0])?;
            if index != k {
                return Err(p.malformed(format!("expected object {k}, found object {index}")));
            }
            let m = p.count(&h[1])?;
            let mut o = Vec::with_capacity(m.min(1 << 24));
            for _ in 0..m {
                let f = p.fields(3)?;
                o.push([p.float(&f[0])?, p.float(&f[1])?, p.float(&f[2])?]);
            }
            objects.push(o);
        }
        let n_references = if with_references {
            p.keyed_count("references")?
        } else {
            0
        };
        if with_references && n_references != n_objects {
            return Err(p.malformed(format!(
                "references {n_references} does not match objects {n_objects}"
            )));
        }
        let mut references = Vec::with_capacity(n_objects.min(1 << 20));
        if !with_references {
            references.resize(n_objects, Vec::new());
        }
        for (k, object) in objects.iter().enumerate().filter(|_| with_references) {
            let h = p.keyed("reference", 2)?;
            let index = p.count(&h[0])?;
            if index != k {
                return Err(p.malformed(format!("expected reference {k}, found reference {index}")));
            }
            let m = p.count(&h[1])?;
            if m != 0 && m != object.len() {
                return Err(p.malformed(format!(
                    "object {k} has {} vertices but {m} reference points (0 or the vertex count)",
                    object.len()
                )));
            }
            let mut r = Vec::with_capacity(m.min(1 << 24));
            for _ in 0..m {
                let f = p.fields(3)?;
                r.push([p.float(&f[0])?, p.float(&f[1])?, p.float(&f[2])?]);
            }
            references.push(r);
        }
        let n_scalars = p.keyed_count("scalars")?;
        let mut scalars = Vec::with_capacity(n_scalars.min(1 << 20));
        for _ in 0..n_scalars {
            let f = p.fields(1)?;
            scalars.push(p.float(&f[0])?);
        }
        let r = p.keyed_at_least("rng", 1)?;
        let n_rng = p.count(&r[0])?;
        if r.len() != n_rng + 1 {
            return Err(p.malformed(format!(
                "rng says {n_rng} words but the line has {}",
                r.len() - 1
            )));
        }
        let rng = r[1..]
            .iter()
            .map(|w| p.hex_word(w))
            .collect::<Result<Vec<u64>>>()?;
        let body_len = p.consumed;
        let found = p.keyed("checksum", 1)?[0].clone();
        let computed = format!("{:016x}", fnv1a64(&text.as_bytes()[..body_len]));
        if found != computed {
            return Err(CheckpointError::Checksum {
                path: path.to_path_buf(),
                found,
                computed,
            });
        }
        if p.next < p.lines.len() {
            return Err(p.malformed("unexpected content after the checksum line".into()));
        }
        Ok(Self {
            time,
            step,
            dt,
            controller,
            objects,
            references,
            scalars,
            rng,
        })
    }
}

struct Parser<'a> {
    path: &'a Path,
    lines: Vec<&'a str>,
    next: usize,
    consumed: usize,
}

impl Parser<'_> {
    fn malformed(&self, message: String) -> CheckpointError {
        CheckpointError::Malformed {
            path: self.path.to_path_buf(),
            line: self.next,
            message,
        }
    }

    fn line(&mut self) -> Result<String> {
        let Some(l) = self.lines.get(self.next) else {
            self.next += 1;
            return Err(self.malformed("the file ends early (truncated?)".into()));
        };
        self.next += 1;
        self.consumed += l.len();
        match l.strip_suffix('\n') {
            Some(s) => Ok(s.to_string()),
            None => Err(self.malformed("the last line has no line break (truncated?)".into())),
        }
    }

    fn fields(&mut self, n: usize) -> Result<Vec<String>> {
        let l = self.line()?;
        let f: Vec<String> = l.split(' ').map(str::to_string).collect();
        if f.len() != n {
            return Err(self.malformed(format!("expected {n} fields, found {l:?}")));
        }
        Ok(f)
    }

    fn keyed(&mut self, key: &str, n: usize) -> Result<Vec<String>> {
        let f = self.fields(n + 1)?;
        if f[0] != key {
            return Err(self.malformed(format!("expected `{key}`, found `{}`", f[0])));
        }
        Ok(f[1..].to_vec())
    }

    fn keyed_float(&mut self, key: &str) -> Result<f64> {
        let f = self.keyed(key, 1)?;
        self.float(&f[0])
    }

    fn keyed_int(&mut self, key: &str) -> Result<u64> {
        let f = self.keyed(key, 1)?;
        self.int(&f[0])
    }

    fn keyed_count(&mut self, key: &str) -> Result<usize> {
        let f = self.keyed(key, 1)?;
        self.count(&f[0])
    }

    fn keyed_at_least(&mut self, key: &str, n: usize) -> Result<Vec<String>> {
        let l = self.line()?;
        let f: Vec<String> = l.split(' ').map(str::to_string).collect();
        if f.len() < n + 1 || f[0] != key {
            return Err(self.malformed(format!(
                "expected `{key}` and {n} or more fields, found {l:?}"
            )));
        }
        Ok(f[1..].to_vec())
    }

    fn hex_word(&self, s: &str) -> Result<u64> {
        if s.len() != 16 {
            return Err(self.malformed(format!("expected 16 hexadecimal digits, found {s:?}")));
        }
        u64::from_str_radix(s, 16)
            .map_err(|_| self.malformed(format!("expected 16 hexadecimal digits, found {s:?}")))
    }

    fn float(&self, s: &str) -> Result<f64> {
        self.hex_word(s).map(f64::from_bits)
    }

    fn int(&self, s: &str) -> Result<u64> {
        s.parse()
            .map_err(|_| self.malformed(format!("expected a non-negative integer, found {s:?}")))
    }

    fn count(&self, s: &str) -> Result<usize> {
        let n = self.int(s)?;
        usize::try_from(n).map_err(|_| self.malformed(format!("count {n} is too large")))
    }
}

/// Writes `checkpoint` to `path` atomically: into a temporary file in the same directory, synced to disk,
/// then renamed over `path` (module docs).
pub fn write_checkpoint(path: impl AsRef<Path>, checkpoint: &Checkpoint) -> Result<()> {
    let path = path.as_ref();
    let text = checkpoint.to_text();
    let tmp = temporary_path(path);
    let io_err = |action, p: &Path| {
        let p = p.to_path_buf();
        move |source| CheckpointError::Io {
            action,
            path: p,
            source,
        }
    };
    let mut file = File::create(&tmp).map_err(io_err("create", &tmp))?;
    file.write_all(text.as_bytes())
        .map_err(io_err("write", &tmp))?;
    file.sync_all().map_err(io_err("sync", &tmp))?;
    drop(file);
    if let Err(e) = std::fs::rename(&tmp, path) {
        let _ = std::fs::remove_file(&tmp);
        return Err(io_err("rename", path)(e));
    }
    // Make the rename itself durable where the platform allows syncing a directory.
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty())
        && let Ok(d) = File::open(dir)
    {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Reads a checkpoint written by [`write_checkpoint`], checking the magic word, the version, the syntax and
/// the checksum.
pub fn read_checkpoint(path: impl AsRef<Path>) -> Result<Checkpoint> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| CheckpointError::Io {
        action: "read",
        path: path.to_path_buf(),
        source,
    })?;
    Checkpoint::from_text(&text, path)
}
