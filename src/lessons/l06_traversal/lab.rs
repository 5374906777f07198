//! Lab 6: one front-to-back compositing step.
//!
//! Every check ends, where it fails, with what one step from a half-opaque accumulator shows:
//! that probe tells the typical mistakes apart by the numbers they give.

use crate::compositing::{self, Accumulator, back_to_front};
use crate::labs::check::{Lab, Property, Reference, call, cases, fail, num, vec3};
use glam::Vec3;
use proptest::prelude::*;

/// Lab 6: one front-to-back compositing step (f32 by design, as the renderer's colours are).
pub trait FrontToBack {
    /// Adds a segment with associated (premultiplied) colour `c` and opacity `alpha` behind
    /// what `acc` holds.
    fn front_to_back(&self, acc: &mut Accumulator, c: Vec3, alpha: f32);
}

impl FrontToBack for Reference {
    fn front_to_back(&self, acc: &mut Accumulator, c: Vec3, alpha: f32) {
        compositing::front_to_back(acc, c, alpha);
    }
}

/// The lab.
pub const LAB: Lab = Lab {
    number: 6,
    bonus: false,
    crate_name: "lab06_front_to_back",
    title: "The front-to-back compositing step",
    task: "Write `front_to_back`: add one segment, with associated colour `c` and opacity \
           `alpha`, behind what the accumulator `acc` already holds (its colour C and opacity \
           A, from the eye inward). The background is added once at the end by \
           `Accumulator::finish`. f32 by design, as the renderer's colours are.",
    maths: "Back to front, each segment is laid over what is behind it: C ← c + (1 − α)·C. Front \
            to back, the ray is walked from the eye, and what it meets is seen through \
            everything in front of it. Derive the update of C and A that gives the same pixel \
            as back to front, and say why `c` is not multiplied by α here.",
    chapter: "06-traversal.md",
    picture: "Marschner–Lobb composited with your step beside the crate's, with the PSNR \
              between them: 60 dB or more counts as the same image.",
    trait_path: "dvrlab::labs::FrontToBack",
    method: "front_to_back",
    imports: "use dvrlab::compositing::Accumulator;\nuse glam::Vec3;",
    solution_imports: "",
    source: (
        "src/lessons/l06_traversal/compositing.rs",
        "lab_front_to_back",
    ),
    stage: "compositing",
    checks: "compositing_properties",
    shader: None,
};

/// The probe: a half-opaque accumulator, then a segment with α = 0.4 whose associated colour
/// differs per channel.
const C0: Vec3 = Vec3::new(0.2, 0.1, 0.05);
const A0: f32 = 0.5;
const C: Vec3 = Vec3::new(0.3, 0.2, 0.1);
const ALPHA: f32 = 0.4;

fn same(a: Vec3, b: Vec3) -> bool {
    (a - b).abs().max_element() < 1e-5
}

/// What one step from the probe shows: `None` where it is right, else what was seen and, where
/// the numbers match a typical mistake, its name.
fn probe(imp: &dyn FrontToBack) -> Result<Option<String>, String> {
    let mut yours = Accumulator { c: C0, a: A0 };
    call(|| imp.front_to_back(&mut yours, C, ALPHA))?;
    let mut expected = Accumulator { c: C0, a: A0 };
    compositing::front_to_back(&mut expected, C, ALPHA);
    if same(yours.c, expected.c) && (yours.a - expected.a).abs() < 1e-6 {
        return Ok(None);
    }
    let seen = format!(
        "from C = {}, A = {A0}, adding c = {}, α = {ALPHA}: yours C = {}, A = {}; expected C = {}, A = {}",
        vec3(C0),
        vec3(C),
        vec3(yours.c),
        num(yours.a as f64),
        vec3(expected.c),
        num(expected.a as f64)
    );
    let a_right = (yours.a - expected.a).abs() < 1e-6;
    let named = if same(yours.c, C0 + (1.0 - expected.a) * C) {
        "your colour is weighted by 1 − A after A was updated: compute 1 − A once, before either update"
    } else if same(yours.c, C0 + C) {
        "your colour is added unweighted: what is behind is seen through what is in front, so weight c by 1 − A"
    } else if same(yours.c, C0 + (1.0 - A0) * ALPHA * C) {
        "your colour is multiplied by α again: c is already associated (premultiplied by α), so it is weighted by 1 − A alone"
    } else if same(yours.c, back_to_front(C0, C, ALPHA)) {
        "you composite back to front (the new segment over what you hold): front to back, the new segment lies behind everything accumulated"
    } else if !same(yours.c, expected.c) {
        "C ← C + (1 − A)·c: the new colour, seen through what is in front"
    } else if (yours.a - (A0 + ALPHA)).abs() < 1e-6 {
        "your opacity adds α unweighted: A can then pass 1; it grows by (1 − A)·α"
    } else if (yours.a - A0).abs() < 1e-6 {
        "your A never changes: each segment makes what lies behind it less visible"
    } else if (yours.a - A0 * (1.0 - ALPHA)).abs() < 1e-6 {
        "your A shrinks: that is the transparency T = 1 − A; the opacity grows by (1 − A)·α"
    } else if !a_right {
        "A ← A + (1 − A)·α"
    } else {
        "C and A are updated together"
    };
    Ok(Some(format!("{seen}\n{named}")))
}

