//! Lesson 11 — two-dimensional transfer functions, beyond the lecture: classification by the
//! value and the gradient magnitude, so that a boundary between materials can be told from
//! the materials.
//!
//! Prints the engine CT's g₉₉.₅ (what g = 1 is), the share of its nodes that the figure's 2-D
//! TF classifies against the share the `ct` preset does, how long the light volume of the
//! shadow figure takes to sweep and how much light it lets through, how far half-angle
//! slicing on the GPU lies from the reference's shadows, and writes the figures.
//! `cargo run --release --example lesson11_tf2d [DIR]`

use dvrlab::classification::preset;
use dvrlab::gradient::GradientSettings;
use dvrlab::io::{LoadOptions, VolumeSpec, load};
use dvrlab::lessons::l11_tf2d_shadows::figures::{OBLIQUE_LIGHT, engine_boundaries};
use dvrlab::lessons::{lesson, output_dir, write_figures};
use dvrlab::tf2d::{GradientClassifier, node_gradients};

fn main() -> anyhow::Result<()> {
    let this = lesson(11).expect("lesson 11 is registered");
    println!("Lesson {}: {}\n", this.number, this.title);
    let (volume, _) = load(
        &VolumeSpec::Data("engine.nrrd".into()),
        &LoadOptions::default(),
    )?;
    let field = volume.normalized(None)?;
    let gradient = GradientSettings::default();
    let classifier = GradientClassifier::new(&engine_boundaries(), &field, &gradient);
    let g = node_gradients(&field, &gradient);
    let one_d = preset("ct").expect("exists").lut(1024);
    let (mut shown_2d, mut shown_1d) = (0usize, 0usize);
    for (&s, &g) in field.values().iter().zip(&g) {
        shown_2d += usize::from(classifier.classify_gradient(s, g).w > 0.0);
        shown_1d += usize::from(dvrlab::classification::Classify::classify(&one_d, s).w > 0.0);
    }
    let n = field.values().len() as f64;
    println!(
        "engine: g99.5 = {:.5} s per Δ₀",
        classifier.scale.unwrap_or(0.0)
    );
    println!(
        "nodes the ct preset classifies:   {:5.1} %",
        100.0 * shown_1d as f64 / n
    );
    println!(
        "nodes the 2-D TF classifies:      {:5.1} %",
        100.0 * shown_2d as f64 / n
    );
    // The shadow figure's light volume: one sweep over the engine's nodes.
    let settings = dvrlab::render::RenderSettings {
        shading: Some(dvrlab::render::Shading {
            phong: dvrlab::illumination::Phong::default(),
            light: dvrlab::illumination::Light::Directional(OBLIQUE_LIGHT),
        }),
        shadows: true,
        ..Default::default()
    };
    let camera = dvrlab::camera::Camera::default_view(field.grid(), 256, 256);
    let start = std::time::Instant::now();
    let light = dvrlab::render::light_volume(&field, &one_d, &camera, &settings)
        .expect("shadows are on");
    let ms = start.elapsed().as_secs_f64() * 1e3;
    let [nx, ny, nz] = field.grid().dims();
    let mean = (0..nz)
        .flat_map(|k| (0..ny).flat_map(move |j| (0..nx).map(move |i| (i, j, k))))
        .map(|(i, j, k)| light.at(i, j, k) as f64)
        .sum::<f64>()
        / n;
    println!(
        "light volume (ct preset, light {OBLIQUE_LIGHT}): swept in {ms:.0} ms, mean T_L {mean:.3}"
    );
    #[cfg(feature = "gpu")]
    half_angle()?;
    let dir = output_dir(this);
    for path in write_figures(this, &dir)?.all()? {
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// Half-angle slicing against the CPU's shadows on Marschner–Lobb, under the figure's light
/// (behind the viewer) and its reverse (facing the viewer): the CPU on the same planes, and the
/// reference on its own segments.
#[cfg(feature = "gpu")]
fn half_angle() -> anyhow::Result<()> {
    use dvrlab::gpu::{Gpu, SliceSettings, render_slices};
    use dvrlab::illumination::{Light, Phong};
    use dvrlab::render::{RenderSettings, Shading, render, slicer_plane_count, slicer_planes};
    use dvrlab::slicing::Slicing;
    let gpu = match Gpu::new() {
        Ok(gpu) => gpu,
        Err(e) => {
            println!("half-angle slicing skipped: {e}");
            return Ok(());
        }
    };
    let field = dvrlab::synthetic::marschner_lobb_field(41);
    let grid = *field.grid();
    let camera = dvrlab::camera::Camera::default_view(&grid, 256, 256);
    let lut = preset(dvrlab::classification::DEFAULT_PRESET)
        .expect("the default preset")
        .lut(1024);
    println!(
        "\nhalf-angle slicing on {} (Marschner–Lobb 41³, 256², step ½):",
        gpu.info
    );
    println!(
        "{:>16}  {:>7}  {:>14}  {:>22}  {:>22}",
        "light", "planes", "eye buffer", "|GPU − CPU planes|", "|GPU − reference|"
    );
    for to_light in [OBLIQUE_LIGHT, -OBLIQUE_LIGHT] {
        let reference = RenderSettings {
            shading: Some(Shading {
                phong: Phong::default(),
                light: Light::Directional(to_light),
            }),
            shadows: true,
            step: 0.5,
            early_termination: 1.0,
            ..Default::default()
        };
        let n = slicer_plane_count(&reference, Slicing::ViewAligned, &camera, &grid);
        let planes = slicer_planes(&reference, Slicing::ViewAligned, &camera, &grid, n);
        let order = dvrlab::shadows::half_angle(camera.forward, to_light)
            .expect("a light direction")
            .1;
        let slices = SliceSettings::of(&reference, Slicing::ViewAligned, n);
        let gpu_image = render_slices(&gpu, &field, &lut, &camera, &slices)?.0;
        let draw = |s: &RenderSettings| render(&field, &lut, &camera, s, &|_| {}).0;
        let on_planes = draw(&RenderSettings {
            planes: Some(planes),
            ..reference
        });
        let stats = |cpu: &dvrlab::render::Image| {
            let d = gpu_image.difference_stats(cpu).expect("one size");
            format!("mean {:.2}, p99 {:.1} /255", d.mean, d.p99)
        };
        println!(
            "{:>16}  {n:>7}  {:>14}  {:>22}  {:>22}",
            format!("{to_light}"),
            format!("{order:?}"),
            stats(&on_planes),
            stats(&draw(&reference)),
        );
    }
    Ok(())
}
