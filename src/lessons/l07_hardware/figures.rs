//! Lesson 7's figures, in the order of its registry entry ([`super::LESSON`]).

use crate::camera::View;
use crate::camera::{Camera, Projection};
use crate::classification::{DEFAULT_PRESET, TransferFunction, preset};
use crate::lesson::Unavailable;
use crate::lessons::scenes::field_render;
use crate::plot::{self};
use crate::render::Classification;
use crate::render::{RenderSettings, render};
use crate::slicing::{SlicePlanes, Slicing};
use crate::synthetic;
use crate::volume::ScalarField;

/// Lesson 7's figures; a figure whose input cannot be had is [`Unavailable`].
pub fn draw() -> Vec<Result<image::RgbImage, Unavailable>> {
    let drawn = hardware_figures();
    drawn.into_iter().map(Ok).collect()
}

/// Renders with the GPU slicer when an adapter is present, else with the CPU renderer on the
/// same planes (the same method; the label says which ran).
fn slice_render(
    field: &ScalarField,
    tf: &TransferFunction,
    cam: &Camera,
    slicing: Slicing,
    slices: u32,
    classification: Classification,
) -> (image::RgbImage, &'static str) {
    #[cfg(feature = "gpu")]
    if let Some(gpu) = gpu_device() {
        let settings = crate::gpu::SliceSettings {
            slicing,
            slices,
            filter: crate::reconstruction::Filter::Trilinear,
            classification,
            order: crate::traversal::Order::FrontToBack,
            background: glam::Vec3::ZERO,
            target: crate::gpu::Target::Float,
            clip: crate::clipping::Clip::default(),
            shading: None,
            gradient: Default::default(),
            shadows: false,
        };
        if let Ok((img, _)) =
            crate::gpu::render_slices(gpu, field, &tf.lut(1024), cam, &settings)
        {
            return (img.to_rgb8(), "GPU");
        }
    }
    let g = field.grid();
    let settings = RenderSettings {
        classification,
        early_termination: 1.0,
        planes: Some(SlicePlanes::new(
            slicing,
            cam,
            g.box_max(),
            g.dims(),
            slices,
        )),
        ..RenderSettings::default()
    };
    (
        render(field, &tf.lut(1024), cam, &settings, &|_| {})
            .0
            .to_rgb8(),
        "CPU planes",
    )
}

/// One device for all the figures of a run (None without an adapter).
#[cfg(feature = "gpu")]
fn gpu_device() -> Option<&'static crate::gpu::Gpu> {
    crate::gpu::Gpu::shared()
}

fn hardware_figures() -> Vec<image::RgbImage> {
    let field = synthetic::marschner_lobb_field(synthetic::ML_DEFAULT_N);
    let g = field.grid();
    let tf = preset(DEFAULT_PRESET).expect("exists");
    let view = |azimuth| View::Orbit {
        azimuth,
        elevation: 20.0,
    };
    let cam = |azimuth| {
        Camera::fit(
            view(azimuth),
            Projection::Perspective,
            g.box_max(),
            g.spacing(),
            200,
            200,
        )
    };
    let post = Classification::Post;
    let (v3, by3) = slice_render(&field, &tf, &cam(30.0), Slicing::ViewAligned, 120, post);
    let (v2, by2) = slice_render(&field, &tf, &cam(30.0), Slicing::AxisAligned, 41, post);
    // Across the x = y diagonal the 2-D slicer switches from the x stack to the y stack.
    let (a44, by44) = slice_render(&field, &tf, &cam(44.0), Slicing::AxisAligned, 41, post);
    let (a46, by46) = slice_render(&field, &tf, &cam(46.0), Slicing::AxisAligned, 41, post);
    let backends = vec![
        (
            "CPU ray caster".to_string(),
            field_render(&field, &tf, &RenderSettings::default(), 200),
        ),
        (format!("3-D slices ({by3})"), v3),
        (format!("2-D slices ({by2})"), v2),
        (format!("2-D, azimuth 44 ({by44})"), a44),
        (format!("2-D, azimuth 46 ({by46})"), a46),
    ];
    let peak = preset("peak").expect("exists");
    let mut classification = Vec::new();
    for (label, c, n) in [
        ("pre, 128 slices", Classification::Pre, 128),
        ("post, 128 slices", post, 128),
        ("post, 284 slices", post, 284),
    ] {
        let (img, by) = slice_render(&field, &peak, &cam(30.0), Slicing::ViewAligned, n, c);
        classification.push((format!("{label} ({by})"), img));
    }
    vec![plot::panels(&backends), plot::panels(&classification)]
}
