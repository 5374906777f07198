//! The labs' checks are the crate's own property tests of lessons 1–6 (and lesson 6's bonus,
//! the crop box): they pass on the
//! crate's implementation ([`Reference`]), and each fails on a plausible student mistake — so
//! a check can fail as well as pass. The exported student crates are checked end to end by
//! `.ci/run` (untouched: "not implemented"; filled with the solutions: all pass).

use dvrlab::camera::Ray;
use dvrlab::compositing::Accumulator;
use dvrlab::illumination::{Phong, PhongTerms};
use dvrlab::integral::{Emission, Medium, Rule};
use dvrlab::labs::*;
use glam::{Vec3, Vec4};
use std::sync::Arc;

fn all_pass(results: Vec<CheckResult>) {
    for r in &results {
        println!("{r}");
        assert_eq!(r.outcome, Outcome::Passed, "{r}");
    }
    assert!(results.len() >= 3);
}

/// Every check passes on the crate's own implementation of every stage.
#[test]
fn the_crate_passes_every_lab() {
    all_pass(check_all(&integral_properties(), &Reference));
    all_pass(check_all(&lookup_properties(), &Reference));
    all_pass(check_all(&trilinear_properties(), &Reference));
    all_pass(check_all(&normal_properties(), &Reference));
    all_pass(check_all(&phong_properties(), &Reference));
    all_pass(check_all(&compositing_properties(), &Reference));
    all_pass(check_all(&crop_properties(), &Reference));
}

/// The check named `name` fails (not "not implemented") on `imp`.
fn fails<T: ?Sized>(properties: &[Property<T>], imp: &T, name: &str) {
    let p = properties.iter().find(|p| p.name == name).expect(name);
    let r = check_one(p, imp);
    println!("{r}");
    assert!(
        matches!(r.outcome, Outcome::Failed(_)),
        "{name} did not fail: {r}"
    );
}

/// Lab 1 mistake: c and T applied in the wrong order (I ← (I + c)·T).
struct AddThenAttenuate;
impl RiemannSum for AddThenAttenuate {
    fn integrate(&self, m: &dyn Medium, i0: f64, n: usize, rule: Rule, e: Emission) -> f64 {
        let dx = m.length() / n as f64;
        (0..n).fold(i0, |i, seg| {
            let s = (seg as f64 + rule.s_fraction()) * dx;
            let (t, c) = e.terms(m.k(s), m.q(s), dx);
            (i + c) * t
        })
    }
}

/// Lab 1 mistake: the rule's offset read along s instead of t, so "left" samples the end
/// farthest from the eye (the midpoint is the same either way).
struct OffsetAlongS;
impl RiemannSum for OffsetAlongS {
    fn integrate(&self, m: &dyn Medium, i0: f64, n: usize, rule: Rule, e: Emission) -> f64 {
        let dx = m.length() / n as f64;
        (0..n).fold(i0, |i, seg| {
            let s = (seg as f64 + rule.offset() as f64) * dx;
            let (t, c) = e.terms(m.k(s), m.q(s), dx);
            i * t + c
        })
    }
}

/// Lab 2 mistake: nearest entry instead of interpolation.
struct NearestEntry;
impl TfLookup for NearestEntry {
    fn lut_lookup(&self, table: &[Vec4], s: f32) -> Vec4 {
        if s.is_nan() {
            return Vec4::ZERO;
        }
        table[(s.clamp(0.0, 1.0) * (table.len() - 1) as f32).round() as usize]
    }
}

/// Lab 3 mistake: y and z weights swapped.
struct SwappedAxes;
impl Trilinear for SwappedAxes {
    fn trilinear(&self, c: &[f32; 8], f: Vec3) -> f32 {
        dvrlab::reconstruction::trilinear(c, Vec3::new(f.x, f.z, f.y))
    }
}

/// Lab 4 mistakes: forward differences (first order), and no zero guard.
struct Forward;
impl CentralNormal for Forward {
    fn central_normal(&self, s: &dyn Fn(Vec3) -> f32, p: Vec3, h: f32, _: f32) -> Option<Vec3> {
        let d = |a: Vec3| (s(p + a * h) - s(p)) / h;
        Vec3::new(d(Vec3::X), d(Vec3::Y), d(Vec3::Z)).try_normalize()
    }
}
struct Unguarded;
impl CentralNormal for Unguarded {
    fn central_normal(&self, s: &dyn Fn(Vec3) -> f32, p: Vec3, h: f32, _: f32) -> Option<Vec3> {
        let d = |a: Vec3| (s(p + a * h) - s(p - a * h)) / (2.0 * h);
        let g = Vec3::new(d(Vec3::X), d(Vec3::Y), d(Vec3::Z));
        Some(g / g.length())
    }
}

