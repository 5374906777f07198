//! Lesson 11's viewer panel: volumetric shadows with the light's direction, and the 2-D
//! transfer function's toggle with its editor over the volume's joint (s, g) histogram.

use super::tf2d::{self, Shape, Tf2d, Widget};
use super::{SHADOWS, TF2D};
use crate::gradient::GradientSettings;
use crate::illumination::Light;
use crate::panel::{LessonPanel, PanelView};
use crate::traversal::Mode;
use std::path::Path;

/// The editor's side in points: s across, g up.
const SIDE: egui::Vec2 = egui::vec2(300.0, 200.0);
/// Histogram bins along s and g.
const BINS: (usize, usize) = (256, 200);
/// How near (in points) a press must land to a handle to grab it.
const GRAB: f32 = 7.0;

/// Lesson 11's controls, with the editor's state between frames.
pub struct Panel {
    /// The widgets the toggle turns back on.
    kept: Tf2d,
    selected: usize,
    dragging: Option<Drag>,
    /// The histogram's texture and what it was made from (the volume's address, dims and
    /// the gradient estimator).
    histogram: Option<(HistogramKey, egui::TextureHandle)>,
    path: String,
}

#[derive(Clone, Copy, PartialEq)]
struct HistogramKey {
    field: usize,
    dims: [usize; 3],
    gradient: GradientSettings,
}

/// What a drag moves: a widget whole, or one of its handles.
#[derive(Clone, Copy)]
enum Drag {
    /// The widget, with the press's offset from its reference point in (s, g).
    Move(usize, egui::Vec2),
    /// A box's low corner (s0, g0) or a triangle's cut-off (g0).
    Low(usize),
    /// A box's high corner (s1, g1) or a triangle's top right (half width, g1).
    High(usize),
}

impl Default for Panel {
    fn default() -> Panel {
        let boundary = Widget {
            shape: Shape::Triangle {
                s: 0.5,
                width: 0.4,
                g: [0.3, 1.0],
            },
            rgba: [1.0, 0.8, 0.6, 0.5],
            soft: 0.5,
        };
        Panel {
            kept: Tf2d::new(vec![boundary]).expect("a valid widget"),
            selected: 0,
            dragging: None,
            histogram: None,
            path: "transfer-function-2d.json".into(),
        }
    }
}

impl LessonPanel for Panel {
    fn ui(&mut self, ui: &mut egui::Ui, view: &mut PanelView<'_>) {
        shadows_ui(ui, view);
        ui.separator();
        let state = &mut *view.state;
        let mut on = state.tf2d.is_some();
        if ui.checkbox(&mut on, TF2D.label).changed() {
            state.tf2d = on.then(|| self.kept.clone());
        }
        ui.label(
            "Classify by s and by g, the gradient magnitude over the volume's 99.5th \
             percentile of it: a boundary between two materials is an arch in the histogram, \
             and a widget over its top selects the boundary, not the materials.",
        );
        if state.tf2d.is_none() {
            return;
        }
        if state.active_tf2d().is_none() {
            ui.colored_label(
                egui::Color32::from_rgb(230, 160, 40),
                "the 2-D TF classifies composite and absorption with post- or \
                 pre-classification; this frame uses the 1-D TF",
            );
        }
        self.editor(ui, view);
        if let Some(tf) = &view.state.tf2d {
            self.kept = tf.clone();
        }
    }
}

