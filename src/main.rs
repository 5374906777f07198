//! The `dvrlab` command line: `render`, `view`, `demo`, `lab` (`export`, `grade`), `volume`,
//! `compare`, `figures`, `info` and `bench`. With no subcommand it opens the viewer on the
//! built-in Marschner–Lobb volume (without a display it writes the lesson gallery to
//! `dvrlab-gallery/`).

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use dvrlab::camera::{AxisView, Camera, Projection, View};
use dvrlab::classification::{
    DEFAULT_PRESET, PRESETS, TransferFunction, WINDOW_PRESETS, Window,
};
use dvrlab::clipping::{self, Clip};
use dvrlab::gradient::{Estimator, GradientSettings};
use dvrlab::illumination::{Light, Phong};
use dvrlab::integral::Rule;
use dvrlab::io::{self, DEFAULT_MAX_VOXELS, Endian, LoadOptions, RawLayout, VolumeSpec};
use dvrlab::preintegration::{self, Classifier};
use dvrlab::reconstruction::{Filter, SINC_RADII};
use dvrlab::render::{Buffer, Classification, RaySampling, render_sampled};
use dvrlab::render::{RenderSettings, ScalarColour, Shading};
use dvrlab::slicing::Slicing;
use dvrlab::tf2d::{GradientClassifier, Tf2d};
use dvrlab::traversal::{Mode, Order};
use dvrlab::volume::{Volume, VoxelType};
use glam::Vec3;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "dvrlab",
    version,
    about = "A teaching direct volume renderer (Clyne, NCAR 2008)."
)]
struct Cli {
    /// Worker threads for rendering (default: RAYON_NUM_THREADS, else one per core). Images
    /// are bit-identical for any count.
    #[arg(long, global = true)]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Render a volume to a PNG with the CPU ray caster.
    Render(Box<RenderArgs>),
    /// Open the viewer (without a display: write the lesson gallery to dvrlab-gallery/).
    View {
        /// The volume to open (as `render --volume`).
        #[arg(long, default_value = "marschner-lobb:41")]
        volume: String,
    },
    /// Lesson 8's demos of the sources of error: figures of panels beside a converged
    /// reference with difference images and PSNRs, each panel's PNG, and a NAME.txt with
    /// every panel's `dvrlab render` command. NAME: sampling, rays, classification,
    /// preintegration, quantization, jitter, or all.
    Demo {
        /// The demo, or `all`.
        name: String,
        /// Output folder.
        #[arg(long, default_value = "dvrlab-demos")]
        out: PathBuf,
        /// Side of each panel in pixels (16–2048).
        #[arg(long, default_value_t = dvrlab::demos::SIZE)]
        size: u32,
    },
    /// The course labs: `dvrlab lab export DIR` writes one student crate per lab (lessons
    /// 1–6, and lesson 6's bonus, the crop box) whose stage is `todo!()`; inside, `cargo
    /// test` checks it and `cargo run` draws it. `dvrlab lab grade DIR` marks an export.
    Lab {
        #[command(subcommand)]
        command: LabCommand,
    },
    /// Write a volume's normalised scalars s ∈ [0, 1] as a raw little-endian float32 file (x
    /// fastest; empty voxels as 0) and print `dims X,Y,Z spacing SX,SY,SZ`: the input of the
    /// VTK peer benchmark (tests/peer/), so both tools render the same numbers.
    Volume {
        /// The volume (as `render --volume`).
        #[arg(long)]
        volume: String,
        /// Output raw file.
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        load: LoadArgs,
    },
    /// Compare two PNGs of the same size: PSNR (dB) and the mean and largest per-channel
    /// difference in 1/255.
    Compare {
        /// The image.
        a: PathBuf,
        /// The reference.
        b: PathBuf,
    },
    /// Write every figure of the lessons and the book (the book's `figures/` folder):
    /// DIR/lessonNN/*.png and the troubleshooting gallery in DIR/appendix/.
    Figures {
        /// Output folder.
        #[arg(long, default_value = "book/src/figures")]
        out: PathBuf,
    },
    /// Print a volume's dims, type, spacing, value range, NaN count and histogram.
    Info {
        /// A .nrrd/.nhdr, .nii/.nii.gz or raw file, or a built-in spec (sphere:N, marschner-lobb:N).
        file: String,
        #[command(flatten)]
        load: LoadArgs,
    },
    /// Time Marschner–Lobb N³ at 512×512, step 0.5: the CPU ray caster in composite,
    /// Phong-shaded composite and MIP, and where an adapter exists GPU 3-D slicing and the
    /// GPU ray caster on the same three (median ms per frame; samples, slices or rays per
    /// second).
    Bench {
        /// Marschner–Lobb resolution.
        #[arg(long, default_value_t = 256)]
        n: usize,
        /// Image side in pixels.
        #[arg(long, default_value_t = 512)]
        size: u32,
        /// Timed frames after one warm-up frame.
        #[arg(long, default_value_t = 5)]
        frames: usize,
        /// Also time `dvrlab demo all` (256² panels, into a scratch folder): the median of
        /// --frames runs, no warm-up.
        #[arg(long)]
        demos: bool,
        /// Also measure the viewer (no window) on Marschner–Lobb n³: frames shown per second
        /// while the camera turns for 3 s under a 60 Hz UI, and the time from stopping to the
        /// full-quality frame.
        #[cfg(feature = "viewer")]
        #[arg(long)]
        viewer: bool,
        /// Print only what the benchmark runs on (the CPU's model, the SIMD the fast path
        /// runs with, the render threads) and time nothing.
        #[arg(long)]
        machine: bool,
    },
}

#[derive(Subcommand)]
enum LabCommand {
    /// Write a standalone student crate per lab under DIR.
    Export {
        /// Output folder.
        dir: PathBuf,
        /// Fill each stage with the crate's own solution instead of `todo!()`.
        #[arg(long)]
        solutions: bool,
        /// The dvrlab crate the labs depend on [default: this build's source folder].
        #[arg(long)]
        dvrlab: Option<PathBuf>,
        /// A target directory for the labs to share (e.g. the project's `target`).
        #[arg(long)]
        target_dir: Option<PathBuf>,
    },
    /// Run every lab's checks in a student's export DIR and print a table: lab, check,
    /// result, diagnosis (for marking a class).
    Grade {
        /// The student's export (the folder `lab export` wrote).
        dir: PathBuf,
        /// Where its labs build [default: DIR/target]. One per export: every export's labs
        /// have the same crate names, and two exports built in one place mix their results.
        #[arg(long)]
        target_dir: Option<PathBuf>,
        /// Where its shader lab (lab 10) builds [default: --target-dir]. Its crate is the
        /// same in every export (the student's WGSL is read when the checks run), so exports
        /// may share this one, and wgpu builds once for a class.
        #[arg(long)]
        shader_target_dir: Option<PathBuf>,
    },
}

/// How to read the volume.
#[derive(Args, Clone)]
struct LoadArgs {
    /// Raw files: dims X,Y,Z (x fastest). Giving it reads the file as headerless raw.
    #[arg(long, value_parser = parse_dims)]
    dims: Option<[usize; 3]>,
    /// Raw files: element type (int8, uint8, int16, uint16, int32, uint32, float32, float64).
    #[arg(long = "type", value_parser = parse_type)]
    voxel_type: Option<VoxelType>,
    /// Raw files: byte order.
    #[arg(long, value_parser = ["little", "big"], default_value = "little")]
    endian: String,
    /// Raw files: voxel spacing SX,SY,SZ.
    #[arg(long, value_parser = parse_vec3, default_value = "1,1,1")]
    spacing: Vec3,
    /// Raw files: bytes to skip before the data.
    #[arg(long, default_value_t = 0)]
    header_bytes: u64,
    /// Refuse volumes with more voxels than this (checked before allocating).
    #[arg(long, default_value_t = DEFAULT_MAX_VOXELS)]
    max_voxels: u64,
}

