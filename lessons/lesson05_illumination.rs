//! Lesson 5 — Phong illumination: ambient (emission), diffuse and specular (scattering).
//!
//! Prints the three terms as the light swings away from the normal and writes the lesson's
//! figures. `cargo run --release --example lesson05_illumination [DIR]`

use dvrlab::illumination::Phong;
use dvrlab::lessons::{lesson, output_dir, write_figures};
use glam::Vec3;

fn main() -> anyhow::Result<()> {
    let this = lesson(5).expect("lesson 5 is registered");
    println!("Lesson {}: {}\n", this.number, this.title);
    let phong = Phong::default();
    println!("{phong:?}\nN = +z, eye along +z, light tilted by θ toward +x:");
    println!(
        "{:>6}  {:>8}  {:>8}  {:>8}",
        "θ°", "ambient", "diffuse", "specular"
    );
    for deg in [0.0f32, 15.0, 30.0, 60.0, 89.0, 120.0] {
        let l = Vec3::new(deg.to_radians().sin(), 0.0, deg.to_radians().cos());
        let t = phong.terms(Vec3::Z, l, Vec3::Z);
        println!(
            "{deg:>6}  {:>8.4}  {:>8.4}  {:>8.4}",
            t.ambient, t.diffuse, t.specular
        );
    }
    let dir = output_dir(this);
    for path in write_figures(this, &dir)?.all()? {
        println!("wrote {}", path.display());
    }
    Ok(())
}
