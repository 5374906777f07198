//! Classification: piecewise-linear 1-D transfer functions mapping s to (r,g,b,α), their
//! presets, file format and lookup tables (lesson 2; book chapter "Classification"; viewer
//! panel "Classification").
//!
//! # The TF file format, version 1
//! ```json
//! {"version": 1, "points": [{"s": 0.0, "rgba": [0, 0, 0, 0]}, {"s": 1.0, "rgba": [1, 1, 1, 1]}]}
//! ```
//! `version` is optional (1 when absent); `name` is an optional string. `points` holds at least
//! one control point; `s` is non-decreasing in [0, 1] and every component lies in [0, 1]. An equal
//! pair of `s` makes a step: the later point applies from s on. Below the first point and above
//! the last the end values hold. Colours are non-premultiplied; α is the opacity of one
//! reference length Δ₀ (the smallest voxel spacing).

pub mod figures;
pub mod lab;
#[cfg(feature = "viewer")]
pub mod panel;
#[cfg(test)]
mod properties;

use crate::lesson::{Figure, Lesson, Stage, Toggle};
use glam::Vec4;
use serde::de::{self, DeserializeSeed, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};
use std::fmt;
use std::path::Path;
use thiserror::Error;

/// Lesson 2's entry in the registry (`lessons::LESSONS`).
pub const LESSON: Lesson = Lesson {
    number: 2,
    title: "Classification",
    stage: Stage::Classification,
    modules: &["classification"],
    folder: "l02_classification",
    chapters: &["02-classification.md"],
    program: "lesson02_classification",
    figures: &[
        Figure {
            file: "tf-spectrum.png",
            caption: "the default transfer function: colour bar and opacity",
        },
        Figure {
            file: "classification-presets.png",
            caption: "Marschner–Lobb under each preset",
        },
    ],
    toggles: &[TF, CLASSIFY, WINDOW, CT_WINDOW],
};

/// The transfer-function preset.
pub const TF: Toggle = Toggle {
    label: "transfer function",
    flags: &["--tf"],
};

/// Post-, pre- or pre-integrated classification.
pub const CLASSIFY: Toggle = Toggle {
    label: "classify",
    flags: &["--classification"],
};

/// A window/level transfer function: a grey and opacity ramp over a window of s.
pub const WINDOW: Toggle = Toggle {
    label: "window/level (right-drag on the image)",
    flags: &["--window"],
};

/// A named CT window, in Hounsfield units.
pub const CT_WINDOW: Toggle = Toggle {
    label: "CT window (HU)",
    flags: &["--window-preset"],
};

/// The one file-format version this crate reads and writes.
pub const TF_FORMAT_VERSION: u32 = 1;

/// One control point: a scalar position and the non-premultiplied colour and opacity there.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ControlPoint {
    /// Position in s ∈ [0, 1].
    pub s: f32,
    /// Red, green, blue and α, each in [0, 1].
    pub rgba: [f32; 4],
}

/// Anything that maps s to non-premultiplied RGBA: a [`TransferFunction`] or its [`Lut`].
/// This is the classification stage's contract with the renderer.
pub trait Classify: Sync {
    /// Colour and opacity (of one reference length Δ₀) at s; NaN s is empty (all zero).
    fn classify(&self, s: f32) -> Vec4;
}

/// Why a transfer function was rejected.
#[derive(Debug, Error)]
pub enum TfError {
    /// The file could not be read.
    #[error("cannot read transfer function {path}: {error}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        error: std::io::Error,
    },
    /// The JSON is malformed or breaks a rule of the format.
    #[error("transfer function{file}: line {line}, column {column}: {message}")]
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
    /// Points built in code broke a rule of the format.
    #[error("invalid transfer function: {0}")]
    Invalid(String),
    /// A preset name that does not exist.
    #[error("unknown transfer function preset {0:?} (presets: {presets})", presets = preset_names().join(", "))]
    UnknownPreset(String),
}

