//! Lab 10: the GPU ray caster's march loop, written in WGSL.
//!
//! The student's `march_ray` replaces the ray caster's own loop
//! (`gpu::raycast::RayCaster::with_march`): the rays, their clipping and the readback stay
//! the crate's, so every check draws
//! Marschner–Lobb on the GPU with the student's loop and compares it with the CPU reference.
//! Where the images differ, a check says where and by how much, and tries the CPU with the
//! typical mistakes made on purpose (no opacity correction, samples at the segments' middle,
//! no early termination, no background): the one that matches is named, else which way the
//! image is off.

use crate::labs::check::{Lab, Property, Reference, Shader, call};

/// Lab 10: the march loop of a GPU ray caster, in WGSL.
pub trait MarchLoop {
    /// The WGSL source of `march_ray` (the lab's `src/march.wgsl`): `fn march_ray(entry:
    /// vec3<f32>, dir: vec3<f32>, length: f32) -> vec3<f32>`, the pixel's colour, written
    /// against the functions the shader around it gives (`shaders/march_interface.wgsl`).
    fn march_wgsl(&self) -> String;
}

/// The crate's march loop: lab 10's solution.
pub const SOLUTION_WGSL: &str = include_str!("march.wgsl");

impl MarchLoop for Reference {
    fn march_wgsl(&self) -> String {
        SOLUTION_WGSL.into()
    }
}

/// The student's `src/march.wgsl` as exported: it compiles and draws the background, and a
/// check that finds it untouched reports "not implemented".
pub const STUB_WGSL: &str = "\
// Lab 10: your march loop. README.md states the task; `cargo test` checks it on the GPU.
fn march_ray(entry: vec3<f32>, dir: vec3<f32>, length: f32) -> vec3<f32> {
    return background();
}
";

/// The lab.
pub const LAB: Lab = Lab {
    number: 10,
    bonus: false,
    crate_name: "lab10_march",
    title: "The GPU ray caster's march loop, in WGSL",
    task: "Write `march_ray` in `src/march.wgsl`: the loop a GPU ray caster runs for every \
           pixel, in WGSL. The ray enters the volume at `entry` and runs along the unit \
           vector `dir` for `length` world units (clipping is done). Cut it into segments of \
           `segment_length()` from the entry (the last one shorter), sample each at its start \
           with `sample_world(p)` (−1 where the volume is empty), classify the sample with \
           `classify(s)` (straight RGBA for a segment of `reference_length()`), composite front \
           to back, stop once the accumulated opacity reaches `termination()`, and return the \
           pixel's colour over `background()`. The shader around your function \
           (dvrlab's `shaders/raycast.wgsl` and `shaders/march_interface.wgsl`) gives these \
           functions; `cargo test` draws Marschner–Lobb on the GPU with your loop (Mesa's \
           lavapipe will do) and compares it with the CPU reference.",
    maths: "The volume rendering integral's Riemann sum of chapter 6, one segment at a time. \
            The TF's α is the opacity of a segment Δ₀ long; a segment of length Δᵢ is a stack \
            of Δᵢ/Δ₀ such segments, whose transparencies multiply: derive its opacity αᵢ. Then \
            derive the front-to-back update of the colour C and opacity A that gives the same \
            pixel as laying each segment over the ones behind it, what the background I₀ adds \
            at the end, and why the ray may stop once A is close to 1.",
    chapter: "10-raycasting.md",
    picture: "Marschner–Lobb drawn on the GPU with your loop, the CPU reference, and their \
              difference sixteen times over, with the PSNR: 60 dB or more counts as the same \
              image.",
    trait_path: "dvrlab::labs::MarchLoop",
    method: "march_wgsl",
    imports: "",
    solution_imports: "",
    source: ("src/lessons/l10_raycasting/march.wgsl", "lab_march"),
    stage: "march",
    checks: "march_properties",
    shader: Some(Shader {
        file: "march.wgsl",
        stub: STUB_WGSL,
        interface: include_str!("../../../shaders/march_interface.wgsl"),
    }),
};

/// Whether `source` is the exported stub, whitespace aside.
fn untouched(source: &str) -> bool {
    let squeeze = |s: &str| s.split_whitespace().collect::<String>();
    squeeze(source) == squeeze(STUB_WGSL)
}

/// The student's source, or "not yet implemented" (the runner's word for a `todo!()`) while
/// it is the stub.
fn source_of(imp: &dyn MarchLoop) -> Result<String, String> {
    let source = call(|| imp.march_wgsl())?;
    if untouched(&source) {
        return Err("not yet implemented: src/march.wgsl is the stub".into());
    }
    Ok(source)
}

