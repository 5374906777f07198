//! Lesson 1 — the volume rendering integral and its Riemann sum.
//!
//! Prints the convergence of the left, right and midpoint rules against closed-form answers
//! and writes the lesson's figures. `cargo run --release --example lesson01_integral [DIR]`

use dvrlab::integral::{ConvergenceStudy, LinearEmission, Medium, lesson_medium};
use dvrlab::lessons::l01_integral::study::piecewise_study;
use dvrlab::lessons::{lesson, output_dir, write_figures};

fn main() -> anyhow::Result<()> {
    let this = lesson(1).expect("lesson 1 is registered");
    println!("Lesson {}: {}\n", this.number, this.title);

    let i0 = 0.5;
    let smooth = lesson_medium();
    println!(
        "Smooth medium, k from {} to {}, q = {}, length {}: I(D) = {:.12} (erf closed form)",
        smooth.k0,
        smooth.k1,
        smooth.q,
        smooth.length,
        smooth.exact(i0)
    );
    print!("{}", ConvergenceStudy::run(&smooth, i0, 4, 11).table());

    let emission = LinearEmission {
        k: 1.0,
        q0: 0.1,
        q1: 0.9,
        length: 2.0,
    };
    println!(
        "\nLinear emission, k = 1, q from 0.1 to 0.9: I(D) = {:.12}",
        emission.exact(i0)
    );
    print!("{}", ConvergenceStudy::run(&emission, i0, 4, 11).table());

    println!(
        "\nPiecewise-constant media (3 pieces, 512 break positions): the mean error over them"
    );
    print!("{}", piecewise_study(i0).table());

    let dir = output_dir(this);
    for path in write_figures(this, &dir)?.all()? {
        println!("wrote {}", path.display());
    }
    Ok(())
}