fn check_point(p: &ControlPoint) -> Result<(), String> {
    if !(0.0..=1.0).contains(&p.s) {
        return Err(format!("s = {} is outside [0,1]", p.s));
    }
    if let Some(c) = p.rgba.iter().find(|c| !(0.0..=1.0).contains(*c)) {
        return Err(format!("component {c} at s = {} is outside [0,1]", p.s));
    }
    Ok(())
}

fn check_order(prev: &ControlPoint, p: &ControlPoint) -> Result<(), String> {
    if p.s < prev.s {
        return Err(format!(
            "s = {} follows s = {}: s must be non-decreasing",
            p.s, prev.s
        ));
    }
    Ok(())
}

/// Reads one control point and checks it against the format's rules and the point before
/// it inside the point's own map, so that an error carries the position of that point.
struct PointSeed(Option<ControlPoint>);

impl<'de> DeserializeSeed<'de> for PointSeed {
    type Value = ControlPoint;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<ControlPoint, D::Error> {
        d.deserialize_struct("ControlPoint", &["s", "rgba"], self)
    }
}

impl<'de> Visitor<'de> for PointSeed {
    type Value = ControlPoint;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a control point {\"s\": …, \"rgba\": [r, g, b, a]}")
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<ControlPoint, A::Error> {
        let (mut s, mut rgba) = (None, None);
        while let Some(key) = map.next_key::<String>()? {
            match key.as_str() {
                "s" if s.is_none() => s = Some(map.next_value::<f32>()?),
                "rgba" if rgba.is_none() => rgba = Some(map.next_value::<[f32; 4]>()?),
                "s" | "rgba" => {
                    return Err(de::Error::custom(format!("duplicate field `{key}`")));
                }
                other => return Err(de::Error::unknown_field(other, &["s", "rgba"])),
            }
        }
        let s = s.ok_or_else(|| de::Error::missing_field("s"))?;
        let rgba = rgba.ok_or_else(|| de::Error::missing_field("rgba"))?;
        let p = ControlPoint { s, rgba };
        check_point(&p).map_err(de::Error::custom)?;
        if let Some(prev) = &self.0 {
            check_order(prev, &p).map_err(de::Error::custom)?;
        }
        Ok(p)
    }
}

/// The point list, validated while it is read.
struct Points(Vec<ControlPoint>);

impl<'de> Deserialize<'de> for Points {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Points;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a list of control points {\"s\": …, \"rgba\": [r, g, b, a]}")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Points, A::Error> {
                let mut points: Vec<ControlPoint> = Vec::new();
                while let Some(p) = seq.next_element_seed(PointSeed(points.last().copied()))? {
                    points.push(p);
                }
                if points.is_empty() {
                    return Err(de::Error::custom(
                        "points must hold at least one control point",
                    ));
                }
                Ok(Points(points))
            }
        }
        d.deserialize_seq(V)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TfFile {
    version: Option<u32>,
    #[allow(dead_code)]
    name: Option<String>,
    points: Option<Points>,
    window: Option<Window>,
}

#[derive(Serialize)]
struct TfFileOut<'a> {
    version: u32,
    #[serde(skip_serializing_if = "Option::is_none")]
    window: Option<Window>,
    #[serde(skip_serializing_if = "Option::is_none")]
    points: Option<&'a [ControlPoint]>,
}

/// A window/level transfer function's window, in s units: s from `centre − width/2` to
/// `centre + width/2` maps linearly onto grey 0 → 1 and opacity 0 → 1 (clamped outside), as
/// a clinical viewer's window and level map values onto the display.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Window {
    /// The window's centre C (the level), s units.
    pub centre: f32,
    /// The window's width W > 0, s units.
    pub width: f32,
}

