//! Lesson 11's laws as property tests (proptest); every tolerance states its reason.

use crate::camera::{Camera, Projection, View};
use crate::classification::{ControlPoint, TransferFunction};
use crate::gradient::GradientSettings;
use crate::lessons::strategies::*;
use crate::render::{RenderSettings, render};
use crate::tf2d::{GradientClassifier, Shape, Tf2d, Widget, gradient_per_delta0};
use glam::{Vec3, Vec4};
use proptest::prelude::*;

/// Table entries along s in these tests: the 1-D LUT's default.
const N_S: usize = 1024;

/// Hard boxes over every g whose s-edges lie halfway between table nodes, so that the 2-D
/// table and a 1-D TF stepping at the same edges agree at every node (an edge on a node
/// would count as inside a box and past a TF's step).
fn staircase() -> impl Strategy<Value = Tf2d> {
    let edge = 0usize..N_S - 1;
    let widget =
        (edge.clone(), edge, prop::array::uniform4(0.0f32..=1.0)).prop_map(|(a, b, rgba)| {
            let at = |k: usize| (k as f32 + 0.5) / (N_S - 1) as f32;
            Widget {
                shape: Shape::Box {
                    s: [at(a.min(b)), at(a.max(b))],
                    g: [0.0, 1.0],
                },
                rgba,
                soft: 0.0,
            }
        });
    prop::collection::vec(widget, 1..4).prop_map(|w| Tf2d::new(w).unwrap())
}

/// The 1-D TF that steps where the staircase's boxes start and end, with the staircase's
/// composited colour between the steps (read at each stretch's middle).
fn one_dimensional(tf: &Tf2d) -> TransferFunction {
    let mut edges: Vec<f32> = vec![0.0, 1.0];
    for w in tf.widgets() {
        if let Shape::Box { s: [s0, s1], .. } = w.shape {
            edges.extend([s0, s1]);
        }
    }
    edges.sort_by(f32::total_cmp);
    edges.dedup();
    let value = |s: f32| tf.eval(s, 0.0).to_array();
    let mut points = vec![ControlPoint {
        s: 0.0,
        rgba: value(0.0),
    }];
    for pair in edges.windows(2) {
        let inside = value(0.5 * (pair[0] + pair[1]));
        points.push(ControlPoint {
            s: pair[0],
            rgba: inside,
        });
        points.push(ControlPoint {
            s: pair[1],
            rgba: inside,
        });
    }
    points.push(ControlPoint {
        s: 1.0,
        rgba: value(1.0),
    });
    // A box ends at s1 inclusive: the stretch after it starts just past its edge, which lies
    // between nodes, so the step's side at the edge itself is never read at a node.
    TransferFunction::new(points).unwrap()
}

/// The property tests' own reading of one widget at (s, g), from its definition and not from
/// [`Widget::weight`]: inside a box or under a triangle's edges α, else 0; with a soft rim,
/// α times the distance from the nearest edge over e times the half-extent, at most 1.
/// `None` within 1e-5 of an edge, where rounding decides the side and either answer is right.
fn widget_oracle(w: &Widget, s: f32, g: f32) -> Option<Vec4> {
    let (s_lo, s_hi, g_lo, g_hi) = match w.shape {
        Shape::Box {
            s: [s0, s1],
            g: [g0, g1],
        } => (s0, s1, g0, g1),
        Shape::Triangle {
            s: centre,
            width,
            g: [g0, g1],
        } => {
            let half = 0.5 * width * g / g1;
            (centre - half, centre + half, g0, g1)
        }
    };
    let near = |x: f32, edge: f32| (x - edge).abs() < 1e-5;
    if [s_lo, s_hi].iter().any(|&e| near(s, e)) || [g_lo, g_hi].iter().any(|&e| near(g, e)) {
        return None;
    }
    let inside = s_lo <= s && s <= s_hi && g_lo <= g && g <= g_hi;
    if !inside {
        return Some(Vec4::ZERO);
    }
    // The rim: along each edge inside the square's border (a triangle's along its slanted
    // edges only), as a fraction of the half-extent.
    let rim = |x: f32, lo: f32, hi: f32| {
        let mut d = f32::INFINITY;
        if hi > lo {
            if lo > 0.0 {
                d = d.min((x - lo) / (0.5 * (hi - lo)));
            }
            if hi < 1.0 {
                d = d.min((hi - x) / (0.5 * (hi - lo)));
            }
        }
        d
    };
    let triangle = matches!(w.shape, Shape::Triangle { .. });
    let d = rim(s, s_lo, s_hi).min(if triangle {
        f32::INFINITY
    } else {
        rim(g, g_lo, g_hi)
    });
    let weight = if w.soft > 0.0 {
        (d / w.soft).min(1.0)
    } else {
        1.0
    };
    let [r, gr, b, a] = w.rgba;
    Some(if a * weight > 0.0 {
        Vec4::new(r, gr, b, a * weight)
    } else {
        Vec4::ZERO
    })
}