/// The shadows' toggle and the light's direction, as azimuth and elevation (degrees, like
/// the camera's), or the headlight.
fn shadows_ui(ui: &mut egui::Ui, view: &mut PanelView<'_>) {
    let s = &mut view.state.settings;
    ui.checkbox(&mut s.shadows, SHADOWS.label).on_hover_text(
        "diffuse and specular light attenuated by the medium between each sample and the light",
    );
    if !s.shadows {
        return;
    }
    let Some(shading) = s.shading.as_mut().filter(|_| s.mode == Mode::Composite) else {
        ui.colored_label(
            egui::Color32::from_rgb(230, 160, 40),
            "shadows need Phong shading (lesson 5) in composite mode",
        );
        return;
    };
    let mut head = shading.light == Light::Headlight;
    ui.checkbox(&mut head, "headlight (the light at the eye)");
    if head {
        shading.light = Light::Headlight;
        return;
    }
    let d = match shading.light {
        Light::Directional(d) => d.try_normalize().unwrap_or(glam::Vec3::Z),
        Light::Headlight => super::figures::OBLIQUE_LIGHT.normalize(),
    };
    let mut azimuth = d.y.atan2(d.x).to_degrees();
    let mut elevation = d.z.clamp(-1.0, 1.0).asin().to_degrees();
    ui.add(egui::Slider::new(&mut azimuth, -180.0..=180.0).text("light azimuth°"));
    ui.add(egui::Slider::new(&mut elevation, -90.0..=90.0).text("light elevation°"));
    let (a, e) = (azimuth.to_radians(), elevation.to_radians());
    let dir = glam::Vec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin());
    // Only a moved slider changes the light (a round trip through degrees would nudge it).
    if (dir - d).length() > 1e-4 || shading.light == Light::Headlight {
        shading.light = Light::Directional(dir);
    }
}

impl Panel {
    /// The histogram texture of the loaded volume, made once per volume and estimator.
    fn histogram(&mut self, ui: &egui::Ui, view: &PanelView<'_>) -> egui::TextureId {
        let gradient = view.state.settings.gradient;
        let key = HistogramKey {
            field: view.field as *const _ as usize,
            dims: view.field.grid().dims(),
            gradient,
        };
        if let Some((k, tex)) = &self.histogram
            && *k == key
        {
            return tex.id();
        }
        let gradients = tf2d::node_gradients(view.field, &gradient);
        let scale = tf2d::gradient_scale(view.field, &gradient);
        let counts = tf2d::joint_histogram(view.field, &gradients, scale, BINS);
        let picture = tf2d::histogram_image(&counts, BINS);
        let pixels = picture
            .pixels()
            // Light for many nodes on the panel's dark background.
            .map(|p| egui::Color32::from_gray(24 + ((255 - p.0[0]) as u32 * 200 / 255) as u8))
            .collect();
        let image = egui::ColorImage::new([BINS.0, BINS.1], pixels);
        let tex = ui
            .ctx()
            .load_texture("tf2d-histogram", image, egui::TextureOptions::LINEAR);
        let id = tex.id();
        self.histogram = Some((key, tex));
        id
    }

