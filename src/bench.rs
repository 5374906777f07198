//! `dvrlab bench`: frame times of the CPU ray caster, the GPU slicer and the GPU ray caster
//! on fixed workloads, reported as medians
//! (issue "Performance"; book chapter "Acceleration").

use crate::camera::Camera;
use crate::classification::{DEFAULT_PRESET, preset};
use crate::illumination::{Light, Phong};
use crate::render::{RenderSettings, RenderStats, Shading, render};
use crate::synthetic;
use crate::traversal::Mode;
use std::time::Instant;

/// One benchmark row.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchRow {
    /// What was rendered.
    pub workload: String,
    /// Median milliseconds per frame.
    pub median_ms: f64,
    /// Samples taken per second at the median frame time (slices per second for the slicer,
    /// rays per second for the GPU ray caster).
    pub samples_per_s: f64,
    /// What `samples_per_s` counts: "samples", "slices" or "rays".
    pub unit: &'static str,
    /// Where it ran: "cpu", or the GPU adapter's name, driver and backend.
    pub device: String,
    /// Counts of one frame.
    pub stats: RenderStats,
    /// Worker threads.
    pub threads: usize,
}

/// What a benchmark ran on: every figure it prints is that machine's.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Machine {
    /// The CPU's model name (Linux's /proc/cpuinfo), or "unknown CPU".
    pub cpu: String,
    /// The SIMD the fast path runs with, and what the CPU offers beyond it.
    pub simd: String,
    /// Render threads.
    pub threads: usize,
}

impl Machine {
    /// This machine, with the render pool's thread count.
    pub fn this() -> Machine {
        let cpu = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|text| {
                text.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split_once(':'))
                    .map(|(_, name)| name.trim().to_string())
            })
            .unwrap_or_else(|| "unknown CPU".into());
        Machine {
            cpu,
            simd: simd_level(),
            threads: rayon::current_num_threads(),
        }
    }
}

impl std::fmt::Display for Machine {
    /// "CPU, SIMD, N threads".
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}, {}, {} threads", self.cpu, self.simd, self.threads)
    }
}

/// The fast path's SIMD: SSE2's four lanes along one ray on x86-64 (the baseline, so never
/// missing), scalar elsewhere; on x86-64 the wider sets the CPU has and the fast path does
/// not use yet.
fn simd_level() -> String {
    #[cfg(target_arch = "x86_64")]
    {
        let wider: Vec<&str> = [
            ("avx2", std::arch::is_x86_feature_detected!("avx2")),
            ("fma", std::arch::is_x86_feature_detected!("fma")),
            ("avx512f", std::arch::is_x86_feature_detected!("avx512f")),
        ]
        .into_iter()
        .filter_map(|(name, has)| has.then_some(name))
        .collect();
        if wider.is_empty() {
            "SSE2, 4 lanes along one ray".into()
        } else {
            format!("SSE2, 4 lanes along one ray (unused: {})", wider.join(", "))
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        "scalar (no SIMD on this architecture)".into()
    }
}

/// The median of `values` (sorted in place); 0 for none.
pub fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    let m = values.len() / 2;
    if values.len() % 2 == 1 {
        values[m]
    } else {
        0.5 * (values[m - 1] + values[m])
    }
}

/// The benchmark's rows: composite, Phong-shaded composite and MIP.
pub const WORKLOADS: [&str; 3] = ["composite", "composite + phong", "mip"];

/// The settings of [`WORKLOADS`], in order: step 0.5, the default TF's LUT, a headlight.
pub fn workloads() -> [RenderSettings; 3] {
    let base = RenderSettings::default();
    let shaded = RenderSettings {
        shading: Some(Shading {
            phong: Phong::default(),
            light: Light::Headlight,
        }),
        ..base
    };
    let mip = RenderSettings {
        mode: Mode::Mip,
        ..base
    };
    [base, shaded, mip]
}

/// Renders Marschner–Lobb n³ at `size`², step 0.5, default TF and view, for each of
/// [`WORKLOADS`]: one warm-up frame, then `frames` timed frames (the median is reported).
pub fn marschner_lobb(n: usize, size: u32, frames: usize) -> Vec<BenchRow> {
    let field = synthetic::marschner_lobb_field(n);
    let tf = preset(DEFAULT_PRESET).expect("default preset").lut(1024);
    let g = field.grid();
    let cam = Camera::default_view(g, size, size);
    WORKLOADS
        .iter()
        .zip(workloads())
        .map(|(name, settings)| {
            let mut stats = render(&field, &tf, &cam, &settings, &|_| {}).1;
            let mut times = Vec::with_capacity(frames);
            for _ in 0..frames.max(1) {
                let t = Instant::now();
                stats = render(&field, &tf, &cam, &settings, &|_| {}).1;
                times.push(t.elapsed().as_secs_f64() * 1e3);
            }
            let median_ms = median(&mut times);
            BenchRow {
                workload: format!("marschner-lobb:{n} {size}x{size} step 0.5 {name}"),
                median_ms,
                samples_per_s: stats.samples as f64 / (median_ms / 1e3),
                unit: "samples",
                device: "cpu".into(),
                stats,
                threads: rayon::current_num_threads(),
            }
        })
        .collect()
}