/// Lab 5 mistake: no clamp of N·L (light from behind).
struct Unclamped;
impl PhongShading for Unclamped {
    fn phong_terms(&self, p: &Phong, n: Vec3, l: Vec3, v: Vec3) -> PhongTerms {
        let (n, l, v) = (n.normalize(), l.normalize(), v.normalize());
        let r = 2.0 * n.dot(l) * n - l;
        PhongTerms {
            ambient: p.i_a * p.k_d,
            diffuse: p.i_p * p.k_d * n.dot(l),
            specular: p.i_p * p.k_s * r.dot(v).max(0.0).powf(p.n),
        }
    }
}

/// Lab 6 mistake: A updated before it weights the colour.
struct EarlyUpdate;
impl FrontToBack for EarlyUpdate {
    fn front_to_back(&self, acc: &mut Accumulator, c: Vec3, alpha: f32) {
        acc.a += (1.0 - acc.a) * alpha;
        acc.c += (1.0 - acc.a) * c;
    }
}

/// Lab 6 bonus mistakes: the two crossings never ordered (a negative direction component
/// enters at hi); the interval started from 0 and ∞ instead of the ray's; a ray parallel to a
/// face taken for a miss.
struct Unordered;
impl CropRay for Unordered {
    fn crop_interval(
        &self,
        r: &Ray,
        lo: Vec3,
        hi: Vec3,
        t0: f32,
        t1: f32,
    ) -> Option<(f32, f32)> {
        let (mut t0, mut t1) = (t0, t1);
        for a in 0..3 {
            if r.dir[a] != 0.0 {
                t0 = t0.max((lo[a] - r.origin[a]) / r.dir[a]);
                t1 = t1.min((hi[a] - r.origin[a]) / r.dir[a]);
            } else if r.origin[a] < lo[a] || r.origin[a] > hi[a] {
                return None;
            }
        }
        (t0 <= t1).then_some((t0, t1))
    }
}
struct FromZero;
impl CropRay for FromZero {
    fn crop_interval(&self, r: &Ray, lo: Vec3, hi: Vec3, _: f32, _: f32) -> Option<(f32, f32)> {
        Reference.crop_interval(r, lo, hi, 0.0, f32::INFINITY)
    }
}
struct ParallelMisses;
impl CropRay for ParallelMisses {
    fn crop_interval(
        &self,
        r: &Ray,
        lo: Vec3,
        hi: Vec3,
        t0: f32,
        t1: f32,
    ) -> Option<(f32, f32)> {
        if r.dir.to_array().contains(&0.0) {
            return None;
        }
        Reference.crop_interval(r, lo, hi, t0, t1)
    }
}

#[test]
fn the_checks_catch_the_usual_mistakes() {
    fails(
        &integral_properties(),
        &AddThenAttenuate,
        "equals_the_closed_sum",
    );
    fails(
        &integral_properties(),
        &OffsetAlongS,
        "equals_the_closed_sum",
    );
    fails(
        &lookup_properties(),
        &NearestEntry,
        "interpolates_linearly_between_entries",
    );
    fails(&trilinear_properties(), &SwappedAxes, "hits_the_corners");
    fails(
        &normal_properties(),
        &Forward,
        "second_order_on_smooth_fields",
    );
    fails(
        &normal_properties(),
        &Unguarded,
        "no_normal_where_the_gradient_is_zero",
    );
    fails(&phong_properties(), &Unclamped, "terms_are_bounded");
    fails(
        &compositing_properties(),
        &EarlyUpdate,
        "equals_back_to_front",
    );
    fails(
        &crop_properties(),
        &Unordered,
        "keeps_exactly_the_points_inside",
    );
    fails(
        &crop_properties(),
        &FromZero,
        "stays_within_the_ray_interval",
    );
    fails(
        &crop_properties(),
        &ParallelMisses,
        "rays_along_a_face_are_inside",
    );
}

/// A `todo!()` stage is reported as not implemented, not as a failure or a crash.
#[test]
fn a_todo_stage_is_not_implemented() {
    struct Todo;
    impl Trilinear for Todo {
        fn trilinear(&self, _: &[f32; 8], _: Vec3) -> f32 {
            todo!("lab 3")
        }
    }
    for r in check_all(&trilinear_properties(), &Todo) {
        assert!(matches!(r.outcome, Outcome::NotImplemented(_)), "{r}");
    }
}

