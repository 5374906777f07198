//! Lab 4: normals by central differences, with the zero-gradient guard.
//!
//! Most guard mistakes leave every normal's direction right and move only the threshold, so
//! the checks measure the student's threshold: on linear fields of growing gradient they
//! find by bisection the smallest ‖∇s‖ that gets a normal, in units of the specified guard,
//! and read the mistake off how that number moves with h, Δ₀ and the data's step.

use crate::gradient::{self, GridSpacing, ZERO_GRADIENT, ZERO_GRADIENT_FLOOR};
use crate::labs::check::{Lab, Property, Reference, call, cases, fail, num, vec3};
use glam::Vec3;
use proptest::prelude::*;

/// Lab 4: normals by central differences, with the zero-gradient guard (f32 by design: the
/// renderer's samples and normals are f32).
pub trait CentralNormal {
    /// The unit normal ∇s/‖∇s‖ of `sample` (the field in voxel coordinates) at voxel
    /// position `p`, by central differences with a step of `h` voxels on the grid `grid`,
    /// with ∇s in s per world unit; `None` where ‖∇s‖ is at or below the grid's guard, or not
    /// finite.
    fn central_normal(
        &self,
        sample: &dyn Fn(Vec3) -> f32,
        p: Vec3,
        h: f32,
        grid: &GridSpacing,
    ) -> Option<Vec3>;
}

impl CentralNormal for Reference {
    fn central_normal(
        &self,
        sample: &dyn Fn(Vec3) -> f32,
        p: Vec3,
        h: f32,
        grid: &GridSpacing,
    ) -> Option<Vec3> {
        gradient::central_normal(sample, p, h, grid)
    }
}

/// The lab.
pub const LAB: Lab = Lab {
    number: 4,
    bonus: false,
    crate_name: "lab04_normals",
    title: "Normals by central differences, with the zero-gradient guard",
    task: "Write `central_normal`: the unit normal N = ∇s/‖∇s‖ of the field `sample` at the \
           voxel position `p`, with ∇s estimated by central differences `h` voxels either side \
           along each axis and measured in s per world unit on the grid `grid` (its spacing, \
           its reference length Δ₀ and, for integer data, the step between stored values). \
           Where the gradient is too small to have a direction, or is not a number, there is \
           no normal: return `None`. f32 by design, as the renderer is.",
    maths: "A central difference along axis a is (s(p + h·eₐ) − s(p − h·eₐ)) over the distance \
            between the two points, in world units. The guard, in s per Δ₀: ‖∇s‖·Δ₀ ≤ \
            ZERO_GRADIENT has no normal for float data. Integer data store values one step q \
            apart; one step across a central difference along the widest spacing h_max is the \
            faintest real gradient, q/(2·h_max), and their guard is half of it, clamped to \
            [ZERO_GRADIENT_FLOOR, ZERO_GRADIENT] per Δ₀: a change of one stored value always has \
            a normal, and rounding noise never does. Why does the guard need Δ₀ at all, and \
            what does a NaN sample do to ‖∇s‖ and to a comparison with it?",
    chapter: "04-normals.md",
    picture: "An 8-bit ball (a flat core, a sloping shell, flat surroundings) shaded with your \
              normals beside the crate's, and a map of the pixels where the two disagree on \
              whether a sample has a normal (the guard's pixels, in red), with the PSNR between \
              the two images: 60 dB or more, and no red pixel, counts as the same.",
    trait_path: "dvrlab::labs::CentralNormal",
    method: "central_normal",
    imports: "use dvrlab::gradient::{GridSpacing, ZERO_GRADIENT, ZERO_GRADIENT_FLOOR};\nuse glam::Vec3;",
    solution_imports: "",
    source: ("src/lessons/l04_normals/mod.rs", "lab_normal"),
    stage: "normal",
    checks: "normal_properties",
    shader: None,
};

/// A probe point inside no particular cell, in voxels.
const P: Vec3 = Vec3::new(1.3, 0.7, 2.1);

/// Whether the student gives a finite normal on the linear field of gradient `u` times the
/// grid's guard along `dir` (world), at step `h`.
fn has_normal(
    imp: &dyn CentralNormal,
    grid: &GridSpacing,
    h: f32,
    dir: Vec3,
    u: f64,
) -> Result<bool, String> {
    let w = dir.normalize() * (u * grid.guard() as f64) as f32;
    let spacing = grid.spacing;
    // No constant term: s stays small, so f32 resolves its differences at any gradient.
    let s = move |p: Vec3| w.dot(p * spacing);
    let n = call(|| imp.central_normal(&s, P, h, grid))?;
    Ok(n.is_some_and(|n| n.is_finite()))
}

