//! A picture of a frame as SVG: an orthographic view of triangle surfaces drawn back to front (painter's
//! algorithm), each face flat-shaded by a Lambert term and coloured by a point field averaged over the face.
//!
//! Closed surfaces (cells, capsules, drops, bubbles) are drawn opaque with back faces culled; open surfaces
//! (walls) are drawn translucent from both sides, so that the objects inside a channel stay visible. Sorting by
//! face centroid depth is exact for convex objects and a good approximation for meshes whose faces are small
//! against the objects, which is what hemobim writes; it needs no rasterisation and no system library.

use std::fmt::Write as _;

use crate::mesh::TriMesh;

/// What rendering can fail with.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// A view parameter is out of range (named with its value).
    #[error("{name} = {value}: {allowed}")]
    View {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// A part's data is unusable.
    #[error("part {part}: {message}")]
    Part {
        /// Index of the part.
        part: usize,
        /// What is wrong.
        message: String,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, RenderError>;

/// How a part is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PartStyle {
    /// A closed surface: opaque, back faces culled.
    Object,
    /// An open surface such as a wall: translucent grey, both sides.
    Wall,
}

/// One surface to draw.
#[derive(Clone, Copy, Debug)]
pub struct RenderPart<'a> {
    /// The surface.
    pub mesh: &'a TriMesh,
    /// One value per vertex to colour by, or `None` for a uniform colour.
    pub values: Option<&'a [f64]>,
    /// How to draw it.
    pub style: PartStyle,
}

/// The camera and the picture size.
#[derive(Clone, Debug, PartialEq)]
pub struct View {
    /// Angle of the camera around the z axis, from +x towards +y (degrees).
    pub azimuth_deg: f64,
    /// Angle of the camera above the x-y plane (degrees, -90 to 90).
    pub elevation_deg: f64,
    /// Picture width (pixels).
    pub width: u32,
    /// Picture height (pixels).
    pub height: u32,
    /// Title written in the top-left corner (may be empty).
    pub title: String,
    /// Name of the colour field for the colour bar (ignored when no part has values).
    pub field: String,
}

impl Default for View {
    fn default() -> Self {
        View {
            azimuth_deg: -60.0,
            elevation_deg: 25.0,
            width: 900,
            height: 600,
            title: String::new(),
            field: String::new(),
        }
    }
}

/// Control points of the viridis colour map (van der Walt and Smith 2015), at equal spacing on [0, 1].
const VIRIDIS: [[f64; 3]; 9] = [
    [68.0, 1.0, 84.0],
    [71.0, 44.0, 122.0],
    [59.0, 81.0, 139.0],
    [44.0, 113.0, 142.0],
    [33.0, 144.0, 141.0],
    [39.0, 173.0, 129.0],
    [92.0, 200.0, 99.0],
    [170.0, 220.0, 50.0],
    [253.0, 231.0, 37.0],
];