fn widget() -> impl Strategy<Value = Widget> {
    let range = (0.0f32..=1.0, 0.0f32..=1.0).prop_map(|(a, b)| [a.min(b), a.max(b)]);
    let shape = prop_oneof![
        (range.clone(), range.clone()).prop_map(|(s, g)| Shape::Box { s, g }),
        (
            0.0f32..=1.0,
            0.0f32..=1.0,
            range.prop_filter("g1 > 0", |g| g[1] > 0.0)
        )
            .prop_map(|(s, width, g)| Shape::Triangle { s, width, g }),
    ];
    let soft = prop_oneof![Just(0.0f32), 0.05f32..=1.0];
    (shape, prop::array::uniform4(0.0f32..=1.0), soft).prop_map(|(shape, rgba, soft)| Widget {
        shape,
        rgba,
        soft,
    })
}

proptest! {
    #![proptest_config(config())]

    /// A 2-D TF constant in g draws the image of the 1-D TF with its values, to 1/255 (the
    /// issue's bound): both tables hold the same values at every node, so the g the renderer
    /// reads, wherever it falls, changes nothing but lerp rounding (far below 1/255).
    #[test]
    fn constant_in_g_draws_the_one_dimensional_image(tf in staircase(), field in small_field(), azimuth in 0.0f32..360.0) {
        let one_d = one_dimensional(&tf).lut(N_S);
        let two_d = GradientClassifier { lut: tf.lut(N_S, 8), scale: Some(0.5) };
        for (i, (a, b)) in one_d.entries().iter().zip(two_d.lut.entries()).enumerate() {
            prop_assert!((*a - *b).abs().max_element() < 1e-6, "table node {i}: {a} against {b}");
        }
        let g = field.grid();
        let view = View::Orbit { azimuth, elevation: 20.0 };
        let cam = Camera::fit(view, Projection::Perspective, g.box_max(), g.spacing(), 16, 16);
        let settings = RenderSettings::default();
        let a = render(&field, &one_d, &cam, &settings, &|_| {}).0;
        let b = render(&field, &two_d, &cam, &settings, &|_| {}).0;
        let worst = a.pixels.iter().zip(&b.pixels).map(|(p, q)| (*p - *q).abs().max_element()).fold(0.0f32, f32::max);
        prop_assert!(worst <= 1.0 / 255.0, "worst channel difference {}/255", worst * 255.0);
    }

    /// The table agrees with the widget's own definition at its nodes, to f32 rounding of
    /// the node coordinates and of C/α (1e-5), and inside every table cell whose four corners
    /// read the same values exactly as the corners (a bilinear blend of equal values).
    #[test]
    fn the_lookup_agrees_with_the_widget_formulas(w in widget(), n_s in 2usize..64, n_g in 2usize..64, u in 0.0f32..1.0, v in 0.0f32..1.0) {
        let tf = Tf2d::new(vec![w]).unwrap();
        let lut = tf.lut(n_s, n_g);
        let node = |i: usize, j: usize| (i as f32 / (n_s - 1) as f32, j as f32 / (n_g - 1) as f32);
        for j in 0..n_g {
            for i in 0..n_s {
                let (s, g) = node(i, j);
                let Some(want) = widget_oracle(&w, s, g) else { continue };
                let got = lut.lookup(s, g);
                prop_assert!((got - want).abs().max_element() < 1e-5, "node ({s}, {g}): {got} against {want}");
            }
        }
        // A random point in a random cell.
        let (i, j) = (((u * (n_s - 1) as f32) as usize).min(n_s - 2), ((v * (n_g - 1) as f32) as usize).min(n_g - 2));
        let corners = [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)].map(|(i, j)| { let (s, g) = node(i, j); widget_oracle(&w, s, g) });
        if corners.iter().all(|c| c.is_some() && *c == corners[0]) {
            let corner = corners[0].unwrap();
            let (s0, g0) = node(i, j);
            let (s1, g1) = node(i + 1, j + 1);
            let (s, g) = (s0 + 0.37 * (s1 - s0), g0 + 0.61 * (g1 - g0));
            prop_assert!((lut.lookup(s, g) - corner).abs().max_element() < 1e-5);
        }
    }
}

