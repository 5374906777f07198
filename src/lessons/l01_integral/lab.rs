//! Lab 1: the Riemann sum of the emission–absorption integral, with both emission terms.

use crate::integral::{
    self, Emission, Medium, PiecewiseConstant, Rule, closed_sum, lesson_medium, segments,
};
use crate::labs::check::{Lab, Property, Reference, call, cases, close, fail, num};
use proptest::prelude::*;

/// Lab 1: the Riemann sum of the emission–absorption integral.
pub trait RiemannSum {
    /// I(D) over `n` equal segments of medium `m`, each sampled where `rule` says, by the
    /// recursion I(sᵢ) = I(sᵢ₋₁)·Tᵢ + cᵢ from I(s₀) = `i0`, with cᵢ formed as `emission`
    /// says.
    fn integrate(
        &self,
        m: &dyn Medium,
        i0: f64,
        n: usize,
        rule: Rule,
        emission: Emission,
    ) -> f64;
}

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

/// The lab.
pub const LAB: Lab = Lab {
    number: 1,
    bonus: false,
    crate_name: "lab01_riemann_sum",
    title: "The Riemann sum",
    task: "Write `integrate`: the radiance I(D) leaving a medium of length L = `m.length()`, \
           lit from behind by I₀ = `i0`, as a Riemann sum over `n` equal segments. Sample each \
           segment once, where `rule` says, and form its transparency Tᵢ and its emission term \
           cᵢ from the sample's absorption k and emission q; `emission` chooses between the \
           lecture's term and the segment form. All of it is f64.",
    maths: "Along the ray s runs from s₀ = 0 at the back, where the background enters, to D at \
            the eye. Over a segment [sᵢ₋₁, sᵢ] of length Δx the light is attenuated and added \
            to: I(sᵢ) = I(sᵢ₋₁)·Tᵢ + cᵢ, with Tᵢ = e^(−k·Δx). The lecture's emission term is \
            cᵢ ≈ q·Δx (`Emission::Riemann`); the exact emission of a segment with constant k \
            and q is the segment form cᵢ = ∫ q·e^(−k(sᵢ − s)) ds over the segment \
            (`Emission::Segment`): derive it, and its limit as k → 0. `Rule::Left` samples a \
            segment's end nearest the eye (sᵢ), `Rule::Right` the end farthest from it (sᵢ₋₁), \
            `Rule::Midpoint` its middle. The checks measure each scheme's order of \
            convergence: which one is second order, and why?",
    chapter: "01-riemann-sum.md",
    picture: "The Marschner–Lobb volume drawn by your sum at a coarse step (4 voxels per \
              segment) beside the crate's at the same step and the converged image (¼ voxel), \
              with each PSNR against the converged one. Your coarse image should match the \
              crate's coarse one (PSNR 60 dB or more); both approach the converged image as \
              the step shrinks.",
    trait_path: "dvrlab::labs::RiemannSum",
    method: "integrate",
    imports: "use dvrlab::integral::{Emission, Medium, Rule};",
    solution_imports: "",
    source: ("src/lessons/l01_integral/mod.rs", "lab_integrate"),
    stage: "integral",
    checks: "integral_properties",
    shader: None,
};

/// The order measured between n and 2n segments: log₂(e(n)/e(2n)).
fn measured_order(
    imp: &dyn RiemannSum,
    m: &dyn Medium,
    rule: Rule,
    emission: Emission,
    n: usize,
) -> Result<f64, String> {
    let exact = m.exact(0.5);
    let e = |n| call(|| imp.integrate(m, 0.5, n, rule, emission)).map(|i| (i - exact).abs());
    Ok((e(n)? / e(2 * n)?).log2())
}