impl Window {
    /// The whole range: C = ½, W = 1 (s = 0 black and clear, s = 1 white and opaque).
    pub const FULL: Window = Window {
        centre: 0.5,
        width: 1.0,
    };
    /// The centres the viewer offers, s units (a window may reach past [0, 1]).
    pub const CENTRES: std::ops::RangeInclusive<f32> = -1.0..=2.0;
    /// The widths the viewer offers, s units.
    pub const WIDTHS: std::ops::RangeInclusive<f32> = 1e-3..=4.0;

    /// The window of `centre` and `width` given in data units (e.g. HU), in s units through
    /// the normalisation `range` (lo, hi) that maps lo to s = 0 and hi to s = 1.
    pub fn from_data_units(centre: f64, width: f64, (lo, hi): (f64, f64)) -> Window {
        Window {
            centre: ((centre - lo) / (hi - lo)) as f32,
            width: (width / (hi - lo)) as f32,
        }
    }
}

/// Clinical CT windows (centre, width) in Hounsfield units, for data whose values are HU:
/// `--window-preset NAME` maps one onto s through the volume's range.
pub const WINDOW_PRESETS: &[(&str, f64, f64)] = &[
    ("brain", 40.0, 80.0),
    ("soft-tissue", 40.0, 400.0),
    ("lung", -600.0, 1500.0),
    ("bone", 400.0, 1800.0),
];

/// A piecewise-linear transfer function over s ∈ [0, 1]. Valid by construction.
#[derive(Clone, Debug, PartialEq)]
pub struct TransferFunction {
    points: Vec<ControlPoint>,
    /// The window this TF was made from, if it is a window/level TF (kept for its file).
    window: Option<Window>,
}

impl TransferFunction {
    /// Builds a TF from control points, checking the format's rules (see the module docs).
    pub fn new(points: Vec<ControlPoint>) -> Result<TransferFunction, TfError> {
        if points.is_empty() {
            return Err(TfError::Invalid(
                "at least one control point is needed".into(),
            ));
        }
        for p in &points {
            check_point(p).map_err(TfError::Invalid)?;
        }
        for w in points.windows(2) {
            check_order(&w[0], &w[1]).map_err(TfError::Invalid)?;
        }
        Ok(TransferFunction {
            points,
            window: None,
        })
    }

    // ANCHOR: window
    /// The window/level TF of `window`: grey and opacity v(s) = clamp((s − C + W/2)/W, 0, 1),
    /// as control points at 0, the window's ends inside [0, 1], and 1. A width that is not a
    /// finite number > 0, or a centre that is not finite, is refused.
    pub fn window(window: Window) -> Result<TransferFunction, TfError> {
        let Window { centre, width } = window;
        if !(width.is_finite() && width > 0.0) {
            return Err(TfError::Invalid(format!(
                "window width {width}: it must be a finite number > 0"
            )));
        }
        if !centre.is_finite() {
            return Err(TfError::Invalid(format!(
                "window centre {centre}: it must be a finite number"
            )));
        }
        let (lo, hi) = (centre - width / 2.0, centre + width / 2.0);
        // Exactly 0 and 1 at and beyond the ends (in f32, (hi − lo)/W need not be 1, and an
        // opacity a hair below 1 is far from opaque for a short segment).
        let v = |s: f32| {
            if s <= lo {
                0.0
            } else if s >= hi {
                1.0
            } else {
                ((s - lo) / width).clamp(0.0, 1.0)
            }
        };
        let mut at: Vec<f32> = vec![0.0];
        at.extend([lo, hi].into_iter().filter(|&s| s > 0.0 && s < 1.0));
        at.push(1.0);
        at.dedup();
        let points = at
            .into_iter()
            .map(|s| ControlPoint { s, rgba: [v(s); 4] })
            .collect();
        let mut tf = TransferFunction::new(points)?;
        tf.window = Some(window);
        Ok(tf)
    }
    // ANCHOR_END: window

    /// The window this TF was made from ([`TransferFunction::window`]), if any.
    pub fn window_of(&self) -> Option<Window> {
        self.window
    }

    /// The control points, in order.
    pub fn points(&self) -> &[ControlPoint] {
        &self.points
    }

