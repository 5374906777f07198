//! Lesson 6's figures, in the order of its registry entry ([`super::LESSON`]).

use crate::camera::View;
use crate::camera::{Camera, Projection};
use crate::classification::{self, DEFAULT_PRESET, TransferFunction, preset};
use crate::gradient::GradientSettings;
use crate::illumination::Phong;
use crate::lesson::Unavailable;
use crate::lessons::scenes::{head_field, ml_render_with, surface};
use crate::plot::{self};
use crate::render::{RenderSettings, render};
use crate::synthetic;
use crate::traversal::Mode;

/// Lesson 6's figures; a figure whose input cannot be had is [`Unavailable`].
/// Lesson 6's figures; a figure whose input cannot be had is [`Unavailable`].
pub fn draw() -> Vec<Result<image::RgbImage, Unavailable>> {
    let spectrum = preset(DEFAULT_PRESET).expect("exists");
    vec![
        modes(&spectrum),
        optical_models(),
        jitter(),
        clipping(&spectrum),
    ]
    .into_iter()
    .map(Ok)
    .collect()
}

/// Marschner–Lobb 41³ under each traversal mode.
fn modes(spectrum: &TransferFunction) -> image::RgbImage {
    let panels = Mode::SHOWN
        .iter()
        .map(|&mode| {
            let settings = match mode {
                Mode::Threshold { .. } => {
                    surface(Phong::default(), GradientSettings::default())
                }
                _ => RenderSettings {
                    mode,
                    ..RenderSettings::default()
                },
            };
            let tf = if mode.is_threshold() {
                preset("peak").expect("exists")
            } else {
                spectrum.clone()
            };
            (mode.name().to_string(), ml_render_with(&tf, &settings, 160))
        })
        .collect::<Vec<_>>();
    plot::panels(&panels)
}

/// Max's optical models on the CT head seen from the front.
fn optical_models() -> image::RgbImage {
    // Max's models side by side on the head, the same TF and step for all three.
    let head = head_field();
    let front = Camera::fit(
        View::Axis(crate::camera::AxisView::NegY),
        Projection::Orthographic,
        head.grid().box_max(),
        head.grid().spacing(),
        200,
        200,
    );
    // A faint ramp (α from 0 to 0.05 per Δ₀, white) lets light through the whole head.
    let faint = TransferFunction::new(vec![
        classification::ControlPoint {
            s: 0.0,
            rgba: [1.0, 1.0, 1.0, 0.0],
        },
        classification::ControlPoint {
            s: 1.0,
            rgba: [1.0, 1.0, 1.0, 0.05],
        },
    ])
    .expect("valid points")
    .lut(1024);
    let model = |mode: Mode| {
        let settings = RenderSettings {
            mode,
            background: mode.default_background(),
            ..RenderSettings::default()
        };
        render(&head, &faint, &front, &settings, &|_| {})
            .0
            .to_rgb8()
    };
    let models = vec![
        ("absorption only".to_string(), model(Mode::Absorption)),
        ("emission-absorption".to_string(), model(Mode::Composite)),
        ("additive".to_string(), model(Mode::Additive)),
    ];
    plot::panels(&models)
}

/// Wood grain at a coarse step, the noise jitter trades it for, and a fine-step reference.
fn jitter() -> image::RgbImage {
    // A narrow opacity peak at a coarse step: each ray meets the thin layer at a few
    // samples whose positions line up across pixels into contours (wood grain).
    let peak = preset("peak").expect("exists");
    let coarse = RenderSettings {
        step: 2.0,
        ..RenderSettings::default()
    };
    let jitter = vec![
        ("step 2".to_string(), ml_render_with(&peak, &coarse, 240)),
        (
            "step 2, jittered".to_string(),
            ml_render_with(
                &peak,
                &RenderSettings {
                    jitter: Some(1),
                    ..coarse
                },
                240,
            ),
        ),
        (
            "step 0.1 (reference)".to_string(),
            ml_render_with(
                &peak,
                &RenderSettings {
                    step: 0.1,
                    ..coarse
                },
                240,
            ),
        ),
    ];
    plot::panels(&jitter)
}

/// Cutting Marschner–Lobb 41³ open: a crop box, a clipping plane and its cap, a window.
fn clipping(spectrum: &TransferFunction) -> image::RgbImage {
    // Cutting the volume open (Marschner–Lobb 41³, nodes 0…40, world = index).
    let n = synthetic::ML_DEFAULT_N;
    let dims = [n; 3];
    let crop =
        crate::clipping::CropBox::new([0, 0, 0], [40, 20, 40], dims).expect("inside the grid");
    let plane = crate::clipping::ClipPlane::new(glam::Vec3::new(1.0, 1.0, 0.0), 30.0)
        .expect("a direction");
    let cut = |clip: crate::clipping::Clip| RenderSettings {
        clip,
        ..RenderSettings::default()
    };
    let none = crate::clipping::Clip::default();
    let window = TransferFunction::window(crate::classification::Window {
        centre: 0.6,
        width: 0.3,
    })
    .expect("a valid window");
    let clipping = vec![
        (
            "whole".to_string(),
            ml_render_with(spectrum, &cut(none), 200),
        ),
        (
            "crop y <= 20".to_string(),
            ml_render_with(
                spectrum,
                &cut(crate::clipping::Clip {
                    crop: Some(crop),
                    ..none
                }),
                200,
            ),
        ),
        (
            "plane x + y <= 30".to_string(),
            ml_render_with(
                spectrum,
                &cut(crate::clipping::Clip {
                    plane: Some(plane),
                    ..none
                }),
                200,
            ),
        ),
        (
            "plane, capped".to_string(),
            ml_render_with(
                spectrum,
                &cut(crate::clipping::Clip {
                    plane: Some(plane),
                    cap: true,
                    ..none
                }),
                200,
            ),
        ),
        (
            "window C 0.6, W 0.3".to_string(),
            ml_render_with(&window, &cut(none), 200),
        ),
    ];
    plot::panels(&clipping)
}
