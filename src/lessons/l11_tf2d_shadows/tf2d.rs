//! Two-dimensional transfer functions: classification by the value s and the gradient
//! magnitude g of the reconstructed field (Kindlmann and Durkin 1998; Kniss, Kindlmann and
//! Hansen 2002; *Real-Time Volume Graphics* ch. 10). A material boundary between two values
//! is an arch in the (s, g) histogram, from one value to the other with its peak g at the
//! boundary: a widget over the arch's top selects the boundary and not the materials.
//!
//! # g
//! g = ‖∇s‖·Δ₀ (s per reference length, the render's gradient estimator) divided by g₉₉.₅,
//! the 99.5th percentile of that magnitude over the volume's nodes ([`gradient_scale`]), and
//! clamped to [0, 1]: the scale is the volume's, so one file serves every volume, and the
//! percentile rather than the maximum keeps a few noisy voxels from squeezing every real
//! boundary into the bottom of the range.
//!
//! # The file format, version 1
//! ```json
//! {"version": 1, "widgets": [
//!   {"shape": "box", "s": [0.2, 0.5], "g": [0.0, 1.0], "rgba": [1, 0.8, 0.6, 0.3]},
//!   {"shape": "triangle", "s": 0.4, "width": 0.3, "g": [0.2, 1.0], "rgba": [1, 1, 1, 0.9], "soft": 0.5}
//! ]}
//! ```
//! `version` is optional (1 when absent). A box covers s0 ≤ s ≤ s1, g0 ≤ g ≤ g1. Kniss's
//! triangle has its apex at (s, 0), is `width` wide in s at g = g1, and is cut off below g0.
//! `soft` (default 0) ramps α linearly to 0 over the outer fraction e of the widget: of its
//! half-extent along each axis for a box, of its half-width at each g for a triangle (its
//! g-edges are hard), never along an edge on the border of the (s, g) square. Colours are non-premultiplied
//! and α is the opacity of one reference length Δ₀, as for a 1-D TF. Overlapping widgets
//! composite in list order, the later over the earlier, on premultiplied colour.

use crate::classification::Classify;
use crate::gradient::{GradientSettings, gradient};
use crate::preintegration::{Classifier, ClassifyPreIntegrated};
use crate::volume::ScalarField;
use glam::{Vec3, Vec4};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;
use thiserror::Error;

/// The one file-format version this crate reads and writes.
pub const TF2D_FORMAT_VERSION: u32 = 1;

/// The percentile of the nodes' gradient magnitudes that maps to g = 1.
pub const G_PERCENTILE: f64 = 99.5;

/// Table entries along s and along g by default: the 1-D LUT's 1024 along s, and 256 along g,
/// where the widgets' edges are at most as sharp as along s and g is the noisier coordinate.
pub const DEFAULT_TABLE: (usize, usize) = (1024, 256);

/// A widget's region of the (s, g) plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// s0 ≤ s ≤ s1 and g0 ≤ g ≤ g1.
    Box {
        /// [s0, s1].
        s: [f32; 2],
        /// [g0, g1].
        g: [f32; 2],
    },
    /// Kniss's triangle: apex at (s, 0), `width` wide at g = g1, cut off below g0.
    Triangle {
        /// The apex's s, the centre line.
        s: f32,
        /// The width in s at g = g1.
        width: f32,
        /// [g0, g1].
        g: [f32; 2],
    },
}

/// One widget: a region, its colour and opacity, and how soft its edges are.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Widget {
    /// The region.
    pub shape: Shape,
    /// Non-premultiplied red, green, blue and α, each in [0, 1].
    pub rgba: [f32; 4],
    /// The outer fraction e ∈ [0, 1] of the widget over which α ramps to 0 (0: hard edges).
    pub soft: f32,
}

/// A widget as the file writes it: one flat object, `s` a range for a box and a number for a
/// triangle.
#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct WidgetFile {
    shape: ShapeName,
    s: SField,
    #[serde(skip_serializing_if = "Option::is_none")]
    width: Option<f32>,
    g: [f32; 2],
    rgba: [f32; 4],
    #[serde(default, skip_serializing_if = "is_zero")]
    soft: f32,
}