    /// Parses the JSON file format; `file` names the source in error messages.
    pub fn from_json(text: &str, file: Option<&str>) -> Result<TransferFunction, TfError> {
        let parsed: TfFile = serde_json::from_str(text).map_err(|e| {
            let message = e.to_string();
            // serde_json appends " at line L column C"; the error states those separately.
            let message = match message.rfind(" at line ") {
                Some(i) => message[..i].to_string(),
                None => message,
            };
            TfError::Parse {
                file: file.map(|f| format!(" {f}")).unwrap_or_default(),
                line: e.line(),
                column: e.column(),
                message,
            }
        })?;
        if let Some(v) = parsed.version
            && v != TF_FORMAT_VERSION
        {
            return Err(TfError::Parse {
                file: file.map(|f| format!(" {f}")).unwrap_or_default(),
                line: 1,
                column: 1,
                message: format!("version {v} is not supported (this build reads version 1)"),
            });
        }
        match (parsed.points, parsed.window) {
            (Some(points), None) => TransferFunction::new(points.0),
            (None, Some(window)) => TransferFunction::window(window),
            (points, _) => Err(TfError::Parse {
                file: file.map(|f| format!(" {f}")).unwrap_or_default(),
                line: 1,
                column: 1,
                message: if points.is_some() {
                    "a TF file holds either \"points\" or a \"window\", not both".into()
                } else {
                    "a TF file needs \"points\" or a \"window\"".into()
                },
            }),
        }
    }

    /// Reads a TF file.
    pub fn load(path: &Path) -> Result<TransferFunction, TfError> {
        let text = std::fs::read_to_string(path).map_err(|source| TfError::Io {
            path: path.display().to_string(),
            error: source,
        })?;
        TransferFunction::from_json(&text, Some(&path.display().to_string()))
    }

    /// The TF in the file format (version 1), pretty-printed.
    pub fn to_json(&self) -> String {
        let out = TfFileOut {
            version: TF_FORMAT_VERSION,
            window: self.window,
            points: self.window.is_none().then_some(&self.points[..]),
        };
        serde_json::to_string_pretty(&out).expect("plain numbers always serialise")
    }

    /// A preset by name, or a TF file if `name` is not a preset: what `--tf` accepts.
    pub fn preset_or_file(name: &str) -> Result<TransferFunction, TfError> {
        match preset(name) {
            Some(tf) => Ok(tf),
            None if name.ends_with(".json") || Path::new(name).exists() => {
                TransferFunction::load(Path::new(name))
            }
            None => Err(TfError::UnknownPreset(name.to_string())),
        }
    }

    /// A new point at `s` with opacity `alpha` and the colour the TF has there, inserted after
    /// any points at the same s; returns its index. Values clamp to [0, 1]. Editing a
    /// window/level TF makes it a plain one (its file then records the points).
    pub fn add_point(&mut self, s: f32, alpha: f32) -> usize {
        self.window = None;
        let s = s.clamp(0.0, 1.0);
        let rgb = self.eval(s).truncate().to_array();
        let at = self.points.partition_point(|p| p.s <= s);
        let rgba = [rgb[0], rgb[1], rgb[2], alpha.clamp(0.0, 1.0)];
        self.points.insert(at, ControlPoint { s, rgba });
        at
    }

    /// Moves point `i` to `s` (kept between its neighbours, so the order holds) and opacity
    /// `alpha` (clamped to [0, 1]); an index out of range changes nothing.
    pub fn move_point(&mut self, i: usize, s: f32, alpha: f32) {
        if i >= self.points.len() {
            return;
        }
        self.window = None;
        let lo = if i == 0 { 0.0 } else { self.points[i - 1].s };
        let hi = self.points.get(i + 1).map_or(1.0, |p| p.s);
        self.points[i].s = s.clamp(lo, hi);
        self.points[i].rgba[3] = alpha.clamp(0.0, 1.0);
    }

