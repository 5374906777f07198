//! The course labs (book chapter per lesson, "Lab"): for each of lessons 1–6 the student
//! implements the stage's core function — the Riemann sum, the TF lookup, trilinear
//! interpolation, central differences with the zero guard, Phong's terms, the front-to-back
//! step, and as lesson 6's bonus the crop box's slab test — behind a trait, and the checks
//! here run the laws the crate's own implementation is tested with against it
//! ([`Reference`] is the crate's). [`LABS`] lists them; `dvrlab lab
//! export DIR` writes a standalone student crate per lab ([`export`]); [`render_with`] draws
//! a volume with any student's stages swapped in (the lab's `cargo run`, and the viewer).

use crate::camera::{self, Camera, Ray};
use crate::classification::{Classify, Lut, lut_lookup};
use crate::clipping::CropBox;
use crate::compositing::{self, Accumulator, back_to_front, opacity_correction};
use crate::gradient;
use crate::illumination::{Phong, PhongTerms, phong_terms};
use crate::integral::{
    self, Emission, Medium, PiecewiseConstant, Rule, closed_sum, lesson_medium, segments,
};
use crate::reconstruction::{self, cell_corners};
use crate::render::Image;
use crate::volume::ScalarField;
use glam::{Vec3, Vec4};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::sync::Arc;

// ---- The stages, one trait each ------------------------------------------------------------

/// Lab 1: the Riemann sum of the emission–absorption integral.
pub trait RiemannSum {
    /// I(D) over `n` equal segments of medium `m`, each sampled where `rule` says, by the
    /// recursion I(sᵢ) = I(sᵢ₋₁)·Tᵢ + cᵢ from I(s₀) = `i0` (`emission.terms` gives Tᵢ and
    /// cᵢ of a sample).
    fn integrate(
        &self,
        m: &dyn Medium,
        i0: f64,
        n: usize,
        rule: Rule,
        emission: Emission,
    ) -> f64;
}

/// Lab 2: reading a transfer function's lookup table.
pub trait TfLookup {
    /// The table (n ≥ 2 entries at s = i/(n−1)) at `s`: clamped to [0, 1], linear between
    /// neighbouring entries, all zero for NaN.
    fn lut_lookup(&self, table: &[Vec4], s: f32) -> Vec4;
}

/// Lab 3: trilinear interpolation in a cell.
pub trait Trilinear {
    /// The value at `f` ∈ [0, 1]³ inside a cell with corner values `c[dx + 2·dy + 4·dz]`.
    fn trilinear(&self, c: &[f32; 8], f: Vec3) -> f32;
}

/// Lab 4: normals by central differences, with the zero-gradient guard.
pub trait CentralNormal {
    /// The unit normal ∇s/‖∇s‖ of `sample` at `p` by central differences with step `h`, or
    /// `None` where ‖∇s‖·Δ₀ ≤ [`gradient::ZERO_GRADIENT`] (`delta0` = Δ₀).
    fn central_normal(
        &self,
        sample: &dyn Fn(Vec3) -> f32,
        p: Vec3,
        h: f32,
        delta0: f32,
    ) -> Option<Vec3>;
}

/// Lab 5: Phong's three terms.
pub trait PhongShading {
    /// Ambient I_a·k_d, diffuse I_p·k_d·(N·L) and specular I_p·k_s·(R·V)ⁿ of `p` (vectors of
    /// any length; two-sided flips N toward the eye).
    fn phong_terms(&self, p: &Phong, normal: Vec3, to_light: Vec3, to_eye: Vec3) -> PhongTerms;
}

/// Lab 6: one front-to-back compositing step.
pub trait FrontToBack {
    /// Adds a segment with associated colour `c` and opacity `alpha` behind `acc`:
    /// C ← C + (1 − A)·c, A ← A + (1 − A)·α.
    fn front_to_back(&self, acc: &mut Accumulator, c: Vec3, alpha: f32);
}

/// Lab 6's bonus: the crop box in the ray caster.
pub trait CropRay {
    /// The part of `ray`'s interval [`t0`, `t1`] inside the axis-aligned box [`lo`, `hi`]
    /// (world), by the slab test, or `None` where nothing is left; a ray parallel to a face
    /// and lying on it is inside, and no input makes a NaN.
    fn crop_interval(
        &self,
        ray: &Ray,
        lo: Vec3,
        hi: Vec3,
        t0: f32,
        t1: f32,
    ) -> Option<(f32, f32)>;
}

/// The crate's own implementation of every stage (the labs' solutions).
#[derive(Clone, Copy, Debug, Default)]
pub struct Reference;

impl RiemannSum for Reference {
    fn integrate(
        &self,
        m: &dyn Medium,
        i0: f64,
        n: usize,
        rule: Rule,
        emission: Emission,
    ) -> f64 {
        integral::integrate(m, i0, n, rule, emission)
    }
}

impl TfLookup for Reference {
    fn lut_lookup(&self, table: &[Vec4], s: f32) -> Vec4 {
        lut_lookup(table, s)
    }
}

impl Trilinear for Reference {
    fn trilinear(&self, c: &[f32; 8], f: Vec3) -> f32 {
        reconstruction::trilinear(c, f)
    }
}

impl CentralNormal for Reference {
    fn central_normal(
        &self,
        sample: &dyn Fn(Vec3) -> f32,
        p: Vec3,
        h: f32,
        delta0: f32,
    ) -> Option<Vec3> {
        gradient::central_normal(sample, p, h, delta0)
    }
}

impl PhongShading for Reference {
    fn phong_terms(&self, p: &Phong, normal: Vec3, to_light: Vec3, to_eye: Vec3) -> PhongTerms {
        phong_terms(p, normal, to_light, to_eye)
    }
}

impl FrontToBack for Reference {
    fn front_to_back(&self, acc: &mut Accumulator, c: Vec3, alpha: f32) {
        compositing::front_to_back(acc, c, alpha);
    }
}

impl CropRay for Reference {
    fn crop_interval(
        &self,
        ray: &Ray,
        lo: Vec3,
        hi: Vec3,
        t0: f32,
        t1: f32,
    ) -> Option<(f32, f32)> {
        camera::slab_interval(ray, lo, hi, t0, t1)
    }
}

// ---- Checks ---------------------------------------------------------------------------------

/// A law a stage must obey, checked against any implementation `T`.
pub struct Property<T: ?Sized> {
    /// Its name (a Rust identifier: the lab's test function is called so).
    pub name: &'static str,
    /// The law, in words.
    pub law: &'static str,
    /// What to look at when it fails.
    pub hint: &'static str,
    /// The check: `Err` says what went wrong.
    pub run: fn(&T) -> Result<(), String>,
}

/// How a check came out.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// The law holds.
    Passed,
    /// It does not: what was found.
    Failed(String),
    /// The implementation is still `todo!()`.
    NotImplemented(String),
}

/// One check's result.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckResult {
    /// The property's name.
    pub name: &'static str,
    /// The law.
    pub law: &'static str,
    /// The hint.
    pub hint: &'static str,
    /// The outcome.
    pub outcome: Outcome,
}

impl std::fmt::Display for CheckResult {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match &self.outcome {
            Outcome::Passed => write!(f, "passed: {} — {}", self.name, self.law),
            Outcome::Failed(why) => write!(
                f,
                "FAILED: {} — {}\n  found: {why}\n  hint: {}",
                self.name, self.law, self.hint
            ),
            Outcome::NotImplemented(why) => write!(
                f,
                "not implemented: {} — {}\n  ({why})\n  hint: {}",
                self.name, self.law, self.hint
            ),
        }
    }
}

thread_local! {
    /// Set while this thread runs a check: its panics (a `todo!()` hit by every case the
    /// property runner tries) are reported in the result, not printed one by one.
    static QUIET: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Installs, once, a panic hook that stays silent on threads running a check and defers to
/// the previous hook everywhere else.
fn quiet_checks() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET.with(|q| q.get()) {
                previous(info);
            }
        }));
    });
}

