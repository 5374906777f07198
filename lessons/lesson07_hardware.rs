//! Lesson 7 — hardware volume rendering: proxy polygons sample a 3-D texture (or a stack of
//! 2-D slices) and the blender composites them.
//!
//! Prints the proxy polygons' vertex counts, the GPU-vs-CPU difference for the same planes
//! and the error against a fine ray-cast reference as slices are added, and writes the
//! lesson's figures. `cargo run --release --example lesson07_hardware [DIR]`

use dvrlab::camera::Camera;
use dvrlab::lessons::{lesson, output_dir, write_figures};
use dvrlab::slicing::{SlicePlanes, Slicing};
use dvrlab::synthetic::marschner_lobb_field;

fn main() -> anyhow::Result<()> {
    let this = lesson(7).expect("lesson 7 is registered");
    println!("Lesson {}: {}\n", this.number, this.title);
    let field = marschner_lobb_field(41);
    let g = field.grid();
    let cam = Camera::default_view(g, 256, 256);
    let planes = SlicePlanes::new(Slicing::ViewAligned, &cam, g.box_max(), g.dims(), 16);
    print!("vertices of 16 view-aligned proxy polygons:");
    for k in 0..planes.count {
        print!(" {}", planes.polygon(k, g.box_max()).len());
    }
    println!("\n");
    println!(
        "2-D slicing draws the stack of 2-D slices along the axis nearest the view (a 2-D array \
         texture per axis, built on first use) with bilinear reconstruction in each slice; \
         3-D slicing samples the 3-D texture trilinearly on view-aligned planes.\n"
    );
    #[cfg(feature = "gpu")]
    gpu_tables(&field, &cam);
    let dir = output_dir(this);
    for path in write_figures(this, &dir)?.all()? {
        println!("wrote {}", path.display());
    }
    Ok(())
}

#[cfg(feature = "gpu")]
fn gpu_tables(field: &dvrlab::volume::ScalarField, cam: &Camera) {
    use dvrlab::classification::{DEFAULT_PRESET, preset};
    use dvrlab::gpu::{Gpu, SliceSettings, render_slices};
    use dvrlab::render::{Classification, RenderSettings, render};
    use dvrlab::traversal::Order;
    let gpu = match Gpu::new() {
        Ok(gpu) => gpu,
        Err(e) => return println!("GPU tables skipped: {e}\n"),
    };
    println!("on {}:", gpu.info);
    let lut = preset(DEFAULT_PRESET).expect("default preset").lut(1024);
    let reference = render(
        field,
        &lut,
        cam,
        &RenderSettings {
            step: 0.05,
            early_termination: 1.0,
            ..RenderSettings::default()
        },
        &|_| {},
    )
    .0;
    println!(
        "{:>7}  {:>22}  {:>26}",
        "slices", "mean |GPU − CPU planes|", "mean |GPU − ray reference|"
    );
    for n in [16u32, 32, 64, 128, 256] {
        let s = SliceSettings {
            slicing: Slicing::ViewAligned,
            slices: n,
            filter: dvrlab::reconstruction::Filter::Trilinear,
            classification: Classification::Post,
            order: Order::FrontToBack,
            background: glam::Vec3::ZERO,
            target: dvrlab::gpu::Target::Float,
            clip: dvrlab::clipping::Clip::default(),
            shading: None,
            gradient: Default::default(),
            shadows: false,
        };
        let img = match render_slices(&gpu, field, &lut, cam, &s) {
            Ok((img, _)) => img,
            Err(e) => {
                println!("{n:>7}  GPU error: {e}");
                continue;
            }
        };
        let g = field.grid();
        let planes = SlicePlanes::new(Slicing::ViewAligned, cam, g.box_max(), g.dims(), n);
        let cpu = render(
            field,
            &lut,
            cam,
            &RenderSettings {
                planes: Some(planes),
                early_termination: 1.0,
                ..RenderSettings::default()
            },
            &|_| {},
        )
        .0;
        let diff = |a: &dvrlab::render::Image, b: &dvrlab::render::Image| {
            let d: Vec<f32> = a
                .pixels
                .iter()
                .zip(&b.pixels)
                .map(|(x, y)| (*x - *y).abs().max_element())
                .collect();
            (
                d.iter().cloned().fold(0.0, f32::max),
                d.iter().sum::<f32>() / d.len() as f32,
            )
        };
        let (max, mean) = diff(&img, &cpu);
        let planes_col = format!("{mean:.1e} (max {max:.1e})");
        println!(
            "{n:>7}  {planes_col:>22}  {:>26.2e}",
            diff(&img, &reference).1
        );
    }
    println!();
}
