//! The fast path against the reference: the same images within a stated tolerance.

use dvrlab::camera::Camera;
use dvrlab::classification::preset;
use dvrlab::fast::{Blocks, render as fast_render, supports};
use dvrlab::illumination::{Light, Phong};
use dvrlab::render::{RenderSettings, ScalarColour, Shading, render};
use dvrlab::traversal::Mode;
use dvrlab::volume::ScalarField;

fn compare(field: &ScalarField, tf: &str, settings: &RenderSettings, size: u32) -> (f32, f32) {
    let lut = preset(tf).unwrap().lut(1024);
    let cam = Camera::default_view(field.grid(), size, size);
    assert!(supports(settings));
    let blocks = Blocks::new(field);
    let (fast, _) = fast_render(field, &lut, &blocks, &cam, settings).unwrap();
    let (reference, _) = render(field, &lut, &cam, settings, &|_| {});
    let mut worst = (0.0f32, 0usize);
    let mut sum = 0.0;
    for (i, (a, b)) in fast.pixels.iter().zip(&reference.pixels).enumerate() {
        let d = (*a - *b).abs().max_element();
        sum += d;
        if d > worst.0 {
            worst = (d, i);
        }
    }
    let lit = reference
        .pixels
        .iter()
        .filter(|p| p.max_element() > 0.1)
        .count();
    assert!(
        lit > 50,
        "a near-black reference proves nothing ({lit} lit)"
    );
    println!(
        "worst {} at pixel {} (fast {} vs reference {})",
        worst.0, worst.1, fast.pixels[worst.1], reference.pixels[worst.1]
    );
    (worst.0, sum / fast.pixels.len() as f32)
}

/// The fast path draws the reference's images. Tolerances, per channel: the corrected,
/// premultiplied table interpolates (α_Δ·rgb, α_Δ) between entries where the reference
/// corrects and premultiplies the interpolated entry, a difference of O(δα²) between entries
/// (δα the change over one of 1024 entries; measured worst 1.5/255 for the ramp, 0.1/255 for
/// the narrow peak here, and 3/255 for the peak on the jitter demo's thin spherical shell,
/// at a handful of pixels: bounded by 4/255); on average the images agree to well under
/// 0.1/255. MIP is exact (skipping only blocks whose
/// maximum cannot win). Empty-space skipping itself is exact.
#[test]
fn fast_matches_reference() {
    let ml = dvrlab::synthetic::marschner_lobb_field(41);
    let base = RenderSettings::default();
    let phong = Some(Shading {
        phong: Phong::default(),
        light: Light::Headlight,
    });
    for (name, s, exact) in [
        ("composite", base, false),
        (
            "composite, step 1.7, jitter",
            RenderSettings {
                step: 1.7,
                jitter: Some(3),
                ..base
            },
            false,
        ),
        (
            // A TF reaching α = 1 at a step below Δ₀: the corrected table's singular
            // intervals are looked up exactly (the fast path once declined these).
            "composite, step 0.25",
            RenderSettings { step: 0.25, ..base },
            false,
        ),
        (
            "composite, background, A_max 1",
            RenderSettings {
                background: glam::Vec3::new(0.2, 0.3, 0.4),
                early_termination: 1.0,
                ..base
            },
            false,
        ),
        (
            "phong",
            RenderSettings {
                shading: phong,
                ..base
            },
            false,
        ),
        (
            "mip",
            RenderSettings {
                mode: Mode::Mip,
                ..base
            },
            true,
        ),
        (
            "mip, tf colour",
            RenderSettings {
                mode: Mode::Mip,
                scalar_colour: ScalarColour::Tf,
                ..base
            },
            true,
        ),
    ] {
        for tf in ["ramp", "spectrum", "peak"] {
            let (worst, mean) = compare(&ml, tf, &s, 64);
            println!(
                "{name}, {tf}: worst {:.3}/255, mean {:.4}/255",
                worst * 255.0,
                mean * 255.0
            );
            if exact {
                assert_eq!(worst, 0.0, "{name}, {tf}");
            } else {
                assert!(
                    worst < 2.0 / 255.0 && mean < 0.1 / 255.0,
                    "{name}, {tf}: worst {worst}, mean {mean}"
                );
            }
        }
    }
}

/// On the real engine CT (mostly air, which the ramp TF makes invisible: most blocks are
/// skipped) the fast path also draws the reference's image, composite and MIP.
#[test]
fn fast_matches_reference_on_the_engine() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/engine.nrrd");
    let spec = dvrlab::io::VolumeSpec::parse(path.to_str().unwrap()).unwrap();
    let (volume, _) = dvrlab::io::load(&spec, &dvrlab::io::LoadOptions::default()).unwrap();
    let field = volume.normalized(None).unwrap();
    let base = RenderSettings::default();
    let (worst, mean) = compare(&field, "ramp", &base, 48);
    assert!(
        worst < 2.0 / 255.0 && mean < 0.1 / 255.0,
        "composite: {worst} {mean}"
    );
    let (worst, _) = compare(
        &field,
        "ramp",
        &RenderSettings {
            mode: Mode::Mip,
            ..base
        },
        48,
    );
    assert_eq!(worst, 0.0, "mip");
}