/// Runs one property against `imp`, catching panics (a `todo!()` is "not implemented").
pub fn check_one<T: ?Sized>(property: &Property<T>, imp: &T) -> CheckResult {
    quiet_checks();
    QUIET.with(|q| q.set(true));
    let result = std::panic::catch_unwind(AssertUnwindSafe(|| (property.run)(imp)));
    QUIET.with(|q| q.set(false));
    let todo =
        |why: &str| why.contains("not yet implemented") || why.contains("not implemented");
    let outcome = match result {
        Ok(Ok(())) => Outcome::Passed,
        Ok(Err(why)) if todo(&why) => {
            Outcome::NotImplemented("the stage is still todo!()".into())
        }
        Ok(Err(why)) => Outcome::Failed(why),
        Err(panic) => {
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "panicked".into());
            if todo(&msg) {
                Outcome::NotImplemented("the stage is still todo!()".into())
            } else {
                Outcome::Failed(format!("panicked: {msg}"))
            }
        }
    };
    CheckResult {
        name: property.name,
        law: property.law,
        hint: property.hint,
        outcome,
    }
}

/// Runs every property against `imp`.
pub fn check_all<T: ?Sized>(properties: &[Property<T>], imp: &T) -> Vec<CheckResult> {
    properties.iter().map(|p| check_one(p, imp)).collect()
}

/// Runs the property named `name` and panics with its report unless it passes (what a lab's
/// generated tests call); prints the report either way.
pub fn expect<T: ?Sized>(properties: &[Property<T>], imp: &T, name: &str) {
    let property = properties
        .iter()
        .find(|p| p.name == name)
        .unwrap_or_else(|| panic!("no property {name}"));
    let result = check_one(property, imp);
    println!("{result}");
    assert!(result.outcome == Outcome::Passed, "{result}");
}

/// A deterministic property runner: the same cases in every run, so a class sees the same
/// counterexamples.
fn cases<S: Strategy>(
    strategy: S,
    test: impl Fn(S::Value) -> Result<(), TestCaseError>,
) -> Result<(), String> {
    let config = Config {
        cases: 128,
        failure_persistence: None,
        max_shrink_iters: 512,
        ..Config::default()
    };
    let rng = TestRng::deterministic_rng(RngAlgorithm::ChaCha);
    TestRunner::new_with_rng(config, rng)
        .run(&strategy, test)
        .map_err(|e| e.to_string())
}

// ---- Lab 1 ------------------------------------------------------------------------------------

/// The order measured between n and 2n segments: log₂(e(n)/e(2n)).
fn measured_order(
    imp: &dyn RiemannSum,
    m: &dyn Medium,
    rule: Rule,
    emission: Emission,
    n: usize,
) -> f64 {
    let exact = m.exact(0.5);
    let e = |n| (imp.integrate(m, 0.5, n, rule, emission) - exact).abs();
    (e(n) / e(2 * n)).log2()
}

/// Lab 1's properties.
pub fn integral_properties() -> Vec<Property<dyn RiemannSum>> {
    vec![
        Property {
            name: "converges_at_the_rules_order",
            law: "on a smooth medium the error halves with n (order 1) for every rule and emission term but the midpoint with the segment form, whose error quarters (order 2)",
            hint: "sample segment i at s = (i + rule.s_fraction())·Δx (s runs from s₀ at the back toward the eye) and apply I ← I·Tᵢ + cᵢ once per segment, in order from s₀",
            run: |imp| {
                let m = lesson_medium();
                for emission in Emission::ALL {
                    for rule in Rule::ALL {
                        let order = measured_order(imp, &m, rule, emission, 512);
                        let want = rule.order(emission);
                        if (order - want as f64).abs() > 0.15 {
                            return Err(format!(
                                "{} rule, {} emission: measured order {order:.3}, expected {want}",
                                rule.name(),
                                emission.name(),
                            ));
                        }
                    }
                }
                Ok(())
            },
        },
        Property {
            name: "equals_the_closed_sum",
            law: "the recursion equals the lecture's closed sum I(D) = Σ cᵢ Πⱼ₌ᵢ₊₁ⁿ Tⱼ with c₀ = I₀, on any piecewise-constant medium",
            hint: "start from I = I₀, and multiply by each segment's Tᵢ before adding its cᵢ",
            run: |imp| {
                let medium = (
                    prop::collection::vec(0.05f64..1.0, 1..5),
                    prop::collection::vec(0.0f64..4.0, 5),
                    prop::collection::vec(0.0f64..2.0, 5),
                );
                cases((medium, 0.0f64..1.0, 1usize..60), |((w, k, q), i0, n)| {
                    let mut breaks = vec![0.0];
                    for x in &w {
                        breaks.push(breaks.last().unwrap() + x);
                    }
                    let pieces = w.len();
                    let m = PiecewiseConstant::new(
                        breaks,
                        k[..pieces].to_vec(),
                        q[..pieces].to_vec(),
                    )
                    .unwrap();
                    for rule in Rule::ALL {
                        for emission in Emission::ALL {
                            let want = closed_sum(i0, &segments(&m, n, rule, emission));
                            let got = imp.integrate(&m, i0, n, rule, emission);
                            prop_assert!(
                                (got - want).abs() <= 1e-9 * (1.0 + want.abs()),
                                "{} rule, {} emission, n = {n}: {got} vs {want}",
                                rule.name(),
                                emission.name()
                            );
                        }
                    }
                    Ok(())
                })
            },
        },
        Property {
            name: "absorption_alone_attenuates_exactly",
            law: "with no emission and constant k, I(D) = I₀·e^(−k·L) for every n and rule",
            hint: "Tᵢ = e^(−k(sᵢ)·Δx) multiplies: n segments give e^(−k·L) whatever n is",
            run: |imp| {
                cases(
                    (0.0f64..5.0, 0.1f64..4.0, 0.0f64..1.0, 1usize..50),
                    |(k, len, i0, n)| {
                        let m =
                            PiecewiseConstant::new(vec![0.0, len], vec![k], vec![0.0]).unwrap();
                        let want = i0 * (-k * len).exp();
                        for rule in Rule::ALL {
                            for emission in Emission::ALL {
                                let got = imp.integrate(&m, i0, n, rule, emission);
                                prop_assert!(
                                    (got - want).abs() <= 1e-12 + 1e-9 * want,
                                    "{} rule, {} emission, n = {n}: {got} vs {want}",
                                    rule.name(),
                                    emission.name()
                                );
                            }
                        }
                        Ok(())
                    },
                )
            },
        },
    ]
}

// ---- Lab 2 ------------------------------------------------------------------------------------

fn table() -> impl Strategy<Value = Vec<Vec4>> {
    prop::collection::vec(prop::array::uniform4(0.0f32..=1.0), 2..33)
        .prop_map(|v| v.into_iter().map(Vec4::from_array).collect())
}

/// Lab 2's properties.
pub fn lookup_properties() -> Vec<Property<dyn TfLookup>> {
    vec![
        Property {
            name: "passes_through_the_entries",
            law: "at s = i/(n−1) the lookup is entry i",
            hint: "entry i sits at s = i/(n−1): scale s by n − 1",
            run: |imp| {
                cases(table(), |t| {
                    let n = t.len();
                    for (i, e) in t.iter().enumerate() {
                        let v = imp.lut_lookup(&t, i as f32 / (n - 1) as f32);
                        prop_assert!(
                            (v - *e).abs().max_element() < 1e-5,
                            "entry {i}: {v} vs {e}"
                        );
                    }
                    Ok(())
                })
            },
        },
        Property {
            name: "interpolates_linearly_between_entries",
            law: "between entries i and i+1 the lookup is their linear interpolation",
            hint: "x = s·(n − 1), i = ⌊x⌋ (at most n − 2), then lerp(entry i, entry i + 1, x − i)",
            run: |imp| {
                cases((table(), 0.0f32..1.0), |(t, u)| {
                    let n = t.len();
                    let x = u * (n - 1) as f32;
                    let i = (x as usize).min(n - 2);
                    let want = t[i].lerp(t[i + 1], x - i as f32);
                    let v = imp.lut_lookup(&t, u);
                    prop_assert!(
                        (v - want).abs().max_element() < 1e-5,
                        "s = {u}: {v} vs {want}"
                    );
                    Ok(())
                })
            },
        },
        Property {
            name: "clamps_outside_the_range_and_empties_nan",
            law: "s below 0 reads the first entry, above 1 the last, and NaN is all zero",
            hint: "clamp s to [0, 1] first; test for NaN before anything else (clamp keeps NaN)",
            run: |imp| {
                cases((table(), 0.001f32..10.0), |(t, d)| {
                    let n = t.len();
                    prop_assert!((imp.lut_lookup(&t, -d) - t[0]).abs().max_element() < 1e-6);
                    prop_assert!(
                        (imp.lut_lookup(&t, 1.0 + d) - t[n - 1]).abs().max_element() < 1e-6
                    );
                    prop_assert_eq!(imp.lut_lookup(&t, f32::NAN), Vec4::ZERO);
                    Ok(())
                })
            },
        },
    ]
}

