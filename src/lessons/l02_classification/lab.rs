//! Lab 2: reading a transfer function's lookup table.

use crate::classification::lut_lookup;
use crate::labs::check::{
    Lab, Property, Reference, call, cases, fail, num, same_rgba as same, vec4 as v4,
};
use glam::Vec4;
use proptest::prelude::*;

/// Lab 2: reading a transfer function's lookup table (f32 by design: the table is RGBA in
/// f32, as a GPU's 1-D texture is).
pub trait TfLookup {
    /// The table (n ≥ 2 entries at s = i/(n−1)) at `s`: clamped to [0, 1], linear between
    /// neighbouring entries, all zero for NaN.
    fn lut_lookup(&self, table: &[Vec4], s: f32) -> Vec4;
}

impl TfLookup for Reference {
    fn lut_lookup(&self, table: &[Vec4], s: f32) -> Vec4 {
        lut_lookup(table, s)
    }
}

/// The lab.
pub const LAB: Lab = Lab {
    number: 2,
    bonus: false,
    crate_name: "lab02_tf_lookup",
    title: "The transfer function's lookup table",
    task: "Write `lut_lookup`: read a transfer function stored as a table of n ≥ 2 RGBA \
           entries the way a GPU reads a filtered 1-D texture. Values of s outside [0, 1] read \
           the nearest end, and a NaN s (an empty voxel) is all zero. The table is f32 by \
           design, as a texture is.",
    maths: "The n entries sit at s = 0, 1/(n − 1), …, 1: entry i at s = i/(n − 1). Between two \
            neighbouring entries the lookup is their linear interpolation, so it passes \
            through every entry and is continuous. Work out which two entries surround a given \
            s, and the weight of each.",
    chapter: "02-classification.md",
    picture: "Marschner–Lobb classified by your lookup beside the crate's, with the PSNR \
              between them; 60 dB or more counts as the same image.",
    trait_path: "dvrlab::labs::TfLookup",
    method: "lut_lookup",
    imports: "use glam::Vec4;",
    solution_imports: "",
    source: ("src/lessons/l02_classification/mod.rs", "lab_lookup"),
    stage: "lookup",
    checks: "lookup_properties",
    shader: None,
};

/// Five entries whose every channel differs, so that a value names the entries it came from.
fn probe_table() -> Vec<Vec4> {
    (0..5)
        .map(|i| {
            let i = i as f32;
            Vec4::new(
                0.1 + 0.2 * i,
                0.9 - 0.15 * i,
                0.3 + 0.13 * i,
                0.05 + 0.21 * i,
            )
        })
        .collect()
}

/// What the typical mistakes read at `s` (where they read anything).
fn mistakes(t: &[Vec4], s: f32) -> Vec<(Vec4, &'static str)> {
    let n = t.len();
    let x = s.clamp(0.0, 1.0) * (n - 1) as f32;
    let i = (x as usize).min(n - 2);
    let f = x - i as f32;
    let xn = s.clamp(0.0, 1.0) * n as f32;
    let j = (xn as usize).min(n - 2);
    vec![
        (
            t[(x.round() as usize).min(n - 1)],
            "yours is the nearest entry: interpolate linearly between the two entries around s",
        ),
        (
            t[i],
            "yours is the entry below s, unweighted: interpolate linearly between the two entries around s",
        ),
        (
            t[i].lerp(t[i + 1], 1.0 - f),
            "your weights are reversed: the nearer entry must weigh more (entry i + 1 weighs x − i, where x = s·(n − 1))",
        ),
        (
            t[j].lerp(t[j + 1], (xn - j as f32).min(1.0)),
            "you scale s by n: the n entries span n − 1 intervals, so entry i sits at s = i/(n − 1)",
        ),
    ]
}

/// The diagnosis of `yours` against the right value at `s`.
fn diagnose(t: &[Vec4], s: f32, yours: Vec4) -> Option<String> {
    let expected = lut_lookup(t, s);
    if same(yours, expected) {
        return None;
    }
    let seen = format!(
        "a table of {} entries at s = {}: yours {}, expected {}",
        t.len(),
        num(s as f64),
        v4(yours),
        v4(expected)
    );
    let named = mistakes(t, s)
        .into_iter()
        .find(|(v, _)| !same(*v, expected) && same(*v, yours))
        .map(|(_, why)| why)
        .unwrap_or("entry i sits at s = i/(n − 1); between two entries the lookup is linear");
    Some(format!("{seen}\n{named}"))
}