    /// Sets the colour of point `i` (components clamped to [0, 1]).
    pub fn set_colour(&mut self, i: usize, rgb: [f32; 3]) {
        if let Some(p) = self.points.get_mut(i) {
            self.window = None;
            for (c, v) in p.rgba.iter_mut().zip(rgb) {
                *c = v.clamp(0.0, 1.0);
            }
        }
    }

    /// Removes point `i`; the last point stays (a TF has at least one).
    pub fn remove_point(&mut self, i: usize) {
        if self.points.len() > 1 && i < self.points.len() {
            self.window = None;
            self.points.remove(i);
        }
    }

    // ANCHOR: classify
    /// Evaluates the TF at s: clamps s to [0, 1], holds the end values outside the control
    /// points, interpolates linearly between neighbours, and at a step (two points with equal
    /// s) takes the later one from s on. NaN s is empty (all zero).
    pub fn eval(&self, s: f32) -> Vec4 {
        if s.is_nan() {
            return Vec4::ZERO;
        }
        let s = s.clamp(0.0, 1.0);
        let p = &self.points;
        // The first point strictly after s; the one before it is the last point at or below s.
        let upper = p.partition_point(|c| c.s <= s);
        if upper == 0 {
            return Vec4::from_array(p[0].rgba);
        }
        if upper == p.len() {
            return Vec4::from_array(p[p.len() - 1].rgba);
        }
        let (a, b) = (&p[upper - 1], &p[upper]);
        let t = (s - a.s) / (b.s - a.s);
        Vec4::from_array(a.rgba).lerp(Vec4::from_array(b.rgba), t)
    }
    // ANCHOR_END: classify

    /// A lookup table of `n` ≥ 2 entries sampling the TF at s = i/(n−1); `n` below 2 is raised
    /// to 2.
    pub fn lut(&self, n: usize) -> Lut {
        let n = n.max(2);
        let table = (0..n)
            .map(|i| self.eval(i as f32 / (n - 1) as f32))
            .collect();
        Lut { table }
    }
}

impl Classify for TransferFunction {
    fn classify(&self, s: f32) -> Vec4 {
        self.eval(s)
    }
}

/// A transfer function tabulated at n equally spaced s, read back by linear interpolation
/// between entries (as a GPU's filtered 1-D texture does).
#[derive(Clone, Debug, PartialEq)]
pub struct Lut {
    table: Vec<Vec4>,
}

impl Lut {
    /// A LUT of the given entries at s = i/(n−1); `None` for fewer than two.
    pub fn from_entries(table: Vec<Vec4>) -> Option<Lut> {
        (table.len() >= 2).then_some(Lut { table })
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.table.len()
    }

    /// Always false: a LUT has at least two entries.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The entries, at s = i/(n−1).
    pub fn entries(&self) -> &[Vec4] {
        &self.table
    }
}

impl Classify for Lut {
    #[inline]
    fn classify(&self, s: f32) -> Vec4 {
        lut_lookup(&self.table, s)
    }
}

// ANCHOR: lut_lookup
/// Reads a table of n ≥ 2 entries at s = i/(n−1) the way a GPU's filtered 1-D texture does:
/// s clamped to [0, 1], linear interpolation between the two entries around it; NaN s is
/// empty (all zero). Lab 2's solution.
#[inline]
pub fn lut_lookup(table: &[Vec4], s: f32) -> Vec4 {
    // ANCHOR: lab_lookup
    if s.is_nan() {
        return Vec4::ZERO;
    }
    let x = s.clamp(0.0, 1.0) * (table.len() - 1) as f32;
    let i = (x as usize).min(table.len() - 2);
    table[i].lerp(table[i + 1], x - i as f32)
    // ANCHOR_END: lab_lookup
}
// ANCHOR_END: lut_lookup