/// The GPU 3-D slicer on the same workload (composite, slices Δ = 0.5 Δ₀ apart): the volume
/// is uploaded once, then each timed frame draws every slice and reads the image back.
#[cfg(feature = "gpu")]
pub fn gpu_slicing(
    n: usize,
    size: u32,
    frames: usize,
) -> Result<BenchRow, crate::gpu::GpuError> {
    use crate::gpu::{Gpu, SliceRenderer, SliceSettings};
    use crate::slicing::{SlicePlanes, Slicing};
    let field = synthetic::marschner_lobb_field(n);
    let lut = preset(DEFAULT_PRESET).expect("default preset").lut(1024);
    let g = field.grid();
    let cam = Camera::default_view(g, size, size);
    let gpu = Gpu::new()?;
    let renderer = SliceRenderer::new(&gpu, &field, &lut, crate::render::Classification::Post)?;
    let slices =
        SlicePlanes::count_for_step(Slicing::ViewAligned, &cam, g.box_max(), 0.5 * g.delta0());
    let settings = SliceSettings::of(&RenderSettings::default(), Slicing::ViewAligned, slices);
    let median_ms = gpu_median_ms(frames, || renderer.render(&cam, &settings).map(|_| ()))?;
    Ok(BenchRow {
        workload: format!("marschner-lobb:{n} {size}x{size} gpu-3d, {slices} slices"),
        median_ms,
        samples_per_s: slices as f64 / (median_ms / 1e3),
        unit: "slices",
        device: gpu.info.clone(),
        stats: RenderStats {
            rays: size as u64 * size as u64,
            samples: slices as u64,
        },
        threads: rayon::current_num_threads(),
    })
}

/// The median ms of `frames` calls of `draw` (at least one), after one untimed call (the
/// pipelines are made there); the first GPU error ends it.
#[cfg(feature = "gpu")]
fn gpu_median_ms(
    frames: usize,
    draw: impl Fn() -> Result<(), crate::gpu::GpuError>,
) -> Result<f64, crate::gpu::GpuError> {
    draw()?;
    let mut times = Vec::with_capacity(frames.max(1));
    for _ in 0..frames.max(1) {
        let t = Instant::now();
        draw()?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    Ok(median(&mut times))
}

/// The GPU ray caster on the same workloads as [`marschner_lobb`] ([`WORKLOADS`]): the
/// volume is uploaded once (with its pipelines made in the warm-up frame), then each timed
/// frame casts every ray and reads the image back. Counts rays (the GPU counts no samples).
#[cfg(feature = "gpu")]
pub fn gpu_raycasting(
    n: usize,
    size: u32,
    frames: usize,
) -> Result<Vec<BenchRow>, crate::gpu::GpuError> {
    use crate::gpu::{Gpu, raycast::RayCaster};
    let field = synthetic::marschner_lobb_field(n);
    let lut = preset(DEFAULT_PRESET).expect("default preset").lut(1024);
    let cam = Camera::default_view(field.grid(), size, size);
    let gpu = Gpu::new()?;
    let caster = RayCaster::new(&gpu, &field, &lut)?;
    let rays = size as u64 * size as u64;
    let mut rows = Vec::new();
    for (name, settings) in WORKLOADS.iter().zip(workloads()) {
        let median_ms = gpu_median_ms(frames, || caster.render(&cam, &settings).map(|_| ()))?;
        rows.push(BenchRow {
            workload: format!("marschner-lobb:{n} {size}x{size} gpu-raycast {name}"),
            median_ms,
            samples_per_s: rays as f64 / (median_ms / 1e3),
            unit: "rays",
            device: gpu.info.clone(),
            stats: RenderStats { rays, samples: 0 },
            threads: rayon::current_num_threads(),
        });
    }
    Ok(rows)
}

/// `dvrlab demo all` at the demos' panel size, written into a scratch folder under the
/// system's temporary directory: the median of `runs` runs (no warm-up: each run loads its
/// volumes and builds its tables afresh, as a user's run does). Counts figures, not samples.
pub fn demos_all(runs: usize) -> anyhow::Result<BenchRow> {
    let dir = std::env::temp_dir().join("dvrlab-bench-demos");
    let mut times = Vec::with_capacity(runs);
    let mut figures = 0;
    for _ in 0..runs.max(1) {
        let t = Instant::now();
        figures = crate::demos::run("all", &dir, crate::demos::SIZE)?
            .figures
            .len();
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let median_ms = median(&mut times);
    Ok(BenchRow {
        workload: format!("demo all ({0}x{0} panels)", crate::demos::SIZE),
        median_ms,
        samples_per_s: figures as f64 / (median_ms / 1e3),
        unit: "figures",
        device: "cpu".into(),
        stats: RenderStats {
            rays: 0,
            samples: figures as u64,
        },
        threads: rayon::current_num_threads(),
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn median_of_odd_and_even() {
        assert_eq!(super::median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(super::median(&mut [4.0, 1.0, 2.0, 3.0]), 2.5);
    }
}