/// What one segment of a constant medium (k, q, length `len`) gives, lit by `i0`, next to
/// what typical mistakes give: the diagnosis of `yours`, or `None` where it is right.
fn one_segment_diagnosis(
    yours: f64,
    (k, q, len): (f64, f64, f64),
    i0: f64,
    emission: Emission,
) -> Option<String> {
    let t = (-k * len).exp();
    let (_, c) = emission.terms(k, q, len);
    let expected = i0 * t + c;
    if close(yours, expected, 1e-12) {
        return None;
    }
    let setting = format!(
        "one segment, k = {}, q = {}, Δx = {}, I₀ = {}, {} emission",
        num(k),
        num(q),
        num(len),
        num(i0),
        emission.name()
    );
    let seen = format!(
        "{setting}: yours {}, expected I₀·T + c = {}",
        num(yours),
        num(expected)
    );
    let other = match emission {
        Emission::Riemann => Emission::Segment,
        Emission::Segment => Emission::Riemann,
    };
    let (_, c_other) = other.terms(k, q, len);
    let t_linear = 1.0 - k * len;
    let mistakes = [
        (
            (i0 + c) * t,
            "you add cᵢ before attenuating: Tᵢ dims the light from behind, I(sᵢ₋₁), and the segment's own cᵢ is added after it".to_string(),
        ),
        (
            i0 + c,
            "nothing is attenuated: I(sᵢ₋₁) is multiplied by the segment's transparency Tᵢ".into(),
        ),
        (
            c,
            "I₀ is lost: the recursion starts from I(s₀) = I₀, the background light".into(),
        ),
        (i0 * t, "the segment adds no light: cᵢ is missing".into()),
        (
            i0 * t_linear + c,
            "your Tᵢ is 1 − kΔx, the first two terms of e^(−kΔx)'s series: the transparency is the exponential".into(),
        ),
        (
            i0 * t_linear + q * len,
            "your Tᵢ is 1 − kΔx, the first two terms of e^(−kΔx)'s series: the transparency is the exponential".into(),
        ),
        (
            i0 * t + c_other,
            match emission {
                Emission::Segment => "your segment-form term is the lecture's q·Δx: the segment form is the emission of a segment that also absorbs its own light — integrate q·e^(−k(sᵢ − s)) over the segment".into(),
                Emission::Riemann => "your Emission::Riemann term is the segment form: the lecture's term is cᵢ ≈ q·Δx".into(),
            },
        ),
    ];
    let named = if yours.is_nan() && k == 0.0 {
        "yours is NaN at k = 0: the segment form divides by k there; find its limit as k → 0"
            .into()
    } else if yours.is_nan() {
        "yours is NaN".to_string()
    } else if let Some((_, why)) = mistakes
        .iter()
        .find(|(v, _)| !close(*v, expected, 1e-12) && close(yours, *v, 1e-9))
    {
        why.clone()
    } else if close(yours, expected, 1e-6) {
        format!(
            "yours is off by {} relative, about f32's rounding: the lab's API is f64; compute in f64 throughout",
            num(((yours - expected) / expected).abs())
        )
    } else {
        "compare your Tᵢ and cᵢ with the recursion I(sᵢ) = I(sᵢ₋₁)·Tᵢ + cᵢ".into()
    };
    Some(format!("{seen}\n{named}"))
}

