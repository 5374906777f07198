//! Lesson 11 — two-dimensional transfer functions, beyond the lecture: classification by the
//! value and the gradient magnitude, so that a boundary between materials can be told from
//! the materials.
//!
//! Prints the engine CT's g₉₉.₅ (what g = 1 is), the share of its nodes that the figure's 2-D
//! TF classifies against the share the `ct` preset does, and writes the lesson's figure.
//! `cargo run --release --example lesson11_tf2d [DIR]`

use dvrlab::classification::preset;
use dvrlab::gradient::GradientSettings;
use dvrlab::io::{LoadOptions, VolumeSpec, load};
use dvrlab::lessons::l11_tf2d_shadows::figures::engine_boundaries;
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
    let dir = output_dir(this);
    for path in write_figures(this, &dir)?.all()? {
        println!("wrote {}", path.display());
    }
    Ok(())
}