/// The student's threshold on `grid` at step `h` along `dir`, in units of the grid's
/// specified guard: the smallest gradient that gets a normal, found by bisection between
/// 10⁻⁴ and 10⁴ guards (0 where even 10⁻⁴ has one, infinity where 10⁴ has none).
fn threshold(
    imp: &dyn CentralNormal,
    grid: &GridSpacing,
    h: f32,
    dir: Vec3,
) -> Result<f64, String> {
    let (mut lo, mut hi) = (1e-4f64, 1e4f64);
    if has_normal(imp, grid, h, dir, lo)? {
        return Ok(0.0);
    }
    if !has_normal(imp, grid, h, dir, hi)? {
        return Ok(f64::INFINITY);
    }
    for _ in 0..60 {
        let mid = (lo * hi).sqrt();
        if has_normal(imp, grid, h, dir, mid)? {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(hi)
}

/// Whether a measured threshold is the expected one: bisection ends within 10⁻⁶, and f32
/// differences of a linear field round by a few ulps, so 1 % is wide and still tells 0.5
/// (a gradient twice too large) apart.
fn is_one(t: f64) -> bool {
    (t - 1.0).abs() < 0.01
}

fn about(t: f64, want: f64) -> bool {
    (t / want - 1.0).abs() < 0.05
}

/// A float grid with unit spacing and Δ₀ = 1.
fn unit_grid() -> GridSpacing {
    GridSpacing {
        spacing: Vec3::ONE,
        delta0: 1.0,
        step: None,
    }
}

/// What a threshold `t` times the specified one says, for the guard `guard_name`.
fn constant_threshold(t: f64) -> &'static str {
    if t == 0.0 {
        "yours gives a normal to every gradient, even 10⁻⁴ of the guard: is your guard `== 0.0`? Rounding noise is never exactly zero, and it points anywhere"
    } else if about(t, 0.5) {
        "your gradient is twice the true one: the two points of a central difference are 2h apart, so divide by 2h, not h"
    } else if about(t, 2.0) {
        "your gradient is half the true one: the two points of a central difference are 2h apart"
    } else if t.is_infinite() {
        "yours gives no normal even at 10⁴ times the guard: is the comparison the wrong way round?"
    } else if t > 1.0 {
        "your threshold is higher than the guard: compare ‖∇s‖·Δ₀ with ZERO_GRADIENT itself, not a multiple of it"
    } else {
        "your threshold is lower than the guard: compare ‖∇s‖·Δ₀ with ZERO_GRADIENT itself"
    }
}

/// Lab 4's properties.
///
/// Long because it is a list: one check per law, in the order a student meets them.
pub fn normal_properties() -> Vec<Property<dyn CentralNormal>> {
    vec![
        Property {
            name: "exact_on_linear_fields",
            law: "for s = w·x (x in world units, on any spacing) the normal is w/‖w‖ at any point and step",
            run: |imp| {
                let v3 =
                    |lo: f32, hi: f32| prop::array::uniform3(lo..hi).prop_map(Vec3::from_array);
                cases(
                    (
                        v3(-2.0, 2.0),
                        -1.0f32..1.0,
                        v3(0.0, 4.0),
                        0.1f32..2.0,
                        v3(0.25, 4.0),
                    ),
                    |(w, b, p, h, spacing)| {
                        prop_assume!(w.length() > 0.05);
                        let grid = GridSpacing {
                            spacing,
                            delta0: spacing.min_element(),
                            step: None,
                        };
                        let s = |q: Vec3| w.dot(q * spacing) + b;
                        let yours =
                            call(|| imp.central_normal(&s, p, h, &grid)).map_err(fail)?;
                        let expected = w.normalize();
                        let seen = |yours: String| {
                            format!(
                                "s = w·x with w = {}, spacing {}, Δ₀ = {}, h = {} at p = {}: yours {yours}, expected {}",
                                vec3(w),
                                vec3(spacing),
                                num(grid.delta0 as f64),
                                num(h as f64),
                                vec3(p),
                                vec3(expected)
                            )
                        };
                        let Some(n) = yours else {
                            return Err(fail(format!(
                                "{}\nno normal where ‖∇s‖·Δ₀ = {}, far above the guard",
                                seen("None".into()),
                                num((w.length() * grid.delta0) as f64)
                            )));
                        };
                        if (n - expected).abs().max_element() < 1e-3 {
                            return Ok(());
                        }
                        let along = |v: Vec3| {
                            (n.normalize_or_zero() - v.normalize()).abs().max_element() < 1e-3
                        };
                        let named = if !n.is_finite() {
                            "yours is not finite"
                        } else if along(w) {
                            "yours points the right way but is not unit length: divide the gradient by its length"
                        } else if along(-w) {
                            "your normal points the opposite way: the difference is s(p + h) − s(p − h)"
                        } else if along(w * spacing) {
                            "yours is the gradient per voxel: divide each axis's difference by its world length, 2h times that axis's spacing"
                        } else if along(w * spacing * spacing) {
                            "yours multiplies by the spacing where it should divide: the world distance between the two points is 2h·spacing"
                        } else {
                            "each component is that axis's central difference over the world distance between its two points"
                        };
                        let length = format!(" (length {})", num(n.length() as f64));
                        Err(fail(format!(
                            "{}\n{named}",
                            seen(format!("{}{length}", vec3(n)))
                        )))
                    },
                )
            },
        },
        Property {
            name: "second_order_on_smooth_fields",
            law: "on a smooth field the normal's error falls about four times when h halves",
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
                let grid = unit_grid();
                let err = |h: f32| -> Result<f32, String> {
                    call(|| imp.central_normal(&s, p, h, &grid))?
                        .map(|n| (n - grad(p)).length())
                        .ok_or(format!("a smooth field at p = {}, h = {h}: yours None, expected a normal\nthis gradient is far above the guard", vec3(p)))
                };
                let ratio = err(0.2)? / err(0.1)?;
                if ratio >= 3.0 {
                    return Ok(());
                }
                let named = if (ratio - 2.0).abs() < 0.5 {
                    "yours is first order: one-sided (forward) differences; take both neighbours, p + h and p − h"
                } else {
                    "the error does not fall with h as a central difference's does"
                };
                Err(format!(
                    "sin(1.3x) + cos(0.7y)·sin(0.9z) at p = {}: your error falls {ratio:.2} times when h halves from 0.2 to 0.1, expected about 4 (second order)\n{named}",
                    vec3(p)
                ))
            },
        },
        Property {
            name: "guards_at_the_threshold",
            law: "on float data a gradient gets a normal exactly when ‖∇s‖·Δ₀ > ZERO_GRADIENT, whatever h is",
            run: |imp| {
                let grid = unit_grid();
                let mut t = Vec::new();
                for h in [0.5, 1.0, 2.0] {
                    t.push((h, threshold(imp, &grid, h, Vec3::new(1.0, 0.4, -0.3))?));
                }
                if t.iter().all(|(_, t)| is_one(*t)) {
                    return Ok(());
                }
                let listed = t
                    .iter()
                    .map(|(h, t)| format!("{} × the guard at h = {h}", num(*t)))
                    .collect::<Vec<_>>()
                    .join(", ");
                let seen = format!(
                    "float data, unit spacing, Δ₀ = 1: your smallest gradient with a normal is {listed}; expected 1 × the guard (‖∇s‖·Δ₀ = ZERO_GRADIENT = {}) at every h",
                    num(ZERO_GRADIENT as f64)
                );
                let moves_with_h = t.iter().all(|(h, t)| about(*t, 1.0 / (2.0 * *h as f64)));
                let named = if moves_with_h {
                    "your threshold moves with h as 1/(2h): your guard tests the differences before they are divided by 2h"
                } else if t.iter().all(|(_, x)| *x == t[0].1 || about(*x, t[0].1)) {
                    constant_threshold(t[0].1)
                } else {
                    "your threshold moves with h: test the gradient itself, after dividing by 2h"
                };
                Err(format!("{seen}\n{named}"))
            },
        },
        Property {
            name: "the_guard_is_per_reference_length",
            law: "the guard compares ‖∇s‖·Δ₀ with ZERO_GRADIENT: a grid ten times finer or coarser moves the threshold in s per world unit, not in s per Δ₀",
            run: |imp| {
                let base = threshold(imp, &unit_grid(), 1.0, Vec3::X)?;
                if base == 0.0 || base.is_infinite() {
                    // guards_at_the_threshold names this mistake.
                    return Err(format!(
                        "float data, unit spacing, Δ₀ = 1: yours has {} normal at {} × the guard\n{}",
                        if base == 0.0 { "a" } else { "no" },
                        if base == 0.0 { "10⁻⁴" } else { "10⁴" },
                        constant_threshold(base)
                    ));
                }
                for delta0 in [0.1f32, 10.0] {
                    let grid = GridSpacing {
                        spacing: Vec3::splat(delta0),
                        delta0,
                        step: None,
                    };
                    let t = threshold(imp, &grid, 1.0, Vec3::X)?;
                    let r = t / base;
                    if about(r, 1.0) {
                        continue;
                    }
                    let seen = format!(
                        "float data with spacing {d} and Δ₀ = {d}: your smallest gradient with a normal is {} × the guard (‖∇s‖·Δ₀ = {}), expected the guard itself, ‖∇s‖·Δ₀ = ZERO_GRADIENT, as on a unit grid",
                        num(r),
                        num(r * ZERO_GRADIENT as f64),
                        d = num(delta0 as f64),
                    );
                    let d = delta0 as f64;
                    let named = if about(r, d) {
                        "your guard ignores Δ₀: it compares ‖∇s‖ in s per world unit with a threshold in s per Δ₀; multiply by Δ₀ first"
                    } else if about(r, d * d) {
                        "your guard divides by Δ₀ where it should multiply: ‖∇s‖·Δ₀ is the change of s over one reference length"
                    } else if about(r, 1.0 / d) {
                        "your gradient is per voxel, not per world unit: divide each difference by the axis's spacing too"
                    } else {
                        "the guard is ‖∇s‖·Δ₀ ≤ ZERO_GRADIENT, with ∇s in s per world unit"
                    };
                    return Err(format!("{seen}\n{named}"));
                }
                Ok(())
            },
        },
        Property {
            name: "a_stored_step_always_has_a_normal",
            law: "on integer data one stored step across a central difference along the widest spacing has a normal; half of it has none; the guard stays within [ZERO_GRADIENT_FLOOR, ZERO_GRADIENT] per Δ₀",
            run: |imp| {
                // 12-bit data on a 1 × 1 × 3 grid: the guard is q/12 per Δ₀, below ZERO_GRADIENT.
                let q = 1.0 / 4095.0;
                let grid = GridSpacing {
                    spacing: Vec3::new(1.0, 1.0, 3.0),
                    delta0: 1.0,
                    step: Some(q),
                };
                let one_step = (q / (2.0 * 3.0)) as f64; // s per world unit, along z
                let guard = grid.guard() as f64;
                let at = |g: f64| has_normal(imp, &grid, 1.0, Vec3::Z, g / guard);
                let seen = |what: &str, yours: &str, expected: &str| {
                    format!(
                        "12-bit data (q = 1/4095), spacing (1, 1, 3), Δ₀ = 1, {what} along z: yours {yours}, expected {expected}"
                    )
                };
                if !at(one_step)? {
                    let t = threshold(imp, &grid, 1.0, Vec3::Z)?;
                    let named = if about(t * guard, ZERO_GRADIENT as f64) {
                        "your guard is ZERO_GRADIENT on integer data too, which takes their faintest real gradients for zero: integer data's guard is half of one stored step's gradient, q/(2·h_max)"
                    } else {
                        "integer data's guard is half of one stored step's gradient, q/(2·h_max), with h_max the widest spacing"
                    };
                    return Err(format!(
                        "{}\n{named}",
                        seen(
                            &format!(
                                "one stored step across the central difference (‖∇s‖ = {})",
                                num(one_step)
                            ),
                            "no normal",
                            "a normal"
                        )
                    ));
                }
                if at(0.45 * one_step)? {
                    return Err(format!(
                        "{}\nthe guard is half of one step's gradient (q/(2·h_max))/2, with h_max the widest spacing: is yours the narrowest, or no half?",
                        seen(
                            &format!(
                                "0.45 of one stored step's gradient (‖∇s‖ = {})",
                                num(0.45 * one_step)
                            ),
                            "a normal",
                            "none"
                        )
                    ));
                }
                // 8-bit data on a unit grid: half a step (1/1020) is above ZERO_GRADIENT, which
                // caps it.
                let byte = GridSpacing {
                    spacing: Vec3::ONE,
                    delta0: 1.0,
                    step: Some(1.0 / 255.0),
                };
                let g = 1.5 * ZERO_GRADIENT;
                if !has_normal(imp, &byte, 1.0, Vec3::Z, g as f64 / byte.guard() as f64)? {
                    return Err("8-bit data, unit spacing, Δ₀ = 1, ‖∇s‖·Δ₀ = 1.5 × ZERO_GRADIENT: yours no normal, expected a normal\ninteger data's guard is clamped to at most ZERO_GRADIENT per Δ₀".to_string());
                }
                // 16-bit data on a 1 × 1 × 4 grid: half a step is below the floor.
                let word = GridSpacing {
                    spacing: Vec3::new(1.0, 1.0, 4.0),
                    delta0: 1.0,
                    step: Some(1.0 / 65535.0),
                };
                let g = 0.9 * ZERO_GRADIENT_FLOOR;
                if has_normal(imp, &word, 1.0, Vec3::Z, g as f64 / word.guard() as f64)? {
                    return Err("16-bit data, spacing (1, 1, 4), Δ₀ = 1, ‖∇s‖·Δ₀ = 0.9 × ZERO_GRADIENT_FLOOR: yours a normal, expected none\ninteger data's guard is clamped to at least ZERO_GRADIENT_FLOOR per Δ₀: below it is f32's rounding noise".to_string());
                }
                Ok(())
            },
        },
        Property {
            name: "no_normal_on_noise_or_nan",
            law: "rounding noise on a plateau has no normal, and neither has a NaN sample: None, never NaN",
            run: |imp| {
                // An 8-bit plateau (stored value 77) sampled between nodes: its dequantised
                // values differ by an ulp from node to node, as a scale-and-offset does.
                let c = 77.0f32 / 255.0;
                let node = |i: i32, j: i32, k: i32| match (7 * i + 13 * j + 5 * k).rem_euclid(3)
                {
                    0 => c,
                    1 => f32::from_bits(c.to_bits() + 1),
                    _ => f32::from_bits(c.to_bits() - 1),
                };
                let plateau = move |p: Vec3| {
                    let (i, j, k) =
                        (p.x.floor() as i32, p.y.floor() as i32, p.z.floor() as i32);
                    let f = p - p.floor();
                    let corner = |d: usize| {
                        node(
                            i + (d & 1) as i32,
                            j + ((d >> 1) & 1) as i32,
                            k + ((d >> 2) & 1) as i32,
                        )
                    };
                    crate::reconstruction::trilinear(&std::array::from_fn(corner), f)
                };
                let grid = GridSpacing {
                    spacing: Vec3::ONE,
                    delta0: 1.0,
                    step: Some(1.0 / 255.0),
                };
                let yours = call(|| imp.central_normal(&plateau, P, 1.0, &grid))?;
                if let Some(n) = yours {
                    return Err(format!(
                        "a plateau of 8-bit data whose nodes differ by one f32 ulp, sampled between nodes at p = {}: yours {}, expected None\nrounding noise got a normal: is your guard `== 0.0`, or its threshold far below the guard?",
                        vec3(P),
                        vec3(n)
                    ));
                }
                let nan = |p: Vec3| {
                    if p.x > P.x {
                        f32::NAN
                    } else {
                        0.2 * p.x + 0.1 * p.y
                    }
                };
                let yours = call(|| imp.central_normal(&nan, P, 1.0, &unit_grid()))?;
                if let Some(n) = yours {
                    return Err(format!(
                        "a field whose sample at p + h·x̂ is NaN: yours {}, expected None\na NaN gradient has a NaN length, and every comparison with NaN is false: a guard `len <= guard` lets it through; test that the length is finite (or `!(len > guard)`)",
                        vec3(n)
                    ));
                }
                Ok(())
            },
        },
    ]
}

