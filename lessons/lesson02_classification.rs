//! Lesson 2 — classification: transfer functions map s to colour and opacity.
//!
//! Prints each preset's control points and its LUT error as the table grows, and writes the
//! lesson's figures. `cargo run --release --example lesson02_classification [DIR]`

use dvrlab::classification::{PRESETS, preset};
use dvrlab::lessons::{lesson, output_dir, write_figures};

fn main() -> anyhow::Result<()> {
    let this = lesson(2).expect("lesson 2 is registered");
    println!("Lesson {}: {}\n", this.number, this.title);
    for p in PRESETS {
        let tf = preset(p.name).expect("listed presets exist");
        println!("{:<9} {}", p.name, p.description);
        for c in tf.points() {
            println!("          s = {:.3}  rgba = {:?}", c.s, c.rgba);
        }
        print!("          LUT L1 error:");
        for n in [16, 64, 256, 1024] {
            print!(
                "  n={n}: {:.2e}",
                dvrlab::classification::lut_l1_error(&tf, n, 1 << 16)
            );
        }
        println!();
    }
    let dir = output_dir(this);
    for path in write_figures(this, &dir)?.all()? {
        println!("wrote {}", path.display());
    }
    Ok(())
}