/// A box over high g selects the boundary of a blurred sphere and nothing else: with
/// g ≥ ½ of g₉₉.₅, and g₉₉.₅ near the surface's peak (its thin shell holds well over 0.5 % of
/// the nodes), the exact ‖∇s‖ is at least half its peak only within |ρ − r| ≤ σ·√(2 ln 2)
/// ≈ 1.18σ. The bounds tested leave room for the estimator's error (central differences of a
/// trilinear field, a few per cent at σ = 1.5 voxels): every sample within 0.5σ of the surface
/// (exact g ≥ 0.88 of the peak) is classified, none beyond 1.6σ (exact g ≤ 0.28).
#[test]
fn a_high_gradient_box_selects_the_boundary() {
    let (n, r, sigma) = (32usize, 8.0f64, 1.5f64);
    let field = crate::synthetic::blurred_sphere(n, r, sigma).unwrap();
    let settings = GradientSettings::default();
    let tf = Tf2d::new(vec![Widget {
        shape: Shape::Box {
            s: [0.0, 1.0],
            g: [0.5, 1.0],
        },
        rgba: [1.0; 4],
        soft: 0.0,
    }])
    .unwrap();
    let classifier = GradientClassifier::new(&tf, &field, &settings);
    let c = 0.5 * (n - 1) as f32;
    let (mut near, mut far) = (0, 0);
    // Points on rays from the centre in many directions, at distances across the shell.
    for a in 0..24 {
        for b in 1..12 {
            let (theta, phi) = (
                a as f32 * std::f32::consts::TAU / 24.0,
                b as f32 * std::f32::consts::PI / 12.0,
            );
            let dir = Vec3::new(phi.sin() * theta.cos(), phi.sin() * theta.sin(), phi.cos());
            for k in 0..=40 {
                let x = (k as f64 / 10.0 - 2.0) * 2.0 * sigma; // ρ − r from −4σ to 4σ
                let p = Vec3::splat(c) + dir * (r + x) as f32;
                let s = crate::reconstruction::Filter::Trilinear.sample(&field, p);
                let alpha = classifier
                    .classify_gradient(s, gradient_per_delta0(&field, p, &settings))
                    .w;
                if x.abs() <= 0.5 * sigma {
                    near += 1;
                    assert!(alpha > 0.0, "ρ − r = {x:.2}: not classified");
                } else if x.abs() >= 1.6 * sigma {
                    far += 1;
                    assert_eq!(alpha, 0.0, "ρ − r = {x:.2}: classified");
                }
            }
        }
    }
    assert!(near > 500 && far > 2000, "{near} near, {far} far");
}