#[cfg(test)]
pub(crate) mod tests {
    //! The typical mistakes of this lab: each fails some check, and its diagnosis names it.

    use super::*;

    use crate::gradient::{GridSpacing, ZERO_GRADIENT, ZERO_GRADIENT_FLOOR};

    use glam::Vec3;

    use crate::labs::mistakes::{all_caught, mistake};

    pub(crate) type NormalFn =
        fn(&dyn Fn(Vec3) -> f32, Vec3, f32, &GridSpacing) -> Option<Vec3>;
    pub(crate) struct Normal(pub(crate) NormalFn);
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
    pub(crate) fn raw(s: &dyn Fn(Vec3) -> f32, p: Vec3, h: f32) -> Vec3 {
        let d = |a: Vec3| s(p + a * h) - s(p - a * h);
        Vec3::new(d(Vec3::X), d(Vec3::Y), d(Vec3::Z))
    }

    /// ∇s in s per world unit by central differences.
    pub(crate) fn central(
        s: &dyn Fn(Vec3) -> f32,
        p: Vec3,
        h: f32,
        grid: &GridSpacing,
    ) -> Vec3 {
        raw(s, p, h) / (2.0 * h * grid.spacing)
    }

    /// The specified guard in s per Δ₀.
    pub(crate) fn per_delta0(grid: &GridSpacing) -> f32 {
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
                        (len.is_finite() && len * g.delta0 > 400.0 * per_delta0(g))
                            .then(|| v / len)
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
}
