//! Lesson 3 — reconstruction: box, tent and cubic filters between grid nodes.
//!
//! Prints the RMS error of each filter on Marschner–Lobb against the analytic function and
//! writes the lesson's figures. `cargo run --release --example lesson03_reconstruction [DIR]`

use dvrlab::lessons::l03_reconstruction::study::reconstruction_table;
use dvrlab::lessons::{lesson, output_dir, write_figures};
use dvrlab::synthetic::ML_DEFAULT_N;

fn main() -> anyhow::Result<()> {
    let this = lesson(3).expect("lesson 3 is registered");
    println!("Lesson {}: {}\n", this.number, this.title);
    for n in [ML_DEFAULT_N, 81] {
        println!("{}", reconstruction_table(n, 24));
    }
    let dir = output_dir(this);
    for path in write_figures(this, &dir)?.all()? {
        println!("wrote {}", path.display());
    }
    Ok(())
}
