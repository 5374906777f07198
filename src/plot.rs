//! Figures: log–log convergence plots, transfer-function pictures and labelled panels, drawn
//! with tiny-skia and labelled with the bundled Noto Sans Mono bitmap font (every lesson's
//! figures; book chapters' figures).

use crate::classification::TransferFunction;
use noto_sans_mono_bitmap::{FontWeight, RasterHeight, get_raster, get_raster_width};
use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Rect, Stroke, Transform};

/// Height of label text in pixels.
const TEXT: RasterHeight = RasterHeight::Size16;

/// A drawing surface: a tiny-skia pixmap plus text.
pub struct Canvas {
    /// The pixels (premultiplied RGBA).
    pub pixmap: Pixmap,
}

/// An sRGB-free 8-bit colour for figures.
pub fn rgb(r: u8, g: u8, b: u8) -> Color {
    Color::from_rgba8(r, g, b, 255)
}

impl Canvas {
    /// A white canvas; `None` for a zero or huge size.
    pub fn new(width: u32, height: u32) -> Option<Canvas> {
        let mut pixmap = Pixmap::new(width, height)?;
        pixmap.fill(Color::WHITE);
        Some(Canvas { pixmap })
    }

    /// Width of `text` in pixels.
    pub fn text_width(text: &str) -> u32 {
        (text.chars().count() * get_raster_width(FontWeight::Regular, TEXT)) as u32
    }

    /// Draws `text` with its top-left corner at (x, y); characters the font lacks show as '?'.
    pub fn text(&mut self, x: i32, y: i32, text: &str, color: Color) {
        let (w, h) = (self.pixmap.width() as i32, self.pixmap.height() as i32);
        let c = color.to_color_u8();
        let mut pen = x;
        for ch in text.chars() {
            let glyph = get_raster(ch, FontWeight::Regular, TEXT)
                .or_else(|| get_raster('?', FontWeight::Regular, TEXT))
                .expect("the basic Latin range is bundled");
            for (gy, row) in glyph.raster().iter().enumerate() {
                for (gx, &a) in row.iter().enumerate() {
                    let (px, py) = (pen + gx as i32, y + gy as i32);
                    if a == 0 || px < 0 || py < 0 || px >= w || py >= h {
                        continue;
                    }
                    let i = (py * w + px) as usize * 4;
                    let data = self.pixmap.data_mut();
                    let blend = |dst: u8, src: u8| -> u8 {
                        ((dst as u32 * (255 - a as u32) + src as u32 * a as u32) / 255) as u8
                    };
                    data[i] = blend(data[i], c.red());
                    data[i + 1] = blend(data[i + 1], c.green());
                    data[i + 2] = blend(data[i + 2], c.blue());
                }
            }
            pen += glyph.width() as i32;
        }
    }

    /// Strokes a polyline.
    pub fn polyline(&mut self, points: &[(f32, f32)], color: Color, width: f32) {
        let mut pb = PathBuilder::new();
        for (i, &(x, y)) in points.iter().enumerate() {
            if i == 0 {
                pb.move_to(x, y)
            } else {
                pb.line_to(x, y)
            }
        }
        if let Some(path) = pb.finish() {
            let mut paint = Paint::default();
            paint.set_color(color);
            paint.anti_alias = true;
            let stroke = Stroke {
                width,
                ..Stroke::default()
            };
            self.pixmap
                .stroke_path(&path, &paint, &stroke, Transform::identity(), None);
        }
    }

    /// Fills an axis-aligned rectangle.
    pub fn rect(&mut self, x: f32, y: f32, w: f32, h: f32, color: Color) {
        if let Some(r) = Rect::from_xywh(x, y, w, h) {
            let mut paint = Paint::default();
            paint.set_color(color);
            self.pixmap
                .fill_rect(r, &paint, Transform::identity(), None);
        }
    }

    /// Fills a small disc (a plot marker).
    pub fn dot(&mut self, x: f32, y: f32, r: f32, color: Color) {
        if let Some(path) = PathBuilder::from_circle(x, y, r) {
            let mut paint = Paint::default();
            paint.set_color(color);
            paint.anti_alias = true;
            self.pixmap.fill_path(
                &path,
                &paint,
                FillRule::Winding,
                Transform::identity(),
                None,
            );
        }
    }

    /// Copies an RGB image in with its top-left corner at (x, y).
    pub fn blit(&mut self, x: u32, y: u32, img: &image::RgbImage) {
        let w = self.pixmap.width();
        for (ix, iy, p) in img.enumerate_pixels() {
            let (px, py) = (x + ix, y + iy);
            if px < w && py < self.pixmap.height() {
                let i = ((py * w + px) * 4) as usize;
                let data = self.pixmap.data_mut();
                data[i..i + 4].copy_from_slice(&[p[0], p[1], p[2], 255]);
            }
        }
    }

