//! Lesson 9's figures, in the order of its registry entry ([`super::LESSON`]).

use crate::camera::Camera;
use crate::classification::preset;
use crate::lesson::Unavailable;
use crate::plot::{self};
use crate::render::RenderSettings;
use crate::synthetic;

/// Lesson 9's figures; a figure whose input cannot be had is [`Unavailable`].
pub fn draw() -> Vec<Result<image::RgbImage, Unavailable>> {
    let drawn = vec![acceleration_figure(200)];
    drawn.into_iter().map(Ok).collect()
}

/// Lesson 9's figure: Marschner–Lobb 41³ through the narrow `peak` TF (most blocks
/// invisible), drawn by the fast path, beside the samples each ray takes on the reference
/// path and on the fast path, as grey levels on one scale (white: the reference's most),
/// with the totals.
fn acceleration_figure(size: u32) -> image::RgbImage {
    let field = synthetic::marschner_lobb_field(synthetic::ML_DEFAULT_N);
    let lut = preset("peak").expect("exists").lut(1024);
    let cam = Camera::default_view(field.grid(), size, size);
    let settings = RenderSettings::default();
    let blocks = crate::fast::Blocks::new(&field);
    let (image, _, fast) = crate::fast::render_counted(&field, &lut, &blocks, &cam, &settings)
        .expect("the default settings are the fast path's");
    let reference: Vec<u32> = (0..size)
        .flat_map(|y| (0..size).map(move |x| (x, y)))
        .map(|(x, y)| {
            crate::render::cast_ray(&field, &lut, &cam.ray(x, y), &settings, 1.0).samples
        })
        .collect();
    let top = reference.iter().copied().max().unwrap_or(1).max(1) as f32;
    let heat = |counts: &[u32]| {
        image::RgbImage::from_fn(size, size, |x, y| {
            let v = counts[(y * size + x) as usize] as f32 / top;
            image::Rgb([(v.min(1.0) * 255.0).round() as u8; 3])
        })
    };
    let total = |counts: &[u32]| counts.iter().map(|&c| c as u64).sum::<u64>();
    plot::panels(&[
        ("fast path".into(), image.to_rgb8()),
        (
            format!("reference: {}k samples", total(&reference) / 1000),
            heat(&reference),
        ),
        (
            format!("fast: {}k samples", total(&fast) / 1000),
            heat(&fast),
        ),
    ])
}