#[derive(Args)]
#[command(allow_negative_numbers = true)]
struct RenderArgs {
    /// sphere:N (distance from the centre of [−1, 1]³ on N³ nodes), marschner-lobb:N
    /// (f_M = 6, α = 0.25 on [−1, 1]³; N = 41 if omitted), hdr:N (Marschner–Lobb over four
    /// decades, 10^(4(ρ−1))), a .nrrd/.nhdr or .nii/.nii.gz file, or a headerless raw file
    /// with --dims and --type.
    #[arg(long, default_value = "marschner-lobb:41")]
    volume: String,
    /// Output PNG (RGB, round(255·clamp(C)), no gamma).
    #[arg(long, default_value = "marschner-lobb.png")]
    out: PathBuf,
    /// A preset name or a TF .json file [default: spectrum]. Presets: see the long help (--help).
    #[arg(long, long_help = tf_help())]
    tf: Option<String>,
    /// An axis view (+x, -x, +y, -y, +z, -z; never mirrored); not with --azimuth/--elevation.
    #[arg(long, value_parser = ["+x", "-x", "+y", "-y", "+z", "-z"], allow_hyphen_values = true)]
    view: Option<String>,
    /// Orbit view: degrees from +x toward +y [default: 30].
    #[arg(long, allow_hyphen_values = true)]
    azimuth: Option<f32>,
    /// Orbit view: degrees toward +z (world up), in [−90, 90] [default: 20].
    #[arg(long, allow_hyphen_values = true)]
    elevation: Option<f32>,
    /// Magnify the view about the image centre, in (0, 100] [default: 1].
    #[arg(long)]
    zoom: Option<f32>,
    /// Image size WxH, or `voxels` (axis views only: one pixel per voxel column).
    #[arg(long, default_value = "512x512")]
    size: String,
    /// Segment length Δ in units of Δ₀ = the smallest voxel spacing.
    #[arg(long, default_value_t = 0.5)]
    step: f32,
    /// Reconstruction filter: nearest, trilinear, catmull-rom (interpolating cubic),
    /// b-spline (smoothing cubic) or sinc (Lanczos-windowed, interpolating).
    #[arg(long, default_value = "trilinear", value_parser = Filter::NAMES)]
    filter: String,
    /// Taps on each side of the sinc filter, 2 to 8 [default: 3].
    #[arg(long)]
    sinc_radius: Option<u32>,
    /// Where each segment is sampled: left (its start, the lecture's Riemann sum), midpoint or right.
    #[arg(long, default_value = "left", value_parser = ["left", "midpoint", "right"])]
    rule: String,
    /// Data range LO,HI (data units) mapped to s ∈ [0, 1]; default: the data's finite min and max.
    #[arg(long, value_parser = parse_range, allow_hyphen_values = true)]
    range: Option<(f64, f64)>,
    /// Projection; default: perspective for orbit views, orthographic for axis views.
    #[arg(long, value_parser = ["ortho", "perspective"])]
    projection: Option<String>,
    /// Transfer-function lookup-table entries.
    #[arg(long, default_value_t = 1024)]
    lut: usize,
    /// Traversal: composite (the integral), mip, minip, average, additive (Σ s·Δ / box
    /// diagonal), threshold (first crossing of --iso) or threshold-accumulate (every crossing,
    /// with the TF's opacity). mip/minip/average/additive show grey round(255·s) unless --tf
    /// is given, then the TF's colour at that s.
    #[arg(long, default_value = "composite", value_parser = Mode::NAMES)]
    mode: String,
    /// Isovalue S ∈ [0, 1] (s units) of the threshold modes.
    #[arg(long)]
    iso: Option<f32>,
    /// Order of composite (and scalar) modes: front-to-back (early termination allowed) or
    /// back-to-front ("over") [default: front-to-back].
    #[arg(long, value_parser = ["front-to-back", "back-to-front"])]
    order: Option<String>,
    /// Stop a front-to-back ray once its opacity reaches A_MAX ∈ (0,1]; 1 turns it off. The
    /// pixel then differs from the full integral by at most 1 − A_MAX per channel
    /// [default: 0.99].
    #[arg(long)]
    early_termination: Option<f32>,
    /// Jitter the first segment boundary of each ray by a deterministic random fraction of Δ
    /// (seeded), turning wood-grain banding into noise.
    #[arg(long)]
    jitter: Option<u64>,
    /// Background radiance I₀ as R,G,B in [0, 1] [default: 0,0,0; 1,1,1 in absorption mode].
    #[arg(long, value_parser = parse_colour)]
    background: Option<Vec3>,
    /// Shading: none (the classified colour) or phong.
    #[arg(long, default_value = "none", value_parser = ["none", "phong"])]
    shading: String,
    /// Phong: ambient intensity I_a ∈ [0, 1]; the light's intensity is I_p = 1 − I_a [default: 0.3].
    #[arg(long)]
    ambient: Option<f32>,
    /// Phong: diffuse reflectance k_d ∈ [0, 1] (also scales the ambient term) [default: 1].
    #[arg(long)]
    diffuse: Option<f32>,
    /// Phong: specular reflectance k_s ∈ [0, 1] [default: 0.4].
    #[arg(long)]
    specular: Option<f32>,
    /// Phong: shininess n ≥ 1 [default: 20].
    #[arg(long)]
    shininess: Option<f32>,
    /// Phong: `head` (a headlight at the eye) or a world direction DX,DY,DZ toward the light
    /// [default: head].
    #[arg(long, allow_hyphen_values = true)]
    light: Option<String>,
    /// Phong: light only the side the gradient points to (default: two-sided, since a
    /// volume's gradient sign is arbitrary).
    #[arg(long)]
    one_sided: bool,
    /// Gradient estimator for normals: central (second order), forward (first order) or sobel
    /// (smoothed central).
    #[arg(long, default_value = "central", value_parser = ["central", "forward", "sobel"])]
    gradient: String,
    /// Gradient step h in voxels along each axis (> 0); the render's --filter reconstructs the
    /// field at the offsets.
    #[arg(long, default_value_t = 1.0)]
    gradient_step: f32,
    /// Turn the zero-gradient guard off: samples with no normal are dropped and their pixels
    /// painted magenta (what the guard prevents; never NaN).
    #[arg(long)]
    no_gradient_guard: bool,
    /// With the guard on, tint the pixels it saved halfway to magenta (where it acted).
    #[arg(long)]
    highlight_guarded: bool,
    /// Crop box in voxel indices, inclusive: X0,X1,Y0,Y1,Z0,Z1 (the image keeps the whole
    /// volume's framing).
    #[arg(long)]
    crop: Option<String>,
    /// Clipping plane NX,NY,NZ,D in world coordinates: the half-space N·x ≤ D is kept.
    #[arg(long, allow_hyphen_values = true)]
    clip_plane: Option<String>,
    /// Paint the clipping plane's cut face with the TF's colour of s there, opaque (a capped
    /// slice; composite mode).
    #[arg(long)]
    cap: bool,
    /// A window/level transfer function instead of --tf: centre and width C,W in s units
    /// (--range sets the data range first); grey and opacity rise from 0 at C − W/2 to 1 at
    /// C + W/2.
    #[arg(long, allow_hyphen_values = true)]
    window: Option<String>,
    /// A clinical CT window in Hounsfield units (brain, soft-tissue, lung, bone), mapped onto
    /// s through the data range (give --range in HU for CT data).
    #[arg(long)]
    window_preset: Option<String>,
    /// A two-dimensional transfer function (a .json list of box and triangle widgets over s and
    /// g, the gradient magnitude over the volume's 99.5th percentile of it) instead of --tf:
    /// boundaries between materials, not only values, get colour and opacity. Composite and
    /// absorption, post- or pre-classification, on --backend cpu and gpu-raycast (and gpu-3d,
    /// post-classification).
    #[arg(long)]
    tf2d: Option<PathBuf>,
    /// Scale opacity by min(1, ‖∇s‖·Δ₀ / G): boundaries stand out, plateaus fade (off by default).
    #[arg(long)]
    gradient_opacity: Option<f32>,
    /// Volumetric shadows (with --shading phong): diffuse and specular are scaled by the
    /// transmittance toward the light, exp(−∫k), from a light volume swept once per frame from
    /// the light (--light, or the headlight along the view direction); ambient is not
    /// shadowed. On --backend gpu-3d, half-angle slicing draws them: slices halfway between
    /// the view and the light, an eye buffer and a light buffer updated slice by slice.
    #[arg(long)]
    shadows: bool,
    /// Renderer: the CPU ray caster, GPU texture slicing with 2-D (axis-aligned stacks,
    /// bilinear) or 3-D (view-aligned, trilinear) textures, or GPU ray casting. The slicers
    /// composite every slice (composite mode, no jitter, nearest or trilinear; gpu-3d also
    /// shades post-classified slices, and draws --shadows by half-angle slicing);
    /// the GPU ray caster samples the CPU's segments (every mode, Phong, jitter, early
    /// termination, clipping and the cap; nearest or trilinear; post-, pre- and
    /// pre-integrated classification).
    #[arg(long, default_value = "cpu", value_parser = ["cpu", "gpu-2d", "gpu-3d", "gpu-raycast"])]
    backend: String,
    /// Slices across the volume's extent along the view direction, each the centre of an
    /// equal slab (gpu-2d and axis-planes: across the chosen stack from its first data slice
    /// to its last, the two end slices counting half a slab; with --shadows, gpu-3d and
    /// view-planes: along the half-way vector) [default: spaced --step apart along the view].
    #[arg(long)]
    slices: Option<u32>,
    /// CPU sampling: segments along each ray, or the planes a slicer draws (view-planes as
    /// gpu-3d, axis-planes as gpu-2d), for exact parity in method.
    #[arg(long, default_value = "segments", value_parser = ["segments", "view-planes", "axis-planes"])]
    sampling: String,
    /// Classify after reconstruction (post), at the nodes before it (pre; nearest and
    /// trilinear only), or per segment from a pre-integration table over (s_front, s_back)
    /// (preintegrated; composite mode, CPU or gpu-3d).
    #[arg(long, default_value = "post", value_parser = Classification::NAMES)]
    classification: String,
    /// Pre-integration table side n (n×n entries; the TF is integrated at this resolution)
    /// [default: 256].
    #[arg(long)]
    table: Option<usize>,
    /// Quantize the volume to this many bits (1–16) before rendering, as an integer
    /// texture stores it (lesson 8).
    #[arg(long)]
    quantize: Option<u32>,
    /// CPU compositing buffer: f32, or u8 (C and A rounded to 1/255 after every step, as an
    /// 8-bit framebuffer does).
    #[arg(long, default_value = "f32", value_parser = ["f32", "u8"])]
    buffer: String,
    /// Use each sample's opacity as is, whatever the step (no α_Δ = 1 − (1 − α)^(Δ/Δ₀)).
    #[arg(long)]
    no_opacity_correction: bool,
    /// K×K rays per pixel, box-filtered (supersampling) [default: 1].
    #[arg(long, default_value_t = 1)]
    supersample: u32,
    /// Rays on a grid F ∈ (0, 1] times the image's, each pixel showing its nearest ray
    /// (fewer rays than pixels) [default: 1].
    #[arg(long, default_value_t = 1.0)]
    image_scale: f32,
    /// GPU accumulation target: float (Rgba32Float, or Rgba16Float without float32
    /// blending) or 8bit (Rgba8Unorm: every blend rounds to 1/255).
    #[arg(long, default_value = "float", value_parser = ["float", "8bit"])]
    gpu_target: String,
    /// Render with the reference path only (the lessons' code), even where the fast path
    /// (empty-space skipping, a corrected lookup table) would draw the same image.
    #[arg(long)]
    reference: bool,
    /// Render the same frame N times (after the first, as a warm-up, when N > 1) and print
    /// `median <ms> ms` over them: render only, no load or PNG encode.
    #[arg(long)]
    frames: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    #[command(flatten)]
    load: LoadArgs,
}