mod shadows {
    use crate::camera::{Camera, Projection, View};
    use crate::classification::{ControlPoint, TransferFunction};
    use crate::illumination::{Light, Phong};
    use crate::lessons::strategies::*;
    use crate::render::{RenderSettings, Shading, render};
    use crate::shadows::{LightVolume, exact_transmittance, extinction};
    use crate::volume::{Grid, ScalarField};
    use glam::Vec3;
    use proptest::prelude::*;

    /// A homogeneous slab lit along its normal passes e^(−kd) of the light to depth d, to
    /// 10⁻³ (the bound): along an axis every step looks back onto a node, so the sweep
    /// multiplies exact factors e^(−kℓ) (f32 rounding only), and between nodes the trilinear
    /// read of an exponential errs by at most (kℓ)²/8 ≈ 5·10⁻⁴ at kℓ = 0.06.
    #[test]
    fn a_homogeneous_slab_passes_e_to_the_minus_kd() {
        let n = 24;
        let grid = Grid::new([6, 5, n], Vec3::new(1.0, 1.0, 0.5)).unwrap();
        let alpha = 0.03; // per Δ₀ = 0.5: k = −ln(0.97)/0.5 ≈ 0.061 per world unit
        let k = extinction(alpha, grid.delta0());
        let volume = LightVolume::sweep(&grid, Vec3::Z, |_| k).unwrap();
        let top = grid.box_max().z;
        for step in 0..(2 * n - 1) {
            let z = step as f32 * 0.5; // nodes and the midpoints between them
            let p = Vec3::new(2.5, 1.5, z);
            let want = (-k * (top - z * 0.5)).exp();
            let got = volume.transmittance(p);
            assert!(
                (got - want).abs() < 1e-3,
                "depth {}: {got} against {want}",
                top - z * 0.5
            );
        }
        // The exact shadow ray agrees too (the midpoint rule is exact for a constant k).
        let exact = exact_transmittance(&grid, Vec3::new(2.0, 2.0, 1.0), Vec3::Z, 0.1, |_| k);
        assert!((exact - (-k * (top - 1.0)).exp()).abs() < 1e-5);
    }

    /// The worst and the mean |T_L| error of the sweep against exact shadow rays at 7³
    /// points across the box, for the smooth test field on n³ nodes over a box of side 2 and
    /// extinction k = 1.5·s per world unit (an optical depth of about 3 across the box).
    fn sweep_error(n: usize, to_light: Vec3) -> (f32, f32) {
        let h = 2.0 / (n - 1) as f32;
        let field = ScalarField::from_fn([n, n, n], Vec3::splat(h), |i, j, k| {
            let p = crate::synthetic::unit_cube_from_voxel(
                n,
                Vec3::new(i as f32, j as f32, k as f32),
            );
            crate::synthetic::smooth(p) as f32
        })
        .unwrap();
        let g = *field.grid();
        let k_voxel =
            |p: Vec3| 1.5 * crate::reconstruction::Filter::Trilinear.sample(&field, p);
        let volume = LightVolume::sweep(&g, to_light, k_voxel).unwrap();
        let (mut worst, mut sum) = (0.0f32, 0.0f32);
        let at = |i: usize| 0.05 + 0.15 * i as f32;
        for (i, j, l) in
            (0..7).flat_map(|i| (0..7).flat_map(move |j| (0..7).map(move |l| (i, j, l))))
        {
            let p = g.box_max() * Vec3::new(at(i), at(j), at(l));
            let exact =
                exact_transmittance(&g, p, to_light, 0.01, |q| k_voxel(g.voxel_from_world(q)));
            let e = (volume.transmittance(g.voxel_from_world(p)) - exact).abs();
            worst = worst.max(e);
            sum += e;
        }
        (worst, sum / 343.0)
    }