#[derive(Clone, Copy, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
enum ShapeName {
    Box,
    Triangle,
}

#[derive(Clone, Copy, Deserialize, Serialize)]
#[serde(untagged)]
enum SField {
    Range([f32; 2]),
    Centre(f32),
}

fn is_zero(v: &f32) -> bool {
    *v == 0.0
}

impl WidgetFile {
    /// The widget, or what the file got wrong about its shape's fields.
    fn widget(self) -> Result<Widget, (&'static str, String)> {
        let shape = match (self.shape, self.s, self.width) {
            (ShapeName::Box, SField::Range(s), None) => Shape::Box { s, g: self.g },
            (ShapeName::Triangle, SField::Centre(s), Some(width)) => Shape::Triangle {
                s,
                width,
                g: self.g,
            },
            (ShapeName::Box, SField::Centre(_), _) => {
                return Err(("box", "a box's s is a range [s0, s1]".into()));
            }
            (ShapeName::Box, _, Some(_)) => {
                return Err(("box", "a box has no width (its s is a range)".into()));
            }
            (ShapeName::Triangle, SField::Range(_), _) => {
                return Err(("triangle", "a triangle's s is its apex, one number".into()));
            }
            (ShapeName::Triangle, _, None) => {
                return Err(("triangle", "missing field `width`".into()));
            }
        };
        Ok(Widget {
            shape,
            rgba: self.rgba,
            soft: self.soft,
        })
    }

    fn of(w: &Widget) -> WidgetFile {
        let (shape, s, width, g) = match w.shape {
            Shape::Box { s, g } => (ShapeName::Box, SField::Range(s), None, g),
            Shape::Triangle { s, width, g } => {
                (ShapeName::Triangle, SField::Centre(s), Some(width), g)
            }
        };
        WidgetFile {
            shape,
            s,
            width,
            g,
            rgba: w.rgba,
            soft: w.soft,
        }
    }
}

/// Why a 2-D transfer function was rejected.
#[derive(Debug, Error)]
pub enum Tf2dError {
    /// The file could not be read.
    #[error("cannot read 2-D transfer function {path}: {error}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        error: std::io::Error,
    },
    /// The JSON is malformed or misses a field.
    #[error("2-D transfer function{file}: line {line}, column {column}: {message}")]
    Parse {
        /// " FILE" or empty.
        file: String,
        /// 1-based line of the problem.
        line: usize,
        /// 1-based column of the problem.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// A widget breaks a rule of the format.
    #[error("2-D transfer function{file}: widget {index} ({shape}): {message}")]
    Widget {
        /// " FILE" or empty.
        file: String,
        /// 1-based position in the list.
        index: usize,
        /// "box" or "triangle".
        shape: &'static str,
        /// What is wrong.
        message: String,
    },
}

impl Shape {
    /// The file's name of the shape.
    pub fn name(&self) -> &'static str {
        match self {
            Shape::Box { .. } => "box",
            Shape::Triangle { .. } => "triangle",
        }
    }
}

fn check_range(name: &str, [lo, hi]: [f32; 2]) -> Result<(), String> {
    if !(0.0..=1.0).contains(&lo) || !(0.0..=1.0).contains(&hi) {
        return Err(format!("{name} = [{lo}, {hi}] is outside [0, 1]"));
    }
    if lo > hi {
        return Err(format!("{name} = [{lo}, {hi}]: {name}0 exceeds {name}1"));
    }
    Ok(())
}

impl Widget {
    /// Checks the format's rules: ranges inside [0, 1] and in order, a triangle's width ≥ 0
    /// and g1 > 0 (its apex is at g = 0), components and `soft` in [0, 1].
    pub fn check(&self) -> Result<(), String> {
        match self.shape {
            Shape::Box { s, g } => {
                check_range("s", s)?;
                check_range("g", g)?;
            }
            Shape::Triangle { s, width, g } => {
                if !(0.0..=1.0).contains(&s) {
                    return Err(format!("s = {s} is outside [0, 1]"));
                }
                if !(width.is_finite() && width >= 0.0) {
                    return Err(format!("width = {width}: it must be a number ≥ 0"));
                }
                check_range("g", g)?;
                if g[1] <= 0.0 {
                    return Err(
                        "g1 = 0: a triangle's apex is at g = 0, so g1 must exceed it".into(),
                    );
                }
            }
        }
        if let Some(c) = self.rgba.iter().find(|c| !(0.0..=1.0).contains(*c)) {
            return Err(format!("rgba component {c} is outside [0, 1]"));
        }
        if !(0.0..=1.0).contains(&self.soft) {
            return Err(format!("soft = {} is outside [0, 1]", self.soft));
        }
        Ok(())
    }