/// Lab 10's properties.
pub fn march_properties() -> Vec<Property<dyn MarchLoop>> {
    vec![
        Property {
            name: "compiles",
            law: "your march_ray compiles inside the ray caster's shader (naga's message, with your file's line numbers)",
            run: |imp| gpu::compiles(&source_of(imp)?),
        },
        Property {
            name: "transparent_shows_the_background",
            law: "through a TF with α = 0 everywhere every pixel is the background I₀",
            run: |imp| gpu::check(&source_of(imp)?, gpu::Case::Transparent),
        },
        Property {
            name: "opaque_shows_the_first_sample",
            law: "through a TF with α = 1 everywhere each pixel is the TF's colour at the ray's first sample, at the entry",
            run: |imp| gpu::check(&source_of(imp)?, gpu::Case::Opaque),
        },
        Property {
            name: "matches_the_cpu_reference",
            law: "Marschner–Lobb through the default TF matches the CPU reference: mean ≤ 0.25/255, p99 ≤ 1/255",
            run: |imp| gpu::check(&source_of(imp)?, gpu::Case::Default),
        },
        Property {
            name: "stops_when_opaque",
            law: "with --early-termination 0.3 each ray stops once A ≥ 0.3, as the CPU reference's do",
            run: |imp| gpu::check(&source_of(imp)?, gpu::Case::EarlyStop),
        },
    ]
}

#[cfg(not(feature = "gpu"))]
mod gpu {
    //! Without the GPU the checks cannot run: each says so.

    /// A check's scene (see the GPU build's).
    pub(super) enum Case {
        Transparent,
        Opaque,
        Default,
        EarlyStop,
    }

    const WHY: &str = "this build of dvrlab has no GPU support: lab 10 needs its gpu feature";

    pub(super) fn compiles(_: &str) -> Result<(), String> {
        Err(WHY.into())
    }

    pub(super) fn check(_: &str, _: Case) -> Result<(), String> {
        Err(WHY.into())
    }
}

#[cfg(feature = "gpu")]
pub(crate) mod gpu {
    //! The checks' scenes, drawn on the GPU with the student's loop and on the CPU.

    use crate::camera::Camera;
    use crate::classification::{ControlPoint, DEFAULT_PRESET, Lut, TransferFunction, preset};
    use crate::gpu::raycast::RayCaster;
    use crate::gpu::{Gpu, GpuError};
    use crate::integral::Rule;
    use crate::render::{Image, RenderSettings, render};
    use crate::volume::ScalarField;
    use glam::Vec3;

    /// The file the student's source is named as in naga's messages.
    const FILE: &str = "src/march.wgsl";

    /// The side of the checks' images: enough rays to meet every kind of ray (grazing the
    /// box, through the peaks, through empty corners), few enough for a software GPU.
    const SIDE: u32 = 96;

    /// The background of the checks, not black, so a missing background shows.
    const I0: Vec3 = Vec3::new(0.2, 0.4, 0.6);