fn tf_help() -> String {
    let mut s = String::from(
        "A preset name or a TF .json file (format version 1: \
        {\"points\": [{\"s\": 0, \"rgba\": [r,g,b,a]}, …]}, s non-decreasing in [0,1]). Presets:",
    );
    for p in PRESETS {
        s += &format!("\n  {:<9} {}", p.name, p.description);
    }
    s
}

fn parse_triple<T: std::str::FromStr>(text: &str, what: &str) -> Result<[T; 3], String> {
    let parts: Vec<&str> = text.split(',').collect();
    if parts.len() != 3 {
        return Err(format!("expected {what} as three comma-separated numbers"));
    }
    let mut out = Vec::with_capacity(3);
    for p in parts {
        out.push(
            p.trim()
                .parse::<T>()
                .map_err(|_| format!("{p:?} is not a valid {what} component"))?,
        );
    }
    out.try_into().map_err(|_| "three parts".to_string())
}

fn parse_dims(text: &str) -> Result<[usize; 3], String> {
    let dims = parse_triple::<usize>(text, "dims")?;
    if dims.contains(&0) {
        return Err("dims must be ≥ 1".into());
    }
    Ok(dims)
}

fn parse_vec3(text: &str) -> Result<Vec3, String> {
    let v = parse_triple::<f32>(text, "spacing")?;
    let v = Vec3::from_array(v);
    if !(v.is_finite() && v.min_element() > 0.0) {
        return Err("spacing must be finite and > 0".into());
    }
    Ok(v)
}

fn parse_colour(text: &str) -> Result<Vec3, String> {
    let v = Vec3::from_array(parse_triple::<f32>(text, "colour")?);
    if !(v.is_finite() && v.min_element() >= 0.0 && v.max_element() <= 1.0) {
        return Err("colour components must lie in [0,1]".into());
    }
    Ok(v)
}

fn parse_type(text: &str) -> Result<VoxelType, String> {
    VoxelType::from_name(text).ok_or_else(|| {
        let names: Vec<_> = VoxelType::ALL.iter().map(|t| t.name()).collect();
        format!("unknown type {text:?} (types: {})", names.join(", "))
    })
}

fn parse_range(text: &str) -> Result<(f64, f64), String> {
    let parts: Vec<&str> = text.split(',').collect();
    let [lo, hi] = parts[..] else {
        return Err("expected LO,HI".into());
    };
    let lo: f64 = lo
        .trim()
        .parse()
        .map_err(|_| format!("{lo:?} is not a number"))?;
    let hi: f64 = hi
        .trim()
        .parse()
        .map_err(|_| format!("{hi:?} is not a number"))?;
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err("the range must be finite with LO < HI".into());
    }
    Ok((lo, hi))
}