    /// The sweep against exact shadow rays (the oracle: the midpoint rule at a hundredth of a
    /// world unit, its error far below the sweep's), for a light along an axis, a diagonal and
    /// an oblique direction. The sweep is first order: where a step's back point falls between
    /// nodes, the bilinear read of T blurs it a little at every slice (numerical diffusion),
    /// and near the planes through the box's lit edges, where T has a kink (the light switches
    /// from one entry face to another), the trilinear read of T errs to first order. Measured
    /// at 17³: worst 0.12 and mean 0.022 (oblique), 0.002 and 0.0007 (axis, where every back
    /// point is a node). The test holds the worst to 0.15 and the mean to 0.03 at 17³, and
    /// doubling the resolution to divide the worst by at least 1.5 and the mean by 1.8 (first
    /// order gives 2).
    #[test]
    fn the_sweep_converges_to_exact_shadow_rays() {
        for to_light in [Vec3::Z, Vec3::ONE, Vec3::new(0.3, -1.0, 0.6)] {
            let (coarse, coarse_mean) = sweep_error(17, to_light);
            let (fine, fine_mean) = sweep_error(33, to_light);
            eprintln!(
                "light {to_light}: 17³ worst {coarse} mean {coarse_mean}; 33³ worst {fine} mean {fine_mean}"
            );
            assert!(
                coarse < 0.15 && coarse_mean < 0.03,
                "light {to_light}: 17³ worst {coarse}, mean {coarse_mean}"
            );
            assert!(
                fine * 1.5 <= coarse,
                "light {to_light}: worst {coarse} at 17³, {fine} at 33³"
            );
            assert!(
                fine_mean * 1.8 <= coarse_mean,
                "light {to_light}: mean {coarse_mean} at 17³, {fine_mean} at 33³"
            );
        }
    }

    fn shaded(light: Light, shadows: bool) -> RenderSettings {
        RenderSettings {
            shading: Some(Shading {
                phong: Phong::default(),
                light,
            }),
            shadows,
            ..RenderSettings::default()
        }
    }

    fn light() -> impl Strategy<Value = Light> {
        prop_oneof![
            Just(Light::Headlight),
            (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0)
                .prop_filter("a direction", |(x, y, z)| x * x + y * y + z * z > 0.01)
                .prop_map(|(x, y, z)| Light::Directional(Vec3::new(x, y, z))),
        ]
    }

    fn image(
        field: &ScalarField,
        tf: &TransferFunction,
        settings: &RenderSettings,
    ) -> Vec<Vec3> {
        let g = field.grid();
        let view = View::Orbit {
            azimuth: 30.0,
            elevation: 20.0,
        };
        let cam = Camera::fit(
            view,
            Projection::Perspective,
            g.box_max(),
            g.spacing(),
            16,
            16,
        );
        render(field, &tf.lut(256), &cam, settings, &|_| {})
            .0
            .pixels
    }

    /// `tf` with every α scaled by `f`.
    fn thinner(tf: &TransferFunction, f: f32) -> TransferFunction {
        let points = tf
            .points()
            .iter()
            .map(|p| ControlPoint {
                s: p.s,
                rgba: [p.rgba[0], p.rgba[1], p.rgba[2], p.rgba[3] * f],
            })
            .collect();
        TransferFunction::new(points).unwrap()
    }

