//! Lesson 3's figures, in the order of its registry entry ([`super::LESSON`]).

use crate::classification::{self};
use crate::lesson::Unavailable;
use crate::lessons::scenes::ml_render;
use crate::plot::{self};
use crate::reconstruction::Filter;
use crate::synthetic;
use glam::Vec3;

/// Lesson 3's figures; a figure whose input cannot be had is [`Unavailable`].
pub fn draw() -> Vec<Result<image::RgbImage, Unavailable>> {
    let drawn = {
        let n = synthetic::ML_DEFAULT_N;
        let field = synthetic::marschner_lobb_volume(n)
            .normalized(Some((0.0, 1.0)))
            .expect("valid");
        let up = 4u32;
        let side = (n as u32 - 1) * up + 1;
        let z = (n / 2) as f32;
        let slice = |f: &dyn Fn(Vec3) -> f32| {
            image::RgbImage::from_fn(side, side, |x, y| {
                let p = Vec3::new(x as f32 / up as f32, (side - 1 - y) as f32 / up as f32, z);
                let v = (f(p).clamp(0.0, 1.0) * 255.0).round() as u8;
                image::Rgb([v, v, v])
            })
        };
        let mut slices = vec![(
            "analytic".to_string(),
            slice(&|p| synthetic::marschner_lobb(synthetic::unit_cube_from_voxel(n, p)) as f32),
        )];
        let mut renders = Vec::new();
        let tf = classification::preset(classification::DEFAULT_PRESET).expect("exists");
        for filter in Filter::ALL {
            slices.push((
                filter.name().to_string(),
                slice(&|p| filter.sample(&field, p)),
            ));
            renders.push((filter.name().to_string(), ml_render(&tf, filter, 160)));
        }
        vec![plot::panels(&slices), plot::panels(&renders)]
    };
    drawn.into_iter().map(Ok).collect()
}