// ---- Lab 3 ------------------------------------------------------------------------------------

fn corner(i: usize) -> Vec3 {
    Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32)
}

/// Lab 3's properties.
pub fn trilinear_properties() -> Vec<Property<dyn Trilinear>> {
    vec![
        Property {
            name: "hits_the_corners",
            law: "at a cell corner the value is that corner's",
            hint: "corner (dx, dy, dz) is c[dx + 2·dy + 4·dz]: x varies fastest",
            run: |imp| {
                cases(prop::array::uniform8(0.0f32..=1.0), |c| {
                    for (i, ci) in c.iter().enumerate() {
                        let v = imp.trilinear(&c, corner(i));
                        prop_assert!((v - ci).abs() < 1e-6, "corner {i}: {v} vs {ci}");
                    }
                    Ok(())
                })
            },
        },
        Property {
            name: "reproduces_multilinear_functions",
            law: "a + bx + cy + dz + exy + fyz + gxz + hxyz is reproduced exactly anywhere in the cell",
            hint: "four lerps along x (pairs c0–c1, c2–c3, c4–c5, c6–c7), two along y, one along z",
            run: |imp| {
                cases(
                    (
                        prop::array::uniform8(-1.0f32..1.0),
                        prop::array::uniform3(0.0f32..=1.0),
                    ),
                    |(k, f)| {
                        let v = |p: Vec3| {
                            k[0] + k[1] * p.x
                                + k[2] * p.y
                                + k[3] * p.z
                                + k[4] * p.x * p.y
                                + k[5] * p.y * p.z
                                + k[6] * p.x * p.z
                                + k[7] * p.x * p.y * p.z
                        };
                        let c: [f32; 8] = std::array::from_fn(|i| v(corner(i)));
                        let f = Vec3::from_array(f);
                        let got = imp.trilinear(&c, f);
                        prop_assert!((got - v(f)).abs() < 1e-5, "at {f}: {got} vs {}", v(f));
                        Ok(())
                    },
                )
            },
        },
        Property {
            name: "stays_within_the_corners",
            law: "inside the cell the value lies between the smallest and the largest corner",
            hint: "each lerp's weight t must lie in [0, 1]: use f.x, f.y, f.z, not 1 − f",
            run: |imp| {
                cases(
                    (
                        prop::array::uniform8(0.0f32..=1.0),
                        prop::array::uniform3(0.0f32..=1.0),
                    ),
                    |(c, f)| {
                        let v = imp.trilinear(&c, Vec3::from_array(f));
                        let lo = c.iter().copied().fold(f32::INFINITY, f32::min);
                        let hi = c.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                        prop_assert!(
                            v >= lo - 1e-6 && v <= hi + 1e-6,
                            "{v} outside [{lo}, {hi}]"
                        );
                        Ok(())
                    },
                )
            },
        },
    ]
}

// ---- Lab 4 ------------------------------------------------------------------------------------

/// Lab 4's properties.
pub fn normal_properties() -> Vec<Property<dyn CentralNormal>> {
    vec![
        Property {
            name: "exact_on_linear_fields",
            law: "for s = w·p + b the normal is w/‖w‖ at any point and step",
            hint: "∂s/∂x ≈ (s(p + h·x̂) − s(p − h·x̂)) / 2h, and likewise for y and z; then divide by the length",
            run: |imp| {
                let v3 = || prop::array::uniform3(-2.0f32..2.0).prop_map(Vec3::from_array);
                cases((v3(), -1.0f32..1.0, v3(), 0.1f32..2.0), |(w, b, p, h)| {
                    prop_assume!(w.length() > 0.05);
                    let s = |q: Vec3| w.dot(q) + b;
                    let n = imp.central_normal(&s, p, h, 1.0);
                    let Some(n) = n else {
                        return Err(TestCaseError::fail(format!("no normal for w = {w}")));
                    };
                    prop_assert!(
                        (n - w.normalize()).abs().max_element() < 1e-3,
                        "{n} vs {}",
                        w.normalize()
                    );
                    Ok(())
                })
            },
        },
        Property {
            name: "no_normal_where_the_gradient_is_zero",
            law: "on a constant field (a plateau) there is no normal: None, never NaN",
            hint: "check ‖∇s‖·Δ₀ against gradient::ZERO_GRADIENT (and for NaN) before dividing",
            run: |imp| {
                cases(
                    (
                        0.0f32..1.0,
                        prop::array::uniform3(-5.0f32..5.0),
                        0.1f32..2.0,
                    ),
                    |(c, p, h)| {
                        let s = |_: Vec3| c;
                        let n = imp.central_normal(&s, Vec3::from_array(p), h, 1.0);
                        prop_assert!(n.is_none(), "a normal {n:?} on a constant field");
                        Ok(())
                    },
                )
            },
        },
        Property {
            name: "second_order_on_smooth_fields",
            law: "on a smooth field the normal's error falls about four times when h halves",
            hint: "use both neighbours, p + h and p − h, over 2h: one-sided differences are first order",
            run: |imp| {
                let s = |p: Vec3| (1.3 * p.x).sin() + (0.7 * p.y).cos() * (0.9 * p.z).sin();
                let grad = |p: Vec3| {
                    Vec3::new(
                        1.3 * (1.3 * p.x).cos(),
                        -0.7 * (0.7 * p.y).sin() * (0.9 * p.z).sin(),
                        0.9 * (0.7 * p.y).cos() * (0.9 * p.z).cos(),
                    )
                    .normalize()
                };
                let p = Vec3::new(0.4, 1.1, 0.7);
                let err = |h: f32| {
                    imp.central_normal(&s, p, h, 1.0)
                        .map(|n| (n - grad(p)).length())
                        .ok_or(format!("no normal at h = {h}"))
                };
                let ratio = err(0.2)? / err(0.1)?;
                if ratio < 3.0 {
                    return Err(format!(
                        "error ratio {ratio:.2} when h halves (second order: 4)"
                    ));
                }
                Ok(())
            },
        },
    ]
}

// ---- Lab 5 ------------------------------------------------------------------------------------

/// Valid Phong coefficients: I_a, I_p, k_d, k_s in [0, 1], n in [1, 100), either sidedness
/// (a strategy the crate's own property tests share).
pub fn phong() -> impl Strategy<Value = Phong> {
    (
        0.0f32..=1.0,
        0.0f32..=1.0,
        0.0f32..=1.0,
        0.0f32..=1.0,
        1.0f32..100.0,
        any::<bool>(),
    )
        .prop_map(|(i_a, i_p, k_d, k_s, n, two)| {
            Phong::new(i_a, i_p, k_d, k_s, n, two).unwrap()
        })
}

/// Directions of length ≥ 0.1 (not unit: the laws hold for any length).
pub fn direction() -> impl Strategy<Value = Vec3> {
    prop::array::uniform3(-1.0f32..1.0)
        .prop_filter("non-zero", |v| Vec3::from_array(*v).length() > 0.1)
        .prop_map(Vec3::from_array)
}