impl LoadArgs {
    fn options(&self) -> Result<LoadOptions> {
        let raw = match (self.dims, self.voxel_type) {
            (Some(dims), Some(voxel_type)) => Some(RawLayout {
                dims,
                voxel_type,
                endian: Endian::from_name(&self.endian).expect("clap checked the name"),
                spacing: self.spacing,
                header_bytes: self.header_bytes,
            }),
            (None, None) => None,
            _ => bail!("a raw file needs both --dims X,Y,Z and --type T"),
        };
        Ok(LoadOptions {
            max_voxels: self.max_voxels,
            raw,
        })
    }

    fn load(&self, spec: &str) -> Result<(Volume, io::SourceInfo)> {
        let spec = VolumeSpec::parse(spec)?;
        Ok(io::load(&spec, &self.options()?)?)
    }
}

fn run_render(args: &RenderArgs) -> Result<()> {
    let RenderPlan {
        view,
        projection,
        plane,
        window_preset,
        mut tf,
        tf2d,
        mut settings,
        rays,
        preintegrated,
    } = args.plan()?;
    let (volume, _) = args.load.load(&args.volume)?;
    let field = volume.normalized(args.range)?;
    let crop = args
        .crop
        .as_deref()
        .map(|text| clipping::parse_crop(text, field.grid().dims()))
        .transpose()
        .map_err(anyhow::Error::msg)?;
    settings.clip = Clip {
        crop,
        plane,
        cap: args.cap,
    };
    if let Some((_, centre, width)) = window_preset {
        tf = TransferFunction::window(Window::from_data_units(centre, width, field.range()))
            .map_err(|e| anyhow::anyhow!("--window-preset: {e}"))?;
    }
    let field = match args.quantize {
        Some(bits) => field.quantized(bits).expect("bits checked"),
        None => field,
    };
    if field.non_finite() > 0 {
        eprintln!(
            "warning: {} NaN or infinite voxels are rendered as empty",
            field.non_finite()
        );
    }
    let g = *field.grid();
    let camera = args.camera(view, projection, rays, &g)?;
    let (width, height) = (camera.width, camera.height);
    let slicing = match (args.backend.as_str(), args.sampling.as_str()) {
        ("gpu-3d", _) | (_, "view-planes") => Some(Slicing::ViewAligned),
        ("gpu-2d", _) | (_, "axis-planes") => Some(Slicing::AxisAligned),
        _ => None,
    };
    if args.slices.is_some() && slicing.is_none() {
        bail!(
            "--slices applies to --backend gpu-2d/gpu-3d or --sampling view-planes/axis-planes"
        );
    }
    if args.gpu_target != "float" && matches!(args.backend.as_str(), "cpu" | "gpu-raycast") {
        bail!("--gpu-target applies to --backend gpu-2d/gpu-3d");
    }
    if args.slices == Some(0) {
        bail!("--slices must be at least 1");
    }
    // With shadows, view-aligned slices are half-angle slices (lesson 11).
    let slices = slicing.map(|sl| {
        args.slices
            .unwrap_or_else(|| dvrlab::render::slicer_plane_count(&settings, sl, &camera, &g))
    });
    let planes_of =
        |sl: Slicing, n: u32| dvrlab::render::slicer_planes(&settings, sl, &camera, &g, n);
    if args.backend == "gpu-raycast" {
        return raycast(args, &tf, tf2d.as_ref(), &field, &camera, &settings, rays);
    }
    if args.backend != "cpu" {
        if args.sampling != "segments" {
            bail!(
                "--sampling applies to --backend cpu (the GPU backends sample their own slices)"
            );
        }
        if let Some(limit) = settings.slicer_limitation(slicing.expect("gpu backends slice")) {
            bail!("--backend {} {limit}", args.backend);
        }
        if preintegrated && args.backend == "gpu-2d" {
            bail!("--classification preintegrated runs on --backend gpu-3d or the CPU");
        }
        let (slicing, slices) = slicing.zip(slices).expect("gpu backends slice");
        let planes = planes_of(slicing, slices);
        let classifier = classifier(&tf, args, &settings, Some(planes.spacing / g.delta0()))?;
        let tf2d = tf2d
            .as_ref()
            .map(|tf2d| GradientClassifier::new(tf2d, &field, &settings.gradient));
        return render_gpu(
            args,
            &field,
            (&classifier, tf2d.as_ref()),
            &camera,
            &settings,
            (slicing, slices),
            rays,
        );
    }
    if let (Some(sl), Some(n)) = (slicing, slices) {
        if !matches!(settings.mode, Mode::Composite | Mode::Absorption) {
            bail!(
                "--sampling {} needs --mode composite or absorption",
                args.sampling
            );
        }
        if args.jitter.is_some() || args.rule != "left" || args.early_termination.is_some() {
            bail!(
                "--sampling {} samples the slicer's planes: --jitter, --rule and --early-termination do not apply",
                args.sampling
            );
        }
        settings.planes = Some(planes_of(sl, n));
    }
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(width as u64 * height as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} rendering {bar:40} {percent}% {elapsed}")
            .expect("valid template"),
    );
    if let Some(tf2d) = &tf2d {
        // The fast path's corrected table is one-dimensional: a 2-D TF renders on the reference.
        let classifier = GradientClassifier::new(tf2d, &field, &settings.gradient);
        let draw = || render_sampled(&field, &classifier, &camera, &settings, rays, &|_| {});
        if let Some(n) = args.frames {
            return time_frames(
                args,
                n,
                "reference path (the fast path reads 1-D TFs)",
                draw,
            );
        }
        let (image, stats) =
            render_sampled(&field, &classifier, &camera, &settings, rays, &|done| {
                bar.set_position(done)
            });
        bar.finish_and_clear();
        return save_cpu_image(args, &image, &stats);
    }
    let plane_length = settings.planes.map(|p| p.spacing / g.delta0());
    let classifier = classifier(&tf, args, &settings, plane_length)?;
    // The fast path where it draws the same image (one ray per pixel, a plain LUT).
    let fast = (!args.reference
        && rays == RaySampling::PerPixel
        && classifier.table.is_none()
        && dvrlab::fast::supports(&settings))
    .then(|| dvrlab::fast::Blocks::new(&field));
    let draw = || match &fast {
        Some(blocks) => {
            dvrlab::fast::render(&field, &classifier.lut, blocks, &camera, &settings)
                .expect("settings checked above")
        }
        None => render_sampled(&field, &classifier, &camera, &settings, rays, &|_| {}),
    };
    if let Some(n) = args.frames {
        let path = if fast.is_some() { "fast" } else { "reference" };
        return time_frames(args, n, &format!("{path} path"), draw);
    }
    let (image, stats) = match &fast {
        Some(_) => draw(),
        None => render_sampled(&field, &classifier, &camera, &settings, rays, &|done| {
            bar.set_position(done)
        }),
    };
    bar.finish_and_clear();
    save_cpu_image(args, &image, &stats)
}

/// Writes a CPU render to `--out` and says so.
fn save_cpu_image(
    args: &RenderArgs,
    image: &dvrlab::render::Image,
    stats: &dvrlab::render::RenderStats,
) -> Result<()> {
    image
        .save_png(&args.out)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    eprintln!(
        "wrote {} ({}×{}, {} samples)",
        args.out.display(),
        image.width,
        image.height,
        stats.samples
    );
    Ok(())
}