    /// The widget's outline in the (s, g) square, counter-clockwise from the bottom left: a
    /// box's corners, or a triangle's cut-off edge and its top (where g = g0 and g = g1).
    pub fn corners(&self) -> [(f32, f32); 4] {
        match self.shape {
            Shape::Box {
                s: [s0, s1],
                g: [g0, g1],
            } => [(s0, g0), (s1, g0), (s1, g1), (s0, g1)],
            Shape::Triangle {
                s,
                width,
                g: [g0, g1],
            } => {
                let half = |g: f32| 0.5 * width * g / g1;
                [
                    (s - half(g0), g0),
                    (s + half(g0), g0),
                    (s + half(g1), g1),
                    (s - half(g1), g1),
                ]
            }
        }
    }

    // ANCHOR: weight
    /// The factor on the widget's α at (s, g): 0 outside, 1 inside, and inside the soft rim
    /// the distance from the nearest edge over the rim's width, e times the half-extent. A
    /// box's rim runs along its four edges, a triangle's along its two slanted ones (across s,
    /// the boundary's width at each g). An edge on the border of the (s, g) square has no
    /// rim: the values beyond it are clamped onto it, so fading there would fade them too.
    pub fn weight(&self, s: f32, g: f32) -> f32 {
        // Along one axis: the distance from the nearest rimmed edge over the half-extent (∞
        // with none), or −1 outside. An interval of no extent holds its one point, unrimmed.
        let depth = |x: f32, lo: f32, hi: f32, rimmed: bool| {
            if x < lo || x > hi {
                return -1.0;
            }
            let mut d = f32::INFINITY;
            if rimmed && hi > lo {
                if lo > 0.0 {
                    d = d.min(x - lo);
                }
                if hi < 1.0 {
                    d = d.min(hi - x);
                }
                d /= 0.5 * (hi - lo);
            }
            d
        };
        let (d_s, d_g) = match self.shape {
            Shape::Box {
                s: [s0, s1],
                g: [g0, g1],
            } => (depth(s, s0, s1, true), depth(g, g0, g1, true)),
            Shape::Triangle {
                s: centre,
                width,
                g: [g0, g1],
            } => {
                let half = 0.5 * width * g / g1;
                (
                    depth(s, centre - half, centre + half, true),
                    depth(g, g0, g1, false),
                )
            }
        };
        let d = d_s.min(d_g);
        if d < 0.0 {
            0.0
        } else if self.soft > 0.0 {
            (d / self.soft).min(1.0)
        } else {
            1.0
        }
    }
    // ANCHOR_END: weight
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Tf2dFile {
    version: Option<u32>,
    #[allow(dead_code)]
    name: Option<String>,
    widgets: Vec<WidgetFile>,
}

#[derive(Serialize)]
struct Tf2dFileOut {
    version: u32,
    widgets: Vec<WidgetFile>,
}

/// A 2-D transfer function: widgets over (s, g), composited in list order.
#[derive(Clone, Debug, PartialEq)]
pub struct Tf2d {
    widgets: Vec<Widget>,
}

impl Tf2d {
    /// Builds a TF from widgets, checking each ([`Widget::check`]); an empty list is the
    /// transparent TF.
    pub fn new(widgets: Vec<Widget>) -> Result<Tf2d, Tf2dError> {
        Tf2d::checked(widgets, None)
    }

