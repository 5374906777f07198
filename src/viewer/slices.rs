//! The slice views beside the rendering: three orthogonal slices of the loaded volume,
//! relating the image to the data.

use crate::volume::ScalarField;

/// The three orthogonal slice views of the loaded volume: each slice's node index and
/// texture, and what the cursor is over.
pub struct SliceViews {
    /// Node index of each slice (x, y, z).
    pub index: [usize; 3],
    textures: [Option<(usize, egui::TextureHandle)>; 3],
    /// What the cursor is over in a slice view: the node and its s and data value.
    pub probe: Option<String>,
}

impl SliceViews {
    /// The middle slices of a grid of `dims`.
    pub(super) fn new(dims: [usize; 3]) -> SliceViews {
        SliceViews {
            index: dims.map(|n| n / 2),
            textures: [None, None, None],
            probe: None,
        }
    }

    /// Three orthogonal slices through the nodes with a crosshair at the other slices, and
    /// the value under the cursor (s and data units), to relate the rendering to the data.
    pub(super) fn ui(&mut self, ui: &mut egui::Ui, field: &ScalarField) {
        let dims = field.grid().dims();
        let (lo, hi) = field.range();
        for (index, n) in self.index.iter_mut().zip(dims) {
            *index = (*index).min(n - 1);
        }
        // For the slice normal to `a`: the image's right and up axes.
        let axes = [(1, 2), (0, 2), (0, 1)];
        for (a, name) in ["x", "y", "z"].iter().enumerate() {
            let (r, u) = axes[a];
            let k = self.index[a];
            let stale = self.textures[a]
                .as_ref()
                .is_none_or(|(index, _)| *index != k);
            if stale {
                let mut img =
                    egui::ColorImage::filled([dims[r], dims[u]], egui::Color32::BLACK);
                for y in 0..dims[u] {
                    for x in 0..dims[r] {
                        let mut node = [0usize; 3];
                        node[a] = k;
                        node[r] = x;
                        node[u] = dims[u] - 1 - y;
                        let s = field.at(node[0], node[1], node[2]);
                        img.pixels[y * dims[r] + x] = if s.is_nan() {
                            egui::Color32::from_rgb(200, 0, 0)
                        } else {
                            egui::Color32::from_gray((s * 255.0).round() as u8)
                        };
                    }
                }
                let tex = ui.ctx().load_texture(
                    format!("slice-{name}"),
                    img,
                    egui::TextureOptions::NEAREST,
                );
                self.textures[a] = Some((k, tex));
            }
            ui.add(
                egui::Slider::new(&mut self.index[a], 0..=dims[a] - 1)
                    .text(format!("{name} slice")),
            );
            let Some((_, tex)) = &self.textures[a] else {
                continue;
            };
            let side = 180.0;
            let aspect = dims[u] as f32 / dims[r] as f32;
            let size = if aspect > 1.0 {
                egui::vec2(side / aspect, side)
            } else {
                egui::vec2(side, side * aspect)
            };
            let response =
                ui.add(egui::Image::new((tex.id(), size)).sense(egui::Sense::hover()));
            let rect = response.rect;
            // The crosshair: where the other two slices cut this one.
            let px = |i: usize, n: usize| (i as f32 + 0.5) / n as f32;
            let cx = rect.left() + px(self.index[r], dims[r]) * rect.width();
            let cy = rect.bottom() - px(self.index[u], dims[u]) * rect.height();
            let stroke = egui::Stroke::new(1.0, egui::Color32::from_rgb(255, 200, 0));
            ui.painter().line_segment(
                [egui::pos2(cx, rect.top()), egui::pos2(cx, rect.bottom())],
                stroke,
            );
            ui.painter().line_segment(
                [egui::pos2(rect.left(), cy), egui::pos2(rect.right(), cy)],
                stroke,
            );
            if let Some(pos) = response.hover_pos() {
                let fx = ((pos.x - rect.left()) / rect.width() * dims[r] as f32) as usize;
                let fy = ((rect.bottom() - pos.y) / rect.height() * dims[u] as f32) as usize;
                let mut node = [0usize; 3];
                node[a] = k;
                node[r] = fx.min(dims[r] - 1);
                node[u] = fy.min(dims[u] - 1);
                let s = field.at(node[0], node[1], node[2]);
                let value = lo + s as f64 * (hi - lo);
                self.probe = Some(format!("node {node:?}: s = {s:.4}, value {value:.5}"));
            }
        }
        if let Some(p) = &self.probe {
            ui.small(p.clone());
        }
    }
}
