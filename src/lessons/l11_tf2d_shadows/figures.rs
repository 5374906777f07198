//! Lesson 11's figures, in the order of its registry entry ([`super::LESSON`]).

use crate::camera::Camera;
use crate::classification::preset;
use crate::gradient::GradientSettings;
use crate::lesson::Unavailable;
use crate::plot::{self, Canvas, rgb};
use crate::render::{RenderSettings, render};
use crate::tf2d::{self, GradientClassifier, Shape, Tf2d, Widget};
use crate::volume::ScalarField;

/// Lesson 11's figures; the engine CT comes from the data folder, without which they are
/// [`Unavailable`].
pub fn draw() -> Vec<Result<image::RgbImage, Unavailable>> {
    match engine() {
        Ok(field) => vec![Ok(boundaries(&field, 240)), Ok(shadows(&field, 220))],
        Err(reason) => super::LESSON
            .figures
            .iter()
            .map(|f| {
                Err(Unavailable {
                    file: f.file.into(),
                    reason: reason.clone(),
                })
            })
            .collect(),
    }
}

/// The oblique light of the shadow figure: from above and to the viewer's right, so that the
/// engine's ribs and bosses cast shadows across its faces and into its bores.
pub const OBLIQUE_LIGHT: glam::Vec3 = glam::Vec3::new(1.0, -0.4, 0.8);

/// Marschner–Lobb 41³ (the `spectrum` preset) and the engine (the `ct` preset), Phong-shaded
/// under [`OBLIQUE_LIGHT`], without and with shadows, each at `size`² from the default view.
fn shadows(engine: &ScalarField, size: u32) -> image::RgbImage {
    use crate::illumination::{Light, Phong};
    use crate::render::Shading;
    let ml = crate::synthetic::marschner_lobb_field(crate::synthetic::ML_DEFAULT_N);
    let lit = |shadows: bool| RenderSettings {
        shading: Some(Shading {
            phong: Phong::default(),
            light: Light::Directional(OBLIQUE_LIGHT),
        }),
        shadows,
        ..RenderSettings::default()
    };
    let draw = |field: &ScalarField, tf: &str, shadows: bool| {
        let cam = Camera::default_view(field.grid(), size, size);
        let lut = preset(tf).expect("exists").lut(1024);
        render(field, &lut, &cam, &lit(shadows), &|_| {})
            .0
            .to_rgb8()
    };
    plot::stack(&[
        plot::panels(&[
            ("Marschner-Lobb, Phong".into(), draw(&ml, "spectrum", false)),
            ("with shadows".into(), draw(&ml, "spectrum", true)),
        ]),
        plot::panels(&[
            ("engine, Phong".into(), draw(engine, "ct", false)),
            ("with shadows".into(), draw(engine, "ct", true)),
        ]),
    ])
}

/// The engine CT from the data folder, or why it cannot be had.
fn engine() -> Result<ScalarField, String> {
    let spec = crate::io::VolumeSpec::Data("engine.nrrd".into());
    let (volume, _) = crate::io::load(&spec, &crate::io::LoadOptions::default())
        .map_err(|e| e.to_string())?;
    volume.normalized(None).map_err(|e| e.to_string())
}

// ANCHOR: engine_boundaries
/// The 2-D TF of the figure, one Kniss triangle over the top of each of the engine's two
/// arches: air to the lighter metal (s ≈ 0 to 0.5, translucent blue) and the lighter to the
/// denser metal (s ≈ 0.5 to 0.95, opaque orange). The materials themselves, at the arches'
/// feet where g ≈ 0, stay transparent.
pub fn engine_boundaries() -> Tf2d {
    let triangle = |s: f32, width: f32, g0: f32, rgba: [f32; 4]| Widget {
        shape: Shape::Triangle {
            s,
            width,
            g: [g0, 1.0],
        },
        rgba,
        soft: 0.6,
    };
    Tf2d::new(vec![
        triangle(0.25, 0.3, 0.45, [0.45, 0.7, 1.0, 0.12]),
        triangle(0.72, 0.3, 0.35, [1.0, 0.55, 0.15, 0.9]),
    ])
    .expect("valid widgets")
}
// ANCHOR_END: engine_boundaries

/// The engine with the `ct` preset (1-D) and with [`engine_boundaries`] (2-D), each at
/// `size`² from the default view, beside its (s, g) histogram with the widgets drawn over it.
fn boundaries(field: &ScalarField, size: u32) -> image::RgbImage {
    let cam = Camera::default_view(field.grid(), size, size);
    let settings = RenderSettings::default();
    let one_d = preset("ct").expect("exists").lut(1024);
    let one_d = render(field, &one_d, &cam, &settings, &|_| {}).0;
    let tf = engine_boundaries();
    let gradient = GradientSettings::default();
    let classifier = GradientClassifier::new(&tf, field, &gradient);
    let two_d = render(field, &classifier, &cam, &settings, &|_| {}).0;
    // One bin per stored 8-bit value along s, so no bin holds two values and another none.
    let bins = (256, size as usize);
    let gradients = tf2d::node_gradients(field, &gradient);
    let counts = tf2d::joint_histogram(field, &gradients, classifier.scale, bins);
    let (w, h) = (bins.0 as u32, bins.1 as u32);
    let mut hist = Canvas::new(w, h).expect("non-zero size");
    hist.blit(0, 0, &tf2d::histogram_image(&counts, bins));
    for widget in tf.widgets() {
        hist.polyline(&outline(widget, w as f32, h as f32), rgb(220, 40, 40), 1.5);
    }
    plot::panels(&[
        ("1-D TF (ct preset)".into(), one_d.to_rgb8()),
        ("2-D TF: the two boundaries".into(), two_d.to_rgb8()),
        ("(s, g) histogram, log".into(), hist.to_rgb8()),
    ])
}

/// A widget's outline, closed, in a `w`×`h` picture of the (s, g) plane (s right, g up).
fn outline(widget: &Widget, w: f32, h: f32) -> Vec<(f32, f32)> {
    let corners = widget.corners();
    corners
        .iter()
        .chain(&corners[..1])
        .map(|&(s, g)| (s * w, (1.0 - g) * h))
        .collect()
}