/// Lab 5's properties.
pub fn phong_properties() -> Vec<Property<dyn PhongShading>> {
    vec![
        Property {
            name: "terms_are_bounded",
            law: "0 ≤ ambient ≤ I_a·k_d, 0 ≤ diffuse ≤ I_p·k_d, 0 ≤ specular ≤ I_p·k_s, all finite",
            hint: "normalise N, L and V first (try_normalize), and clamp N·L and R·V at 0",
            run: |imp| {
                cases(
                    (phong(), direction(), direction(), direction()),
                    |(p, n, l, v)| {
                        let t = imp.phong_terms(&p, n, l, v);
                        prop_assert!(
                            t.ambient.is_finite()
                                && t.diffuse.is_finite()
                                && t.specular.is_finite()
                        );
                        prop_assert!((0.0..=p.i_a * p.k_d + 1e-6).contains(&t.ambient));
                        prop_assert!(
                            (0.0..=p.i_p * p.k_d + 1e-6).contains(&t.diffuse),
                            "diffuse {}",
                            t.diffuse
                        );
                        prop_assert!(
                            (0.0..=p.i_p * p.k_s + 1e-6).contains(&t.specular),
                            "specular {}",
                            t.specular
                        );
                        Ok(())
                    },
                )
            },
        },
        Property {
            name: "no_light_from_behind",
            law: "one-sided, N·L ≤ 0 gives no diffuse and no specular light",
            hint: "return ambient only when N·L ≤ 0 (after the two-sided flip, if any)",
            run: |imp| {
                cases(
                    (phong(), direction(), direction(), direction()),
                    |(p, n, l, v)| {
                        let p = Phong {
                            two_sided: false,
                            ..p
                        };
                        if n.dot(l) <= 0.0 {
                            let t = imp.phong_terms(&p, n, l, v);
                            prop_assert_eq!((t.diffuse, t.specular), (0.0, 0.0));
                        }
                        Ok(())
                    },
                )
            },
        },
        Property {
            name: "specular_peaks_in_the_mirror_direction",
            law: "the highlight is I_p·k_s seen from R = 2(N·L)N − L, and no other view sees more",
            hint: "R is L mirrored about N: 2(N·L)N − L with unit N and L",
            run: |imp| {
                cases(
                    (phong(), direction(), direction(), direction()),
                    |(p, n, d, v)| {
                        let n = n.normalize();
                        let l = (n + 0.9 * d.normalize()).normalize();
                        let p = Phong {
                            two_sided: false,
                            ..p
                        };
                        let r = 2.0 * n.dot(l) * n - l;
                        let peak = imp.phong_terms(&p, n, l, r).specular;
                        prop_assert!(
                            (peak - p.i_p * p.k_s).abs() < 1e-4 * (1.0 + p.n),
                            "peak {peak}"
                        );
                        prop_assert!(imp.phong_terms(&p, n, l, v).specular <= peak + 1e-6);
                        Ok(())
                    },
                )
            },
        },
        Property {
            name: "ignores_vector_lengths",
            law: "scaling N or L by a positive factor changes nothing",
            hint: "normalise every vector before the dot products",
            run: |imp| {
                cases(
                    (
                        phong(),
                        direction(),
                        direction(),
                        direction(),
                        0.01f32..100.0,
                        0.01f32..100.0,
                    ),
                    |(p, n, l, v, a, b)| {
                        let t0 = imp.phong_terms(&p, n, l, v);
                        let t1 = imp.phong_terms(&p, n * a, l * b, v);
                        prop_assert!((t0.diffuse - t1.diffuse).abs() < 1e-6);
                        prop_assert!((t0.specular - t1.specular).abs() < 1e-6 * (1.0 + p.n));
                        Ok(())
                    },
                )
            },
        },
    ]
}

// ---- Lab 6 ------------------------------------------------------------------------------------

fn samples() -> impl Strategy<Value = Vec<(Vec3, f32)>> {
    prop::collection::vec((prop::array::uniform3(0.0f32..=1.0), 0.0f32..0.99), 0..40).prop_map(
        |v| {
            v.into_iter()
                .map(|(c, a)| (Vec3::from_array(c) * a, a))
                .collect()
        },
    )
}

/// Lab 6's properties.
pub fn compositing_properties() -> Vec<Property<dyn FrontToBack>> {
    vec![
        Property {
            name: "equals_back_to_front",
            law: "front to back, with the background added once at the end, equals back to front (\"over\") from the background",
            hint: "what is behind is seen through what is in front: weight the new colour by 1 − A before adding, then update A the same way",
            run: |imp| {
                cases(
                    (samples(), prop::array::uniform3(0.0f32..=1.0)),
                    |(s, i0)| {
                        let i0 = Vec3::from_array(i0);
                        let mut acc = Accumulator::default();
                        for (c, a) in &s {
                            imp.front_to_back(&mut acc, *c, *a);
                        }
                        let mut btf = i0;
                        for (c, a) in s.iter().rev() {
                            btf = back_to_front(btf, *c, *a);
                        }
                        prop_assert!(
                            (acc.finish(i0) - btf).abs().max_element() < 1e-5,
                            "{} vs {btf}",
                            acc.finish(i0)
                        );
                        Ok(())
                    },
                )
            },
        },
        Property {
            name: "opacity_grows_and_stays_below_one",
            law: "the accumulated opacity never decreases and never exceeds 1",
            hint: "A ← A + (1 − A)·α: compute 1 − A once, before changing A",
            run: |imp| {
                cases(samples(), |s| {
                    let mut acc = Accumulator::default();
                    for (c, a) in &s {
                        let before = acc.a;
                        imp.front_to_back(&mut acc, *c, *a);
                        prop_assert!(
                            acc.a >= before - 1e-7 && acc.a <= 1.0 + 1e-6,
                            "A = {}",
                            acc.a
                        );
                    }
                    Ok(())
                })
            },
        },
        Property {
            name: "an_opaque_sample_hides_what_is_behind",
            law: "once A = 1, later samples add nothing; an empty sample (c = 0, α = 0) never changes anything",
            hint: "both follow from weighting by 1 − A: check you use the accumulated A, not the sample's α",
            run: |imp| {
                cases(
                    (samples(), prop::array::uniform3(0.0f32..=1.0)),
                    |(s, c)| {
                        let mut acc = Accumulator::default();
                        for (c, a) in &s {
                            imp.front_to_back(&mut acc, *c, *a);
                        }
                        let before = acc;
                        imp.front_to_back(&mut acc, Vec3::ZERO, 0.0);
                        prop_assert!(
                            (acc.c - before.c).abs().max_element() < 1e-7
                                && (acc.a - before.a).abs() < 1e-7
                        );
                        let c = Vec3::from_array(c);
                        imp.front_to_back(&mut acc, c, 1.0);
                        let opaque = acc;
                        prop_assert!((opaque.a - 1.0).abs() < 1e-6);
                        imp.front_to_back(&mut acc, Vec3::ONE, 0.5);
                        prop_assert!(
                            (acc.c - opaque.c).abs().max_element() < 1e-6,
                            "{} after {}",
                            acc.c,
                            opaque.c
                        );
                        Ok(())
                    },
                )
            },
        },
    ]
}

// ---- Lab 6's bonus -------------------------------------------------------------------------

/// A ray, a box and an interval: origins in [−4, 4]³, boxes with corners in [−2, 2]³ and
/// sides in [0.1, 3], t₀ ∈ [0, 3] and t₁ up to 10 further. Rays aim at a point of the box, so
/// most cross it; one in two then has one or two direction components zeroed (rays parallel
/// to faces, which mostly miss).
fn crop_case() -> impl Strategy<Value = (Ray, Vec3, Vec3, f32, f32)> {
    (
        prop::array::uniform3(-4.0f32..4.0),
        prop::array::uniform3(0.0f32..1.0),
        0u8..12,
        prop::array::uniform3(-2.0f32..2.0),
        prop::array::uniform3(0.1f32..3.0),
        0.0f32..3.0,
        0.0f32..10.0,
    )
        .prop_map(|(o, aim, mask, lo, size, t0, len)| {
            let (o, lo, size) = (
                Vec3::from_array(o),
                Vec3::from_array(lo),
                Vec3::from_array(size),
            );
            let mut d = lo + size * Vec3::from_array(aim) - o;
            for a in 0..3 {
                // Masks 1..=6 zero the components whose bit is set (never all three).
                if (1..=6).contains(&mask) && mask & (1 << a) != 0 {
                    d[a] = 0.0;
                }
            }
            let ray = Ray {
                origin: o,
                dir: d.try_normalize().unwrap_or(Vec3::X),
            };
            (ray, lo, lo + size, t0, t0 + len)
        })
}

