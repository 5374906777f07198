//! Lesson 9 — acceleration: the same images as the lessons' renderer, faster, by skipping
//! empty space (min–max blocks with clearance jumps), a step-corrected lookup table, bricked
//! taps and precomputed gradients, with early ray termination as before.
//!
//! Renders Marschner–Lobb 128³ at 256² both ways in composite, Phong and MIP, prints each
//! way's samples, median time over 5 frames and the largest difference between the images,
//! and writes the lesson's figure. `cargo run --release --example lesson09_acceleration [DIR]`

use dvrlab::bench::{WORKLOADS, workloads};
use dvrlab::camera::Camera;
use dvrlab::classification::preset;
use dvrlab::fast::{Blocks, render as fast_render};
use dvrlab::lessons::{lesson, output_dir, write_figures};
use dvrlab::render::render;
use dvrlab::synthetic::marschner_lobb_field;
use std::time::Instant;

/// The median of `frames` runs of `f`, in ms, and its last result.
fn timed<T>(frames: usize, f: impl Fn() -> T) -> (f64, T) {
    let mut ms = Vec::new();
    let mut last = None;
    for _ in 0..frames {
        let start = Instant::now();
        last = Some(f());
        ms.push(start.elapsed().as_secs_f64() * 1e3);
    }
    ms.sort_by(f64::total_cmp);
    (ms[ms.len() / 2], last.expect("at least one frame"))
}

fn main() -> anyhow::Result<()> {
    let this = lesson(9).expect("lesson 9 is registered");
    println!("Lesson {}: {}\n", this.number, this.title);
    let field = marschner_lobb_field(128);
    let cam = Camera::default_view(field.grid(), 256, 256);
    let lut = preset("ramp").expect("exists").lut(1024);
    let blocks = Blocks::new(&field);
    println!(
        "{:<18} {:>14} {:>14} {:>10} {:>10} {:>8} {:>12}",
        "mode", "ref. samples", "fast samples", "ref. ms", "fast ms", "speed-up", "worst diff"
    );
    for (name, settings) in WORKLOADS.iter().zip(workloads()) {
        let (ref_ms, (reference, ref_stats)) =
            timed(5, || render(&field, &lut, &cam, &settings, &|_| {}));
        let (fast_ms, fast) = timed(5, || fast_render(&field, &lut, &blocks, &cam, &settings));
        let (image, stats) = fast.expect("the default settings are the fast path's");
        let worst = image.max_difference(&reference).expect("same size");
        println!(
            "{name:<18} {:>14} {:>14} {ref_ms:>10.1} {fast_ms:>10.1} {:>7.1}× {:>9.2}/255",
            ref_stats.samples,
            stats.samples,
            ref_ms / fast_ms,
            worst * 255.0
        );
    }
    let dir = output_dir(this);
    for path in write_figures(this, &dir)?.all()? {
        println!("wrote {}", path.display());
    }
    Ok(())
}