/// The L1 distance ∫₀¹ |LUT(s) − TF(s)| ds (summed over the four channels) of an `n`-entry
/// LUT, by the midpoint rule on `samples` points.
pub fn lut_l1_error(tf: &TransferFunction, n: usize, samples: usize) -> f64 {
    let lut = tf.lut(n);
    let samples = samples.max(1);
    (0..samples)
        .map(|i| {
            let s = (i as f32 + 0.5) / samples as f32;
            (lut.classify(s) - tf.eval(s)).abs().element_sum() as f64
        })
        .sum::<f64>()
        / samples as f64
}

/// A named built-in transfer function.
pub struct Preset {
    /// The `--tf` name.
    pub name: &'static str,
    /// What it shows, for `--help` and the viewer.
    pub description: &'static str,
    points: &'static [(f32, [f32; 4])],
}

/// The presets; the first is the default.
pub const PRESETS: &[Preset] = &[
    Preset {
        name: "spectrum",
        description: "default: transparent at s = 0, then blue → green → yellow → red with \
                      opacity rising to 0.35 at s = 1",
        points: &[
            (0.0, [0.0, 0.0, 0.0, 0.0]),
            (0.2, [0.1, 0.2, 0.9, 0.0]),
            (0.4, [0.1, 0.8, 0.4, 0.04]),
            (0.6, [0.9, 0.9, 0.1, 0.12]),
            (0.8, [0.95, 0.4, 0.1, 0.25]),
            (1.0, [0.9, 0.1, 0.1, 0.35]),
        ],
    },
    Preset {
        name: "ramp",
        description: "grey s, opacity 0 up to s = 0.3 rising linearly to 1 at s = 0.7",
        points: &[
            (0.0, [0.0, 0.0, 0.0, 0.0]),
            (0.3, [0.3, 0.3, 0.3, 0.0]),
            (0.7, [0.7, 0.7, 0.7, 1.0]),
            (1.0, [1.0, 1.0, 1.0, 1.0]),
        ],
    },
    Preset {
        name: "ct",
        description: "for CT-like data: faint skin tone from s = 0.15, opaque bone white from 0.45",
        points: &[
            (0.0, [0.0, 0.0, 0.0, 0.0]),
            (0.15, [0.8, 0.5, 0.4, 0.0]),
            (0.25, [0.9, 0.6, 0.5, 0.03]),
            (0.4, [0.9, 0.7, 0.6, 0.03]),
            (0.45, [1.0, 1.0, 0.9, 0.3]),
            (1.0, [1.0, 1.0, 1.0, 0.8]),
        ],
    },
    Preset {
        name: "cold",
        description: "low values opaque blue fading to transparent at s = 0.85: cold anomalies \
                      in a nearly uniform field (the deep-convection plumes)",
        points: &[
            (0.0, [0.1, 0.2, 1.0, 0.5]),
            (0.6, [0.3, 0.8, 1.0, 0.1]),
            (0.85, [1.0, 1.0, 1.0, 0.0]),
        ],
    },
    Preset {
        name: "step",
        description: "transparent below s = 0.5, white with opacity 0.5 from s = 0.5 on",
        points: &[(0.5, [0.0, 0.0, 0.0, 0.0]), (0.5, [1.0, 1.0, 1.0, 0.5])],
    },
    Preset {
        name: "peak",
        description: "a narrow orange opacity peak at s = 0.5 (width 0.04): a high-frequency TF",
        points: &[
            (0.0, [1.0, 0.6, 0.2, 0.0]),
            (0.48, [1.0, 0.6, 0.2, 0.0]),
            (0.5, [1.0, 0.6, 0.2, 0.8]),
            (0.52, [1.0, 0.6, 0.2, 0.0]),
        ],
    },
];

/// The name of the default preset.
pub const DEFAULT_PRESET: &str = "spectrum";

/// The preset called `name`, if there is one.
pub fn preset(name: &str) -> Option<TransferFunction> {
    let p = PRESETS.iter().find(|p| p.name == name)?;
    let points = p
        .points
        .iter()
        .map(|&(s, rgba)| ControlPoint { s, rgba })
        .collect();
    Some(TransferFunction::new(points).expect("built-in presets follow the format's rules"))
}