/// Settings outside the fast path are refused (the caller renders the reference way).
#[test]
fn unsupported_settings_are_refused() {
    use dvrlab::reconstruction::Filter;
    let base = RenderSettings::default();
    for s in [
        RenderSettings {
            filter: Filter::CatmullRom,
            ..base
        },
        RenderSettings {
            mode: Mode::Average,
            ..base
        },
        RenderSettings {
            rule: dvrlab::integral::Rule::Midpoint,
            ..base
        },
        RenderSettings {
            classification: dvrlab::render::Classification::Pre,
            ..base
        },
        RenderSettings {
            opacity_correction: false,
            ..base
        },
    ] {
        assert!(!supports(&s), "{s:?}");
    }
    assert!(supports(&base));
}

/// Phong on the real engine CT, and on a field with anisotropic spacing: the fast path reads
/// ∇s from precomputed node gradients inside the grid (the same central differences, in
/// another order of the same linear operations) and the reference's clipped one-sided
/// differences at the faces. Tolerance as for composite (the table's O(δα²)); measured
/// worst ≤ 2/255 at 512² with `dvrlab compare`.
#[test]
fn fast_phong_matches_reference_on_the_engine_and_anisotropic_grids() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/engine.nrrd");
    let spec = dvrlab::io::VolumeSpec::parse(path.to_str().unwrap()).unwrap();
    let (volume, _) = dvrlab::io::load(&spec, &dvrlab::io::LoadOptions::default()).unwrap();
    let engine = volume.normalized(None).unwrap();
    let ml = dvrlab::synthetic::marschner_lobb_field(33);
    let squashed = ScalarField::from_s(
        ml.grid().dims(),
        glam::Vec3::new(1.0, 0.6, 1.8),
        ml.values().to_vec(),
    )
    .unwrap();
    let phong = RenderSettings {
        shading: Some(Shading {
            phong: Phong::default(),
            light: Light::Headlight,
        }),
        ..RenderSettings::default()
    };
    for (name, field) in [("engine", &engine), ("anisotropic", &squashed)] {
        for tf in ["ramp", "spectrum"] {
            let (worst, mean) = compare(field, tf, &phong, 48);
            assert!(
                worst < 2.0 / 255.0 && mean < 0.1 / 255.0,
                "{name}, {tf}: worst {worst}, mean {mean}"
            );
        }
    }
}

/// "Highlight the pixels the guard saved" on the fast path: on a terraced sphere (plateaus of
/// exactly zero gradient, steps of 1/3 between them, so no gradient lies near the guard's
/// threshold) the fast path tints exactly the pixels the reference tints, and both images
/// agree within the composite tolerance (4/255, the table's O(δα²)).
#[test]
fn fast_highlights_where_the_guard_acted_as_the_reference() {
    let n = 33;
    let c = (n - 1) as f32 / 2.0;
    let field = ScalarField::from_fn([n, n, n], glam::Vec3::ONE, |i, j, k| {
        let d =
            (glam::Vec3::new(i as f32, j as f32, k as f32) - glam::Vec3::splat(c)).length() / c;
        ((1.0 - d).clamp(0.0, 1.0) * 3.0).round() / 3.0
    })
    .unwrap();
    let lut = preset("ramp").unwrap().lut(1024);
    let cam = Camera::default_view(field.grid(), 48, 48);
    let blocks = Blocks::new(&field);
    let shaded = |highlight_guarded| RenderSettings {
        shading: Some(Shading {
            phong: Phong::default(),
            light: Light::Headlight,
        }),
        highlight_guarded,
        ..RenderSettings::default()
    };
    let acted =
        |highlight: &dvrlab::render::Image, plain: &dvrlab::render::Image| -> Vec<bool> {
            highlight
                .pixels
                .iter()
                .zip(&plain.pixels)
                .map(|(a, b)| a != b)
                .collect()
        };
    assert!(supports(&shaded(true)));
    let draw = |s: &RenderSettings| {
        let (fast, _) = fast_render(&field, &lut, &blocks, &cam, s).unwrap();
        let (reference, _) = render(&field, &lut, &cam, s, &|_| {});
        (fast, reference)
    };
    let (fast_plain, reference_plain) = draw(&shaded(false));
    let (fast_lit, reference_lit) = draw(&shaded(true));
    let tinted = acted(&reference_lit, &reference_plain);
    let count = tinted.iter().filter(|&&t| t).count();
    assert!(
        count > 20 && count < tinted.len() / 2,
        "{count} pixels tinted"
    );
    assert_eq!(acted(&fast_lit, &fast_plain), tinted);
    let d = fast_lit.max_difference(&reference_lit).unwrap();
    assert!(d <= 4.0 / 255.0, "worst {d}");
}