/// Lab 2's properties.
pub fn lookup_properties() -> Vec<Property<dyn TfLookup>> {
    vec![
        Property {
            name: "passes_through_the_entries",
            law: "at s = i/(n−1) the lookup is entry i",
            run: |imp| {
                let t = probe_table();
                for i in 0..t.len() {
                    let s = i as f32 / (t.len() - 1) as f32;
                    let yours = call(|| imp.lut_lookup(&t, s)).map_err(|e| {
                        format!(
                            "a table of {} entries at s = {}: {e}",
                            t.len(),
                            num(s as f64)
                        )
                    })?;
                    if let Some(why) = diagnose(&t, s, yours) {
                        return Err(why);
                    }
                }
                Ok(())
            },
        },
        Property {
            name: "interpolates_linearly_between_entries",
            law: "between entries i and i+1 the lookup is their linear interpolation",
            run: |imp| {
                let t = probe_table();
                let yours = call(|| imp.lut_lookup(&t, 0.45))?;
                if let Some(why) = diagnose(&t, 0.45, yours) {
                    return Err(why);
                }
                cases((table(), 0.0f32..1.0), |(t, s)| {
                    let yours = call(|| imp.lut_lookup(&t, s)).map_err(fail)?;
                    match diagnose(&t, s, yours) {
                        Some(why) => Err(fail(why)),
                        None => Ok(()),
                    }
                })
            },
        },
        Property {
            name: "clamps_outside_the_range",
            law: "s = 1 and above read the last entry, s below 0 the first",
            run: |imp| {
                let t = probe_table();
                let n = t.len();
                for (s, expected, which) in [
                    (1.0, t[n - 1], "the last entry"),
                    (1.5, t[n - 1], "the last entry"),
                    (7.0, t[n - 1], "the last entry"),
                    (-0.5, t[0], "the first entry"),
                ] {
                    let at = format!("a table of {n} entries at s = {}", num(s as f64));
                    let yours = match call(|| imp.lut_lookup(&t, s)) {
                        Ok(v) => v,
                        Err(e) if s == 1.0 => {
                            return Err(format!(
                                "{at}: {e}\nat s = 1, ⌊s·(n − 1)⌋ is the last entry and the entry after it does not exist: the lower entry's index stops at n − 2"
                            ));
                        }
                        Err(e) => {
                            return Err(format!(
                                "{at}: {e}\ns outside [0, 1] reads past the table: clamp s to [0, 1] first"
                            ));
                        }
                    };
                    if !same(yours, expected) {
                        return Err(format!(
                            "{at}: yours {}, expected {which} {}\nclamp s to [0, 1] before finding the entries",
                            v4(yours),
                            v4(expected)
                        ));
                    }
                }
                Ok(())
            },
        },
        Property {
            name: "nan_is_empty",
            law: "NaN s (an empty voxel) reads all zero",
            run: |imp| {
                let t = probe_table();
                let at = format!("a table of {} entries at s = NaN", t.len());
                let yours = call(|| imp.lut_lookup(&t, f32::NAN))
                    .map_err(|e| format!("{at}: {e}\ntest s.is_nan() before anything else"))?;
                if yours == Vec4::ZERO {
                    return Ok(());
                }
                let named = if same(yours, t[0]) {
                    "NaN read entry 0: clamp keeps NaN, and NaN as usize is 0; test s.is_nan() before anything else"
                } else {
                    "test s.is_nan() before anything else and return zero"
                };
                Err(format!(
                    "{at}: yours {}, expected (0, 0, 0, 0)\n{named}",
                    v4(yours)
                ))
            },
        },
    ]
}

fn table() -> impl Strategy<Value = Vec<Vec4>> {
    prop::collection::vec(prop::array::uniform4(0.0f32..=1.0), 2..33)
        .prop_map(|v| v.into_iter().map(Vec4::from_array).collect())
}

#[cfg(test)]
pub(crate) mod tests {
    //! The typical mistakes of this lab: each fails some check, and its diagnosis names it.

    use super::*;

    use glam::Vec4;

    use crate::labs::mistakes::{all_caught, mistake};

    pub(crate) struct Lookup(pub(crate) fn(&[Vec4], f32) -> Vec4);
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
                        t[((s.clamp(0.0, 1.0) * (t.len() - 1) as f32) as usize)
                            .min(t.len() - 1)]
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
}