/// A failure's diagnosis: what the case showed, then what the probe names.
fn diagnose(imp: &dyn FrontToBack, seen: String) -> TestCaseError {
    match probe(imp) {
        Ok(Some(named)) => fail(format!("{seen}\n{named}")),
        Ok(None) => fail(seen),
        Err(why) => fail(format!("{seen}\n{why}")),
    }
}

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
            name: "one_step_from_half_opacity",
            law: "from C = C₀, A = 0.5, one segment (c, α = 0.4) gives C = C₀ + 0.5·c and A = 0.7",
            run: |imp| probe(imp)?.map_or(Ok(()), Err),
        },
        Property {
            name: "equals_back_to_front",
            law: "front to back, with the background added once at the end, equals back to front (\"over\") from the background",
            run: |imp| {
                cases(
                    (samples(), prop::array::uniform3(0.0f32..=1.0)),
                    |(s, i0)| {
                        let i0 = Vec3::from_array(i0);
                        let mut acc = Accumulator::default();
                        for (c, a) in &s {
                            call(|| imp.front_to_back(&mut acc, *c, *a)).map_err(fail)?;
                        }
                        let mut btf = i0;
                        for (c, a) in s.iter().rev() {
                            btf = back_to_front(btf, *c, *a);
                        }
                        let yours = acc.finish(i0);
                        if (yours - btf).abs().max_element() < 1e-5 {
                            return Ok(());
                        }
                        Err(diagnose(
                            imp,
                            format!(
                                "{} segments on I₀ = {}: yours C + (1 − A)·I₀ = {}, expected (back to front) {}",
                                s.len(),
                                vec3(i0),
                                vec3(yours),
                                vec3(btf)
                            ),
                        ))
                    },
                )
            },
        },
        Property {
            name: "opacity_grows_and_stays_below_one",
            law: "the accumulated opacity never decreases and never exceeds 1",
            run: |imp| {
                cases(samples(), |s| {
                    let mut acc = Accumulator::default();
                    for (i, (c, a)) in s.iter().enumerate() {
                        let before = acc.a;
                        call(|| imp.front_to_back(&mut acc, *c, *a)).map_err(fail)?;
                        if !(acc.a >= before - 1e-7 && acc.a <= 1.0 + 1e-6) {
                            return Err(diagnose(
                                imp,
                                format!(
                                    "segment {} (α = {}) took A from {} to {}: yours {}, expected A in [{}, 1]",
                                    i + 1,
                                    num(*a as f64),
                                    num(before as f64),
                                    num(acc.a as f64),
                                    num(acc.a as f64),
                                    num(before as f64)
                                ),
                            ));
                        }
                    }
                    Ok(())
                })
            },
        },
        Property {
            name: "an_opaque_sample_hides_what_is_behind",
            law: "once A = 1, later samples add nothing; an empty sample (c = 0, α = 0) never changes anything",
            run: |imp| {
                cases(
                    (samples(), prop::array::uniform3(0.0f32..=1.0)),
                    |(s, c)| {
                        let mut acc = Accumulator::default();
                        for (c, a) in &s {
                            call(|| imp.front_to_back(&mut acc, *c, *a)).map_err(fail)?;
                        }
                        let before = acc;
                        call(|| imp.front_to_back(&mut acc, Vec3::ZERO, 0.0)).map_err(fail)?;
                        if !(same(acc.c, before.c) && (acc.a - before.a).abs() < 1e-7) {
                            return Err(diagnose(
                                imp,
                                format!(
                                    "an empty segment took C = {}, A = {} to yours C = {}, A = {}; expected no change",
                                    vec3(before.c),
                                    num(before.a as f64),
                                    vec3(acc.c),
                                    num(acc.a as f64)
                                ),
                            ));
                        }
                        let c = Vec3::from_array(c);
                        call(|| imp.front_to_back(&mut acc, c, 1.0)).map_err(fail)?;
                        let opaque = acc;
                        call(|| imp.front_to_back(&mut acc, Vec3::ONE, 0.5)).map_err(fail)?;
                        if (opaque.a - 1.0).abs() > 1e-6 || !same(acc.c, opaque.c) {
                            return Err(diagnose(
                                imp,
                                format!(
                                    "after an opaque segment (α = 1), A = {} and a further segment took C from {} to {}: expected A = 1 and C unchanged",
                                    num(opaque.a as f64),
                                    vec3(opaque.c),
                                    vec3(acc.c)
                                ),
                            ));
                        }
                        Ok(())
                    },
                )
            },
        },
    ]
}

#[cfg(test)]
pub(crate) mod tests {
    //! The typical mistakes of this lab: each fails some check, and its diagnosis names it.

    use super::*;

    use crate::compositing::Accumulator;

    use glam::Vec3;

    use crate::labs::mistakes::{all_caught, mistake};

    pub(crate) struct Step(pub(crate) fn(&mut Accumulator, Vec3, f32));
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
}