    /// The editor: the histogram (dark for many nodes, on a log scale) with the widgets over
    /// it. Drag a widget to move it, its corner handles to resize it; the buttons add and
    /// remove widgets; the selected one's colour, opacity and softness below; the TF file row.
    ///
    /// Long because egui draws and edits in one pass: the histogram, the widgets and their
    /// handles, the drags, the selected widget's controls and the file row.
    fn editor(&mut self, ui: &mut egui::Ui, view: &mut PanelView<'_>) {
        let texture = self.histogram(ui, view);
        let (rect, response) = ui.allocate_exact_size(SIDE, egui::Sense::click_and_drag());
        response.widget_info(|| {
            egui::WidgetInfo::labeled(egui::Role::Canvas, true, "2-D transfer function editor")
        });
        let painter = ui.painter_at(rect);
        let uv = egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0));
        painter.image(texture, rect, uv, egui::Color32::WHITE);
        let to_screen =
            |s: f32, g: f32| egui::pos2(rect.left() + s * SIDE.x, rect.bottom() - g * SIDE.y);
        let from_screen = |p: egui::Pos2| {
            egui::vec2(
                ((p.x - rect.left()) / SIDE.x).clamp(0.0, 1.0),
                ((rect.bottom() - p.y) / SIDE.y).clamp(0.0, 1.0),
            )
        };
        let Some(tf) = view.state.tf2d.as_mut() else {
            return;
        };
        let widgets = tf.widgets().to_vec();
        self.selected = self.selected.min(widgets.len().saturating_sub(1));
        // Each widget's outline, tinted with its colour, and its two handles.
        for (i, w) in widgets.iter().enumerate() {
            let q = |v: f32| (v * 255.0).round() as u8;
            let colour = egui::Color32::from_rgb(q(w.rgba[0]), q(w.rgba[1]), q(w.rgba[2]));
            let outline: Vec<egui::Pos2> =
                w.corners().iter().map(|&(s, g)| to_screen(s, g)).collect();
            painter.add(egui::Shape::convex_polygon(
                outline.clone(),
                colour.gamma_multiply(0.25),
                egui::Stroke::new(if i == self.selected { 2.0 } else { 1.0 }, colour),
            ));
            for (s, g) in handles(w) {
                let stroke = if i == self.selected {
                    egui::Color32::WHITE
                } else {
                    egui::Color32::GRAY
                };
                painter.circle(to_screen(s, g), 4.0, colour, egui::Stroke::new(1.5, stroke));
            }
        }
        // What a press grabs: a handle within GRAB points, else the topmost widget under it.
        let grab = |pos: egui::Pos2| {
            for (i, w) in widgets.iter().enumerate().rev() {
                let [low, high] = handles(w);
                if to_screen(low.0, low.1).distance(pos) < GRAB {
                    return Some(Drag::Low(i));
                }
                if to_screen(high.0, high.1).distance(pos) < GRAB {
                    return Some(Drag::High(i));
                }
            }
            let at = from_screen(pos);
            widgets
                .iter()
                .enumerate()
                .rev()
                .find(|(_, w)| covers(w, at.x, at.y))
                .map(|(i, w)| Drag::Move(i, at - anchor(w)))
        };
        let pointer = response.interact_pointer_pos().or(response.hover_pos());
        if response.drag_started() {
            let origin = ui.input(|i| i.pointer.press_origin()).or(pointer);
            self.dragging = origin.and_then(grab);
        }
        if let (Some(drag), Some(pos)) = (self.dragging, pointer)
            && response.dragged()
        {
            let at = from_screen(pos);
            let (i, moved) = match drag {
                Drag::Move(i, offset) => (i, moved_to(&widgets[i], at - offset)),
                Drag::Low(i) => (i, low_to(&widgets[i], at)),
                Drag::High(i) => (i, high_to(&widgets[i], at)),
            };
            // A move the format refuses (it would invert a range) is not made.
            let _ = tf.replace(i, moved);
            self.selected = i;
        }
        if response.drag_stopped() {
            self.dragging = None;
        }
        if response.clicked()
            && let Some(pos) = pointer
            && let Some(Drag::Move(i, _) | Drag::Low(i) | Drag::High(i)) = grab(pos)
        {
            self.selected = i;
        }
        // Adding, removing and editing the selected widget.
        ui.horizontal(|ui| {
            let default_colour = [1.0, 1.0, 1.0, 0.3];
            if ui.button("Add box").clicked() {
                let w = Widget {
                    shape: Shape::Box {
                        s: [0.4, 0.6],
                        g: [0.4, 0.8],
                    },
                    rgba: default_colour,
                    soft: 0.0,
                };
                let _ = tf.push(w);
                self.selected = tf.widgets().len() - 1;
            }
            if ui.button("Add triangle").clicked() {
                let w = Widget {
                    shape: Shape::Triangle {
                        s: 0.5,
                        width: 0.3,
                        g: [0.3, 1.0],
                    },
                    rgba: default_colour,
                    soft: 0.5,
                };
                let _ = tf.push(w);
                self.selected = tf.widgets().len() - 1;
            }
            if !tf.widgets().is_empty() && ui.button("Remove").clicked() {
                tf.remove(self.selected);
                self.selected = self.selected.saturating_sub(1);
            }
        });
        if let Some(&w) = tf.widgets().get(self.selected) {
            let mut edited = w;
            ui.horizontal(|ui| {
                ui.label(format!("widget {} ({})", self.selected + 1, w.shape.name()));
                ui.color_edit_button_rgba_unmultiplied(&mut edited.rgba);
            });
            ui.add(egui::Slider::new(&mut edited.rgba[3], 0.0..=1.0).text("α (per Δ₀)"));
            ui.add(egui::Slider::new(&mut edited.soft, 0.0..=1.0).text("soft rim"));
            if edited != w {
                let _ = tf.replace(self.selected, edited);
            }
        }
        // The TF file.
        ui.horizontal(|ui| {
            ui.add(
                egui::TextEdit::singleline(&mut self.path)
                    .hint_text("2-D TF file")
                    .desired_width(160.0),
            );
            if ui.button("Save 2-D TF").clicked() {
                *view.error = std::fs::write(&self.path, tf.to_json())
                    .err()
                    .map(|e| format!("cannot write {}: {e}", self.path));
            }
            if ui.button("Load 2-D TF").clicked() {
                match Tf2d::load(Path::new(&self.path)) {
                    Ok(loaded) => {
                        *tf = loaded;
                        self.selected = 0;
                        *view.error = None;
                    }
                    Err(e) => *view.error = Some(e.to_string()),
                }
            }
        });
    }
}

