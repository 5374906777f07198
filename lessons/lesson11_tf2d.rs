//! Lesson 11 — two-dimensional transfer functions, beyond the lecture: classification by the
//! value and the gradient magnitude, so that a boundary between materials can be told from
//! the materials.
//!
//! Prints the engine CT's g₉₉.₅ (what g = 1 is), the share of its nodes that the figure's 2-D
//! TF classifies against the share the `ct` preset does, how long the light volume of the
//! shadow figure takes to sweep and how much light it lets through, and writes the figures.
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
    let dir = output_dir(this);
    for path in write_figures(this, &dir)?.all()? {
        println!("wrote {}", path.display());
    }
    Ok(())
}