    fn checked(widgets: Vec<Widget>, file: Option<&str>) -> Result<Tf2d, Tf2dError> {
        for (i, w) in widgets.iter().enumerate() {
            w.check().map_err(|message| Tf2dError::Widget {
                file: file.map(|f| format!(" {f}")).unwrap_or_default(),
                index: i + 1,
                shape: w.shape.name(),
                message,
            })?;
        }
        Ok(Tf2d { widgets })
    }

    /// The widgets, in compositing order.
    pub fn widgets(&self) -> &[Widget] {
        &self.widgets
    }

    /// Appends `w` (composited over the others), if it is valid.
    pub fn push(&mut self, w: Widget) -> Result<(), Tf2dError> {
        Tf2d::checked(vec![w], None)?;
        self.widgets.push(w);
        Ok(())
    }

    /// Replaces widget `i` by `w`, if `i` exists and `w` is valid.
    pub fn replace(&mut self, i: usize, w: Widget) -> Result<(), Tf2dError> {
        Tf2d::checked(vec![w], None)?;
        if let Some(slot) = self.widgets.get_mut(i) {
            *slot = w;
        }
        Ok(())
    }

    /// Removes widget `i` (none past the end).
    pub fn remove(&mut self, i: usize) {
        if i < self.widgets.len() {
            self.widgets.remove(i);
        }
    }

