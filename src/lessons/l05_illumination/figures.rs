//! Lesson 5's figures, in the order of its registry entry ([`super::LESSON`]).

use crate::camera::Camera;
use crate::classification::{DEFAULT_PRESET, preset};
use crate::gradient::GradientSettings;
use crate::illumination::{Light, Phong};
use crate::lesson::Unavailable;
use crate::lessons::scenes::{field_render, head_field, ml_render_with, surface};
use crate::plot::{self};
use crate::render::Shading;
use crate::render::{RenderSettings, render};
use glam::Vec3;

/// Lesson 5's figures; a figure whose input cannot be had is [`Unavailable`].
pub fn draw() -> Vec<Result<image::RgbImage, Unavailable>> {
    let drawn = {
        let tf = preset("peak").expect("exists");
        let g = GradientSettings::default();
        let unshaded = RenderSettings {
            shading: None,
            ..surface(Phong::default(), g)
        };
        let ambient = Phong {
            i_p: 0.0,
            ..Phong::default()
        };
        let diffuse = Phong {
            k_s: 0.0,
            ..Phong::default()
        };
        let terms = vec![
            ("unshaded".to_string(), ml_render_with(&tf, &unshaded, 180)),
            (
                "ambient".to_string(),
                ml_render_with(&tf, &surface(ambient, g), 180),
            ),
            (
                "+ diffuse".to_string(),
                ml_render_with(&tf, &surface(diffuse, g), 180),
            ),
            (
                "+ specular".to_string(),
                ml_render_with(&tf, &surface(Phong::default(), g), 180),
            ),
        ];
        let spectrum = preset(DEFAULT_PRESET).expect("exists");
        let glossy = Phong {
            i_a: 0.1,
            i_p: 0.9,
            k_s: 0.8,
            n: 10.0,
            ..Phong::default()
        };
        let lit = RenderSettings {
            shading: Some(Shading {
                phong: glossy,
                light: Light::Directional(Vec3::new(1.0, -0.5, 1.0)),
            }),
            ..RenderSettings::default()
        };
        let shift = vec![
            (
                "unshaded".to_string(),
                ml_render_with(&spectrum, &RenderSettings::default(), 240),
            ),
            (
                "Phong, side light".to_string(),
                ml_render_with(&spectrum, &lit, 240),
            ),
        ];
        // The head's bone under a light from behind, a headlight, and a one-sided headlight.
        let head = head_field();
        let ct = preset("ct").expect("exists").lut(1024);
        let view = Camera::default_view(head.grid(), 200, 200);
        let lit_by = |light: Light, two_sided: bool| {
            let settings = RenderSettings {
                shading: Some(Shading {
                    phong: Phong {
                        two_sided,
                        ..Phong::default()
                    },
                    light,
                }),
                ..RenderSettings::default()
            };
            render(&head, &ct, &view, &settings, &|_| {}).0.to_rgb8()
        };
        // A light straight behind the head, as the eye sees it: along the view direction.
        let sides = vec![
            (
                "two-sided, light behind".to_string(),
                lit_by(Light::Directional(view.forward), true),
            ),
            (
                "two-sided, headlight".to_string(),
                lit_by(Light::Headlight, true),
            ),
            (
                "one-sided, headlight".to_string(),
                lit_by(Light::Headlight, false),
            ),
        ];
        let faded = |g: Option<f32>| {
            let settings = RenderSettings {
                gradient_opacity: g,
                ..RenderSettings::default()
            };
            field_render(&head, &preset("ct").expect("exists"), &settings, 200)
        };
        let opacity = vec![
            ("no gradient opacity".to_string(), faded(None)),
            ("G = 0.1".to_string(), faded(Some(0.1))),
            ("G = 0.03".to_string(), faded(Some(0.03))),
        ];
        vec![
            plot::panels(&terms),
            plot::panels(&shift),
            plot::panels(&sides),
            plot::panels(&opacity),
        ]
    };
    drawn.into_iter().map(Ok).collect()
}