    /// The canvas as opaque RGB.
    pub fn to_rgb8(&self) -> image::RgbImage {
        let (w, h) = (self.pixmap.width(), self.pixmap.height());
        let rgb: Vec<u8> = self
            .pixmap
            .data()
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        image::RgbImage::from_raw(w, h, rgb).expect("w·h·3 bytes")
    }
}

/// One line of a plot.
pub struct Series {
    /// Legend text.
    pub name: String,
    /// Line colour.
    pub color: Color,
    /// (x, y) points, both > 0 for a log–log plot.
    pub points: Vec<(f64, f64)>,
}

/// The colours series take, in order.
pub const PALETTE: [(u8, u8, u8); 6] = [
    (31, 119, 180),
    (214, 39, 40),
    (44, 160, 44),
    (148, 103, 189),
    (255, 127, 14),
    (140, 86, 75),
];

/// A log–log plot with decade grid lines, labelled axes, a title and a legend.
pub fn loglog(title: &str, x_label: &str, y_label: &str, series: &[Series]) -> image::RgbImage {
    let (w, h) = (720u32, 480u32);
    let (left, right, top, bottom) = (90.0f32, 20.0f32, 40.0f32, 60.0f32);
    let mut c = Canvas::new(w, h).expect("fixed size");
    let pts = series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|p| p.0 > 0.0 && p.1 > 0.0);
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in pts {
        (x0, x1, y0, y1) = (
            x0.min(x.log10()),
            x1.max(x.log10()),
            y0.min(y.log10()),
            y1.max(y.log10()),
        );
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let (x0, x1, y0, y1) = (
        x0.floor(),
        x1.ceil().max(x0.floor() + 1.0),
        y0.floor(),
        y1.ceil().max(y0.floor() + 1.0),
    );
    let pw = w as f32 - left - right;
    let ph = h as f32 - top - bottom;
    let map = |x: f64, y: f64| -> (f32, f32) {
        (
            left + ((x.log10() - x0) / (x1 - x0)) as f32 * pw,
            top + ph - ((y.log10() - y0) / (y1 - y0)) as f32 * ph,
        )
    };
    // Grid and tick labels, one per decade.
    let grey = rgb(220, 220, 220);
    let black = rgb(0, 0, 0);
    for d in x0 as i32..=x1 as i32 {
        let (x, _) = map(10f64.powi(d), 1.0);
        c.polyline(&[(x, top), (x, top + ph)], grey, 1.0);
        let label = format!("1e{d}");
        c.text(
            x as i32 - Canvas::text_width(&label) as i32 / 2,
            (top + ph + 6.0) as i32,
            &label,
            black,
        );
    }
    for d in y0 as i32..=y1 as i32 {
        let (_, y) = map(1.0, 10f64.powi(d));
        c.polyline(&[(left, y), (left + pw, y)], grey, 1.0);
        let label = format!("1e{d}");
        c.text(
            left as i32 - Canvas::text_width(&label) as i32 - 6,
            y as i32 - 8,
            &label,
            black,
        );
    }
    c.polyline(
        &[(left, top), (left, top + ph), (left + pw, top + ph)],
        black,
        1.5,
    );
    // Series, then the legend.
    for (i, s) in series.iter().enumerate() {
        let line: Vec<(f32, f32)> = s
            .points
            .iter()
            .filter(|p| p.0 > 0.0 && p.1 > 0.0)
            .map(|&(x, y)| map(x, y))
            .collect();
        c.polyline(&line, s.color, 2.0);
        for &(x, y) in &line {
            c.dot(x, y, 3.0, s.color);
        }
        // The legend sits bottom left, where decreasing errors leave the plot empty.
        let ly = (top + ph) as i32 - 12 - 20 * (series.len() - i) as i32;
        let lx = left as i32 + 12;
        c.polyline(
            &[
                (lx as f32, ly as f32 + 8.0),
                (lx as f32 + 24.0, ly as f32 + 8.0),
            ],
            s.color,
            3.0,
        );
        c.text(lx + 30, ly, &s.name, black);
    }
    c.text(
        (w as i32 - Canvas::text_width(title) as i32) / 2,
        12,
        title,
        black,
    );
    c.text(
        (left + pw / 2.0) as i32 - Canvas::text_width(x_label) as i32 / 2,
        h as i32 - 24,
        x_label,
        black,
    );
    c.text(8, 12, y_label, black);
    c.to_rgb8()
}