    /// Parses the JSON file format; `file` names the source in error messages.
    pub fn from_json(text: &str, file: Option<&str>) -> Result<Tf2d, Tf2dError> {
        let named = || file.map(|f| format!(" {f}")).unwrap_or_default();
        let parsed: Tf2dFile = serde_json::from_str(text).map_err(|e| {
            let message = e.to_string();
            // serde_json appends " at line L column C"; the error states those separately.
            let message = match message.rfind(" at line ") {
                Some(i) => message[..i].to_string(),
                None => message,
            };
            Tf2dError::Parse {
                file: named(),
                line: e.line(),
                column: e.column(),
                message,
            }
        })?;
        if let Some(v) = parsed.version
            && v != TF2D_FORMAT_VERSION
        {
            return Err(Tf2dError::Parse {
                file: named(),
                line: 1,
                column: 1,
                message: format!("version {v} is not supported (this build reads version 1)"),
            });
        }
        let widgets = parsed
            .widgets
            .into_iter()
            .enumerate()
            .map(|(i, w)| {
                w.widget().map_err(|(shape, message)| Tf2dError::Widget {
                    file: named(),
                    index: i + 1,
                    shape,
                    message,
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Tf2d::checked(widgets, file)
    }

    /// Reads a 2-D TF file.
    pub fn load(path: &Path) -> Result<Tf2d, Tf2dError> {
        let text = std::fs::read_to_string(path).map_err(|error| Tf2dError::Io {
            path: path.display().to_string(),
            error,
        })?;
        Tf2d::from_json(&text, Some(&path.display().to_string()))
    }

    /// The TF in the file format (version 1), pretty-printed.
    pub fn to_json(&self) -> String {
        let out = Tf2dFileOut {
            version: TF2D_FORMAT_VERSION,
            widgets: self.widgets.iter().map(WidgetFile::of).collect(),
        };
        serde_json::to_string_pretty(&out).expect("plain numbers always serialise")
    }

    // ANCHOR: eval
    /// Non-premultiplied RGBA at (s, g): each widget's colour with α times its weight there,
    /// composited in list order, the later over the earlier, on premultiplied colour.
    pub fn eval(&self, s: f32, g: f32) -> Vec4 {
        let mut c = Vec3::ZERO;
        let mut a = 0.0;
        for w in &self.widgets {
            let alpha = w.rgba[3] * w.weight(s, g);
            if alpha > 0.0 {
                let rgb = Vec3::new(w.rgba[0], w.rgba[1], w.rgba[2]);
                c = rgb * alpha + (1.0 - alpha) * c;
                a = alpha + (1.0 - alpha) * a;
            }
        }
        if a > 0.0 {
            (c / a).extend(a)
        } else {
            Vec4::ZERO
        }
    }
    // ANCHOR_END: eval

    /// The TF tabulated at `n_s`×`n_g` nodes (each ≥ 2): [`Tf2dLut`].
    pub fn lut(&self, n_s: usize, n_g: usize) -> Tf2dLut {
        let (n_s, n_g) = (n_s.max(2), n_g.max(2));
        let mut table = Vec::with_capacity(n_s * n_g);
        for j in 0..n_g {
            let g = j as f32 / (n_g - 1) as f32;
            for i in 0..n_s {
                table.push(self.eval(i as f32 / (n_s - 1) as f32, g));
            }
        }
        Tf2dLut { n_s, n_g, table }
    }
}

/// A 2-D TF tabulated at s = i/(n_s − 1), g = j/(n_g − 1), read back bilinearly (as a GPU's
/// filtered 2-D texture does), along s first as [`crate::classification::lut_lookup`] reads a
/// 1-D table, so a table constant in g reads exactly as its 1-D row.
#[derive(Clone, Debug, PartialEq)]
pub struct Tf2dLut {
    n_s: usize,
    n_g: usize,
    /// Row-major, s fastest.
    table: Vec<Vec4>,
}

impl Tf2dLut {
    /// Entries along s and along g.
    pub fn size(&self) -> (usize, usize) {
        (self.n_s, self.n_g)
    }

    /// The entries, s fastest.
    pub fn entries(&self) -> &[Vec4] {
        &self.table
    }

    /// Per s column, the largest α over g (colour 0): a 1-D table that is transparent exactly
    /// where every g is, which empty-space skipping classifies the blocks' s-ranges with.
    pub fn largest_alpha(&self) -> crate::classification::Lut {
        let column = |i: usize| {
            let a = (0..self.n_g)
                .map(|j| self.table[j * self.n_s + i].w)
                .fold(0.0f32, f32::max);
            Vec4::new(0.0, 0.0, 0.0, a)
        };
        crate::classification::Lut::from_entries((0..self.n_s).map(column).collect())
            .expect("a table has at least two columns")
    }

    /// RGBA at (s, g), each clamped to [0, 1]; NaN s or g is empty (all zero)
    /// ([`tf2d_lookup`]).
    pub fn lookup(&self, s: f32, g: f32) -> Vec4 {
        tf2d_lookup(&self.table, self.n_s, self.n_g, s, g)
    }
}

// ANCHOR: tf2d_lookup
/// Reads a table of `n_s`×`n_g` entries (each ≥ 2; s fastest: entry (i, j) at
/// `table[j·n_s + i]`, at s = i/(n_s − 1), g = j/(n_g − 1)) the way a GPU's filtered 2-D
/// texture does: s and g clamped to [0, 1], bilinear between the four entries around them,
/// along s first; NaN s or g is empty (all zero). Lab 11's solution.
pub fn tf2d_lookup(table: &[Vec4], n_s: usize, n_g: usize, s: f32, g: f32) -> Vec4 {
    // ANCHOR: lab_lookup_2d
    if s.is_nan() || g.is_nan() {
        return Vec4::ZERO;
    }
    let x = s.clamp(0.0, 1.0) * (n_s - 1) as f32;
    let y = g.clamp(0.0, 1.0) * (n_g - 1) as f32;
    let i = (x as usize).min(n_s - 2);
    let j = (y as usize).min(n_g - 2);
    let row = |j: usize| {
        let at = |i: usize| table[j * n_s + i];
        at(i).lerp(at(i + 1), x - i as f32)
    };
    row(j).lerp(row(j + 1), y - j as f32)
    // ANCHOR_END: lab_lookup_2d
}
// ANCHOR_END: tf2d_lookup

/// ‖∇s‖·Δ₀ at voxel position `p`: the gradient magnitude in s per reference length, by the
/// render's estimator; what a 2-D TF's g is made from. NaN where a tap is empty.
pub fn gradient_per_delta0(field: &ScalarField, p: Vec3, settings: &GradientSettings) -> f32 {
    gradient(field, p, settings).length() * field.grid().delta0()
}

/// [`gradient_per_delta0`] at every node, in storage order.
pub fn node_gradients(field: &ScalarField, settings: &GradientSettings) -> Vec<f32> {
    let [nx, ny, nz] = field.grid().dims();
    (0..nz)
        .into_par_iter()
        .flat_map_iter(|k| {
            (0..ny).flat_map(move |j| {
                (0..nx).map(move |i| {
                    let p = Vec3::new(i as f32, j as f32, k as f32);
                    gradient_per_delta0(field, p, settings)
                })
            })
        })
        .collect()
}

// ANCHOR: gradient_scale
/// g₉₉.₅: the [`G_PERCENTILE`]th percentile (nearest rank) of [`gradient_per_delta0`] over the
/// field's nodes, NaN ones left out; `None` where no node has a gradient above 0 (a constant
/// field), which maps every g to 0.
pub fn gradient_scale(field: &ScalarField, settings: &GradientSettings) -> Option<f32> {
    percentile_scale(node_gradients(field, settings))
}

/// The scale of [`gradient_scale`] from the nodes' magnitudes.
fn percentile_scale(mut g: Vec<f32>) -> Option<f32> {
    g.retain(|v| !v.is_nan());
    if g.is_empty() {
        return None;
    }
    let rank = ((G_PERCENTILE / 100.0 * g.len() as f64).ceil() as usize).clamp(1, g.len());
    let (_, &mut v, _) = g.select_nth_unstable_by(rank - 1, f32::total_cmp);
    (v > 0.0).then_some(v)
}
// ANCHOR_END: gradient_scale

/// The joint histogram of (s, g) over the field's nodes: `bins.0` bins of s by `bins.1` of g
/// (each ≥ 1), counts s fastest, g = 0 in the first row; g as a [`GradientClassifier`] with
/// `scale` maps it (values at g ≥ 1 in the last row). Nodes with NaN s or g are left out.
pub fn joint_histogram(
    field: &ScalarField,
    gradients: &[f32],
    scale: Option<f32>,
    bins: (usize, usize),
) -> Vec<u64> {
    let (n_s, n_g) = (bins.0.max(1), bins.1.max(1));
    let mut counts = vec![0u64; n_s * n_g];
    let bin = |v: f32, n: usize| ((v * n as f32) as usize).min(n - 1);
    for (&s, &g) in field.values().iter().zip(gradients) {
        if s.is_nan() || g.is_nan() {
            continue;
        }
        let g = scale.map_or(0.0, |scale| (g / scale).clamp(0.0, 1.0));
        counts[bin(g, n_g) * n_s + bin(s, n_s)] += 1;
    }
    counts
}

/// A picture of a [`joint_histogram`] of `bins.0`×`bins.1` counts: s to the right, g upwards,
/// one pixel per bin, darker for more nodes on a log scale (log(1 + count) over the largest's),
/// so the sparse arches between materials show beside the materials' crowded feet.
pub fn histogram_image(counts: &[u64], bins: (usize, usize)) -> image::RgbImage {
    let (n_s, n_g) = bins;
    let top = counts.iter().copied().max().unwrap_or(0).max(1) as f64;
    image::RgbImage::from_fn(n_s as u32, n_g as u32, |x, y| {
        let c = counts[(n_g - 1 - y as usize) * n_s + x as usize] as f64;
        let v = 255.0 * (1.0 - (c.ln_1p() / top.ln_1p()));
        image::Rgb([v.round() as u8; 3])
    })
}

/// A 2-D TF bound to a volume: its table and the volume's g₉₉.₅, what the renderers classify
/// with ([`ClassifyGradient`]).
#[derive(Clone, Debug, PartialEq)]
pub struct GradientClassifier {
    /// The table.
    pub lut: Tf2dLut,
    /// g₉₉.₅ in s per Δ₀ ([`gradient_scale`]); `None` maps every g to 0.
    pub scale: Option<f32>,
}

impl GradientClassifier {
    /// `tf` tabulated at [`DEFAULT_TABLE`], with the scale of `field` under `settings`.
    pub fn new(
        tf: &Tf2d,
        field: &ScalarField,
        settings: &GradientSettings,
    ) -> GradientClassifier {
        GradientClassifier {
            lut: tf.lut(DEFAULT_TABLE.0, DEFAULT_TABLE.1),
            scale: gradient_scale(field, settings),
        }
    }

    /// g ∈ [0, 1] for a magnitude of `per_delta0` s per Δ₀ (NaN stays NaN).
    pub fn g(&self, per_delta0: f32) -> f32 {
        match self.scale {
            Some(scale) if !per_delta0.is_nan() => (per_delta0 / scale).clamp(0.0, 1.0),
            Some(_) => f32::NAN,
            None => 0.0,
        }
    }

    /// RGBA at s for a gradient magnitude of `per_delta0` s per Δ₀.
    pub fn classify_gradient(&self, s: f32, per_delta0: f32) -> Vec4 {
        self.lut.lookup(s, self.g(per_delta0))
    }
}

impl Classify for GradientClassifier {
    /// The table at g = 0: what a renderer reads where it has no gradient to hand. The
    /// renderers read [`GradientClassifier::classify_gradient`] wherever they sample.
    fn classify(&self, s: f32) -> Vec4 {
        self.lut.lookup(s, 0.0)
    }
}

impl ClassifyPreIntegrated for GradientClassifier {}

/// What the renderers classify with: lesson 8's [`ClassifyPreIntegrated`], and the 2-D TF that
/// classification by (s, g) reads where the classifier is one (the earlier lessons' contracts
/// know nothing of gradients in classification: this trait adds it).
pub trait ClassifyGradient: ClassifyPreIntegrated {
    /// The 2-D TF, if this classifier is one; `None` by default.
    fn by_gradient(&self) -> Option<&GradientClassifier> {
        None
    }
}

impl ClassifyGradient for GradientClassifier {
    fn by_gradient(&self) -> Option<&GradientClassifier> {
        Some(self)
    }
}

impl ClassifyGradient for Classifier {}

impl ClassifyGradient for crate::classification::Lut {}

impl ClassifyGradient for crate::classification::TransferFunction {}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(json: &str) -> Result<Tf2d, Tf2dError> {
        Tf2d::from_json(json, Some("t.json"))
    }

    /// Each malformed file gets its own one-line message naming what is wrong.
    #[test]
    fn malformed_files_say_what_is_wrong() {
        let cases = [
            (
                r#"{"widgets": [{"shape": "box", "s": [0.6, 0.4], "g": [0, 1], "rgba": [1, 1, 1, 1]}]}"#,
                "widget 1 (box): s = [0.6, 0.4]: s0 exceeds s1",
            ),
            (
                r#"{"widgets": [{"shape": "box", "s": [0, 1], "g": [0.9, 0.1], "rgba": [1, 1, 1, 1]}]}"#,
                "g = [0.9, 0.1]: g0 exceeds g1",
            ),
            (
                r#"{"widgets": [{"shape": "box", "s": [0, 1], "g": [0, 1.5], "rgba": [1, 1, 1, 1]}]}"#,
                "g = [0, 1.5] is outside [0, 1]",
            ),
            (
                r#"{"widgets": [{"shape": "box", "s": [0, 1], "rgba": [1, 1, 1, 1]}]}"#,
                "missing field `g`",
            ),
            (
                r#"{"widgets": [{"shape": "circle", "s": [0, 1], "g": [0, 1], "rgba": [1, 1, 1, 1]}]}"#,
                "unknown variant `circle`",
            ),
            (
                r#"{"widgets": [{"shape": "triangle", "s": 0.5, "width": 0.2, "g": [0, 0], "rgba": [1, 1, 1, 1]}]}"#,
                "widget 1 (triangle): g1 = 0",
            ),
            (
                r#"{"widgets": [{"shape": "box", "s": [0, 1], "g": [0, 1], "rgba": [1, 1, 1, 1], "soft": 2}]}"#,
                "soft = 2 is outside [0, 1]",
            ),
            (
                r#"{"widgets": [{"shape": "triangle", "s": [0, 1], "width": 0.2, "g": [0, 1], "rgba": [1, 1, 1, 1]}]}"#,
                "widget 1 (triangle): a triangle's s is its apex, one number",
            ),
            (
                r#"{"widgets": [{"shape": "triangle", "s": 0.5, "g": [0, 1], "rgba": [1, 1, 1, 1]}]}"#,
                "missing field `width`",
            ),
            (
                r#"{"version": 2, "widgets": []}"#,
                "version 2 is not supported",
            ),
        ];
        for (json, expected) in cases {
            let e = file(json).expect_err(json).to_string();
            assert!(
                e.contains(expected),
                "{json}\n gave: {e}\n wanted: {expected}"
            );
            assert!(e.starts_with("2-D transfer function t.json"), "{e}");
            assert!(!e.contains('\n'), "{e}");
        }
    }

    /// A file without a version is version 1, and a TF survives a round trip through its file.
    #[test]
    fn the_file_round_trips() {
        let tf = file(
            r#"{"widgets": [
                {"shape": "box", "s": [0.2, 0.5], "g": [0, 1], "rgba": [1, 0.5, 0.25, 0.5]},
                {"shape": "triangle", "s": 0.4, "width": 0.3, "g": [0.2, 1], "rgba": [1, 1, 1, 0.75], "soft": 0.5}
            ]}"#,
        )
        .unwrap();
        assert_eq!(tf.widgets().len(), 2);
        assert_eq!(file(&tf.to_json()).unwrap(), tf);
    }

    /// The later widget composites over the earlier on premultiplied colour: red α ½ under
    /// blue α ½ gives α = ¾ and colour (⅓, 0, ⅔) (blue's ½ over red's ½·½).
    #[test]
    fn overlapping_widgets_composite_in_list_order() {
        let w = |rgb: [f32; 3]| Widget {
            shape: Shape::Box {
                s: [0.0, 1.0],
                g: [0.0, 1.0],
            },
            rgba: [rgb[0], rgb[1], rgb[2], 0.5],
            soft: 0.0,
        };
        let tf = Tf2d::new(vec![w([1.0, 0.0, 0.0]), w([0.0, 0.0, 1.0])]).unwrap();
        let v = tf.eval(0.5, 0.5);
        assert!(
            (v - Vec4::new(1.0 / 3.0, 0.0, 2.0 / 3.0, 0.75))
                .abs()
                .max_element()
                < 1e-6,
            "{v}"
        );
    }

    /// The triangle's edges: at g = g1 it is `width` wide; at half g1, half as wide; below
    /// g0 nothing.
    #[test]
    fn the_triangle_widens_with_g() {
        let w = Widget {
            shape: Shape::Triangle {
                s: 0.5,
                width: 0.4,
                g: [0.2, 1.0],
            },
            rgba: [1.0; 4],
            soft: 0.0,
        };
        assert_eq!(w.weight(0.69, 1.0), 1.0);
        assert_eq!(w.weight(0.71, 1.0), 0.0);
        assert_eq!(w.weight(0.59, 0.5), 1.0);
        assert_eq!(w.weight(0.61, 0.5), 0.0);
        assert_eq!(w.weight(0.5, 0.19), 0.0);
        // Its outline: the cut-off edge at g0 (0.08 wide), the top at g1 (0.4 wide).
        let [a, b, c, d] = w.corners();
        assert!(
            (b.0 - a.0 - 0.08).abs() < 1e-6 && a.1 == 0.2 && b.1 == 0.2,
            "{a:?} {b:?}"
        );
        assert!(
            (c.0 - d.0 - 0.4).abs() < 1e-6 && c.1 == 1.0 && d.1 == 1.0,
            "{c:?} {d:?}"
        );
        // soft ½: across s the weight falls linearly from the inner half to the edge; the
        // top, g = 1 on the square's border, and the cut-off are hard.
        let soft = Widget { soft: 0.5, ..w };
        assert!((soft.weight(0.65, 1.0) - 0.5).abs() < 1e-5);
        assert_eq!(soft.weight(0.5, 1.0), 1.0);
        assert_eq!(soft.weight(0.5, 0.2), 1.0);
    }

    /// A constant field has no gradient: g is 0 everywhere rather than 0/0.
    #[test]
    fn a_constant_field_has_no_scale() {
        let field = ScalarField::from_fn([4, 4, 4], Vec3::ONE, |_, _, _| 0.5).unwrap();
        assert_eq!(gradient_scale(&field, &GradientSettings::default()), None);
    }
}