/// Lab 6's bonus properties.
pub fn crop_properties() -> Vec<Property<dyn CropRay>> {
    vec![
        Property {
            name: "keeps_exactly_the_points_inside",
            law: "along the ray, every point of [t0, t1] inside the box is kept and every point outside is cut (65 points per ray, 1e-3 from the faces)",
            hint: "per axis the ray crosses two faces; the nearer crossing is the one at lo only when the direction is positive. Keep the largest entry and the smallest exit over the three axes",
            run: |imp| {
                cases(crop_case(), |(ray, lo, hi, t0, t1)| {
                    let kept = imp.crop_interval(&ray, lo, hi, t0, t1);
                    let eps = 1e-3;
                    for i in 0..=64 {
                        // t0·(1 − f) + t1·f is exactly t1 at f = 1 (t0 + (t1 − t0)·f can
                        // round one ulp past it).
                        let f = i as f32 / 64.0;
                        let t = t0 * (1.0 - f) + t1 * f;
                        let p = ray.origin + ray.dir * t;
                        let inside =
                            (p - lo).min_element() > eps && (hi - p).min_element() > eps;
                        let outside =
                            (lo - p).max_element() > eps || (p - hi).max_element() > eps;
                        let is_kept = kept.is_some_and(|(a, b)| a <= t && t <= b);
                        prop_assert!(
                            !inside || is_kept,
                            "t = {t} at {p} is inside [{lo}, {hi}] but {kept:?} cuts it"
                        );
                        prop_assert!(
                            !outside || !is_kept,
                            "t = {t} at {p} is outside [{lo}, {hi}] but {kept:?} keeps it"
                        );
                    }
                    Ok(())
                })
            },
        },
        Property {
            name: "stays_within_the_ray_interval",
            law: "what is kept is a non-empty part of [t0, t1]: t0 <= a <= b <= t1, never NaN",
            hint: "start from the t0 and t1 you are given (the volume's interval), not from 0 and infinity, and answer None when nothing is left",
            run: |imp| {
                cases(crop_case(), |(ray, lo, hi, t0, t1)| {
                    if let Some((a, b)) = imp.crop_interval(&ray, lo, hi, t0, t1) {
                        prop_assert!(
                            t0 <= a && a <= b && b <= t1,
                            "[{t0}, {t1}] became [{a}, {b}]"
                        );
                    }
                    Ok(())
                })
            },
        },
        Property {
            name: "a_box_around_the_interval_changes_nothing",
            law: "a crop box holding the whole of [t0, t1] gives back exactly (t0, t1): a crop box as large as the volume changes nothing",
            hint: "only ever shrink the interval (the larger of two entries, the smaller of two exits), so a box with every crossing outside [t0, t1] leaves it as it is",
            run: |imp| {
                cases(
                    (crop_case(), prop::array::uniform3(0.0f32..1.0)),
                    |((ray, _, _, t0, t1), margin)| {
                        let (p0, p1) = (ray.origin + ray.dir * t0, ray.origin + ray.dir * t1);
                        let margin = Vec3::from_array(margin) + Vec3::splat(0.01);
                        let (lo, hi) = (p0.min(p1) - margin, p0.max(p1) + margin);
                        let kept = imp.crop_interval(&ray, lo, hi, t0, t1);
                        prop_assert_eq!(kept, Some((t0, t1)));
                        Ok(())
                    },
                )
            },
        },
        Property {
            name: "rays_along_a_face_are_inside",
            law: "a ray parallel to an axis and lying on a face of the box (or between its faces) keeps the part that crosses the box, with no NaN",
            hint: "a zero direction component never crosses that axis's faces: dividing by it gives ±infinity or NaN; test the origin against the two faces instead",
            run: |imp| {
                cases(
                    (
                        0usize..3,
                        any::<bool>(),
                        prop::array::uniform3(-1.0f32..1.0),
                        any::<bool>(),
                    ),
                    |(axis, backwards, o, on_face)| {
                        // The unit box, a ray along `axis` from 2 units before it.
                        let (lo, hi) = (Vec3::ZERO, Vec3::ONE);
                        let mut origin = (Vec3::from_array(o) + Vec3::ONE) * 0.5;
                        let b = (axis + 1) % 3;
                        if on_face {
                            origin[b] = if backwards { 1.0 } else { 0.0 };
                        }
                        let mut dir = Vec3::ZERO;
                        dir[axis] = if backwards { -1.0 } else { 1.0 };
                        origin[axis] = if backwards { 3.0 } else { -2.0 };
                        let ray = Ray { origin, dir };
                        let kept = imp.crop_interval(&ray, lo, hi, 0.0, 10.0);
                        let Some((a, c)) = kept else {
                            return Err(TestCaseError::fail(format!(
                                "the ray from {origin} along {dir} crosses the box but was cut"
                            )));
                        };
                        prop_assert!(
                            (a - 2.0).abs() < 1e-5 && (c - 3.0).abs() < 1e-5,
                            "from {origin} along {dir}: [{a}, {c}], not [2, 3]"
                        );
                        Ok(())
                    },
                )
            },
        },
    ]
}

// ---- The registry ---------------------------------------------------------------------------

/// One lab.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Lab {
    /// Lab number = its lesson's number (a bonus lab shares its lesson's).
    pub number: u32,
    /// A bonus exercise beside the lesson's main lab.
    pub bonus: bool,
    /// The student crate's name.
    pub crate_name: &'static str,
    /// Title.
    pub title: &'static str,
    /// What to implement.
    pub task: &'static str,
    /// The trait (path from the crate root) and the method's signature.
    pub trait_path: &'static str,
    /// The method's signature, as the student's impl writes it.
    pub signature: &'static str,
    /// What the student's `lib.rs` imports.
    pub imports: &'static str,
    /// The compiled solution: the source file (from the crate root) and the anchor around
    /// the method's body.
    pub source: (&'static str, &'static str),
    /// The field of [`Stages`] the student's implementation fills.
    pub stage: &'static str,
    /// The function of this module listing the lab's properties (what its tests call).
    pub checks: &'static str,
}

impl Lab {
    /// "6", or "6 (bonus)".
    pub fn label(&self) -> String {
        if self.bonus {
            format!("{} (bonus)", self.number)
        } else {
            self.number.to_string()
        }
    }

    /// The stem of the PNG its `cargo run` writes: `lab03`, or `lab06b` for a bonus.
    pub fn image_stem(&self) -> &'static str {
        self.crate_name.split('_').next().unwrap_or(self.crate_name)
    }
}

