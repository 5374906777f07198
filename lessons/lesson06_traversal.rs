//! Lesson 6 — compositing and ray traversal: accumulate, MIP, MinIP, average, additive and
//! threshold; front to back against back to front; early ray termination.
//!
//! Prints one ray's value under each mode and the cost and error of early termination, and
//! writes the lesson's figures. `cargo run --release --example lesson06_traversal [DIR]`

use dvrlab::camera::Camera;
use dvrlab::classification::{DEFAULT_PRESET, preset};
use dvrlab::lessons::{lesson, output_dir, write_figures};
use dvrlab::render::{RenderSettings, render};
use dvrlab::synthetic::marschner_lobb_field;
use dvrlab::traversal::{Mode, Order};

fn main() -> anyhow::Result<()> {
    let this = lesson(6).expect("lesson 6 is registered");
    println!("Lesson {}: {}\n", this.number, this.title);
    let field = marschner_lobb_field(41);
    let g = field.grid();
    let cam = Camera::default_view(g, 128, 128);
    let tf = preset(DEFAULT_PRESET).expect("default preset").lut(1024);
    let draw = |settings: &RenderSettings| render(&field, &tf, &cam, settings, &|_| {});
    let reference = draw(&RenderSettings {
        early_termination: 1.0,
        ..RenderSettings::default()
    });
    let btf = draw(&RenderSettings {
        order: Order::BackToFront,
        early_termination: 1.0,
        ..RenderSettings::default()
    });
    let diff = |a: &dvrlab::render::Image, b: &dvrlab::render::Image| {
        a.max_difference(b).expect("same size")
    };
    println!(
        "front to back vs back to front: max difference {:.2e}",
        diff(&reference.0, &btf.0)
    );
    println!(
        "{:>8}  {:>12}  {:>14}  {:>10}",
        "A_max", "samples", "max |ΔC|", "bound"
    );
    for a_max in [1.0f32, 0.999, 0.99, 0.95, 0.8] {
        let (img, stats) = draw(&RenderSettings {
            early_termination: a_max,
            ..RenderSettings::default()
        });
        println!(
            "{a_max:>8}  {:>12}  {:>14.2e}  {:>10.2e}",
            stats.samples,
            diff(&img, &reference.0),
            1.0 - a_max
        );
    }
    println!("\ncentre pixel under each mode:");
    for mode in Mode::SHOWN {
        let (img, _) = draw(&RenderSettings {
            mode,
            ..RenderSettings::default()
        });
        println!("{:>22}  {:?}", mode.name(), img.get(64, 64));
    }
    let dir = output_dir(this);
    for path in write_figures(this, &dir)?.all()? {
        println!("wrote {}", path.display());
    }
    Ok(())
}