    /// A check's scene.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub(crate) enum Case {
        /// α = 0 everywhere.
        Transparent,
        /// α = 1 everywhere, colour varying with s.
        Opaque,
        /// The default TF.
        Default,
        /// The default TF, stopping at A ≥ 0.3.
        EarlyStop,
    }

    /// A straight TF with `alpha` everywhere and a colour ramp in s.
    fn flat(alpha: f32) -> Lut {
        TransferFunction::new(vec![
            ControlPoint {
                s: 0.0,
                rgba: [0.1, 0.9, 0.3, alpha],
            },
            ControlPoint {
                s: 1.0,
                rgba: [0.9, 0.1, 0.7, alpha],
            },
        ])
        .expect("a valid TF")
        .lut(1024)
    }

    fn scene(case: Case) -> (Lut, RenderSettings) {
        let settings = RenderSettings {
            background: I0,
            ..RenderSettings::default()
        };
        let default = || preset(DEFAULT_PRESET).expect("exists").lut(1024);
        match case {
            Case::Transparent => (flat(0.0), settings),
            Case::Opaque => (flat(1.0), settings),
            Case::Default => (default(), settings),
            Case::EarlyStop => (
                default(),
                RenderSettings {
                    early_termination: 0.3,
                    ..settings
                },
            ),
        }
    }

    fn field() -> ScalarField {
        crate::synthetic::marschner_lobb_field(crate::synthetic::ML_DEFAULT_N)
    }

    fn device() -> Result<&'static Gpu, String> {
        Gpu::shared_or_why().map_err(|e| format!("the checks run on a GPU: {e}"))
    }

    /// The student's loop on the GPU, or why it could not draw.
    pub(crate) fn yours(
        source: &str,
        field: &ScalarField,
        lut: &Lut,
        camera: &Camera,
        settings: &RenderSettings,
    ) -> Result<Image, String> {
        let gpu = device()?;
        let caster =
            RayCaster::with_march(gpu, field, lut, source, FILE).map_err(|e| match e {
                GpuError::Shader(why) => format!("your shader does not compile:\n{why}"),
                e => e.to_string(),
            })?;
        caster
            .render(camera, settings)
            .map_err(|e| format!("your shader did not draw: {e}"))
    }

    pub(super) fn compiles(source: &str) -> Result<(), String> {
        let gpu = device()?;
        RayCaster::with_march(gpu, &field(), &flat(0.5), source, FILE)
            .map(|_| ())
            .map_err(|e| match e {
                GpuError::Shader(why) => why,
                e => e.to_string(),
            })
    }

    /// The parity bound, per channel over the image: a mean of 0.25/255 and a p99 of
    /// 1/255 (tests/raycast.rs's). The loop sums what the CPU sums, in f32 on another
    /// processor; beyond rounding, only a ray whose length is within 10⁻⁴ of a whole number
    /// of segments differs, by a sliver segment.
    fn same(a: &Image, b: &Image) -> bool {
        a.difference_stats(b)
            .is_some_and(|d| d.mean <= 0.25 && d.p99 <= 1.0)
    }

    fn rgb(c: Vec3) -> String {
        format!("({:.3}, {:.3}, {:.3})", c.x, c.y, c.z)
    }

    /// Where `yours` and `expected` differ: the pixels off by more than 1/255, their extent,
    /// the worst one, and the mean and p99.
    pub(crate) fn where_they_differ(yours: &Image, expected: &Image) -> String {
        let w = yours.width;
        let off: Vec<(u32, u32, f32)> = yours
            .pixels
            .iter()
            .zip(&expected.pixels)
            .enumerate()
            .map(|(i, (a, b))| (i as u32 % w, i as u32 / w, (*a - *b).abs().max_element()))
            .filter(|p| p.2 > 1.0 / 255.0)
            .collect();
        let d = yours.difference_stats(expected).expect("the same size");
        let mut out = format!(
            "{} of {} pixels differ by more than 1/255 (mean {:.2}/255, p99 {:.2}/255 per channel; the bound is 0.25 and 1)",
            off.len(),
            yours.pixels.len(),
            d.mean,
            d.p99
        );
        if let Some(&(x, y, _)) = off.iter().max_by(|a, b| a.2.total_cmp(&b.2)) {
            let x0 = off.iter().map(|p| p.0).min().unwrap_or(0);
            let x1 = off.iter().map(|p| p.0).max().unwrap_or(0);
            let y0 = off.iter().map(|p| p.1).min().unwrap_or(0);
            let y1 = off.iter().map(|p| p.1).max().unwrap_or(0);
            out += &format!(
                ", within x {x0}–{x1}, y {y0}–{y1} of the {w}×{} image (row 0 at the top); the worst at ({x}, {y}): yours {}, expected {}",
                yours.height,
                rgb(yours.get(x, y)),
                rgb(expected.get(x, y))
            );
        }
        out
    }

    /// The typical mistakes, made on purpose on the CPU: the first whose image the
    /// student's matches is named.
    fn named(
        field: &ScalarField,
        lut: &Lut,
        camera: &Camera,
        settings: &RenderSettings,
        yours: &Image,
    ) -> Option<&'static str> {
        let cpu = |s: RenderSettings| render(field, lut, camera, &s, &|_| {}).0;
        let background = Image {
            width: yours.width,
            height: yours.height,
            pixels: vec![settings.background; yours.pixels.len()],
        };
        if same(yours, &background) {
            return Some(
                "your image is the background alone: no sample adds to it (is the loop run, and are C and A added to?)",
            );
        }
        // Without the background: black where a ray crosses the box (the shader around the
        // loop gives the rays that miss it the background).
        let mut without_background = cpu(RenderSettings {
            background: Vec3::ZERO,
            ..*settings
        });
        let box_max = field.grid().box_max();
        for (i, p) in without_background.pixels.iter_mut().enumerate() {
            let (x, y) = (i as u32 % yours.width, i as u32 / yours.width);
            if camera.ray(x, y).box_interval(Vec3::ZERO, box_max).is_none() {
                *p = settings.background;
            }
        }
        let mistakes: [(RenderSettings, &str); 3] = [
            (
                RenderSettings {
                    opacity_correction: false,
                    ..*settings
                },
                "your opacities are not corrected for the segment's length: the TF's α is for a segment Δ₀ long, and a segment Δᵢ long is a stack of Δᵢ/Δ₀ of them",
            ),
            (
                RenderSettings {
                    rule: Rule::Midpoint,
                    ..*settings
                },
                "you sample each segment at its middle: the reference samples it at its start (i·Δ from the entry, the left rule)",
            ),
            (
                RenderSettings {
                    early_termination: 1.0,
                    ..*settings
                },
                "your rays do not stop once A reaches termination(): break out of the loop there",
            ),
        ];
        if same(yours, &without_background) {
            return Some(
                "the background is missing: what the ray leaves transparent, 1 − A, shows the background I₀",
            );
        }
        if let Some((_, why)) = mistakes.into_iter().find(|(s, _)| same(yours, &cpu(*s))) {
            return Some(why);
        }
        // No mistake of the list: say which way the image is off.
        let expected = cpu(*settings);
        let mean = |i: &Image| i.pixels.iter().map(|p| p.element_sum()).sum::<f32>();
        Some(if mean(yours) > mean(&expected) {
            "your image is brighter than the reference: is each sample's colour weighted by its opacity αᵢ and by what lies in front, 1 − A?"
        } else {
            "your image is darker than the reference: does each sample add (1 − A)·αᵢ·cᵢ, and does A grow by (1 − A)·αᵢ?"
        })
    }

    pub(super) fn check(source: &str, case: Case) -> Result<(), String> {
        let (lut, settings) = scene(case);
        let field = field();
        let camera = Camera::default_view(field.grid(), SIDE, SIDE);
        let image = yours(source, &field, &lut, &camera, &settings)?;
        let expected = render(&field, &lut, &camera, &settings, &|_| {}).0;
        if same(&image, &expected) {
            return Ok(());
        }
        let mut why = where_they_differ(&image, &expected);
        if let Some(mistake) = named(&field, &lut, &camera, &settings, &image) {
            why += &format!("\n{mistake}");
        }
        Err(why)
    }
}

