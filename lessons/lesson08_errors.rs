//! Lesson 8 — sources of error: too few samples along the ray, too few rays, a transfer
//! function with frequencies the sampling cannot carry (and pre-integration as its remedy),
//! quantization of the volume, the LUT and the compositing buffer, and jitter.
//!
//! Runs every demo: writes each figure (panels beside a converged reference, with difference
//! images and PSNRs), each panel's PNG, and a text file per demo with every panel's PSNR and
//! the `dvrlab render` command that reproduces it.
//! `cargo run --release --example lesson08_errors [DIR]`

use dvrlab::demos::{self, DEMOS};
use dvrlab::lessons::{lesson, output_dir};

fn main() -> anyhow::Result<()> {
    let this = lesson(8).expect("lesson 8 is registered");
    println!("Lesson {}: {}\n", this.number, this.title);
    for d in DEMOS {
        println!("{:<15} {}", d.name, d.title);
    }
    println!();
    let dir = output_dir(this);
    let report = demos::run("all", &dir, demos::SIZE)?;
    print!("{}", report.text);
    println!(
        "wrote {} figures to {}",
        report.figures.len(),
        dir.display()
    );
    dvrlab::lessons::Written {
        paths: report.figures,
        skipped: report.skipped,
    }
    .all()
    .map(|_| ())
}