/// The preset names, default first.
pub fn preset_names() -> Vec<&'static str> {
    PRESETS.iter().map(|p| p.name).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimal_file_from_the_issue_parses() {
        let tf = TransferFunction::from_json(
            r#"{"points": [{"s": 0.0, "rgba": [0, 0, 0, 0]}, {"s": 1.0, "rgba": [1, 1, 1, 1]}]}"#,
            None,
        )
        .unwrap();
        assert_eq!(tf.eval(0.25), Vec4::splat(0.25));
        let again = TransferFunction::from_json(&tf.to_json(), None).unwrap();
        assert_eq!(again, tf);
    }

    #[test]
    fn errors_name_the_line() {
        let text = "{\"points\": [\n {\"s\": 0.5, \"rgba\": [0, 0, 0, 0]},\n {\"s\": 0.2, \"rgba\": [1, 1, 1, 1]}\n]}";
        match TransferFunction::from_json(text, Some("x.json")) {
            Err(TfError::Parse { line, message, .. }) => {
                assert_eq!(line, 3, "{message}");
                assert!(message.contains("non-decreasing"), "{message}");
            }
            other => panic!("expected a parse error, got {other:?}"),
        }
        let text = "{\"points\": [\n\n {\"s\": 0.5, \"rgba\": [0, 0, 2, 0]}]}";
        match TransferFunction::from_json(text, None) {
            Err(TfError::Parse { line, message, .. }) => {
                assert_eq!(line, 3);
                assert!(message.contains("outside [0,1]"), "{message}");
            }
            other => panic!("expected a parse error, got {other:?}"),
        }
        let err = TransferFunction::from_json("{\"points\": [}", Some("y.json")).unwrap_err();
        assert!(
            err.to_string()
                .starts_with("transfer function y.json: line 1"),
            "{err}"
        );
        assert!(TransferFunction::from_json("{\"points\": []}", None).is_err());
        assert!(
            TransferFunction::from_json(
                "{\"version\": 2, \"points\": [{\"s\": 0, \"rgba\": [0,0,0,0]}]}",
                None
            )
            .is_err()
        );
        assert!(TransferFunction::from_json("{\"pionts\": []}", None).is_err());
    }

    #[test]
    fn step_takes_the_later_point_from_s_on() {
        let tf = preset("step").unwrap();
        assert_eq!(tf.eval(0.5), Vec4::new(1.0, 1.0, 1.0, 0.5));
        assert_eq!(tf.eval(0.4999), Vec4::ZERO);
        assert_eq!(tf.eval(f32::NAN), Vec4::ZERO);
    }

    #[test]
    fn editing_keeps_the_rules() {
        let mut tf = preset("ramp").unwrap();
        let i = tf.add_point(0.5, 0.9);
        assert_eq!(tf.points()[i].s, 0.5);
        assert!((tf.eval(0.5).w - 0.9).abs() < 1e-6);
        // Moving past a neighbour stops at it; the points stay sorted and valid.
        tf.move_point(i, 2.0, -1.0);
        assert_eq!(tf.points()[i].s, tf.points()[i + 1].s);
        assert_eq!(tf.points()[i].rgba[3], 0.0);
        assert!(TransferFunction::new(tf.points().to_vec()).is_ok());
        tf.set_colour(i, [2.0, 0.5, -1.0]);
        assert_eq!(tf.points()[i].rgba[..3], [1.0, 0.5, 0.0]);
        let n = tf.points().len();
        tf.remove_point(i);
        assert_eq!(tf.points().len(), n - 1);
        let mut one = preset("step").unwrap();
        one.remove_point(0);
        one.remove_point(0);
        assert_eq!(one.points().len(), 1);
    }

    #[test]
    fn every_preset_builds() {
        for name in preset_names() {
            assert!(preset(name).is_some());
        }
        assert_eq!(preset_names()[0], DEFAULT_PRESET);
    }
}