/// Every lab, in the lecture's order.
pub const LABS: [Lab; 7] = [
    Lab {
        number: 1,
        bonus: false,
        crate_name: "lab01_riemann_sum",
        title: "The Riemann sum",
        task: "the Riemann sum of the emission-absorption integral: n equal segments, each sampled where the rule says, composed by I(s_i) = I(s_{i-1})·T_i + c_i from I(s_0) = I_0 (emission.terms(k, q, dx) gives T_i and c_i; riemann_step(i, t, c) is one step)",
        trait_path: "dvrlab::labs::RiemannSum",
        signature: "fn integrate(\n        &self,\n        m: &dyn Medium,\n        i0: f64,\n        n: usize,\n        rule: Rule,\n        emission: Emission,\n    ) -> f64",
        imports: "use dvrlab::integral::{Emission, Medium, Rule, riemann_step};",
        source: ("src/integral.rs", "lab_integrate"),
        stage: "integral",
        checks: "integral_properties",
    },
    Lab {
        number: 2,
        bonus: false,
        crate_name: "lab02_tf_lookup",
        title: "The transfer function's lookup table",
        task: "reading a lookup table of n entries at s = i/(n-1) as a filtered 1-D texture does: clamp s to [0, 1], interpolate linearly between the two entries around it, and return zero for NaN",
        trait_path: "dvrlab::labs::TfLookup",
        signature: "fn lut_lookup(&self, table: &[Vec4], s: f32) -> Vec4",
        imports: "use glam::Vec4;",
        source: ("src/classification.rs", "lab_lookup"),
        stage: "lookup",
        checks: "lookup_properties",
    },
    Lab {
        number: 3,
        bonus: false,
        crate_name: "lab03_trilinear",
        title: "Trilinear interpolation",
        task: "trilinear interpolation in a cell as the lecture's seven linear interpolations: four along x, two along y, one along z (corner (dx, dy, dz) is c[dx + 2*dy + 4*dz]; lerp(a, b, t) is given)",
        trait_path: "dvrlab::labs::Trilinear",
        signature: "fn trilinear(&self, c: &[f32; 8], f: Vec3) -> f32",
        imports: "use dvrlab::reconstruction::lerp;\nuse glam::Vec3;",
        source: ("src/reconstruction.rs", "lab_trilinear"),
        stage: "trilinear",
        checks: "trilinear_properties",
    },
    Lab {
        number: 4,
        bonus: false,
        crate_name: "lab04_normals",
        title: "Normals by central differences, with the zero-gradient guard",
        task: "the normal N = grad s / |grad s| by central differences (s(p + h) - s(p - h)) / 2h along x, y and z, and None where |grad s|·delta0 <= ZERO_GRADIENT: a zero gradient has no normal",
        trait_path: "dvrlab::labs::CentralNormal",
        signature: "fn central_normal(\n        &self,\n        sample: &dyn Fn(Vec3) -> f32,\n        p: Vec3,\n        h: f32,\n        delta0: f32,\n    ) -> Option<Vec3>",
        imports: "use dvrlab::gradient::ZERO_GRADIENT;\nuse glam::Vec3;",
        source: ("src/gradient.rs", "lab_normal"),
        stage: "normal",
        checks: "normal_properties",
    },
    Lab {
        number: 5,
        bonus: false,
        crate_name: "lab05_phong",
        title: "Phong illumination",
        task: "Phong's three terms: ambient I_a·k_d, diffuse I_p·k_d·(N·L) and specular I_p·k_s·(R·V)^n, with N, L and V normalised (a zero vector gives ambient only), N flipped toward the eye when two-sided, and nothing but ambient when N·L <= 0",
        trait_path: "dvrlab::labs::PhongShading",
        signature: "fn phong_terms(&self, p: &Phong, normal: Vec3, to_light: Vec3, to_eye: Vec3) -> PhongTerms",
        imports: "use dvrlab::illumination::{Phong, PhongTerms};\nuse glam::Vec3;",
        source: ("src/illumination.rs", "lab_phong"),
        stage: "phong",
        checks: "phong_properties",
    },
    Lab {
        number: 6,
        bonus: false,
        crate_name: "lab06_front_to_back",
        title: "The front-to-back compositing step",
        task: "one front-to-back step: C <- C + (1 - A)·c and A <- A + (1 - A)·alpha, for a segment with associated colour c = alpha·rgb",
        trait_path: "dvrlab::labs::FrontToBack",
        signature: "fn front_to_back(&self, acc: &mut Accumulator, c: Vec3, alpha: f32)",
        imports: "use dvrlab::compositing::Accumulator;\nuse glam::Vec3;",
        source: ("src/compositing.rs", "lab_front_to_back"),
        stage: "compositing",
        checks: "compositing_properties",
    },
    Lab {
        number: 6,
        bonus: true,
        crate_name: "lab06b_crop_box",
        title: "The crop box in the ray caster",
        task: "the crop box's slab test: the part of the ray's interval [t0, t1] inside the box [lo, hi], per axis between the ray's crossings (lo - o)/d and (hi - o)/d of the two faces (nearer first), the largest entry and the smallest exit over the three axes, None when nothing is left; a zero direction component crosses no face (the origin is inside that slab or the ray misses)",
        trait_path: "dvrlab::labs::CropRay",
        signature: "fn crop_interval(\n        &self,\n        ray: &Ray,\n        lo: Vec3,\n        hi: Vec3,\n        t0: f32,\n        t1: f32,\n    ) -> Option<(f32, f32)>",
        imports: "use dvrlab::camera::Ray;\nuse glam::Vec3;",
        source: ("src/camera.rs", "lab_crop"),
        stage: "crop",
        checks: "crop_properties",
    },
];

/// The lab whose crate is called `crate_name`.
pub fn lab(crate_name: &str) -> Option<&'static Lab> {
    LABS.iter().find(|l| l.crate_name == crate_name)
}

/// The names, laws and hints of `lab`'s properties (its [`Lab::checks`] list).
pub fn property_names(lab: &Lab) -> Vec<(&'static str, &'static str, &'static str)> {
    fn names<T: ?Sized>(
        p: Vec<Property<T>>,
    ) -> Vec<(&'static str, &'static str, &'static str)> {
        p.iter().map(|p| (p.name, p.law, p.hint)).collect()
    }
    match lab.checks {
        "integral_properties" => names(integral_properties()),
        "lookup_properties" => names(lookup_properties()),
        "trilinear_properties" => names(trilinear_properties()),
        "normal_properties" => names(normal_properties()),
        "phong_properties" => names(phong_properties()),
        "compositing_properties" => names(compositing_properties()),
        "crop_properties" => names(crop_properties()),
        _ => Vec::new(),
    }
}

/// The crate's sources, compiled in, so an export needs no checkout (the solutions are these
/// files' anchored bodies).
const SOURCES: [(&str, &str); 7] = [
    ("src/integral.rs", include_str!("integral.rs")),
    ("src/classification.rs", include_str!("classification.rs")),
    ("src/reconstruction.rs", include_str!("reconstruction.rs")),
    ("src/gradient.rs", include_str!("gradient.rs")),
    ("src/illumination.rs", include_str!("illumination.rs")),
    ("src/compositing.rs", include_str!("compositing.rs")),
    ("src/camera.rs", include_str!("camera.rs")),
];

/// The lines between `// ANCHOR: name` and `// ANCHOR_END: name` of a compiled source,
/// without their common indentation; `None` if the anchor is missing or empty.
pub fn solution(lab: &Lab) -> Option<String> {
    let (file, anchor) = lab.source;
    let text = SOURCES.iter().find(|(f, _)| *f == file)?.1;
    let lines: Vec<&str> = text.lines().collect();
    let start = lines
        .iter()
        .position(|l| l.trim() == format!("// ANCHOR: {anchor}"))?;
    let end = start
        + lines[start..]
            .iter()
            .position(|l| l.trim() == format!("// ANCHOR_END: {anchor}"))?;
    let body = &lines[start + 1..end];
    let indent = body
        .iter()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.len() - l.trim_start().len())
        .min()?;
    let out: Vec<String> = body
        .iter()
        .map(|l| l.get(indent..).unwrap_or("").to_string())
        .collect();
    (!out.is_empty()).then(|| out.join("\n"))
}

// ---- Rendering with a student's stages ------------------------------------------------------

/// A student's implementations, stage by stage; `None` uses the crate's.
#[derive(Clone, Default)]
pub struct Stages {
    /// Lab 1: the integral along each ray (per colour channel, from the classified samples).
    pub integral: Option<Arc<dyn RiemannSum + Send + Sync>>,
    /// Lab 2: the TF lookup.
    pub lookup: Option<Arc<dyn TfLookup + Send + Sync>>,
    /// Lab 3: reconstruction.
    pub trilinear: Option<Arc<dyn Trilinear + Send + Sync>>,
    /// Lab 4: normals.
    pub normal: Option<Arc<dyn CentralNormal + Send + Sync>>,
    /// Lab 5: shading.
    pub phong: Option<Arc<dyn PhongShading + Send + Sync>>,
    /// Lab 6: compositing.
    pub compositing: Option<Arc<dyn FrontToBack + Send + Sync>>,
    /// Lab 6's bonus: the crop box (used where the view has one).
    pub crop: Option<Arc<dyn CropRay + Send + Sync>>,
}

impl Stages {
    /// The crate names of the labs whose stage is swapped in, e.g. "lab03_trilinear".
    pub fn names(&self) -> Vec<&'static str> {
        let mut out = Vec::new();
        let on = [
            self.integral.is_some(),
            self.lookup.is_some(),
            self.trilinear.is_some(),
            self.normal.is_some(),
            self.phong.is_some(),
            self.compositing.is_some(),
            self.crop.is_some(),
        ];
        for (l, on) in LABS.iter().zip(on) {
            if on {
                out.push(l.crate_name);
            }
        }
        out
    }
}