/// The widget's two handles: [low, high] (see [`Drag`]).
fn handles(w: &Widget) -> [(f32, f32); 2] {
    match w.shape {
        Shape::Box {
            s: [s0, s1],
            g: [g0, g1],
        } => [(s0, g0), (s1, g1)],
        Shape::Triangle {
            s,
            width,
            g: [g0, g1],
        } => [(s, g0), (s + 0.5 * width, g1)],
    }
}

/// Whether (s, g) lies in the widget's region.
fn covers(w: &Widget, s: f32, g: f32) -> bool {
    Widget { soft: 0.0, ..*w }.weight(s, g) > 0.0
}

/// The point a move drags: a box's low corner, a triangle's apex.
fn anchor(w: &Widget) -> egui::Vec2 {
    match w.shape {
        Shape::Box { s, g } => egui::vec2(s[0], g[0]),
        Shape::Triangle { s, g, .. } => egui::vec2(s, g[0]),
    }
}

/// The widget moved so that its anchor is at `to`, kept inside the (s, g) square.
fn moved_to(w: &Widget, to: egui::Vec2) -> Widget {
    let shape = match w.shape {
        Shape::Box {
            s: [s0, s1],
            g: [g0, g1],
        } => {
            let ds = to.x.clamp(0.0, 1.0 - (s1 - s0)) - s0;
            let dg = to.y.clamp(0.0, 1.0 - (g1 - g0)) - g0;
            Shape::Box {
                s: [s0 + ds, s1 + ds],
                g: [g0 + dg, g1 + dg],
            }
        }
        Shape::Triangle {
            width, g: [_, g1], ..
        } => Shape::Triangle {
            s: to.x.clamp(0.0, 1.0),
            width,
            g: [to.y.clamp(0.0, g1), g1],
        },
    };
    Widget { shape, ..*w }
}

/// The widget with its low handle at `to`, its ranges kept in order.
fn low_to(w: &Widget, to: egui::Vec2) -> Widget {
    let shape = match w.shape {
        Shape::Box {
            s: [_, s1],
            g: [_, g1],
        } => Shape::Box {
            s: [to.x.min(s1), s1],
            g: [to.y.min(g1), g1],
        },
        Shape::Triangle {
            s,
            width,
            g: [_, g1],
        } => Shape::Triangle {
            s,
            width,
            g: [to.y.min(g1), g1],
        },
    };
    Widget { shape, ..*w }
}

/// The widget with its high handle at `to`, its ranges kept in order.
fn high_to(w: &Widget, to: egui::Vec2) -> Widget {
    let shape = match w.shape {
        Shape::Box {
            s: [s0, _],
            g: [g0, _],
        } => Shape::Box {
            s: [s0, to.x.max(s0)],
            g: [g0, to.y.max(g0)],
        },
        Shape::Triangle { s, g: [g0, _], .. } => Shape::Triangle {
            s,
            width: (2.0 * (to.x - s)).clamp(0.0, 1.0),
            g: [g0, to.y.max(g0).max(1e-3)],
        },
    };
    Widget { shape, ..*w }
}
