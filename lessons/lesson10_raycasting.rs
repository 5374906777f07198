//! Lesson 10 — GPU ray casting, beyond the lecture: the reference's rays, segments and sample
//! positions in a compute shader, one invocation per pixel, with early ray termination and
//! empty-space skipping on the GPU.
//!
//! Renders Marschner–Lobb 128³ at 256² on the CPU reference and on the GPU ray caster (with
//! skipping and without) in composite, Phong and MIP; prints each one's median time over 5
//! frames and the GPU image's mean, p99 and largest difference from the CPU's; and writes
//! the lesson's figure. `cargo run --release --example lesson10_raycasting [DIR]`

use dvrlab::lessons::{lesson, output_dir, write_figures};

#[cfg(feature = "gpu")]
fn compare() -> anyhow::Result<()> {
    use dvrlab::bench::{WORKLOADS, workloads};
    use dvrlab::camera::Camera;
    use dvrlab::classification::preset;
    use dvrlab::gpu::Gpu;
    use dvrlab::gpu::raycast::RayCaster;
    use dvrlab::render::render;
    use dvrlab::synthetic::marschner_lobb_field;
    use std::time::Instant;

    /// The median of 5 runs of `f`, in ms, and its last result.
    fn timed<T>(f: impl Fn() -> T) -> (f64, T) {
        let mut ms = Vec::new();
        let mut last = None;
        for _ in 0..5 {
            let start = Instant::now();
            last = Some(f());
            ms.push(start.elapsed().as_secs_f64() * 1e3);
        }
        (dvrlab::bench::median(&mut ms), last.expect("five frames"))
    }

    let gpu = Gpu::new()?;
    println!("on {}:", gpu.info);
    let field = marschner_lobb_field(128);
    let cam = Camera::default_view(field.grid(), 256, 256);
    let lut = preset("ramp").expect("exists").lut(1024);
    let skipping = RayCaster::new(&gpu, &field, &lut)?;
    let every_sample = RayCaster::new(&gpu, &field, &lut)?.without_skipping();
    println!(
        "{:<18} {:>8} {:>10} {:>12} {:>10} {:>10} {:>10}",
        "mode", "CPU ms", "GPU ms", "no skip ms", "mean/255", "p99/255", "max/255"
    );
    for (name, settings) in WORKLOADS.iter().zip(workloads()) {
        let (cpu_ms, (reference, _)) = timed(|| render(&field, &lut, &cam, &settings, &|_| {}));
        let (gpu_ms, image) = timed(|| skipping.render(&cam, &settings));
        let (all_ms, _) = timed(|| every_sample.render(&cam, &settings));
        let d = image?.difference_stats(&reference).expect("the same size");
        println!(
            "{name:<18} {cpu_ms:>8.1} {gpu_ms:>10.1} {all_ms:>12.1} {:>10.4} {:>10.4} {:>10.4}",
            d.mean, d.p99, d.max
        );
    }
    Ok(())
}

#[cfg(not(feature = "gpu"))]
fn compare() -> anyhow::Result<()> {
    anyhow::bail!("this build has no GPU support: build with the gpu feature (the default)")
}

fn main() -> anyhow::Result<()> {
    let this = lesson(10).expect("lesson 10 is registered");
    println!("Lesson {}: {}\n", this.number, this.title);
    compare()?;
    let dir = output_dir(this);
    for path in write_figures(this, &dir)?.all()? {
        println!("wrote {}", path.display());
    }
    Ok(())
}
