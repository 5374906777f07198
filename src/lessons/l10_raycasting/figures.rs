//! Lesson 10's figures, in the order of its registry entry ([`super::LESSON`]).

use crate::lesson::Unavailable;

/// Lesson 10's figures; without a GPU adapter (or a build without the GPU) the figure is
/// [`Unavailable`]: it shows what the GPU draws, and the CPU cannot stand in for that.
pub fn draw() -> Vec<Result<image::RgbImage, Unavailable>> {
    vec![three_renderers(200)]
}

/// The same view of Marschner–Lobb 41³ by the CPU reference, the GPU's 3-D slicer (120
/// view-aligned planes, lesson 7) and the GPU ray caster, with each GPU image's difference
/// from the reference (×[`super::DIFFERENCE_GAIN`]) and PSNR under it.
#[cfg(feature = "gpu")]
fn three_renderers(size: u32) -> Result<image::RgbImage, Unavailable> {
    use crate::camera::{Camera, Projection, View};
    use crate::classification::{DEFAULT_PRESET, preset};
    use crate::gpu::raycast::RayCaster;
    use crate::gpu::{Gpu, SliceSettings, render_slices};
    use crate::plot;
    use crate::render::{Image, RenderSettings, render};
    use crate::slicing::Slicing;
    use crate::synthetic;

    let unavailable = |reason: String| Unavailable {
        file: super::LESSON.figures[0].file.into(),
        reason,
    };
    let gpu = Gpu::shared_or_why().map_err(|e| unavailable(e.to_string()))?;
    let field = synthetic::marschner_lobb_field(synthetic::ML_DEFAULT_N);
    let g = field.grid();
    let lut = preset(DEFAULT_PRESET).expect("exists").lut(1024);
    let view = View::Orbit {
        azimuth: 30.0,
        elevation: 20.0,
    };
    let cam = Camera::fit(
        view,
        Projection::Perspective,
        g.box_max(),
        g.spacing(),
        size,
        size,
    );
    let settings = RenderSettings::default();
    let reference = render(&field, &lut, &cam, &settings, &|_| {}).0;
    let slicing = SliceSettings::of(&settings, Slicing::ViewAligned, 120);
    let failed = |e: crate::gpu::GpuError| unavailable(format!("the GPU failed: {e}"));
    let (slices, _) = render_slices(gpu, &field, &lut, &cam, &slicing).map_err(failed)?;
    let rays = RayCaster::new(gpu, &field, &lut)
        .and_then(|c| c.render(&cam, &settings))
        .map_err(failed)?;
    let gain = super::DIFFERENCE_GAIN;
    let difference = |image: &Image, name: &str| {
        let psnr = image.psnr(&reference).unwrap_or(f64::NAN);
        (
            format!("{name}: PSNR {psnr:.1} dB"),
            image
                .difference(&reference, gain)
                .expect("same size")
                .to_rgb8(),
        )
    };
    Ok(plot::stack(&[
        plot::panels(&[
            ("CPU reference (segments)".into(), reference.to_rgb8()),
            ("GPU 3-D slicing, 120 planes".into(), slices.to_rgb8()),
            ("GPU ray casting".into(), rays.to_rgb8()),
        ]),
        plot::title(&format!(
            "|GPU - CPU reference| x{gain}, and the PSNR against the reference"
        )),
        plot::panels(&[
            difference(&slices, "slicing"),
            difference(&rays, "ray casting"),
        ]),
    ]))
}

#[cfg(not(feature = "gpu"))]
fn three_renderers(_size: u32) -> Result<image::RgbImage, Unavailable> {
    Err(Unavailable {
        file: super::LESSON.figures[0].file.into(),
        reason: "this build has no GPU support (the gpu feature)".into(),
    })
}