#[cfg(test)]
mod tests {
    //! The typical mistakes of this lab: each fails some check, and its diagnosis names it.
    //! They run on the GPU: skipped without an adapter unless DVRLAB_REQUIRE_GPU=1.

    use super::*;
    use crate::labs::check::{Outcome, check_all};
    use crate::labs::mistakes::{all_caught, mistake};

    struct Wgsl(String);
    impl MarchLoop for Wgsl {
        fn march_wgsl(&self) -> String {
            self.0.clone()
        }
    }

    /// The solution with `from` replaced by `to` (which must be there).
    fn changed(from: &str, to: &str) -> Box<dyn MarchLoop> {
        assert!(SOLUTION_WGSL.contains(from), "{from}");
        Box::new(Wgsl(SOLUTION_WGSL.replace(from, to)))
    }

    fn gpu_or_skip() -> bool {
        #[cfg(feature = "gpu")]
        match crate::gpu::Gpu::shared_or_why() {
            Ok(_) => return true,
            Err(e) if std::env::var("DVRLAB_REQUIRE_GPU").as_deref() == Ok("1") => {
                panic!("DVRLAB_REQUIRE_GPU=1 and no GPU: {e}")
            }
            Err(e) => eprintln!("skipped: {e}"),
        }
        #[cfg(not(feature = "gpu"))]
        eprintln!("skipped: this build has no GPU support");
        false
    }

    /// The stub is "not implemented" in every check; the solution passes every one.
    #[test]
    fn the_stub_is_not_implemented_and_the_solution_passes() {
        let stub = check_all(
            &march_properties(),
            &Wgsl(STUB_WGSL.into()) as &dyn MarchLoop,
        );
        assert!(
            stub.iter().all(|r| r.outcome == Outcome::NotImplemented),
            "{stub:?}"
        );
        if !gpu_or_skip() {
            return;
        }
        let solved = check_all(&march_properties(), &Reference as &dyn MarchLoop);
        assert!(
            solved.iter().all(|r| r.outcome == Outcome::Passed),
            "{solved:?}"
        );
    }

    #[test]
    fn lab10_catches_the_typical_mistakes() {
        if !gpu_or_skip() {
            return;
        }
        all_caught(
            march_properties(),
            vec![
                mistake(
                    "a misspelt name",
                    &["src/march.wgsl:12:", "lenght"],
                    changed("length - t", "lenght - t"),
                ),
                mistake(
                    "no opacity correction",
                    &["not corrected for the segment's length"],
                    changed(
                        "1.0 - pow(1.0 - min(rgba.w, 1.0), min(delta, length - t) / reference_length())",
                        "rgba.w",
                    ),
                ),
                mistake(
                    "samples at the segments' middle",
                    &["at its middle"],
                    changed("let t = f32(i) * delta;", "let t = (f32(i) + 0.5) * delta;"),
                ),
                mistake(
                    "no early termination",
                    &["do not stop"],
                    changed("if a >= termination() {", "if a >= 2.0 {"),
                ),
                mistake(
                    "no background",
                    &["the background is missing"],
                    changed("return c + (1.0 - a) * background();", "return c;"),
                ),
                mistake(
                    "the colour not weighted by α",
                    &["brighter than the reference"],
                    changed(
                        "c += (1.0 - a) * alpha * rgba.xyz;",
                        "c += (1.0 - a) * rgba.xyz;",
                    ),
                ),
            ],
        );
    }
}
