//! Lesson 4 — normal estimation: gradients by finite differences, and what happens when the
//! gradient is zero.
//!
//! Prints the RMS gradient error of each estimator as the grid is refined (h proportional to
//! the spacing), with the measured orders, and writes the lesson's figures.
//! `cargo run --release --example lesson04_normals [DIR]`

use dvrlab::gradient::ZERO_GRADIENT;
use dvrlab::lessons::l04_normals::study::gradient_table;
use dvrlab::lessons::{lesson, output_dir, write_figures};

fn main() -> anyhow::Result<()> {
    let this = lesson(4).expect("lesson 4 is registered");
    println!("Lesson {}: {}\n", this.number, this.title);
    println!("RMS error of ∇s on a smooth field, h = 1 voxel, trilinear, at 8³ fixed points:");
    print!("{}", gradient_table(&[17, 33, 65, 129], 8));
    println!(
        "\nBelow ‖∇s‖·Δ₀ = {ZERO_GRADIENT:e} a sample has no normal and keeps its unshaded colour."
    );
    let dir = output_dir(this);
    for path in write_figures(this, &dir)?.all()? {
        println!("wrote {}", path.display());
    }
    Ok(())
}