/// A picture of a transfer function: a colour bar (the TF's colour alone, then composited by
/// its opacity over a checkerboard) above its opacity curve with the control points, s ticks.
pub fn tf_picture(tf: &TransferFunction, title: &str) -> image::RgbImage {
    let (w, h) = (640u32, 260u32);
    let (left, top, pw) = (40.0f32, 34.0f32, 560.0f32);
    let (bar_h, curve_h) = (40.0f32, 130.0f32);
    let mut c = Canvas::new(w, h).expect("fixed size");
    let black = rgb(0, 0, 0);
    c.text(
        (w as i32 - Canvas::text_width(title) as i32) / 2,
        8,
        title,
        black,
    );
    // Two bars: the colour alone, then the colour composited by its opacity over a
    // checkerboard (what one reference length Δ₀ of the medium looks like).
    let half = bar_h / 2.0;
    for x in 0..pw as u32 {
        let s = x as f32 / (pw - 1.0);
        let v = tf.eval(s);
        let q = |ch: f32| (ch.clamp(0.0, 1.0) * 255.0).round() as u8;
        c.rect(left + x as f32, top, 1.0, half, rgb(q(v.x), q(v.y), q(v.z)));
        for y in 0..half as u32 {
            let checker = if ((x / 8) + (y / 8)) % 2 == 0 {
                0.8
            } else {
                0.5
            };
            let mix = |ch: f32| q(ch * v.w + checker * (1.0 - v.w));
            c.rect(
                left + x as f32,
                top + half + y as f32,
                1.0,
                1.0,
                rgb(mix(v.x), mix(v.y), mix(v.z)),
            );
        }
    }
    let cy = top + bar_h + 12.0;
    c.polyline(
        &[(left, cy), (left, cy + curve_h), (left + pw, cy + curve_h)],
        black,
        1.0,
    );
    let curve: Vec<(f32, f32)> = (0..pw as u32)
        .map(|x| {
            let s = x as f32 / (pw - 1.0);
            (left + x as f32, cy + curve_h - tf.eval(s).w * curve_h)
        })
        .collect();
    c.polyline(&curve, rgb(214, 39, 40), 2.0);
    for p in tf.points() {
        let (x, y) = (left + p.s * (pw - 1.0), cy + curve_h - p.rgba[3] * curve_h);
        c.dot(
            x,
            y,
            4.0,
            rgb(
                (p.rgba[0] * 255.0) as u8,
                (p.rgba[1] * 255.0) as u8,
                (p.rgba[2] * 255.0) as u8,
            ),
        );
        c.polyline(&[(x - 4.0, y), (x + 4.0, y)], black, 1.0);
    }
    for t in 0..=4 {
        let s = t as f32 / 4.0;
        let label = format!("{s:.2}");
        let x = left + s * (pw - 1.0);
        c.polyline(&[(x, cy + curve_h), (x, cy + curve_h + 4.0)], black, 1.0);
        c.text(
            x as i32 - Canvas::text_width(&label) as i32 / 2,
            (cy + curve_h + 6.0) as i32,
            &label,
            black,
        );
    }
    c.text(2, cy as i32 - 4, "a=1", black);
    c.text(2, (cy + curve_h) as i32 - 14, "a=0", black);
    c.text(
        (left + pw) as i32 - 10,
        (cy + curve_h + 22.0) as i32,
        "s",
        black,
    );
    c.to_rgb8()
}

/// Images side by side, each with its label above, on a white background.
pub fn panels(items: &[(String, image::RgbImage)]) -> image::RgbImage {
    let pad = 8u32;
    let label_h = 22u32;
    let width = items.iter().map(|(_, i)| i.width() + pad).sum::<u32>() + pad;
    let height = items.iter().map(|(_, i)| i.height()).max().unwrap_or(0) + label_h + 2 * pad;
    let mut c = Canvas::new(width.max(1), height.max(1)).expect("non-zero size");
    let mut x = pad;
    for (label, img) in items {
        c.text(x as i32, pad as i32 / 2, label, rgb(0, 0, 0));
        c.blit(x, pad + label_h, img);
        x += img.width() + pad;
    }
    c.to_rgb8()
}

/// A line of text on a white strip, as wide as the text, for [`stack`].
pub fn title(text: &str) -> image::RgbImage {
    let pad = 8u32;
    let mut c = Canvas::new(Canvas::text_width(text) + 2 * pad, 26).expect("non-zero size");
    c.text(pad as i32, 4, text, rgb(0, 0, 0));
    c.to_rgb8()
}

/// Images one above the other, left-aligned, on a white background.
pub fn stack(rows: &[image::RgbImage]) -> image::RgbImage {
    let width = rows.iter().map(|r| r.width()).max().unwrap_or(1).max(1);
    let height = rows.iter().map(|r| r.height()).sum::<u32>().max(1);
    let mut out = image::RgbImage::from_pixel(width, height, image::Rgb([255, 255, 255]));
    let mut y = 0;
    for r in rows {
        image::imageops::replace(&mut out, r, 0, y as i64);
        y += r.height();
    }
    out
}