/// Every lab's solution is the crate's own code: its anchored body exists, and the labs'
/// renderer with every stage swapped for the reference is the crate's assembly exactly (the
/// same functions, in the same order); a broken stage changes the image.
#[test]
fn solutions_and_the_labs_renderer() {
    for lab in &LABS {
        let s = solution(lab).unwrap_or_else(|| panic!("{}: no solution", lab.crate_name));
        assert!(s.lines().count() >= 3, "{}: {s}", lab.crate_name);
        assert!(!property_names(lab).is_empty(), "{}", lab.crate_name);
    }
    let field = dvrlab::synthetic::marschner_lobb_field(17);
    let lut = dvrlab::classification::preset("spectrum").unwrap().lut(256);
    let cam = dvrlab::camera::Camera::default_view(field.grid(), 32, 32);
    let view = LabView {
        step: 0.5,
        shaded: true,
        background: Vec3::ZERO,
        crop: None,
    };
    let reference = Stages {
        lookup: Some(Arc::new(Reference)),
        trilinear: Some(Arc::new(Reference)),
        normal: Some(Arc::new(Reference)),
        phong: Some(Arc::new(Reference)),
        compositing: Some(Arc::new(Reference)),
        ..Default::default()
    };
    let plain = render_with(&field, &lut, &cam, &view, &Stages::default());
    assert_eq!(render_with(&field, &lut, &cam, &view, &reference), plain);
    assert!(
        plain.pixels.iter().any(|p| p.max_element() > 0.2),
        "a black image"
    );
    // Lab 1's integral per channel is compositing: the midpoint terms of a constant piece are
    // the exact segment, α·rgb and 1 − α (1e-4: f64 sums against f32 compositing, and α
    // clamped below 1 by 1e-9 for the logarithm).
    let integral = Stages {
        integral: Some(Arc::new(Reference)),
        ..Default::default()
    };
    let by_integral = render_with(&field, &lut, &cam, &view, &integral);
    let worst = by_integral.max_difference(&plain).unwrap();
    assert!(worst < 1e-4, "lab 1's renderer differs by {worst}");
    let broken = Stages {
        trilinear: Some(Arc::new(SwappedAxes)),
        ..Default::default()
    };
    assert_ne!(render_with(&field, &lut, &cam, &view, &broken), plain);
    // The crop box: one as large as the volume changes nothing; a smaller one cuts, the same
    // with the crate's stage passed in as with none, and a broken stage cuts differently.
    let crop = |hi: [usize; 3]| LabView {
        crop: Some(dvrlab::clipping::CropBox { lo: [0, 0, 0], hi }),
        ..view
    };
    assert_eq!(
        render_with(&field, &lut, &cam, &crop([16, 16, 16]), &Stages::default()),
        plain
    );
    let cut = render_with(&field, &lut, &cam, &crop([16, 16, 8]), &Stages::default());
    assert_ne!(cut, plain);
    let with = |c: Arc<dyn CropRay + Send + Sync>| Stages {
        crop: Some(c),
        ..Default::default()
    };
    let cut_by_reference = render_with(
        &field,
        &lut,
        &cam,
        &crop([16, 16, 8]),
        &with(Arc::new(Reference)),
    );
    assert_eq!(cut_by_reference, cut);
    let cut_unordered = render_with(
        &field,
        &lut,
        &cam,
        &crop([16, 16, 8]),
        &with(Arc::new(Unordered)),
    );
    assert_ne!(cut_unordered, cut);
}

/// `export` writes one crate per lab: manifest with the path dependency, the student's
/// `todo!()` (or, with solutions, the crate's body), one test per property, and a main.
#[test]
fn export_writes_the_student_crates() {
    let dir = tempfile::tempdir().unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let labs = export(dir.path(), root, None, false).unwrap();
    assert_eq!(labs.len(), LABS.len());
    for (path, lab) in labs.iter().zip(&LABS) {
        let lib = std::fs::read_to_string(path.join("src/lib.rs")).unwrap();
        assert!(lib.contains("todo!("), "{lib}");
        assert!(lib.contains(lab.trait_path));
        let tests = std::fs::read_to_string(path.join("tests/checks.rs")).unwrap();
        for (name, _, _) in property_names(lab) {
            assert!(tests.contains(&format!("fn {name}()")), "{name}");
        }
        let manifest = std::fs::read_to_string(path.join("Cargo.toml")).unwrap();
        assert!(manifest.contains("dvrlab = { path ="), "{manifest}");
        assert!(path.join("Cargo.lock").is_file() && path.join("src/main.rs").is_file());
    }
    let solved = export(&dir.path().join("solved"), root, None, true).unwrap();
    let lib = std::fs::read_to_string(solved[2].join("src/lib.rs")).unwrap();
    assert!(
        !lib.contains("todo!(") && lib.contains("lerp(c0, c1, f.z)"),
        "{lib}"
    );
}