/// What the lab renderer draws: composite mode along ⌈L/Δ⌉ equal segments of about
/// `step`·Δ₀, each sampled at its middle, with Phong shading from a headlight when `shaded`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LabView {
    /// Segment length in units of Δ₀.
    pub step: f32,
    /// Phong shading (headlight) on.
    pub shaded: bool,
    /// Background I₀.
    pub background: Vec3,
    /// A crop box (voxel indices): each ray's interval is clipped to it.
    pub crop: Option<CropBox>,
}

/// A ray's classified samples as a medium for lab 1: k = −ln(1 − α)/Δ₀ and q = k·rgb\[channel\]
/// per segment (piecewise constant).
struct RayMedium {
    len: f64,
    dx: f64,
    k: Vec<f64>,
    q: Vec<f64>,
}

impl Medium for RayMedium {
    fn length(&self) -> f64 {
        self.len
    }
    fn k(&self, s: f64) -> f64 {
        self.k[((s / self.dx) as usize).min(self.k.len() - 1)]
    }
    fn q(&self, s: f64) -> f64 {
        self.q[((s / self.dx) as usize).min(self.q.len() - 1)]
    }
    fn tau(&self, a: f64, b: f64) -> f64 {
        // Piecewise constant: sum whole and partial pieces (only used by checks, not here).
        let steps = 64;
        let h = (b - a) / steps as f64;
        (0..steps)
            .map(|i| self.k(a + (i as f64 + 0.5) * h) * h)
            .sum()
    }
    fn exact(&self, i0: f64) -> f64 {
        i0
    }
}

/// Renders `field` through `camera` with the stages of `stages` swapped in (the others the
/// crate's): the labs' renderer — segments along each ray, reconstruction, classification,
/// optional shading, compositing, or lab 1's integral per channel — each ray's interval
/// first clipped to the view's crop box, if any. Plainer than [`crate::render::render`]
/// (composite only, equal segments), so each stage's part shows.
pub fn render_with(
    field: &ScalarField,
    lut: &Lut,
    camera: &Camera,
    view: &LabView,
    stages: &Stages,
) -> Image {
    use rayon::prelude::*;
    let g = field.grid();
    let delta0 = g.delta0();
    let phong = Phong::default();
    let reconstruct = |p_voxel: Vec3| -> f32 {
        let (c, f) = cell_corners(field, p_voxel);
        match &stages.trilinear {
            Some(t) => t.trilinear(&c, f),
            None => reconstruction::trilinear(&c, f),
        }
    };
    let classify = |s: f32| match &stages.lookup {
        Some(l) => l.lut_lookup(lut.entries(), s),
        None => lut.classify(s),
    };
    let pixels: Vec<Vec3> = (0..camera.height)
        .into_par_iter()
        .flat_map_iter(|y| (0..camera.width).map(move |x| (x, y)))
        .map(|(x, y)| {
            let ray = camera.ray(x, y);
            let Some((t0, t1)) = ray.box_interval(Vec3::ZERO, g.box_max()) else {
                return view.background;
            };
            // The crop box clips the interval (lab 6's bonus).
            let (t0, t1) = match &view.crop {
                None => (t0, t1),
                Some(crop) => {
                    let (lo, hi) = crop.world(g);
                    let kept = match &stages.crop {
                        Some(c) => c.crop_interval(&ray, lo, hi, t0, t1),
                        None => camera::slab_interval(&ray, lo, hi, t0, t1),
                    };
                    // A student's answer is trusted only within the ray's own interval, so a
                    // wild one cannot make a wild number of segments.
                    match kept {
                        Some((a, b)) if a.is_finite() && b.is_finite() => {
                            let (a, b) = (a.max(t0), b.min(t1));
                            if a > b {
                                return view.background;
                            }
                            (a, b)
                        }
                        _ => return view.background,
                    }
                }
            };
            // n = ⌈L/Δ⌉ equal segments, each sampled at its middle.
            let n = ((t1 - t0) / (view.step.max(crate::render::MIN_STEP) * delta0))
                .ceil()
                .max(1.0) as u32;
            let len = (t1 - t0) / n as f32;
            let entry = ray.origin + ray.dir * t0;
            // Each segment's (premultiplied colour, opacity).
            let mut samples = Vec::with_capacity(n as usize);
            for i in 0..n {
                let p = entry + ray.dir * ((i as f32 + 0.5) * len);
                let pv = g.voxel_from_world(p);
                let s = reconstruct(pv);
                let rgba = classify(s);
                if rgba.w <= 0.0 || s.is_nan() {
                    samples.push((Vec3::ZERO, 0.0, len));
                    continue;
                }
                let mut rgb = rgba.truncate();
                if view.shaded {
                    let n = match &stages.normal {
                        Some(nm) => nm.central_normal(&reconstruct, pv, 1.0, 1.0),
                        None => gradient::central_normal(&reconstruct, pv, 1.0, 1.0),
                    };
                    if let Some(n) = n {
                        let v = -ray.dir;
                        let t = match &stages.phong {
                            Some(ph) => ph.phong_terms(&phong, n, v, v),
                            None => phong_terms(&phong, n, v, v),
                        };
                        rgb = (rgb * (t.ambient + t.diffuse) + Vec3::splat(t.specular))
                            .clamp(Vec3::ZERO, Vec3::ONE);
                    }
                }
                let a = opacity_correction(rgba.w, len, delta0);
                samples.push((rgb * a, a, len));
            }
            if let Some(integral) = &stages.integral {
                // Lab 1: the integral per channel over the piecewise-constant medium the
                // samples make (k from α over the segment, q = k·rgb), by the midpoint rule,
                // whose terms on a constant piece are the exact segment — T = e^(−kΔ) and
                // c = q(1 − e^(−kΔ))/k = α·rgb — so the image is the compositing one.
                let n = samples.len().max(1);
                let len = (t1 - t0) as f64;
                let channel = |ch: usize| {
                    let (mut k, mut q) = (Vec::with_capacity(n), Vec::with_capacity(n));
                    // The integral runs from s₀, where the background light enters — the far
                    // end of the ray — toward the eye at D: the samples in reverse.
                    for (c, a, seg) in samples.iter().rev() {
                        let kk = -(1.0 - (*a as f64).min(1.0 - 1e-9)).ln() / *seg as f64;
                        let rgb = if *a > 0.0 {
                            c[ch] as f64 / *a as f64
                        } else {
                            0.0
                        };
                        k.push(kk);
                        q.push(kk * rgb);
                    }
                    if k.is_empty() {
                        return view.background[ch];
                    }
                    let m = RayMedium {
                        len,
                        dx: len / k.len() as f64,
                        k,
                        q,
                    };
                    integral.integrate(
                        &m,
                        view.background[ch] as f64,
                        m.k.len(),
                        Rule::Midpoint,
                        Emission::Segment,
                    ) as f32
                };
                return Vec3::new(channel(0), channel(1), channel(2));
            }
            let mut acc = Accumulator::default();
            for (c, a, _) in samples {
                match &stages.compositing {
                    Some(f) => f.front_to_back(&mut acc, c, a),
                    None => compositing::front_to_back(&mut acc, c, a),
                }
            }
            acc.finish(view.background)
        })
        .collect();
    Image {
        width: camera.width,
        height: camera.height,
        pixels,
    }
}

// ---- Export ---------------------------------------------------------------------------------

/// The build profile every exported lab crate gets: the settings of dvrlab's own
/// `[profile.dev]` (a test checks they agree), so a lab sharing the project's target directory
/// reuses its build of dvrlab instead of compiling a second copy.
const DEV_PROFILE: &str = "[profile.dev]\nopt-level = 1\ndebug = \"line-tables-only\"\n\n\
                           [profile.dev.package.\"*\"]\ndebug = false\n\n\
                           [profile.dev.package.dvrlab]\ndebug = \"line-tables-only\"\n";