/// Lab 1's properties.
///
/// Long because it is a list: one check per law, in the order a student meets them.
pub fn integral_properties() -> Vec<Property<dyn RiemannSum>> {
    vec![
        Property {
            name: "one_segment_is_the_recursion",
            law: "one segment of a constant medium gives I₀·T + c, with T = e^(−kΔx) and c the chosen emission term (also at k = 0)",
            run: |imp| {
                let i0 = 0.4;
                for emission in Emission::ALL {
                    for medium in [(0.8, 0.6, 1.5), (0.0, 0.6, 1.5), (2.5, 1.2, 0.3)] {
                        let (k, q, len) = medium;
                        let m = PiecewiseConstant::new(vec![0.0, len], vec![k], vec![q])
                            .expect("a valid medium");
                        let yours =
                            call(|| imp.integrate(&m, i0, 1, Rule::Midpoint, emission))?;
                        if let Some(why) = one_segment_diagnosis(yours, medium, i0, emission) {
                            return Err(why);
                        }
                    }
                }
                Ok(())
            },
        },
        Property {
            name: "samples_where_the_rule_says",
            law: "left samples a segment's end nearest the eye (sᵢ), right the end farthest from it (sᵢ₋₁), midpoint its middle",
            run: |imp| {
                // One segment over three pieces: the back fifth, the middle, the front fifth.
                let pieces = [
                    ("back", 0.5, 0.2),
                    ("middle", 1.5, 0.9),
                    ("front", 3.0, 0.4),
                ];
                let m = PiecewiseConstant::new(
                    vec![0.0, 0.2, 0.8, 1.0],
                    pieces.iter().map(|p| p.1).collect(),
                    pieces.iter().map(|p| p.2).collect(),
                )
                .expect("a valid medium");
                let i0 = 0.6;
                let value = |(_, k, q): (&str, f64, f64)| i0 * f64::exp(-k) + q;
                for (rule, want) in [(Rule::Left, 2), (Rule::Right, 0), (Rule::Midpoint, 1)] {
                    let yours = call(|| imp.integrate(&m, i0, 1, rule, Emission::Riemann))?;
                    let expected = value(pieces[want]);
                    if close(yours, expected, 1e-9) {
                        continue;
                    }
                    let seen = format!(
                        "one segment from s₀ = 0 (back) to D = 1 (eye) over three pieces, {} rule, q dx emission: yours {}, expected {} (the sample in the {} piece)",
                        rule.name(),
                        num(yours),
                        num(expected),
                        pieces[want].0
                    );
                    let named = match pieces.iter().position(|p| close(yours, value(*p), 1e-9)) {
                        Some(p) => format!(
                            "your {} rule samples the {} of the segment: s runs from s₀ at the back toward the eye, and the {} rule's sample is at {}",
                            rule.name(),
                            pieces[p].0,
                            rule.name(),
                            match rule {
                                Rule::Left => "sᵢ, the end nearest the eye",
                                Rule::Right => "sᵢ₋₁, the end farthest from the eye",
                                Rule::Midpoint => "the middle, (sᵢ₋₁ + sᵢ)/2",
                            }
                        ),
                        None => "yours matches no single sample of the segment: sample once, at the rule's place".into(),
                    };
                    return Err(format!("{seen}\n{named}"));
                }
                Ok(())
            },
        },
        Property {
            name: "equals_the_closed_sum",
            law: "the recursion equals the lecture's closed sum I(D) = Σ cᵢ Πⱼ₌ᵢ₊₁ⁿ Tⱼ with c₀ = I₀, on any piecewise-constant medium",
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
                            let got = call(|| imp.integrate(&m, i0, n, rule, emission))
                                .map_err(fail)?;
                            if close(got, want, 1e-9) {
                                continue;
                            }
                            let seen = format!(
                                "n = {n} segments, {} rule, {} emission, I₀ = {}, a medium of {pieces} constant pieces over L = {}: yours {}, expected {}",
                                rule.name(),
                                emission.name(),
                                num(i0),
                                num(m.length()),
                                num(got),
                                num(want)
                            );
                            let named = if close(got, want, 1e-6) {
                                "yours is off by about f32's rounding: the lab's API is f64; compute in f64 throughout"
                            } else {
                                "each segment i covers [i·Δx, (i + 1)·Δx] with Δx = L/n: sample it once where the rule says and apply I ← I·Tᵢ + cᵢ once, from the back segment to the front"
                            };
                            return Err(fail(format!("{seen}\n{named}")));
                        }
                    }
                    Ok(())
                })
            },
        },
        Property {
            name: "absorption_alone_attenuates_exactly",
            law: "with no emission and constant k, I(D) = I₀·e^(−k·L) for every n and rule",
            run: |imp| {
                cases(
                    (0.0f64..5.0, 0.1f64..4.0, 0.0f64..1.0, 1usize..50),
                    |(k, len, i0, n)| {
                        let m =
                            PiecewiseConstant::new(vec![0.0, len], vec![k], vec![0.0]).unwrap();
                        let want = i0 * (-k * len).exp();
                        for rule in Rule::ALL {
                            for emission in Emission::ALL {
                                let got = call(|| imp.integrate(&m, i0, n, rule, emission))
                                    .map_err(fail)?;
                                if (got - want).abs() <= 1e-12 + 1e-9 * want {
                                    continue;
                                }
                                let linear = i0 * (1.0 - k * len / n as f64).powi(n as i32);
                                let named = if close(got, linear, 1e-9) {
                                    "your Tᵢ is 1 − kΔx: the product of n such factors is not e^(−kL); the transparency is the exponential"
                                } else {
                                    "n segments of transparency e^(−kΔx) multiply to e^(−kL) whatever n is: check that every segment multiplies I by its Tᵢ exactly once"
                                };
                                return Err(fail(format!(
                                    "k = {}, q = 0, L = {}, I₀ = {}, n = {n}, {} rule, {} emission: yours {}, expected I₀·e^(−kL) = {}\n{named}",
                                    num(k),
                                    num(len),
                                    num(i0),
                                    rule.name(),
                                    emission.name(),
                                    num(got),
                                    num(want)
                                )));
                            }
                        }
                        Ok(())
                    },
                )
            },
        },
        Property {
            name: "converges_at_the_rules_order",
            law: "on a smooth medium the error halves with n (order 1) for every rule and emission term but the midpoint with the segment form, whose error quarters (order 2)",
            run: |imp| {
                let m = lesson_medium();
                for emission in Emission::ALL {
                    for rule in Rule::ALL {
                        let order = measured_order(imp, &m, rule, emission, 512)?;
                        let want = rule.order(emission);
                        if (order - want as f64).abs() <= 0.15 {
                            continue;
                        }
                        let seen = format!(
                            "{} rule, {} emission, from n = 512 to 1024 segments on a smooth medium: your order is {order:.2} where {want} was expected",
                            rule.name(),
                            emission.name()
                        );
                        let named = if want == 2 && (order - 1.0).abs() < 0.3 {
                            "is your emission term the segment form? The lecture's q·Δx drops each segment's self-attenuation, an O(Δx²) error per segment that adds up to O(Δx) over the ray"
                        } else if order.abs() < 0.3 || !order.is_finite() {
                            "your error does not shrink as n grows: Δx = L/n, and each segment samples its own place"
                        } else {
                            "an end point misplaces the sample by O(Δx) (order 1); the midpoint's misplacement cancels to O(Δx²): check where each rule samples"
                        };
                        return Err(format!("{seen}\n{named}"));
                    }
                }
                Ok(())
            },
        },
    ]
}

#[cfg(test)]
mod tests {
    //! The typical mistakes of this lab: each fails some check, and its diagnosis names it.

    use super::*;

    use crate::integral::{Emission, Medium, Rule};

    use crate::labs::mistakes::{all_caught, mistake};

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
}