impl RenderArgs {
    /// Every flag checked against the others before a volume is loaded (what needs the
    /// volume — the crop's extent, a CT window in data units, the image size — is checked
    /// once it is), and the view, the settings and the transfer function they ask for.
    fn plan(&self) -> Result<RenderPlan> {
        let args = self;
        // Check every flag before loading anything.
        if !(args.step.is_finite() && (dvrlab::render::MIN_STEP..=1e6).contains(&args.step)) {
            bail!(
                "--step must lie in [0.001, 1e6] (units of Δ₀), got {}",
                args.step
            );
        }
        if !(2..=1 << 20).contains(&args.lut) {
            bail!(
                "--lut must be between 2 and 1048576 entries, got {}",
                args.lut
            );
        }
        let (azimuth, elevation) =
            (args.azimuth.unwrap_or(30.0), args.elevation.unwrap_or(20.0));
        if !(-90.0..=90.0).contains(&elevation) || !azimuth.is_finite() {
            bail!("--elevation must lie in [-90, 90] and --azimuth must be finite");
        }
        let view = match &args.view {
            Some(_) if args.azimuth.is_some() || args.elevation.is_some() => {
                bail!(
                    "--view is an axis view; --azimuth and --elevation set an orbit view: give one"
                )
            }
            Some(v) => View::Axis(AxisView::from_name(v).expect("clap checked the name")),
            None => View::Orbit { azimuth, elevation },
        };
        let plane = args
            .clip_plane
            .as_deref()
            .map(clipping::parse_plane)
            .transpose()
            .map_err(anyhow::Error::msg)?;
        if let Some(text) = &args.crop {
            // The syntax and the order now; the grid's extent once the volume is loaded.
            clipping::parse_crop(text, [usize::MAX; 3]).map_err(anyhow::Error::msg)?;
        }
        if args.cap && plane.is_none() {
            bail!("--cap needs --clip-plane (it paints the plane's cut face)");
        }
        let window_preset = match &args.window_preset {
            Some(name) => Some(*WINDOW_PRESETS.iter().find(|p| p.0 == name).with_context(
                || {
                    let names: Vec<&str> = WINDOW_PRESETS.iter().map(|p| p.0).collect();
                    format!(
                        "unknown --window-preset {name:?}; one of {}",
                        names.join(", ")
                    )
                },
            )?),
            None => None,
        };
        let tf2d = args.tf2d.as_deref().map(Tf2d::load).transpose()?;
        if tf2d.is_some() {
            if args.tf.is_some() || args.window.is_some() || window_preset.is_some() {
                bail!(
                    "--tf2d is the transfer function: drop --tf, --window and --window-preset"
                );
            }
            if !matches!(args.backend.as_str(), "cpu" | "gpu-raycast" | "gpu-3d") {
                bail!(
                    "--backend {} does not read a 2-D transfer function (--tf2d): use --backend cpu, gpu-3d or gpu-raycast",
                    args.backend
                );
            }
        }
        let tf = match (&args.window, window_preset) {
            (Some(_), Some(_)) => bail!("--window and --window-preset: give one"),
            (Some(_), _) | (_, Some(_)) if args.tf.is_some() => {
                bail!("--window and --window-preset make the transfer function: drop --tf")
            }
            (Some(text), None) => {
                let v: Vec<f32> = text
                    .split(',')
                    .map(|w| w.trim().parse::<f32>())
                    .collect::<Result<_, _>>()
                    .ok()
                    .filter(|v: &Vec<f32>| v.len() == 2)
                    .with_context(|| format!("--window {text:?}: expected two numbers C,W"))?;
                TransferFunction::window(Window {
                    centre: v[0],
                    width: v[1],
                })
                .map_err(|e| anyhow::anyhow!("--window: {e}"))?
            }
            _ => {
                TransferFunction::preset_or_file(args.tf.as_deref().unwrap_or(DEFAULT_PRESET))?
            }
        };
        let filter = match (Filter::from_name(&args.filter), args.sinc_radius) {
            (Some(Filter::Sinc { .. }), Some(radius))
                if u8::try_from(radius).is_ok_and(|r| SINC_RADII.contains(&r)) =>
            {
                Filter::Sinc {
                    radius: radius as u8,
                }
            }
            (Some(Filter::Sinc { .. }), Some(radius)) => bail!(
                "--sinc-radius must be {} to {}, got {radius}",
                SINC_RADII.start(),
                SINC_RADII.end()
            ),
            (_, Some(_)) => bail!("--sinc-radius needs --filter sinc"),
            (Some(filter), None) => filter,
            (None, _) => unreachable!("clap checked the name"),
        };
        let rule = Rule::from_name(&args.rule).expect("clap checked the name");
        let projection = match (args.projection.as_deref(), view) {
            (Some("ortho"), _) | (None, View::Axis(_)) => Projection::Orthographic,
            _ => Projection::Perspective,
        };
        let settings = traversal_settings(args, filter, rule)?;
        let rays = RaySampling::from_flags(args.supersample, args.image_scale).with_context(|| {
            format!(
                "--supersample K needs K ≥ 1 and --image-scale F needs F in (0, 1], not both changed; got {} and {}",
                args.supersample, args.image_scale
            )
        })?;
        if let Some(bits) = args.quantize
            && !(1..=16).contains(&bits)
        {
            bail!("--quantize must be 1 to 16 bits, got {bits}");
        }
        let preintegrated = settings.classification == Classification::PreIntegrated;
        if args.table.is_some() && !preintegrated {
            bail!("--table applies to --classification preintegrated");
        }
        let table_side = args.table.unwrap_or(preintegration::DEFAULT_SIDE);
        if !(2..=preintegration::MAX_SIDE).contains(&table_side) {
            bail!(
                "--table must be 2 to {} entries per side, got {table_side}",
                preintegration::MAX_SIDE
            );
        }
        if tf2d.is_some() {
            if !matches!(settings.mode, Mode::Composite | Mode::Absorption) {
                bail!("--tf2d classifies --mode composite and absorption");
            }
            if preintegrated {
                bail!(
                    "--tf2d classifies --classification post or pre (pre-integration tables are 1-D)"
                );
            }
            if settings.classification == Classification::Pre && args.backend == "gpu-3d" {
                bail!("--tf2d on --backend gpu-3d classifies --classification post only");
            }
        }
        Ok(RenderPlan {
            view,
            projection,
            plane,
            window_preset,
            tf,
            tf2d,
            settings,
            rays,
            preintegrated,
        })
    }

    /// The camera of the image `--size` and `--zoom` ask for, on grid `g`.
    fn camera(
        &self,
        view: View,
        projection: Projection,
        rays: RaySampling,
        g: &dvrlab::volume::Grid,
    ) -> Result<Camera> {
        let args = self;
        let camera = match (args.size.as_str(), view) {
            ("voxels", View::Axis(axis)) if projection == Projection::Orthographic => {
                Camera::voxel_columns(axis, g.dims(), g.spacing())
            }
            ("voxels", _) => bail!("--size voxels needs an orthographic axis view (--view)"),
            (s, _) => {
                let (width, height) = parse_size(s)?;
                Camera::fit(view, projection, g.box_max(), g.spacing(), width, height)
            }
        };
        let camera = match args.zoom {
            None => camera,
            Some(z) if args.size == "voxels" => {
                bail!("--zoom {z} does not combine with --size voxels")
            }
            Some(z) if z.is_finite() && z > 0.0 && z <= 100.0 => camera.zoomed(z),
            Some(z) => bail!("--zoom must lie in (0, 100], got {z}"),
        };
        let (width, height) = (camera.width, camera.height);
        if let RaySampling::Supersample(k) = rays
            && width.max(height) as u64 * k as u64 > 16384
        {
            bail!("--supersample {k}: the rays' image would exceed 16384 pixels on a side");
        }
        Ok(camera)
    }
}