/// Writes one standalone student crate per lab under `dir/<crate_name>/` and returns their
/// folders. Each depends on the dvrlab crate at `dvrlab` (a path) with its lock file, so it
/// builds offline from the cargo cache; its `.cargo/config.toml` points its target directory
/// at `target_dir` when given (sharing the project's build). The method's body is `todo!()`
/// with the lab's task and hints, or — with `solutions` — the crate's own solution, copied
/// from the anchored body of its source. `cargo test` there runs one test per property;
/// `cargo run` renders Marschner–Lobb with the student's stage beside the crate's.
pub fn export(
    dir: &Path,
    dvrlab: &Path,
    target_dir: Option<&Path>,
    solutions: bool,
) -> anyhow::Result<Vec<PathBuf>> {
    let lock = std::fs::read_to_string(dvrlab.join("Cargo.lock")).ok();
    let mut out = Vec::new();
    for lab in &LABS {
        let root = dir.join(lab.crate_name);
        std::fs::create_dir_all(root.join("src"))?;
        std::fs::create_dir_all(root.join("tests"))?;
        std::fs::create_dir_all(root.join(".cargo"))?;
        let manifest = format!(
            "[package]\nname = \"{name}\"\nversion = \"0.1.0\"\nedition = \"2024\"\npublish = false\n\n\
             [dependencies]\ndvrlab = {{ path = {path:?}, default-features = false }}\nglam = \"0.34\"\nanyhow = \"1\"\n\n\
             [features]\n# `cargo run --features viewer` opens the viewer with your stage swapped in.\nviewer = [\"dvrlab/viewer\"]\n\n\
             # The checks and the render run real volumes: unoptimised they would take minutes.\n\
             # The same profile as dvrlab's own, so a shared target directory shares its build.\n\
             {profile}\n\
             # A standalone crate, not a member of any workspace around it.\n[workspace]\n",
            name = lab.crate_name,
            path = dvrlab.display().to_string(),
            profile = DEV_PROFILE,
        );
        std::fs::write(root.join("Cargo.toml"), manifest)?;
        if let Some(lock) = &lock {
            std::fs::write(root.join("Cargo.lock"), lock)?;
        }
        let config = match target_dir {
            Some(t) => format!("[build]\ntarget-dir = {:?}\n", t.display().to_string()),
            None => String::new(),
        };
        std::fs::write(root.join(".cargo/config.toml"), config)?;
        // The student's stage.
        let properties = property_names(lab);
        let hints: String = properties
            .iter()
            .map(|(name, _, hint)| format!("        // - {name}: {hint}\n"))
            .collect();
        let body = if solutions {
            let s = solution(lab)
                .ok_or_else(|| anyhow::anyhow!("{}: no solution anchor", lab.crate_name))?;
            s.lines()
                .map(|l| {
                    if l.is_empty() {
                        String::new()
                    } else {
                        format!("        {l}")
                    }
                })
                .collect::<Vec<_>>()
                .join("\n")
        } else {
            format!(
                "        // Hints, one per check:\n{hints}        todo!(\"lab {}: {}\")",
                lab.label(),
                lab.title.to_lowercase()
            )
        };
        let lib = format!(
            "//! Lab {n}: {title}.\n//!\n//! Implement {task}.\n//!\n\
             //! `cargo test` checks it with the properties the dvrlab crate checks its own\n\
             //! implementation with; `cargo run` renders Marschner–Lobb with your stage beside the\n\
             //! crate's (and `cargo run --features viewer` opens the viewer with it).\n\n\
             #![allow(unused_imports, unused_variables)]\n\n{imports}\n\n\
             /// Your implementation of the stage.\npub struct Student;\n\n\
             impl {trait_path} for Student {{\n    {signature} {{\n{body}\n    }}\n}}\n",
            n = lab.label(),
            title = lab.title,
            task = lab.task,
            imports = lab.imports,
            trait_path = lab.trait_path,
            signature = lab.signature,
        );
        std::fs::write(root.join("src/lib.rs"), lib)?;
        let list = lab.checks;
        let mut tests = format!(
            "//! One test per law of lab {}: each prints \"passed\", or what failed and a hint.\n\n\
             use dvrlab::labs::{{expect, {list}}};\nuse {}::Student;\n",
            lab.label(),
            lab.crate_name
        );
        for (name, law, _) in &properties {
            tests += &format!(
                "\n/// {law}\n#[test]\nfn {name}() {{\n    expect(&{list}(), &Student, {name:?});\n}}\n"
            );
        }
        std::fs::write(root.join("tests/checks.rs"), tests)?;
        let main = format!(
            "//! Renders Marschner–Lobb 41³ with your stage swapped in, beside the crate's, into\n\
             //! {stem}.png (with `--features viewer` and a display, opens the viewer instead).\n\n\
             use std::sync::Arc;\n\n\
             fn main() -> anyhow::Result<()> {{\n    let stages = dvrlab::labs::Stages {{\n        {stage}: Some(Arc::new({name}::Student)),\n        ..Default::default()\n    }};\n    dvrlab::labs::run_lab({name:?}, stages)\n}}\n",
            name = lab.crate_name,
            stage = lab.stage,
            stem = lab.image_stem(),
        );
        std::fs::write(root.join("src/main.rs"), main)?;
        out.push(root);
    }
    Ok(out)
}

/// The crop box the crop lab's `cargo run` cuts Marschner–Lobb 41³ open with: the upper half
/// (z > 20) removed, so the rings inside show on the cut face.
pub const LAB_CROP: CropBox = CropBox {
    lo: [0, 0, 0],
    hi: [40, 40, 20],
};

/// A lab's `cargo run` (the lab's crate name says which): with the `viewer` feature and a
/// display, the viewer with `stages` swapped in; otherwise Marschner–Lobb 41³ rendered with
/// them beside the crate's own stages (shaded for labs 4 and 5, cut by [`LAB_CROP`] for the
/// crop box), written to `labNN.png` ([`Lab::image_stem`]) with the PSNR between the two
/// printed.
pub fn run_lab(crate_name: &str, stages: Stages) -> anyhow::Result<()> {
    let lab = lab(crate_name).ok_or_else(|| anyhow::anyhow!("no lab {crate_name:?}"))?;
    #[cfg(feature = "viewer")]
    {
        let has_display = std::env::var_os("DISPLAY").is_some()
            || std::env::var_os("WAYLAND_DISPLAY").is_some();
        if has_display {
            return crate::viewer::run_with_stages("marschner-lobb:41", Some(Arc::new(stages)));
        }
    }
    let field = crate::synthetic::marschner_lobb_field(41);
    let lut = crate::classification::preset(crate::classification::DEFAULT_PRESET)
        .expect("the default preset")
        .lut(1024);
    let camera = Camera::default_view(field.grid(), 256, 256);
    let view = LabView {
        step: 0.5,
        shaded: matches!(lab.number, 4 | 5) && !lab.bonus,
        background: Vec3::ZERO,
        crop: (lab.stage == "crop").then_some(LAB_CROP),
    };
    let yours = render_with(&field, &lut, &camera, &view, &stages);
    let theirs = render_with(&field, &lut, &camera, &view, &Stages::default());
    let psnr = yours.psnr(&theirs).unwrap_or(0.0);
    let image = crate::plot::panels(&[
        ("yours".into(), yours.to_rgb8()),
        ("the crate's".into(), theirs.to_rgb8()),
    ]);
    let out = format!("{}.png", lab.image_stem());
    image.save_with_format(&out, image::ImageFormat::Png)?;
    println!("wrote {out}: your stage beside the crate's, PSNR {psnr:.1} dB");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::DEV_PROFILE;

    /// The settings lines (comments and blank lines dropped) of `toml`'s sections whose
    /// header starts with `[profile.dev`.
    fn dev_profile_settings(toml: &str) -> Vec<&str> {
        let mut inside = false;
        let mut lines = Vec::new();
        for line in toml.lines().map(str::trim) {
            if line.starts_with('[') {
                inside = line.starts_with("[profile.dev");
            }
            if inside && !line.is_empty() && !line.starts_with('#') {
                lines.push(line);
            }
        }
        lines
    }

    #[test]
    fn exported_labs_build_with_the_projects_dev_profile() {
        let project = include_str!("../Cargo.toml");
        assert_eq!(
            dev_profile_settings(DEV_PROFILE),
            dev_profile_settings(project)
        );
        assert!(
            !dev_profile_settings(project).is_empty(),
            "Cargo.toml has a [profile.dev]"
        );
    }
}