    proptest! {
        #![proptest_config(config())]

        /// Shadows never brighten a pixel: T_L ≤ 1 scales only the non-negative diffuse and
        /// specular terms, the clamp and the compositing are monotone, so each channel is at
        /// most the unshadowed image's (1e-6: f32 rounding of equal sums).
        #[test]
        fn shadows_never_brighten(field in small_field(), tf in transfer_function(), light in light()) {
            let lit = image(&field, &tf, &shaded(light, false));
            let shadowed = image(&field, &tf, &shaded(light, true));
            for (i, (a, b)) in shadowed.iter().zip(&lit).enumerate() {
                prop_assert!((*a - *b).max_element() <= 1e-6, "pixel {i}: {a} against {b}");
            }
        }

        /// As k → 0 the shadowed image tends to the unshadowed one: with every α scaled by
        /// f, T_L ≥ e^(−k_max·D) (D the box's diagonal), so the light-dependent part of a
        /// pixel loses at most 1 − e^(−k_max·D) ≤ k_max·D of itself; the difference is held to
        /// that bound times the unshadowed pixel, and shrinks as f does.
        #[test]
        fn thin_media_cast_no_shadows(field in small_field(), tf in transfer_function(), light in light()) {
            let g = field.grid();
            let diagonal = g.box_max().length();
            let mut last = f32::INFINITY;
            for f in [0.1f32, 0.01, 0.001] {
                let tf = thinner(&tf, f);
                let a_max = tf.points().iter().map(|p| p.rgba[3]).fold(0.0f32, f32::max);
                let bound = extinction(a_max, g.delta0()) * diagonal;
                let lit = image(&field, &tf, &shaded(light, false));
                let shadowed = image(&field, &tf, &shaded(light, true));
                let worst = lit.iter().zip(&shadowed).map(|(a, b)| (*a - *b).max_element()).fold(0.0f32, f32::max);
                let top = lit.iter().map(|p| p.max_element()).fold(0.0f32, f32::max);
                prop_assert!(worst <= bound * top + 1e-6, "f = {f}: {worst} above {bound}·{top}");
                prop_assert!(worst <= last, "f = {f}: {worst} grew from {last}");
                last = worst;
            }
        }

        /// Half-angle slicing's planes serve the eye and the light at once: their normal is
        /// unit, faces away from the eye, and lies within 45° of the view and of the light's
        /// travel P (or its reverse); drawn in order from the light, they run away from the
        /// light (along +n for front to back, −n for back to front), and the eye composites
        /// them front to back exactly when the light is behind the viewer (V·P ≥ 0). Their
        /// count spaces them so that the view direction crosses them a step apart, to f32
        /// rounding of the box's depth over one plane (1e-3 relative).
        #[test]
        fn half_angle_planes_face_the_eye_and_the_light(
            azimuth in 0.0f32..360.0,
            elevation in -89.0f32..89.0,
            light_azimuth in 0.0f32..360.0,
            light_elevation in -90.0f32..90.0,
            step in 0.2f32..2.0,
        ) {
            use crate::shadows::{half_angle, half_angle_count};
            use crate::traversal::Order;
            let grid = crate::volume::Grid::new([9, 7, 5], Vec3::ONE).unwrap();
            let camera = Camera::fit(
                View::Orbit { azimuth, elevation },
                Projection::Orthographic,
                grid.box_max(),
                grid.spacing(),
                8,
                8,
            );
            let forward = camera.forward;
            let (a, e) = (light_azimuth.to_radians(), light_elevation.to_radians());
            let to_light = Vec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin());
            let (n, order) = half_angle(forward, to_light).expect("unit directions");
            let p = -to_light;
            let cos45 = std::f32::consts::FRAC_1_SQRT_2 - 1e-4;
            prop_assert!((n.length() - 1.0).abs() < 1e-5);
            prop_assert!(n.dot(forward) >= cos45, "{n} against V {forward}");
            prop_assert!(n.dot(p).abs() >= cos45, "{n} against P {p}");
            let along = if order == Order::FrontToBack { 1.0 } else { -1.0 };
            prop_assert!(along * n.dot(p) > 0.0, "{order:?} drawn toward the light");
            prop_assert_eq!(order == Order::FrontToBack, forward.dot(p) >= 0.0);
            let count = half_angle_count(&camera, to_light, grid.box_max(), step);
            let (planes, _) =
                crate::shadows::half_angle_planes(&camera, to_light, grid.box_max(), count).unwrap();
            let crossing = planes.spacing / planes.normal.dot(camera.forward);
            prop_assert!(crossing <= step * (1.0 + 1e-3), "{crossing} apart for a step of {step}");
            prop_assert!(count == 1 || crossing >= step * (count - 1) as f32 / count as f32 * (1.0 - 1e-3));
        }
    }
}