/// The viridis colour of `s` in [0, 1] (clamped), as RGB in 0-255.
pub fn viridis(s: f64) -> [f64; 3] {
    let s = if s.is_finite() {
        s.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = s * (VIRIDIS.len() - 1) as f64;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let t = x - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    [
        a[0] + t * (b[0] - a[0]),
        a[1] + t * (b[1] - a[1]),
        a[2] + t * (b[2] - a[2]),
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    let n = dot(a, a).sqrt();
    [a[0] / n, a[1] / n, a[2] / n]
}

struct Face {
    depth: f64,
    points: [[f64; 2]; 3],
    rgb: [f64; 3],
    opacity: f64,
}

/// The SVG text of `parts` seen from `view`. Errors name a bad view parameter, or a part whose values have
/// the wrong length or are not finite, or whose vertices are not finite.
pub fn render_svg(parts: &[RenderPart], view: &View) -> Result<String> {
    if !(view.elevation_deg.is_finite() && view.elevation_deg.abs() <= 90.0) {
        return Err(RenderError::View {
            name: "elevation",
            value: view.elevation_deg,
            allowed: "must be finite, between -90 and 90 degrees",
        });
    }
    if !view.azimuth_deg.is_finite() {
        return Err(RenderError::View {
            name: "azimuth",
            value: view.azimuth_deg,
            allowed: "must be finite (degrees)",
        });
    }
    for (name, v) in [("width", view.width), ("height", view.height)] {
        if !(64..=8192).contains(&v) {
            return Err(RenderError::View {
                name,
                value: f64::from(v),
                allowed: "must be between 64 and 8192 pixels",
            });
        }
    }
    let (az, el) = (
        view.azimuth_deg.to_radians(),
        view.elevation_deg.to_radians(),
    );
    // Unit vector from the scene towards the camera, and the screen's right and up directions.
    let towards_camera = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
    let right = [-az.sin(), az.cos(), 0.0];
    let up = cross(towards_camera, right);
    let light = unit([
        towards_camera[0] + 0.5 * up[0] + 0.3 * right[0],
        towards_camera[1] + 0.5 * up[1] + 0.3 * right[1],
        towards_camera[2] + 0.5 * up[2] + 0.3 * right[2],
    ]);

    let mut range = (f64::INFINITY, f64::NEG_INFINITY);
    for (k, p) in parts.iter().enumerate() {
        let nv = p.mesh.vertices.len();
        if p.mesh.vertices.iter().flatten().any(|c| !c.is_finite()) {
            return Err(RenderError::Part {
                part: k,
                message: "a vertex has non-finite coordinates".into(),
            });
        }
        if let Some(v) = p.values {
            if v.len() != nv {
                return Err(RenderError::Part {
                    part: k,
                    message: format!("{} values for {nv} vertices", v.len()),
                });
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(RenderError::Part {
                    part: k,
                    message: format!("value at vertex {i} is {}", v[i]),
                });
            }
            for &x in v {
                range = (range.0.min(x), range.1.max(x));
            }
        }
    }
    let coloured = range.0 <= range.1;
    let span = if coloured && range.1 > range.0 {
        range.1 - range.0
    } else {
        1.0
    };

    let mut faces = Vec::new();
    for p in parts {
        let normals = p.mesh.face_normals();
        for (f, tri) in p.mesh.faces.iter().enumerate() {
            let x = tri.map(|i| p.mesh.vertices[i]);
            let n = normals[f];
            if !n.iter().all(|c| c.is_finite()) {
                continue; // a degenerate face has no orientation and no visible area
            }
            let facing = dot(n, towards_camera);
            if p.style == PartStyle::Object && facing <= 0.0 {
                continue;
            }
            let lambert = dot(n, light).abs();
            let base = match (p.style, p.values) {
                (PartStyle::Wall, _) => [200.0, 200.0, 205.0],
                (PartStyle::Object, Some(v)) => {
                    viridis((tri.iter().map(|&i| v[i]).sum::<f64>() / 3.0 - range.0) / span)
                }
                (PartStyle::Object, None) => [196.0, 48.0, 43.0],
            };
            let shade = 0.35 + 0.65 * lambert;
            let depth = tri
                .iter()
                .map(|&i| dot(p.mesh.vertices[i], towards_camera))
                .sum::<f64>();
            faces.push(Face {
                depth,
                points: x.map(|v| [dot(v, right), dot(v, up)]),
                rgb: base.map(|c| c * shade),
                opacity: if p.style == PartStyle::Wall {
                    0.22
                } else {
                    1.0
                },
            });
        }
    }
    faces.sort_by(|a, b| a.depth.total_cmp(&b.depth));

    let (w, h) = (f64::from(view.width), f64::from(view.height));
    let bar = if coloured { 90.0 } else { 0.0 };
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for f in &faces {
        for q in f.points {
            for d in 0..2 {
                lo[d] = lo[d].min(q[d]);
                hi[d] = hi[d].max(q[d]);
            }
        }
    }
    let margin = 30.0;
    let top = if view.title.is_empty() { margin } else { 50.0 };
    let scale = if faces.is_empty() {
        1.0
    } else {
        ((w - bar - 2.0 * margin) / (hi[0] - lo[0]).max(1e-300))
            .min((h - top - margin) / (hi[1] - lo[1]).max(1e-300))
    };
    let cx = margin + 0.5 * (w - bar - 2.0 * margin);
    let cy = top + 0.5 * (h - top - margin);
    let mid = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
    let to_px = |q: [f64; 2]| [cx + scale * (q[0] - mid[0]), cy - scale * (q[1] - mid[1])];

    let mut s = String::with_capacity(120 * faces.len() + 2048);
    // Writing to a String cannot fail.
    let _ = writeln!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\">"
    );
    let _ = writeln!(s, "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>");
    let _ = writeln!(s, "<g stroke-linejoin=\"round\" stroke-width=\"0.4\">");
    for f in &faces {
        let px = f.points.map(to_px);
        let [r, g, b] = f.rgb.map(|c| c.round().clamp(0.0, 255.0) as u8);
        let _ = write!(
            s,
            "<polygon points=\"{:.1},{:.1} {:.1},{:.1} {:.1},{:.1}\" fill=\"rgb({r},{g},{b})\"",
            px[0][0], px[0][1], px[1][0], px[1][1], px[2][0], px[2][1]
        );
        if f.opacity < 1.0 {
            let _ = writeln!(s, " fill-opacity=\"{}\" stroke=\"none\"/>", f.opacity);
        } else {
            let _ = writeln!(s, " stroke=\"rgb({r},{g},{b})\"/>");
        }
    }
    let _ = writeln!(s, "</g>");
    let text_anchored = |s: &mut String, x: f64, y: f64, size: u32, anchor: &str, t: &str| {
        let t = t
            .replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;");
        let _ = writeln!(
            s,
            "<text x=\"{x:.1}\" y=\"{y:.1}\" font-family=\"sans-serif\" font-size=\"{size}\" \
             text-anchor=\"{anchor}\">{t}</text>"
        );
    };
    let text = |s: &mut String, x: f64, y: f64, size: u32, t: &str| {
        text_anchored(s, x, y, size, "start", t);
    };
    if !view.title.is_empty() {
        text(&mut s, margin, 32.0, 18, &view.title);
    }
    if coloured {
        let (x0, y0, y1) = (w - bar + 10.0, top + 20.0, h - margin - 20.0);
        let steps = 64;
        for i in 0..steps {
            let t = i as f64 / (steps - 1) as f64;
            let [r, g, b] = viridis(t).map(|c| c.round() as u8);
            let y = y1 - (y1 - y0) * (i + 1) as f64 / steps as f64;
            let _ = writeln!(
                s,
                "<rect x=\"{x0:.1}\" y=\"{y:.1}\" width=\"18\" height=\"{:.2}\" fill=\"rgb({r},{g},{b})\"/>",
                (y1 - y0) / steps as f64 + 0.5
            );
        }
        text_anchored(&mut s, w - 6.0, y0 - 8.0, 13, "end", &view.field);
        text(
            &mut s,
            x0 + 22.0,
            y0 + 10.0,
            12,
            &format!("{:.3e}", range.1),
        );
        text(&mut s, x0 + 22.0, y1, 12, &format!("{:.3e}", range.0));
    }
    let _ = writeln!(s, "</svg>");
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::{PartStyle, RenderPart, View, render_svg, viridis};
    use crate::mesh::icosphere;

    #[test]
    fn sphere_shows_about_half_its_faces_and_a_colour_bar() {
        let mesh = icosphere(3, 1.0).unwrap();
        let z: Vec<f64> = mesh.vertices.iter().map(|v| v[2]).collect();
        let svg = render_svg(
            &[RenderPart {
                mesh: &mesh,
                values: Some(&z),
                style: PartStyle::Object,
            }],
            &View {
                title: "t = 0".into(),
                field: "z".into(),
                ..View::default()
            },
        )
        .unwrap();
        let drawn = svg.matches("<polygon").count() as f64;
        // Back-face culling keeps the faces whose normal faces the camera: half of a sphere's faces, up to
        // the faces straddling the silhouette (a ring of O(sqrt(n)) faces).
        let n = mesh.faces.len() as f64;
        assert!((drawn / n - 0.5).abs() < 0.05, "{drawn} of {n}");
        assert!(svg.contains(">z</text>") && svg.ends_with("</svg>\n"));
    }

    #[test]
    fn bad_view_and_bad_values_are_named() {
        let mesh = icosphere(1, 1.0).unwrap();
        let part = RenderPart {
            mesh: &mesh,
            values: None,
            style: PartStyle::Object,
        };
        let v = View {
            elevation_deg: 120.0,
            ..View::default()
        };
        assert!(
            render_svg(&[part], &v)
                .unwrap_err()
                .to_string()
                .starts_with("elevation = 120")
        );
        let nan = vec![f64::NAN; mesh.vertices.len()];
        let bad = RenderPart {
            values: Some(&nan),
            ..part
        };
        let e = render_svg(&[bad], &View::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("part 0") && e.contains("NaN"), "{e}");
        assert_eq!(viridis(0.0), [68.0, 1.0, 84.0]);
        assert_eq!(viridis(1.0), [253.0, 231.0, 37.0]);
    }
}
