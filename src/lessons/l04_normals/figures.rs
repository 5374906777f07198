//! Lesson 4's figures, in the order of its registry entry ([`super::LESSON`]).

use crate::classification::{DEFAULT_PRESET, preset};
use crate::gradient::{Estimator, GradientSettings};
use crate::illumination::{Light, Phong};
use crate::lesson::Unavailable;
use crate::lessons::scenes::{field_render, ml_render_with, surface};
use crate::plot::{self};
use crate::render::RenderSettings;
use crate::render::Shading;
use crate::synthetic;
use crate::volume::ScalarField;
use glam::Vec3;

/// Lesson 4's figures; a figure whose input cannot be had is [`Unavailable`].
pub fn draw() -> Vec<Result<image::RgbImage, Unavailable>> {
    let drawn = {
        let tf = preset("peak").expect("exists");
        let estimators = Estimator::ALL
            .iter()
            .map(|&estimator| {
                let g = GradientSettings {
                    estimator,
                    ..GradientSettings::default()
                };
                (
                    estimator.name().to_string(),
                    ml_render_with(&tf, &surface(Phong::default(), g), 200),
                )
            })
            .collect::<Vec<_>>();
        // A ball that saturates at s = 1 inside r < 3/8, quantized to 24 levels as 8-bit
        // data is: the saturated core is a plateau of exactly zero gradient.
        let n = 49;
        let quantized = ScalarField::from_fn([n, n, n], Vec3::ONE, |i, j, k| {
            let p = synthetic::unit_cube_from_voxel(n, Vec3::new(i as f32, j as f32, k as f32));
            ((1.6 * (1.0 - p.length() as f32)).clamp(0.0, 1.0) * 24.0).floor() / 24.0
        })
        .expect("valid grid");
        let shaded = |guard: bool| RenderSettings {
            shading: Some(Shading {
                phong: Phong::default(),
                light: Light::Headlight,
            }),
            gradient_guard: guard,
            ..RenderSettings::default()
        };
        let spectrum = preset(DEFAULT_PRESET).expect("exists");
        let guard = vec![
            (
                "guard on".to_string(),
                field_render(&quantized, &spectrum, &shaded(true), 200),
            ),
            (
                "guard off (magenta: no normal)".to_string(),
                field_render(&quantized, &spectrum, &shaded(false), 200),
            ),
        ];
        vec![plot::panels(&estimators), plot::panels(&guard)]
    };
    drawn.into_iter().map(Ok).collect()
}
