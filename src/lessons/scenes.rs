//! The scenes the lessons' figures share: Marschner–Lobb and the CT head from the default
//! view, and the shaded s = 0.5 surface.

use crate::camera::Camera;
use crate::classification::TransferFunction;
use crate::gradient::GradientSettings;
use crate::illumination::{Light, Phong};
use crate::reconstruction::Filter;
use crate::render::{RenderSettings, ScalarColour, Shading, render};
use crate::synthetic;
use crate::traversal::Mode;
use crate::volume::ScalarField;

/// Renders Marschner–Lobb 41³ at `size`² from the default view with `settings`.
pub(crate) fn ml_render_with(
    tf: &TransferFunction,
    settings: &RenderSettings,
    size: u32,
) -> image::RgbImage {
    let field = synthetic::marschner_lobb_field(synthetic::ML_DEFAULT_N);
    field_render(&field, tf, settings, size)
}

/// Renders `field` at `size`² from the default view with `settings`.
pub(crate) fn field_render(
    field: &ScalarField,
    tf: &TransferFunction,
    settings: &RenderSettings,
    size: u32,
) -> image::RgbImage {
    let g = field.grid();
    let cam = Camera::default_view(g, size, size);
    render(field, &tf.lut(1024), &cam, settings, &|_| {})
        .0
        .to_rgb8()
}

/// VTK's CT head from its compiled-in copy (a unit test holds its bytes to data/'s file).
pub(crate) fn head_field() -> ScalarField {
    let spec = crate::io::VolumeSpec::Data(crate::data::HEAD.into());
    let (volume, _) = crate::io::load(&spec, &crate::io::LoadOptions::default())
        .expect("the compiled-in head loads");
    volume.normalized(None).expect("the head has a value range")
}

/// Renders Marschner–Lobb 41³ at `size`² from the default view.
pub(crate) fn ml_render(tf: &TransferFunction, filter: Filter, size: u32) -> image::RgbImage {
    ml_render_with(
        tf,
        &RenderSettings {
            filter,
            ..RenderSettings::default()
        },
        size,
    )
}

/// Settings for the shaded s = 0.5 surface of the lesson figures.
pub(crate) fn surface(phong: Phong, gradient: GradientSettings) -> RenderSettings {
    RenderSettings {
        mode: Mode::Threshold { iso: 0.5 },
        shading: Some(Shading {
            phong,
            light: Light::Headlight,
        }),
        scalar_colour: ScalarColour::Tf,
        gradient,
        ..RenderSettings::default()
    }
}
