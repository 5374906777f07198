//! The labs' checks: they pass on the crate's implementation ([`Reference`]), report a
//! `todo!()` as not implemented, and catch the mistakes students make — each lab is fed at
//! least five typical wrong versions, and for each some check must fail with a diagnosis that
//! names the mistake (the words listed beside it). The exported student crates are checked
//! end to end by `.ci/run` (untouched, solved, and graded by `dvrlab lab grade`).

use dvrlab::camera::Ray;
use dvrlab::compositing::Accumulator;
use dvrlab::gradient::{GridSpacing, ZERO_GRADIENT, ZERO_GRADIENT_FLOOR};
use dvrlab::illumination::{Phong, PhongTerms};
use dvrlab::integral::{Emission, Medium, Rule};
use dvrlab::labs::*;
use glam::{Vec3, Vec4};
use std::sync::Arc;

// ---- The harness of this file -------------------------------------------------------------

/// A typical mistake: what it is, the words its diagnosis must contain, and the wrong version.
struct Mistake<T: ?Sized> {
    what: &'static str,
    words: &'static [&'static str],
    imp: Box<T>,
}

fn mistake<T: ?Sized>(
    what: &'static str,
    words: &'static [&'static str],
    imp: Box<T>,
) -> Mistake<T> {
    Mistake { what, words, imp }
}