/// What `dvrlab render`'s flags ask for, checked ([`RenderArgs::plan`]).
struct RenderPlan {
    view: View,
    projection: Projection,
    plane: Option<clipping::ClipPlane>,
    window_preset: Option<(&'static str, f64, f64)>,
    tf: TransferFunction,
    tf2d: Option<Tf2d>,
    settings: RenderSettings,
    rays: RaySampling,
    preintegrated: bool,
}

/// `--frames N`: draws N frames (after one to warm up, when N > 1), prints their median time
/// and the last image's checksum, and writes it.
fn time_frames(
    args: &RenderArgs,
    n: usize,
    path: &str,
    draw: impl Fn() -> (dvrlab::render::Image, dvrlab::render::RenderStats),
) -> Result<()> {
    if n == 0 {
        bail!("--frames must be at least 1");
    }
    let (mut times, mut last) = (Vec::with_capacity(n), None);
    for _ in 0..n + usize::from(n > 1) {
        let start = std::time::Instant::now();
        let frame = draw();
        times.push(start.elapsed().as_secs_f64() * 1e3);
        last = Some(frame);
    }
    if n > 1 {
        times.remove(0); // the warm-up
    }
    let (image, stats) = last.expect("at least one frame");
    println!(
        "median {:.3} ms ({n} frames, {} threads, {} samples, {path}, checksum {:016x})",
        dvrlab::bench::median(&mut times),
        rayon::current_num_threads(),
        stats.samples,
        image.checksum()
    );
    image
        .save_png(&args.out)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    Ok(())
}

/// The LUT and, for pre-integrated classification, the table for segments of the render's
/// step (or, for plane sampling, the plane spacing `plane_length` in units of Δ₀).
fn classifier(
    tf: &TransferFunction,
    args: &RenderArgs,
    settings: &RenderSettings,
    plane_length: Option<f32>,
) -> Result<Classifier> {
    let lut = tf.lut(args.lut);
    if settings.classification != Classification::PreIntegrated {
        return Ok(Classifier::new(lut));
    }
    let d = plane_length.unwrap_or(settings.step);
    let side = args.table.unwrap_or(preintegration::DEFAULT_SIDE);
    Classifier::preintegrated(lut, side, d)
        .with_context(|| format!("cannot pre-integrate a {side}² table for segments of {d}"))
}

/// Checks the lesson 4–6 flags against each other and builds the settings.
///
/// Long because it is one check per combination of flags, each with its own message.
fn traversal_settings(args: &RenderArgs, filter: Filter, rule: Rule) -> Result<RenderSettings> {
    let threshold = args.mode.starts_with("threshold");
    match args.iso {
        Some(iso) if !(0.0..=1.0).contains(&iso) => {
            bail!("--iso must lie in [0,1] (s units), got {iso}")
        }
        Some(_) if !threshold => {
            bail!("--iso applies to --mode threshold or threshold-accumulate only")
        }
        None if threshold => bail!("--mode {} needs --iso S", args.mode),
        _ => {}
    }
    let mode =
        Mode::from_name(&args.mode, args.iso).expect("clap checked the name; iso checked");
    let order = match args.order.as_deref() {
        Some("back-to-front") => Order::BackToFront,
        _ => Order::FrontToBack,
    };
    if mode == Mode::Absorption && args.order.is_some() {
        bail!(
            "--order does not apply to --mode absorption (its transmittances multiply in any order)"
        );
    }
    if args.order.is_some() && threshold {
        bail!("--order applies to the sampled modes; the threshold modes walk front to back");
    }
    let a_max = args
        .early_termination
        .unwrap_or(dvrlab::render::DEFAULT_EARLY_TERMINATION);
    if !(a_max > 0.0 && a_max <= 1.0) {
        bail!("--early-termination must lie in (0,1], got {a_max}");
    }
    if let Some(given) = args.early_termination {
        if order == Order::BackToFront && given < 1.0 {
            bail!(
                "--early-termination needs --order front-to-back (back to front visits every segment)"
            );
        }
        if matches!(mode, Mode::Threshold { .. }) || mode.is_scalar() {
            bail!(
                "--early-termination applies to the composite, absorption and threshold-accumulate modes"
            );
        }
    }
    if args.jitter.is_some() && threshold {
        bail!("--jitter applies to sampled modes, not to the threshold modes");
    }
    let phong_flags = [args.ambient, args.diffuse, args.specular, args.shininess];
    let phong_given =
        phong_flags.iter().any(Option::is_some) || args.light.is_some() || args.one_sided;
    let shading = match args.shading.as_str() {
        "phong" => {
            let d = Phong::default();
            let i_a = args.ambient.unwrap_or(d.i_a);
            let phong = Phong::new(
                i_a,
                1.0 - i_a,
                args.diffuse.unwrap_or(d.k_d),
                args.specular.unwrap_or(d.k_s),
                args.shininess.unwrap_or(d.n),
                !args.one_sided,
            )
            .ok_or_else(|| anyhow::anyhow!(
                "Phong coefficients out of range: --ambient, --diffuse and --specular must lie in [0,1] and --shininess must be ≥ 1"
            ))?;
            let light = match args.light.as_deref() {
                None | Some("head") => Light::Headlight,
                Some(text) => {
                    let d = Vec3::from_array(
                        parse_triple::<f32>(text, "light direction")
                            .map_err(anyhow::Error::msg)?,
                    );
                    if !(d.is_finite() && d.length() > 0.0) {
                        bail!("--light needs a non-zero finite direction DX,DY,DZ or `head`");
                    }
                    Light::Directional(d)
                }
            };
            Some(Shading { phong, light })
        }
        _ if phong_given => bail!(
            "--ambient, --diffuse, --specular, --shininess, --light and --one-sided need --shading phong"
        ),
        _ => None,
    };
    if let Some(g) = args.gradient_opacity
        && !(g.is_finite() && g > 0.0)
    {
        bail!("--gradient-opacity must be a finite number > 0, got {g}");
    }
    if (mode.is_scalar() || mode == Mode::Absorption)
        && (shading.is_some() || args.gradient != "central" || args.gradient_opacity.is_some())
    {
        bail!(
            "--mode {}: --shading, --gradient and --gradient-opacity apply to composite and threshold modes",
            mode.name()
        );
    }
    if args.highlight_guarded && (args.no_gradient_guard || shading.is_none()) {
        bail!("--highlight-guarded needs --shading phong with the guard on");
    }
    if args.no_gradient_guard && shading.is_none() {
        bail!("--no-gradient-guard needs --shading phong (the guard only matters for normals)");
    }
    if args.shadows && (shading.is_none() || mode != Mode::Composite) {
        bail!(
            "--shadows needs --shading phong in composite mode (shadows attenuate the light)"
        );
    }
    if !(args.gradient_step.is_finite() && args.gradient_step > 0.0) {
        bail!(
            "--gradient-step must be a finite number > 0 (voxels), got {}",
            args.gradient_step
        );
    }
    let gradient = GradientSettings {
        estimator: Estimator::from_name(&args.gradient).expect("clap checked the name"),
        h: args.gradient_step,
        filter,
    };
    Ok(RenderSettings {
        step: args.step,
        filter,
        rule,
        background: args.background.unwrap_or(mode.default_background()),
        mode,
        order,
        early_termination: a_max,
        jitter: args.jitter,
        shading,
        gradient,
        gradient_guard: !args.no_gradient_guard,
        highlight_guarded: args.highlight_guarded,
        gradient_opacity: args.gradient_opacity,
        scalar_colour: if args.tf.is_some() {
            ScalarColour::Tf
        } else {
            ScalarColour::Grey
        },
        classification: match Classification::from_name(&args.classification) {
            Some(Classification::Pre)
                if !matches!(filter, Filter::Nearest | Filter::Trilinear) =>
            {
                bail!("--classification pre needs --filter nearest or trilinear");
            }
            Some(Classification::PreIntegrated)
                if !matches!(mode, Mode::Composite | Mode::Absorption) =>
            {
                bail!("--classification preintegrated needs --mode composite or absorption");
            }
            Some(c) => c,
            None => unreachable!("clap checked the name"),
        },
        opacity_correction: !args.no_opacity_correction,
        buffer: if args.buffer == "u8" {
            Buffer::U8
        } else {
            Buffer::F32
        },
        shadows: args.shadows,
        ..RenderSettings::default()
    })
}

/// Renders with a GPU slicer and writes the PNG.
#[cfg(feature = "gpu")]
fn render_gpu(
    args: &RenderArgs,
    field: &dvrlab::volume::ScalarField,
    (classifier, tf2d): (&Classifier, Option<&GradientClassifier>),
    camera: &Camera,
    settings: &RenderSettings,
    (slicing, slices): (Slicing, u32),
    rays: RaySampling,
) -> Result<()> {
    use dvrlab::gpu::{Gpu, SliceRenderer, SliceSettings, Target};
    let gpu = Gpu::new()?;
    let slice_settings = SliceSettings {
        target: if args.gpu_target == "8bit" {
            Target::Unorm8
        } else {
            Target::Float
        },
        ..SliceSettings::of(settings, slicing, slices)
    };
    let start = std::time::Instant::now();
    let renderer = match (&classifier.table, tf2d) {
        (_, Some(tf2d)) => SliceRenderer::tf2d(&gpu, field, tf2d, &settings.gradient)?,
        (Some(table), None) => SliceRenderer::preintegrated(&gpu, field, table)?,
        (None, None) => {
            SliceRenderer::new(&gpu, field, &classifier.lut, settings.classification)?
        }
    };
    let ray_camera = rays.ray_camera(camera);
    let draw = || {
        renderer
            .render(&ray_camera, &slice_settings)
            .map(|(image, count)| (rays.resolve(&image, camera.width, camera.height), count))
    };
    if let Some(n) = args.frames {
        let (_, count) = draw()?; // a GPU error is reported before the timing starts
        let stats = dvrlab::render::RenderStats {
            rays: camera.width as u64 * camera.height as u64,
            samples: 0,
        };
        let path = format!("{} with {count} slices on {}", args.backend, gpu.info);
        return time_frames(args, n, &path, || {
            (draw().expect("drew once already").0, stats)
        });
    }
    let (image, count) = draw()?;
    let ms = start.elapsed().as_secs_f64() * 1e3;
    let what = format!("{count} slices on {}, {ms:.0} ms with upload", gpu.info);
    save_gpu_image(args, &image, &what)
}

/// Writes a GPU backend's image to `--out` and says so, with `what` drew it.
#[cfg(feature = "gpu")]
fn save_gpu_image(args: &RenderArgs, image: &dvrlab::render::Image, what: &str) -> Result<()> {
    image
        .save_png(&args.out)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    eprintln!(
        "wrote {} ({}×{}, {what})",
        args.out.display(),
        image.width,
        image.height
    );
    Ok(())
}

#[cfg(not(feature = "gpu"))]
fn render_gpu(
    args: &RenderArgs,
    _: &dvrlab::volume::ScalarField,
    _: (&Classifier, Option<&GradientClassifier>),
    _: &Camera,
    _: &RenderSettings,
    _: (Slicing, u32),
    _: RaySampling,
) -> Result<()> {
    bail!(
        "--backend {}: this build has no GPU support (build with the `gpu` feature)",
        args.backend
    )
}

/// `--backend gpu-raycast`: what it does not draw is refused, naming the flag (in every
/// build), then [`render_raycast`] draws.
fn raycast(
    args: &RenderArgs,
    tf: &TransferFunction,
    tf2d: Option<&Tf2d>,
    field: &dvrlab::volume::ScalarField,
    camera: &Camera,
    settings: &RenderSettings,
    rays: RaySampling,
) -> Result<()> {
    if args.sampling != "segments" {
        bail!("--sampling applies to --backend cpu (the GPU ray caster samples segments)");
    }
    if let Some(flag) = settings.raycaster_limitation() {
        bail!("--backend gpu-raycast does not support {flag} yet");
    }
    let classifier = classifier(tf, args, settings, None)?;
    let tf2d = tf2d.map(|tf2d| GradientClassifier::new(tf2d, field, &settings.gradient));
    render_raycast(
        args,
        field,
        &classifier,
        tf2d.as_ref(),
        camera,
        settings,
        rays,
    )
}

/// Renders with the GPU ray caster and writes the PNG; with `--frames`, the volume is
/// uploaded once and each frame drawn and read back.
#[cfg(feature = "gpu")]
fn render_raycast(
    args: &RenderArgs,
    field: &dvrlab::volume::ScalarField,
    classifier: &Classifier,
    tf2d: Option<&GradientClassifier>,
    camera: &Camera,
    settings: &RenderSettings,
    rays: RaySampling,
) -> Result<()> {
    use dvrlab::gpu::{Gpu, raycast::RayCaster};
    let gpu = Gpu::new()?;
    let start = std::time::Instant::now();
    let mut caster = RayCaster::new(&gpu, field, &classifier.lut)?;
    if let Some(table) = &classifier.table {
        caster.set_table(table)?;
    }
    if let Some(tf2d) = tf2d {
        caster.set_tf2d(tf2d)?;
    }
    let ray_camera = rays.ray_camera(camera);
    let draw = || {
        caster
            .render(&ray_camera, settings)
            .map(|image| rays.resolve(&image, camera.width, camera.height))
    };
    if let Some(n) = args.frames {
        draw()?; // a GPU error is reported before the timing starts
        let rays_count = camera.width as u64 * camera.height as u64;
        let stats = dvrlab::render::RenderStats {
            rays: rays_count,
            samples: 0,
        };
        let path = format!("gpu-raycast on {}", gpu.info);
        return time_frames(args, n, &path, || {
            (draw().expect("drew once already"), stats)
        });
    }
    let image = draw()?;
    let ms = start.elapsed().as_secs_f64() * 1e3;
    let what = format!("ray cast on {}, {ms:.0} ms with upload", gpu.info);
    save_gpu_image(args, &image, &what)
}

#[cfg(not(feature = "gpu"))]
fn render_raycast(
    args: &RenderArgs,
    _: &dvrlab::volume::ScalarField,
    _: &Classifier,
    _: Option<&GradientClassifier>,
    _: &Camera,
    _: &RenderSettings,
    _: RaySampling,
) -> Result<()> {
    bail!(
        "--backend {}: this build has no GPU support (build with the `gpu` feature)",
        args.backend
    )
}

fn parse_size(text: &str) -> Result<(u32, u32)> {
    let bad = || anyhow::anyhow!("--size must be WxH (each 1…16384) or `voxels`, got {text:?}");
    let (w, h) = text.split_once('x').ok_or_else(bad)?;
    let (w, h): (u32, u32) = (w.parse().map_err(|_| bad())?, h.parse().map_err(|_| bad())?);
    if !(1..=16384).contains(&w) || !(1..=16384).contains(&h) {
        return Err(bad());
    }
    Ok((w, h))
}

/// Long because it is the subcommands' dispatch, one arm each.
fn run(cli: Cli) -> Result<()> {
    if let Some(n) = cli.threads {
        if !(1..=1024).contains(&n) {
            bail!("--threads must be 1 to 1024, got {n}");
        }
        // Every parallel render runs on rayon's global pool: size it once, before any runs.
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("cannot start the render threads")?;
    }
    match cli.command {
        Some(Command::Render(args)) => run_render(&args),
        Some(Command::Lab {
            command:
                LabCommand::Grade {
                    dir,
                    target_dir,
                    shader_target_dir,
                },
        }) => {
            let rows =
                dvrlab::labs::grade(&dir, target_dir.as_deref(), shader_target_dir.as_deref())?;
            print!("{}", dvrlab::labs::grade_table(&rows));
            Ok(())
        }
        Some(Command::Lab {
            command:
                LabCommand::Export {
                    dir,
                    solutions,
                    dvrlab,
                    target_dir,
                },
        }) => {
            let dvrlab = dvrlab.unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")));
            if !dvrlab.join("Cargo.toml").is_file() {
                bail!(
                    "{} holds no Cargo.toml: --dvrlab must name the dvrlab crate's folder",
                    dvrlab.display()
                );
            }
            let dvrlab = dvrlab.canonicalize()?;
            let target_dir = match target_dir {
                Some(t) => {
                    std::fs::create_dir_all(&t)?;
                    Some(t.canonicalize()?)
                }
                None => None,
            };
            let roots = dvrlab::labs::export(&dir, &dvrlab, target_dir.as_deref(), solutions)?;
            for (root, lab) in roots.iter().zip(dvrlab::labs::LABS) {
                println!("lab {}: {} — {}", lab.label(), root.display(), lab.title);
            }
            eprintln!(
                "wrote {} labs; in each: `cargo test` checks your stage, `cargo run` renders with it",
                roots.len()
            );
            Ok(())
        }
        Some(Command::Volume { volume, out, load }) => {
            let (v, _) = load.load(&volume)?;
            let field = v.normalized(None)?;
            let bytes: Vec<u8> = field
                .values()
                .iter()
                .flat_map(|&s| if s.is_nan() { 0.0f32 } else { s }.to_le_bytes())
                .collect();
            std::fs::write(&out, bytes)
                .with_context(|| format!("cannot write {}", out.display()))?;
            let g = field.grid();
            let ([x, y, z], sp) = (g.dims(), g.spacing());
            println!("dims {x},{y},{z} spacing {},{},{}", sp.x, sp.y, sp.z);
            Ok(())
        }
        Some(Command::Compare { a, b }) => {
            let open = |p: &PathBuf| {
                image::open(p)
                    .map(|i| i.to_rgb8())
                    .with_context(|| format!("cannot read {}", p.display()))
            };
            let (x, y) = (open(&a)?, open(&b)?);
            if x.dimensions() != y.dimensions() {
                bail!(
                    "{:?} and {:?} pixels: the images differ in size",
                    x.dimensions(),
                    y.dimensions()
                );
            }
            let d: Vec<u8> = x
                .as_raw()
                .iter()
                .zip(y.as_raw())
                .map(|(p, q)| p.abs_diff(*q))
                .collect();
            let mse =
                d.iter().map(|&v| (v as f64 / 255.0).powi(2)).sum::<f64>() / d.len() as f64;
            let mean = d.iter().map(|&v| v as f64).sum::<f64>() / d.len() as f64;
            println!(
                "PSNR {:.2} dB, mean {mean:.3}/255, max {}/255",
                -10.0 * mse.log10(),
                d.iter().max().copied().unwrap_or(0)
            );
            Ok(())
        }
        Some(Command::Figures { out }) => {
            let written = dvrlab::book::write_figures(&out)?;
            eprintln!("wrote {} figures to {}", written.paths.len(), out.display());
            written.all().map(|_| ())
        }
        Some(Command::Demo { name, out, size }) => {
            if !(16..=2048).contains(&size) {
                bail!("--size must be 16 to 2048 pixels, got {size}");
            }
            let start = std::time::Instant::now();
            let report = dvrlab::demos::run(&name, &out, size)?;
            print!("{}", report.text);
            eprintln!(
                "wrote {} figures to {} in {:.1} s",
                report.figures.len(),
                out.display(),
                start.elapsed().as_secs_f64()
            );
            dvrlab::lessons::Written {
                paths: report.figures,
                skipped: report.skipped,
            }
            .all()
            .map(|_| ())
        }
        None => open_viewer("marschner-lobb:41"),
        Some(Command::View { volume }) => open_viewer(&volume),
        Some(Command::Info { file, load }) => {
            let (volume, source) = load.load(&file)?;
            print!("{}", dvrlab::info::report(&file, &volume, &source));
            Ok(())
        }
        Some(Command::Bench {
            n,
            size,
            frames,
            demos,
            #[cfg(feature = "viewer")]
            viewer,
            machine,
        }) => {
            if machine {
                println!("{}", dvrlab::bench::Machine::this());
                return Ok(());
            }
            if !(2..=512).contains(&n) || !(1..=16384).contains(&size) || frames == 0 {
                bail!("bench needs 2 ≤ n ≤ 512, 1 ≤ size ≤ 16384 and frames ≥ 1");
            }
            println!(
                "{frames} timed frames after 1 warm-up on {}",
                dvrlab::bench::Machine::this()
            );
            println!(
                "{:<60} {:>10} {:>12} {:>12}",
                "workload", "median ms", "count", "per second"
            );
            #[cfg_attr(not(feature = "gpu"), allow(unused_mut))]
            let mut rows = dvrlab::bench::marschner_lobb(n, size, frames);
            #[cfg(feature = "gpu")]
            match dvrlab::bench::gpu_slicing(n, size, frames) {
                Ok(row) => rows.push(row),
                Err(e) => eprintln!("gpu-3d row skipped: {e}"),
            }
            #[cfg(feature = "gpu")]
            match dvrlab::bench::gpu_raycasting(n, size, frames) {
                Ok(more) => rows.extend(more),
                Err(e) => eprintln!("gpu-raycast rows skipped: {e}"),
            }
            if demos {
                rows.push(dvrlab::bench::demos_all(frames)?);
            }
            for row in &rows {
                println!(
                    "{:<60} {:>10.1} {:>12} {:>10.3e} {}/s",
                    row.workload, row.median_ms, row.stats.samples, row.samples_per_s, row.unit
                );
            }
            for row in rows.iter().filter(|r| r.device != "cpu") {
                println!("{} ran on {}", row.workload, row.device);
            }
            #[cfg(feature = "viewer")]
            if viewer {
                let spec = format!("marschner-lobb:{n}");
                let mut v = dvrlab::viewer::Viewer::new(&spec, true, None)
                    .map_err(anyhow::Error::msg)?;
                // The first full frame (and the volume's blocks) before the camera moves.
                v.measure_motion(60.0, 0.0);
                let m = v.measure_motion(60.0, 3.0);
                println!(
                    "viewer on {spec}, {size}: {:.1} frames/s while moving (coarse frames {:.1} ms), \
                     full frame {:.0} ms after stopping (its render {:.0} ms)",
                    m.frames_per_s,
                    m.coarse_ms,
                    m.full_after_ms,
                    m.full_ms,
                    size = dvrlab::view::FULL_SIZE,
                );
            }
            Ok(())
        }
    }
}

/// The main job: the viewer, or a render of the volume where the build has no viewer.
#[cfg(feature = "viewer")]
fn open_viewer(spec: &str) -> Result<()> {
    dvrlab::viewer::run(spec)
}

#[cfg(not(feature = "viewer"))]
fn open_viewer(spec: &str) -> Result<()> {
    eprintln!("this build has no viewer (feature `viewer`): rendering {spec} instead");
    match Cli::parse_from(["dvrlab", "render", "--volume", spec]).command {
        Some(Command::Render(args)) => run_render(&args),
        _ => unreachable!("\"render\" parses as the render subcommand"),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