/// Every mistake fails some check, and the diagnoses of its failed checks, together, contain
/// every one of its words.
fn all_caught<T: ?Sized>(properties: Vec<Property<T>>, mistakes: Vec<Mistake<T>>) {
    assert!(mistakes.len() >= 5, "at least five mistakes per lab");
    let mut problems = Vec::new();
    for m in &mistakes {
        let results = check_all(&properties, &*m.imp);
        let reports: Vec<String> = results
            .iter()
            .filter(|r| matches!(r.outcome, Outcome::Failed(_)))
            .map(|r| r.report(Some("src/lib.rs, Student")))
            .collect();
        println!("== {}\n{}\n", m.what, reports.join("\n"));
        if reports.is_empty() {
            problems.push(format!("{}: passed every check", m.what));
            continue;
        }
        let all = reports.join("\n");
        let missing: Vec<&&str> = m.words.iter().filter(|w| !all.contains(**w)).collect();
        if !missing.is_empty() {
            problems.push(format!("{}: no diagnosis says {missing:?}", m.what));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

fn all_pass<T: ?Sized>(properties: Vec<Property<T>>, imp: &T) {
    let results = check_all(&properties, imp);
    for r in &results {
        assert_eq!(r.outcome, Outcome::Passed, "{r}");
    }
    assert!(results.len() >= 3);
}

/// Every check passes on the crate's own implementation of every stage.
#[test]
fn the_crate_passes_every_lab() {
    all_pass(integral_properties(), &Reference);
    all_pass(lookup_properties(), &Reference);
    all_pass(trilinear_properties(), &Reference);
    all_pass(normal_properties(), &Reference);
    all_pass(phong_properties(), &Reference);
    all_pass(compositing_properties(), &Reference);
    all_pass(crop_properties(), &Reference);
}

// ---- Lab 1 ----------------------------------------------------------------------------------

type IntegrateFn = fn(&dyn Medium, f64, usize, Rule, Emission) -> f64;
struct Integrate(IntegrateFn);
impl RiemannSum for Integrate {
    fn integrate(&self, m: &dyn Medium, i0: f64, n: usize, rule: Rule, e: Emission) -> f64 {
        (self.0)(m, i0, n, rule, e)
    }
}

/// The recursion with a student's terms and step.
fn recursion(
    m: &dyn Medium,
    i0: f64,
    n: usize,
    fraction: f64,
    terms: impl Fn(f64, f64, f64) -> (f64, f64),
    step: impl Fn(f64, f64, f64) -> f64,
) -> f64 {
    let dx = m.length() / n as f64;
    (0..n).fold(i0, |i, seg| {
        let s = (seg as f64 + fraction) * dx;
        let (t, c) = terms(m.k(s), m.q(s), dx);
        step(i, t, c)
    })
}

/// The right terms (Tᵢ, cᵢ) of a segment, for the mistakes to get wrong one at a time.
fn terms(e: Emission, k: f64, q: f64, dx: f64) -> (f64, f64) {
    let t = (-k * dx).exp();
    match e {
        Emission::Riemann => (t, q * dx),
        Emission::Segment if k * dx > 1e-12 => (t, q * -(-k * dx).exp_m1() / k),
        Emission::Segment => (t, q * dx),
    }
}

/// The segment form without its k → 0 limit.
fn segment_no_limit(k: f64, q: f64, dx: f64) -> (f64, f64) {
    let t = (-k * dx).exp();
    (t, q * (1.0 - t) / k)
}

#[test]
fn lab1_catches_the_typical_mistakes() {
    all_caught(
        integral_properties(),
        vec![
            mistake(
                "c added before attenuating, I ← (I + c)·T",
                &["before attenuating"],
                Box::new(Integrate(|m, i0, n, r, e| {
                    recursion(
                        m,
                        i0,
                        n,
                        r.s_fraction(),
                        |k, q, d| terms(e, k, q, d),
                        |i, t, c| (i + c) * t,
                    )
                })),
            ),
            mistake(
                "no attenuation, I ← I + c",
                &["nothing is attenuated"],
                Box::new(Integrate(|m, i0, n, r, e| {
                    recursion(
                        m,
                        i0,
                        n,
                        r.s_fraction(),
                        |k, q, d| terms(e, k, q, d),
                        |i, _, c| i + c,
                    )
                })),
            ),
            mistake(
                "T = 1 − kΔx",
                &["1 − kΔx"],
                Box::new(Integrate(|m, i0, n, r, e| {
                    recursion(
                        m,
                        i0,
                        n,
                        r.s_fraction(),
                        |k, q, d| (1.0 - k * d, terms(e, k, q, d).1),
                        |i, t, c| i * t + c,
                    )
                })),
            ),
            mistake(
                "the segment form taken to be q·Δx",
                &["segment form", "q·Δx"],
                Box::new(Integrate(|m, i0, n, r, _| {
                    recursion(
                        m,
                        i0,
                        n,
                        r.s_fraction(),
                        |k, q, d| terms(Emission::Riemann, k, q, d),
                        |i, t, c| i * t + c,
                    )
                })),
            ),
            mistake(
                "the rule's offset read along s: left samples the end farthest from the eye",
                &["rule samples"],
                Box::new(Integrate(|m, i0, n, r, e| {
                    recursion(
                        m,
                        i0,
                        n,
                        r.offset(),
                        |k, q, d| terms(e, k, q, d),
                        |i, t, c| i * t + c,
                    )
                })),
            ),
            mistake(
                "computed in f32",
                &["f64"],
                Box::new(Integrate(|m, i0, n, r, e| {
                    let dx = (m.length() / n as f64) as f32;
                    (0..n).fold(i0 as f32, |i, seg| {
                        let s = (seg as f64 + r.s_fraction()) * dx as f64;
                        let (k, q) = (m.k(s) as f32, m.q(s) as f32);
                        let t = (-k * dx).exp();
                        let c = match e {
                            Emission::Riemann => q * dx,
                            Emission::Segment if k > 0.0 => q * (1.0 - t) / k,
                            Emission::Segment => q * dx,
                        };
                        i * t + c
                    }) as f64
                })),
            ),
            mistake(
                "the segment form with no limit at k = 0",
                &["k → 0"],
                Box::new(Integrate(|m, i0, n, r, e| {
                    let terms = move |k, q, d| match e {
                        Emission::Riemann => terms(e, k, q, d),
                        Emission::Segment => segment_no_limit(k, q, d),
                    };
                    recursion(m, i0, n, r.s_fraction(), terms, |i, t, c| i * t + c)
                })),
            ),
        ],
    );
}

// ---- Lab 2 ----------------------------------------------------------------------------------

struct Lookup(fn(&[Vec4], f32) -> Vec4);
impl TfLookup for Lookup {
    fn lut_lookup(&self, table: &[Vec4], s: f32) -> Vec4 {
        (self.0)(table, s)
    }
}

#[test]
fn lab2_catches_the_typical_mistakes() {
    all_caught(
        lookup_properties(),
        vec![
            mistake(
                "the nearest entry",
                &["nearest entry"],
                Box::new(Lookup(|t, s| {
                    if s.is_nan() {
                        return Vec4::ZERO;
                    }
                    t[(s.clamp(0.0, 1.0) * (t.len() - 1) as f32).round() as usize]
                })),
            ),
            mistake(
                "the entry below, unweighted",
                &["entry below"],
                Box::new(Lookup(|t, s| {
                    if s.is_nan() {
                        return Vec4::ZERO;
                    }
                    t[((s.clamp(0.0, 1.0) * (t.len() - 1) as f32) as usize).min(t.len() - 1)]
                })),
            ),
            mistake(
                "weights reversed",
                &["weights are reversed"],
                Box::new(Lookup(|t, s| {
                    if s.is_nan() {
                        return Vec4::ZERO;
                    }
                    let x = s.clamp(0.0, 1.0) * (t.len() - 1) as f32;
                    let i = (x as usize).min(t.len() - 2);
                    t[i].lerp(t[i + 1], 1.0 - (x - i as f32))
                })),
            ),
            mistake(
                "s scaled by n",
                &["scale s by n"],
                Box::new(Lookup(|t, s| {
                    if s.is_nan() {
                        return Vec4::ZERO;
                    }
                    let x = s.clamp(0.0, 1.0) * t.len() as f32;
                    let i = (x as usize).min(t.len() - 2);
                    t[i].lerp(t[i + 1], (x - i as f32).min(1.0))
                })),
            ),
            mistake(
                "no clamp: s outside [0, 1] reads past the table",
                &["clamp s to [0, 1]"],
                Box::new(Lookup(|t, s| {
                    if s.is_nan() {
                        return Vec4::ZERO;
                    }
                    let x = s * (t.len() - 1) as f32;
                    let i = (x.max(0.0) as usize).min(t.len() - 2);
                    t[i].lerp(t[i + 1], x - i as f32)
                })),
            ),
            mistake(
                "NaN not tested: it reads entry 0",
                &["NaN", "is_nan"],
                Box::new(Lookup(|t, s| {
                    let x = s.clamp(0.0, 1.0) * (t.len() - 1) as f32;
                    let i = (x as usize).min(t.len() - 2);
                    let f = x - i as f32;
                    t[i].lerp(t[i + 1], if f.is_nan() { 0.0 } else { f })
                })),
            ),
        ],
    );
}

// ---- Lab 3 ----------------------------------------------------------------------------------

struct Tri(fn(&[f32; 8], Vec3) -> f32);
impl Trilinear for Tri {
    fn trilinear(&self, c: &[f32; 8], f: Vec3) -> f32 {
        (self.0)(c, f)
    }
}

fn tri(c: &[f32; 8], f: Vec3) -> f32 {
    dvrlab::reconstruction::trilinear(c, f)
}

#[test]
fn lab3_catches_the_typical_mistakes() {
    all_caught(
        trilinear_properties(),
        vec![
            mistake(
                "y and z weights swapped",
                &["y and z are swapped"],
                Box::new(Tri(|c, f| tri(c, Vec3::new(f.x, f.z, f.y)))),
            ),
            mistake(
                "every weight 1 − f",
                &["opposite corner"],
                Box::new(Tri(|c, f| tri(c, Vec3::ONE - f))),
            ),
            mistake(
                "the x weight 1 − f.x",
                &["x weight is 1 − f.x"],
                Box::new(Tri(|c, f| tri(c, Vec3::new(1.0 - f.x, f.y, f.z)))),
            ),
            mistake(
                "the nearest corner",
                &["nearest-neighbour"],
                Box::new(Tri(|c, f| tri(c, f.round()))),
            ),
            mistake(
                "the mean of the corners away from them",
                &["mean of the corners"],
                Box::new(Tri(|c, f| {
                    if f.cmpeq(f.round()).all() {
                        tri(c, f)
                    } else {
                        c.iter().sum::<f32>() / 8.0
                    }
                })),
            ),
            mistake(
                "weights that do not sum to 1 (a + t·b)",
                &["extrapolates"],
                Box::new(Tri(|c, f| {
                    let l = |a: f32, b: f32, t: f32| a + t * b;
                    let x0 = l(c[0], c[1], f.x);
                    let x1 = l(c[2], c[3], f.x);
                    let x2 = l(c[4], c[5], f.x);
                    let x3 = l(c[6], c[7], f.x);
                    l(l(x0, x1, f.y), l(x2, x3, f.y), f.z)
                })),
            ),
        ],
    );
}

// ---- Lab 4 ----------------------------------------------------------------------------------

type NormalFn = fn(&dyn Fn(Vec3) -> f32, Vec3, f32, &GridSpacing) -> Option<Vec3>;
struct Normal(NormalFn);
impl CentralNormal for Normal {
    fn central_normal(
        &self,
        s: &dyn Fn(Vec3) -> f32,
        p: Vec3,
        h: f32,
        grid: &GridSpacing,
    ) -> Option<Vec3> {
        (self.0)(s, p, h, grid)
    }
}

/// Each axis's difference s(p + h·eₐ) − s(p − h·eₐ), raw.
fn raw(s: &dyn Fn(Vec3) -> f32, p: Vec3, h: f32) -> Vec3 {
    let d = |a: Vec3| s(p + a * h) - s(p - a * h);
    Vec3::new(d(Vec3::X), d(Vec3::Y), d(Vec3::Z))
}

/// ∇s in s per world unit by central differences.
fn central(s: &dyn Fn(Vec3) -> f32, p: Vec3, h: f32, grid: &GridSpacing) -> Vec3 {
    raw(s, p, h) / (2.0 * h * grid.spacing)
}

/// The specified guard in s per Δ₀.
fn per_delta0(grid: &GridSpacing) -> f32 {
    match grid.step {
        Some(q) => (0.25 * q / grid.spacing.max_element() * grid.delta0)
            .clamp(ZERO_GRADIENT_FLOOR, ZERO_GRADIENT),
        None => ZERO_GRADIENT,
    }
}

/// The right guard on `g`, then g/‖g‖.
fn guarded(g: Vec3, grid: &GridSpacing) -> Option<Vec3> {
    let len = g.length();
    (len.is_finite() && len * grid.delta0 > per_delta0(grid)).then(|| g / len)
}

#[test]
fn lab4_catches_the_typical_mistakes() {
    all_caught(
        normal_properties(),
        vec![
            mistake(
                "the central difference divided by h, not 2h",
                &["2h"],
                Box::new(Normal(|s, p, h, g| guarded(2.0 * central(s, p, h, g), g))),
            ),
            mistake(
                "a guard testing == 0.0",
                &["`== 0.0`"],
                Box::new(Normal(|s, p, h, g| {
                    let v = central(s, p, h, g);
                    (v.length() != 0.0).then(|| v / v.length())
                })),
            ),
            mistake(
                "a guard that ignores Δ₀",
                &["ignores Δ₀"],
                Box::new(Normal(|s, p, h, g| {
                    let v = central(s, p, h, g);
                    let len = v.length();
                    (len.is_finite() && len > per_delta0(g)).then(|| v / len)
                })),
            ),
            mistake(
                "a guard that divides by Δ₀",
                &["divides by Δ₀"],
                Box::new(Normal(|s, p, h, g| {
                    let v = central(s, p, h, g);
                    let len = v.length();
                    (len.is_finite() && len / g.delta0 > per_delta0(g)).then(|| v / len)
                })),
            ),
            mistake(
                "a guard with no NaN test (len <= guard is None)",
                &["NaN"],
                Box::new(Normal(|s, p, h, g| {
                    let v = central(s, p, h, g);
                    let len = v.length();
                    if len * g.delta0 <= per_delta0(g) {
                        None
                    } else {
                        Some(v / len)
                    }
                })),
            ),
            mistake(
                "a guard on the raw differences",
                &["before they are divided"],
                Box::new(Normal(|s, p, h, g| {
                    let d = raw(s, p, h);
                    let len = d.length();
                    (len.is_finite() && len * g.delta0 > per_delta0(g))
                        .then(|| central(s, p, h, g).normalize())
                })),
            ),
            mistake(
                "a threshold 400 times the specified one",
                &["higher than the guard"],
                Box::new(Normal(|s, p, h, g| {
                    let v = central(s, p, h, g);
                    let len = v.length();
                    (len.is_finite() && len * g.delta0 > 400.0 * per_delta0(g)).then(|| v / len)
                })),
            ),
            mistake(
                "the spacing ignored (a gradient per voxel)",
                &["per voxel"],
                Box::new(Normal(|s, p, h, g| guarded(raw(s, p, h) / (2.0 * h), g))),
            ),
            mistake(
                "forward differences",
                &["first order"],
                Box::new(Normal(|s, p, h, g| {
                    let d = |a: Vec3| s(p + a * h) - s(p);
                    let v = Vec3::new(d(Vec3::X), d(Vec3::Y), d(Vec3::Z)) / (h * g.spacing);
                    guarded(v, g)
                })),
            ),
            mistake(
                "the float guard on integer data too",
                &["integer data"],
                Box::new(Normal(|s, p, h, g| {
                    let v = central(s, p, h, g);
                    let len = v.length();
                    (len.is_finite() && len * g.delta0 > ZERO_GRADIENT).then(|| v / len)
                })),
            ),
            mistake(
                "the difference the wrong way round",
                &["opposite way"],
                Box::new(Normal(|s, p, h, g| guarded(-central(s, p, h, g), g))),
            ),
            mistake(
                "the gradient not normalised",
                &["unit length"],
                Box::new(Normal(|s, p, h, g| {
                    let v = central(s, p, h, g);
                    guarded(v, g).map(|_| v)
                })),
            ),
        ],
    );
}

// ---- Lab 5 ----------------------------------------------------------------------------------

struct Shade(fn(&Phong, Vec3, Vec3, Vec3) -> PhongTerms);
impl PhongShading for Shade {
    fn phong_terms(&self, p: &Phong, n: Vec3, l: Vec3, v: Vec3) -> PhongTerms {
        (self.0)(p, n, l, v)
    }
}

/// Phong with a student's choices: `ambient`, the reflection `r` of L about N, whether N·L
/// is clamped (`clamp`), whether the specular term is dropped where N·L ≤ 0 (`gate`),
/// whether vectors are normalised and two-sided honoured.
struct Choices {
    ambient: fn(&Phong) -> f32,
    reflect: fn(Vec3, Vec3) -> Vec3,
    diffuse_has_cos: bool,
    clamp: bool,
    gate: bool,
    normalise: bool,
    two_sided: bool,
}

const RIGHT: Choices = Choices {
    ambient: |p| p.i_a * p.k_d,
    reflect: |n, l| 2.0 * n.dot(l) * n - l,
    diffuse_has_cos: true,
    clamp: true,
    gate: true,
    normalise: true,
    two_sided: true,
};

fn shade(c: &Choices, p: &Phong, n: Vec3, l: Vec3, v: Vec3) -> PhongTerms {
    let ambient = (c.ambient)(p);
    let unit = |x: Vec3| {
        if c.normalise {
            x.normalize_or_zero()
        } else {
            x
        }
    };
    let (mut n, l, v) = (unit(n), unit(l), unit(v));
    if c.two_sided && p.two_sided && n.dot(v) < 0.0 {
        n = -n;
    }
    let mut cos = n.dot(l);
    if c.clamp {
        cos = cos.max(0.0);
    }
    if c.gate && cos <= 0.0 {
        return PhongTerms {
            ambient,
            diffuse: 0.0,
            specular: 0.0,
        };
    }
    let r = (c.reflect)(n, l);
    PhongTerms {
        ambient,
        diffuse: p.i_p * p.k_d * if c.diffuse_has_cos { cos } else { 1.0 },
        specular: p.i_p * p.k_s * r.dot(v).max(0.0).powf(p.n),
    }
}

#[test]
fn lab5_catches_the_typical_mistakes() {
    all_caught(
        phong_properties(),
        vec![
            mistake(
                "ambient I_a alone",
                &["I_a alone"],
                Box::new(Shade(|p, n, l, v| {
                    shade(
                        &Choices {
                            ambient: |p| p.i_a,
                            ..RIGHT
                        },
                        p,
                        n,
                        l,
                        v,
                    )
                })),
            ),
            mistake(
                "diffuse without N·L",
                &["lacks N·L"],
                Box::new(Shade(|p, n, l, v| {
                    shade(
                        &Choices {
                            diffuse_has_cos: false,
                            ..RIGHT
                        },
                        p,
                        n,
                        l,
                        v,
                    )
                })),
            ),
            mistake(
                "R = L − 2(N·L)N",
                &["L − 2(N·L)N"],
                Box::new(Shade(|p, n, l, v| {
                    shade(
                        &Choices {
                            reflect: |n, l| l - 2.0 * n.dot(l) * n,
                            ..RIGHT
                        },
                        p,
                        n,
                        l,
                        v,
                    )
                })),
            ),
            mistake(
                "N·L not clamped",
                &["negative"],
                Box::new(Shade(|p, n, l, v| {
                    shade(
                        &Choices {
                            clamp: false,
                            gate: false,
                            ..RIGHT
                        },
                        p,
                        n,
                        l,
                        v,
                    )
                })),
            ),
            mistake(
                "a highlight from behind",
                &["from behind"],
                Box::new(Shade(|p, n, l, v| {
                    shade(
                        &Choices {
                            gate: false,
                            ..RIGHT
                        },
                        p,
                        n,
                        l,
                        v,
                    )
                })),
            ),
            mistake(
                "vectors not normalised",
                &["normalise"],
                Box::new(Shade(|p, n, l, v| {
                    shade(
                        &Choices {
                            normalise: false,
                            ..RIGHT
                        },
                        p,
                        n,
                        l,
                        v,
                    )
                })),
            ),
            mistake(
                "two-sided ignored",
                &["two-sided"],
                Box::new(Shade(|p, n, l, v| {
                    shade(
                        &Choices {
                            two_sided: false,
                            ..RIGHT
                        },
                        p,
                        n,
                        l,
                        v,
                    )
                })),
            ),
        ],
    );
}

// ---- Lab 6 ----------------------------------------------------------------------------------

struct Step(fn(&mut Accumulator, Vec3, f32));
impl FrontToBack for Step {
    fn front_to_back(&self, acc: &mut Accumulator, c: Vec3, alpha: f32) {
        (self.0)(acc, c, alpha)
    }
}

#[test]
fn lab6_catches_the_typical_mistakes() {
    all_caught(
        compositing_properties(),
        vec![
            mistake(
                "A updated before it weights the colour",
                &["after A was updated"],
                Box::new(Step(|acc, c, a| {
                    acc.a += (1.0 - acc.a) * a;
                    acc.c += (1.0 - acc.a) * c;
                })),
            ),
            mistake(
                "the colour added unweighted",
                &["added unweighted"],
                Box::new(Step(|acc, c, a| {
                    acc.c += c;
                    acc.a += (1.0 - acc.a) * a;
                })),
            ),
            mistake(
                "the colour premultiplied twice",
                &["multiplied by α again"],
                Box::new(Step(|acc, c, a| {
                    let t = 1.0 - acc.a;
                    acc.c += t * a * c;
                    acc.a += t * a;
                })),
            ),
            mistake(
                "A ← A + α",
                &["adds α unweighted"],
                Box::new(Step(|acc, c, a| {
                    acc.c += (1.0 - acc.a) * c;
                    acc.a += a;
                })),
            ),
            mistake(
                "back to front: the new segment laid over",
                &["back to front"],
                Box::new(Step(|acc, c, a| {
                    acc.c = c + (1.0 - a) * acc.c;
                    acc.a += (1.0 - acc.a) * a;
                })),
            ),
            mistake(
                "A never updated",
                &["never changes"],
                Box::new(Step(|acc, c, _| {
                    acc.c += (1.0 - acc.a) * c;
                })),
            ),
        ],
    );
}

// ---- Lab 6's bonus --------------------------------------------------------------------------

type CropFn = fn(&Ray, Vec3, Vec3, f32, f32) -> Option<(f32, f32)>;
struct Crop(CropFn);
impl CropRay for Crop {
    fn crop_interval(
        &self,
        r: &Ray,
        lo: Vec3,
        hi: Vec3,
        t0: f32,
        t1: f32,
    ) -> Option<(f32, f32)> {
        (self.0)(r, lo, hi, t0, t1)
    }
}

/// The interval `t` folded with each non-parallel axis's crossings, nearer first, by `keep`
/// (parallel axes skipped, whatever the origin).
fn slabs(
    r: &Ray,
    lo: Vec3,
    hi: Vec3,
    t: (f32, f32),
    keep: impl Fn((f32, f32), (f32, f32)) -> (f32, f32),
) -> (f32, f32) {
    (0..3).filter(|&a| r.dir[a] != 0.0).fold(t, |t, a| {
        let (ta, tb) = (
            (lo[a] - r.origin[a]) / r.dir[a],
            (hi[a] - r.origin[a]) / r.dir[a],
        );
        keep(t, (ta.min(tb), ta.max(tb)))
    })
}

/// The two crossings never ordered: a negative direction component enters at hi.
fn unordered(r: &Ray, lo: Vec3, hi: Vec3, t0: f32, t1: f32) -> Option<(f32, f32)> {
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

#[test]
fn lab6b_catches_the_typical_mistakes() {
    all_caught(
        crop_properties(),
        vec![
            mistake(
                "the crossings not ordered",
                &["nearer first"],
                Box::new(Crop(unordered)),
            ),
            mistake(
                "the interval started from 0 and infinity",
                &["t0 and t1 you are given"],
                Box::new(Crop(|r, lo, hi, _, _| {
                    Reference.crop_interval(r, lo, hi, 0.0, f32::INFINITY)
                })),
            ),
            mistake(
                "a ray parallel to a face taken for a miss",
                &["parallel"],
                Box::new(Crop(|r, lo, hi, t0, t1| {
                    if r.dir.to_array().contains(&0.0) {
                        return None;
                    }
                    Reference.crop_interval(r, lo, hi, t0, t1)
                })),
            ),
            mistake(
                "a NaN from 0·∞ on a face",
                &["NaN"],
                Box::new(Crop(|r, lo, hi, t0, t1| {
                    let (mut t0, mut t1) = (t0, t1);
                    for a in 0..3 {
                        let inv = 1.0 / r.dir[a];
                        let (ta, tb) =
                            ((lo[a] - r.origin[a]) * inv, (hi[a] - r.origin[a]) * inv);
                        let (near, far) = if ta > tb { (tb, ta) } else { (ta, tb) };
                        t0 = if t0 >= near { t0 } else { near };
                        t1 = if t1 <= far { t1 } else { far };
                    }
                    if t0 > t1 { None } else { Some((t0, t1)) }
                })),
            ),
            mistake(
                "an empty interval kept",
                &["answer None"],
                Box::new(Crop(|r, lo, hi, t0, t1| {
                    let (t0, t1) = slabs(r, lo, hi, (t0, t1), |(t0, t1), (ta, tb)| {
                        (t0.max(ta), t1.min(tb))
                    });
                    Some((t0, t1))
                })),
            ),
            mistake(
                "min and max swapped: the interval grows",
                &["largest entry and the smallest exit"],
                Box::new(Crop(|r, lo, hi, t0, t1| {
                    let (t0, t1) = slabs(r, lo, hi, (t0, t1), |(t0, t1), (ta, tb)| {
                        (t0.min(ta), t1.max(tb))
                    });
                    (t0 <= t1).then_some((t0, t1))
                })),
            ),
        ],
    );
}

// ---- Reports, the renderer, the export -------------------------------------------------------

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
        assert_eq!(r.outcome, Outcome::NotImplemented, "{r}");
        assert!(r.report(None).starts_with("not implemented: "));
    }
}

/// A failure is one block: the check's line, the student's file and function, the diagnosis
/// with *yours* and *expected*; a panic in the student's code is part of it, not a crash.
#[test]
fn a_failure_is_one_block_naming_the_students_code() {
    let r = check_one(
        &compositing_properties()[0],
        &Step(|acc, c, _| acc.c += c) as &dyn FrontToBack,
    );
    let report = r.report(Some("src/lib.rs, Student::front_to_back"));
    let lines: Vec<&str> = report.lines().collect();
    assert!(
        lines[0].starts_with("FAILED: one_step_from_half_opacity — "),
        "{report}"
    );
    assert_eq!(lines[1], "  in src/lib.rs, Student::front_to_back");
    assert!(
        report.contains("yours") && report.contains("expected"),
        "{report}"
    );
    assert_eq!(report.matches("FAILED").count(), 1, "{report}");
    let panics = Lookup(|t, s| t[(s * 100.0) as usize]);
    let r = check_one(&lookup_properties()[0], &panics as &dyn TfLookup);
    let why = r.diagnosis().expect("a failure");
    assert!(
        why.contains("your code panicked: index out of bounds"),
        "{why}"
    );
    assert!(!why.contains("RUST_BACKTRACE"), "{why}");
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
    let by_reference = render_lab(&field, &lut, &cam, &view, &reference);
    assert_eq!(by_reference.image, plain);
    assert!(by_reference.guard_disagrees.iter().all(|d| !d));
    assert!(
        plain.pixels.iter().any(|p| p.max_element() > 0.2),
        "a black image"
    );
    // A guard 400 times too high disagrees with the crate's on some pixels.
    let high = Stages {
        normal: Some(Arc::new(Normal(|s, p, h, g| {
            let v = central(s, p, h, g);
            (v.length() * g.delta0 > 1e4 * per_delta0(g)).then(|| v.normalize())
        }))),
        ..Default::default()
    };
    let by_high = render_lab(&field, &lut, &cam, &view, &high);
    assert!(by_high.guard_disagrees.iter().any(|d| *d));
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
        trilinear: Some(Arc::new(Tri(|c, f| tri(c, Vec3::new(f.x, f.z, f.y))))),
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
        &with(Arc::new(Crop(unordered))),
    );
    assert_ne!(cut_unordered, cut);
}

/// `export` writes one crate per lab: a manifest with the path dependency and the checks'
/// own harness, the student's bare `todo!()` (no hints: they come with the failing check),
/// a README with the task, the maths and the chapter, the checks and a main; with
/// solutions, the crate's body.
#[test]
fn export_writes_the_student_crates() {
    let dir = tempfile::tempdir().unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let labs = export(dir.path(), root, None, false).unwrap();
    assert_eq!(labs.len(), LABS.len());
    for (path, lab) in labs.iter().zip(&LABS) {
        let lib = std::fs::read_to_string(path.join("src/lib.rs")).unwrap();
        assert!(
            lib.contains(&format!("todo!(\"lab {}", lab.label())),
            "{lib}"
        );
        assert_eq!(lib.matches("todo!(").count(), 1, "{lib}");
        assert!(!lib.contains("Hint") && !lib.contains("// -"), "{lib}");
        assert!(lib.contains(lab.trait_path));
        let signature = lab.signature().expect("the trait declares the method");
        let balanced = |open: char, close: char| {
            signature.matches(open).count() == signature.matches(close).count()
        };
        assert!(
            signature.starts_with(&format!("fn {}(", lab.method))
                && balanced('(', ')')
                && balanced('[', ']')
                && lib.contains(&format!("{signature} {{")),
            "{signature}\n{lib}"
        );
        let checks = std::fs::read_to_string(path.join("tests/checks.rs")).unwrap();
        assert!(
            checks.contains(&format!("run_checks({:?}", lab.crate_name)),
            "{checks}"
        );
        for (name, _) in property_names(lab) {
            assert!(checks.contains(&format!("`{name}`")), "{name}");
        }
        let manifest = std::fs::read_to_string(path.join("Cargo.toml")).unwrap();
        assert!(manifest.contains("dvrlab = { path ="), "{manifest}");
        assert!(manifest.contains("harness = false"), "{manifest}");
        let readme = std::fs::read_to_string(path.join("README.md")).unwrap();
        for part in [
            lab.task,
            lab.maths,
            lab.chapter,
            lab.picture,
            "cargo test",
            "cargo run",
        ] {
            assert!(
                readme.contains(part),
                "{}: {part:?} not in\n{readme}",
                lab.crate_name
            );
        }
        assert!(
            root.join("book/src").join(lab.chapter).is_file(),
            "{}: no chapter {}",
            lab.crate_name,
            lab.chapter
        );
        assert!(path.join("Cargo.lock").is_file() && path.join("src/main.rs").is_file());
    }
    let solved = export(&dir.path().join("solved"), root, None, true).unwrap();
    let lib = std::fs::read_to_string(solved[2].join("src/lib.rs")).unwrap();
    assert!(
        !lib.contains("todo!(")
            && lib.contains("lerp(c0, c1, f.z)")
            && lib.contains("use dvrlab::reconstruction::lerp;"),
        "{lib}"
    );
}
