//! Lab 11: reading a 2-D transfer function's table.

use crate::classification::lut_lookup;
use crate::labs::check::{
    Lab, Property, Reference, call, cases, fail, num, same_rgba as same, vec4 as v4,
};
use crate::tf2d::tf2d_lookup;
use glam::Vec4;
use proptest::prelude::*;

/// Lab 11: reading a 2-D transfer function's table (f32 by design, as a GPU's 2-D texture).
pub trait Tf2dLookup {
    /// The table of `n_s`×`n_g` entries (each ≥ 2; s fastest: entry (i, j) at
    /// `table[j * n_s + i]`, at s = i/(n_s − 1) and g = j/(n_g − 1)) at (`s`, `g`): each
    /// clamped to [0, 1], bilinear between the four entries around them, all zero where s or
    /// g is NaN.
    fn lookup_2d(&self, table: &[Vec4], n_s: usize, n_g: usize, s: f32, g: f32) -> Vec4;
}

impl Tf2dLookup for Reference {
    fn lookup_2d(&self, table: &[Vec4], n_s: usize, n_g: usize, s: f32, g: f32) -> Vec4 {
        tf2d_lookup(table, n_s, n_g, s, g)
    }
}

/// The lab.
pub const LAB: Lab = Lab {
    number: 11,
    bonus: false,
    crate_name: "lab11_tf2d_lookup",
    title: "The 2-D transfer function's lookup",
    task: "Write `lookup_2d`: read a 2-D transfer function stored as a table of n_s × n_g RGBA \
           entries, s fastest, the way a GPU reads a filtered 2-D texture. Values of s or g \
           outside [0, 1] read the nearest edge of the table, and a NaN s or g (an empty \
           sample) is all zero.",
    maths: "Entry (i, j) sits at s = i/(n_s − 1), g = j/(n_g − 1), and is stored at \
            table[j·n_s + i]. Between the four entries around (s, g) the lookup is bilinear: \
            linear along s in the two rows around g, then linear along g between the two. \
            Work out which four entries surround (s, g), and the weights; lab 2's 1-D lookup \
            is one row of it.",
    chapter: "11-tf2d.md",
    picture: "The chapter's 2-D TF over the (s, g) square, read by your lookup between the \
              table's entries beside the crate's, with the PSNR between them; 60 dB or more \
              counts as the same image.",
    trait_path: "dvrlab::labs::Tf2dLookup",
    method: "lookup_2d",
    imports: "use glam::Vec4;",
    solution_imports: "",
    source: ("src/lessons/l11_tf2d_shadows/tf2d.rs", "lab_lookup_2d"),
    stage: "lookup_2d",
    checks: "lookup_2d_properties",
    shader: None,
};

/// A table of 5 × 4 entries whose every channel differs, so that a value names the entries
/// it came from.
fn probe_table() -> (Vec<Vec4>, usize, usize) {
    let (n_s, n_g) = (5, 4);
    let table = (0..n_g)
        .flat_map(|j| (0..n_s).map(move |i| (i as f32, j as f32)))
        .map(|(i, j)| {
            Vec4::new(
                0.05 + 0.15 * i + 0.02 * j,
                0.9 - 0.1 * i - 0.12 * j,
                0.1 + 0.03 * i + 0.25 * j,
                0.02 + 0.11 * i + 0.07 * j * j,
            )
        })
        .collect();
    (table, n_s, n_g)
}

/// What the typical mistakes read at (s, g) (where they read anything).
fn mistakes(t: &[Vec4], n_s: usize, n_g: usize, s: f32, g: f32) -> Vec<(Vec4, &'static str)> {
    let x = s.clamp(0.0, 1.0) * (n_s - 1) as f32;
    let y = g.clamp(0.0, 1.0) * (n_g - 1) as f32;
    let (i, j) = ((x as usize).min(n_s - 2), (y as usize).min(n_g - 2));
    let (fx, fy) = (x - i as f32, y - j as f32);
    let at = |i: usize, j: usize| t[j * n_s + i];
    let row = |j: usize| at(i, j).lerp(at(i + 1, j), fx);
    let mut out = vec![
        (
            at(
                (x.round() as usize).min(n_s - 1),
                (y.round() as usize).min(n_g - 1),
            ),
            "yours is the nearest entry: interpolate bilinearly between the four entries around (s, g)",
        ),
        (
            row(j),
            "yours ignores where g lies between its two rows: interpolate along g too, between the rows j and j + 1",
        ),
        (
            at(i, j).lerp(at(i, j + 1), fy),
            "yours ignores where s lies between its two columns: interpolate along s too, between the columns i and i + 1",
        ),
        (
            row(j).lerp(row(j + 1), 1.0 - fy),
            "your weights along g are reversed: the nearer row must weigh more (row j + 1 weighs y − j, where y = g·(n_g − 1))",
        ),
        (
            at(i, j)
                .lerp(at(i, j + 1), 1.0 - fx)
                .lerp(at(i + 1, j).lerp(at(i + 1, j + 1), 1.0 - fx), 1.0 - fy),
            "your weights are reversed: the nearer entries must weigh more",
        ),
    ];
    // s and g swapped (the table read with g fastest), where the square table allows it.
    if n_s == n_g {
        let at_t = |i: usize, j: usize| t[i * n_s + j];
        let row_t = |j: usize| at_t(i, j).lerp(at_t(i + 1, j), fx);
        out.push((
            row_t(j).lerp(row_t(j + 1), fy),
            "yours reads the table with g fastest: entry (i, j) is table[j·n_s + i], s fastest",
        ));
    }
    out
}

/// The diagnosis of `yours` against the right value at (s, g).
fn diagnose(t: &[Vec4], n_s: usize, n_g: usize, s: f32, g: f32, yours: Vec4) -> Option<String> {
    let expected = tf2d_lookup(t, n_s, n_g, s, g);
    if same(yours, expected) {
        return None;
    }
    let seen = format!(
        "a table of {n_s} × {n_g} entries at (s, g) = ({}, {}): yours {}, expected {}",
        num(s as f64),
        num(g as f64),
        v4(yours),
        v4(expected)
    );
    let named = mistakes(t, n_s, n_g, s, g)
        .into_iter()
        .find(|(v, _)| !same(*v, expected) && same(*v, yours))
        .map(|(_, why)| why)
        .unwrap_or(
            "entry (i, j) sits at s = i/(n_s − 1), g = j/(n_g − 1), stored at table[j·n_s + i]; between the four entries around (s, g) the lookup is bilinear",
        );
    Some(format!("{seen}\n{named}"))
}

/// Runs `imp` at (s, g) on `t` and diagnoses it.
fn check_at(
    imp: &dyn Tf2dLookup,
    (t, n_s, n_g): (&[Vec4], usize, usize),
    s: f32,
    g: f32,
) -> Result<(), String> {
    let yours = call(|| imp.lookup_2d(t, n_s, n_g, s, g)).map_err(|e| {
        format!(
            "a table of {n_s} × {n_g} entries at (s, g) = ({}, {}): {e}",
            num(s as f64),
            num(g as f64)
        )
    })?;
    diagnose(t, n_s, n_g, s, g, yours).map_or(Ok(()), Err)
}

/// Lab 11's properties.
pub fn lookup_2d_properties() -> Vec<Property<dyn Tf2dLookup>> {
    vec![
        Property {
            name: "passes_through_the_entries",
            law: "at s = i/(n_s−1), g = j/(n_g−1) the lookup is entry (i, j)",
            run: |imp| {
                // A square table first, where s and g swapped stay inside it and read other
                // entries, which names that mistake.
                let square: Vec<Vec4> = (0..16)
                    .map(|k| Vec4::new(k as f32 / 16.0, 1.0 - k as f32 / 20.0, 0.3, 0.5))
                    .collect();
                check_at(imp, (&square, 4, 4), 1.0 / 3.0, 0.0)?;
                let (t, n_s, n_g) = probe_table();
                for j in 0..n_g {
                    for i in 0..n_s {
                        let (s, g) = (i as f32 / (n_s - 1) as f32, j as f32 / (n_g - 1) as f32);
                        check_at(imp, (&t, n_s, n_g), s, g)?;
                    }
                }
                Ok(())
            },
        },
        Property {
            name: "interpolates_bilinearly_between_entries",
            law: "between the four entries around (s, g) the lookup is bilinear",
            run: |imp| {
                let (t, n_s, n_g) = probe_table();
                check_at(imp, (&t, n_s, n_g), 0.4, 0.5)?;
                cases(
                    (table(), 0.0f32..1.0, 0.0f32..1.0),
                    |((t, n_s, n_g), s, g)| check_at(imp, (&t, n_s, n_g), s, g).map_err(fail),
                )
            },
        },
        Property {
            name: "reads_a_constant_g_as_its_row",
            law: "a table constant in g reads as lab 2's 1-D lookup of its row, whatever g",
            run: |imp| {
                cases(
                    (
                        prop::collection::vec(prop::array::uniform4(0.0f32..=1.0), 2..17),
                        2usize..6,
                        0.0f32..1.0,
                        0.0f32..1.0,
                    ),
                    |(row, n_g, s, g)| {
                        let row: Vec<Vec4> = row.into_iter().map(Vec4::from_array).collect();
                        let n_s = row.len();
                        let t: Vec<Vec4> = (0..n_g).flat_map(|_| row.iter().copied()).collect();
                        let yours = call(|| imp.lookup_2d(&t, n_s, n_g, s, g)).map_err(fail)?;
                        let expected = lut_lookup(&row, s);
                        if same(yours, expected) {
                            return Ok(());
                        }
                        Err(fail(format!(
                            "a table of {n_s} × {n_g} entries, every row the same, at (s, g) = ({}, {}): yours {}, expected the row's 1-D lookup {}\nalong s, read each row as lab 2 reads a 1-D table: entry i at s = i/(n_s − 1)",
                            num(s as f64),
                            num(g as f64),
                            v4(yours),
                            v4(expected)
                        )))
                    },
                )
            },
        },
        Property {
            name: "clamps_outside_the_square",
            law: "s or g at 1 and above read the last entries, below 0 the first",
            run: |imp| {
                let (t, n_s, n_g) = probe_table();
                for (s, g) in [
                    (1.0, 1.0),
                    (1.0, 0.3),
                    (0.3, 1.0),
                    (1.5, 0.5),
                    (0.5, 7.0),
                    (-0.5, 0.5),
                    (0.5, -2.0),
                ] {
                    let at = format!(
                        "a table of {n_s} × {n_g} entries at (s, g) = ({}, {})",
                        num(s as f64),
                        num(g as f64)
                    );
                    let yours = match call(|| imp.lookup_2d(&t, n_s, n_g, s, g)) {
                        Ok(v) => v,
                        Err(e)
                            if (s == 1.0 || g == 1.0)
                                && (0.0..=1.0).contains(&s)
                                && (0.0..=1.0).contains(&g) =>
                        {
                            return Err(format!(
                                "{at}: {e}\nat s = 1 (or g = 1) the lower entry's index is the last and the one after it does not exist: it stops at n − 2"
                            ));
                        }
                        Err(e) => {
                            return Err(format!(
                                "{at}: {e}\ns or g outside [0, 1] reads past the table: clamp both to [0, 1] first"
                            ));
                        }
                    };
                    let expected = tf2d_lookup(&t, n_s, n_g, s, g);
                    if !same(yours, expected) {
                        return Err(format!(
                            "{at}: yours {}, expected {}\nclamp s and g to [0, 1] before finding the entries",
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
            law: "a NaN s or g (an empty sample) reads all zero",
            run: |imp| {
                let (t, n_s, n_g) = probe_table();
                for (s, g) in [(f32::NAN, 0.5), (0.5, f32::NAN)] {
                    let at = format!(
                        "a table of {n_s} × {n_g} entries at (s, g) = ({}, {})",
                        num(s as f64),
                        num(g as f64)
                    );
                    let yours = call(|| imp.lookup_2d(&t, n_s, n_g, s, g)).map_err(|e| {
                        format!("{at}: {e}\ntest s and g for NaN before anything else")
                    })?;
                    if yours != Vec4::ZERO {
                        return Err(format!(
                            "{at}: yours {}, expected (0, 0, 0, 0)\ntest s and g for NaN before anything else and return zero: clamp keeps NaN, and NaN as usize is 0",
                            v4(yours)
                        ));
                    }
                }
                Ok(())
            },
        },
    ]
}

fn table() -> impl Strategy<Value = (Vec<Vec4>, usize, usize)> {
    (2usize..17, 2usize..17).prop_flat_map(|(n_s, n_g)| {
        prop::collection::vec(prop::array::uniform4(0.0f32..=1.0), n_s * n_g)
            .prop_map(move |v| (v.into_iter().map(Vec4::from_array).collect(), n_s, n_g))
    })
}

#[cfg(test)]
pub(crate) mod tests {
    //! The typical mistakes of this lab: each fails some check, and its diagnosis names it.

    use super::*;
    use crate::labs::mistakes::{all_caught, mistake};

    type Lookup2d = fn(&[Vec4], usize, usize, f32, f32) -> Vec4;

    pub(crate) struct Lookup(pub(crate) Lookup2d);
    impl Tf2dLookup for Lookup {
        fn lookup_2d(&self, t: &[Vec4], n_s: usize, n_g: usize, s: f32, g: f32) -> Vec4 {
            (self.0)(t, n_s, n_g, s, g)
        }
    }

    /// The coordinates of a lookup done right: (x, y, i, j, fx, fy).
    fn coords(n_s: usize, n_g: usize, s: f32, g: f32) -> (usize, usize, f32, f32) {
        let x = s.clamp(0.0, 1.0) * (n_s - 1) as f32;
        let y = g.clamp(0.0, 1.0) * (n_g - 1) as f32;
        let (i, j) = ((x as usize).min(n_s - 2), (y as usize).min(n_g - 2));
        (i, j, x - i as f32, y - j as f32)
    }

    #[test]
    fn lab11_catches_the_typical_mistakes() {
        all_caught(
            lookup_2d_properties(),
            vec![
                mistake(
                    "the nearest entry",
                    &["nearest entry"],
                    Box::new(Lookup(|t, n_s, n_g, s, g| {
                        if s.is_nan() || g.is_nan() {
                            return Vec4::ZERO;
                        }
                        let x = (s.clamp(0.0, 1.0) * (n_s - 1) as f32).round() as usize;
                        let y = (g.clamp(0.0, 1.0) * (n_g - 1) as f32).round() as usize;
                        t[y * n_s + x]
                    })),
                ),
                mistake(
                    "g's fraction ignored",
                    &["interpolate along g too"],
                    Box::new(Lookup(|t, n_s, n_g, s, g| {
                        if s.is_nan() || g.is_nan() {
                            return Vec4::ZERO;
                        }
                        let (i, j, fx, _) = coords(n_s, n_g, s, g);
                        t[j * n_s + i].lerp(t[j * n_s + i + 1], fx)
                    })),
                ),
                mistake(
                    "g fastest",
                    &["g fastest"],
                    Box::new(Lookup(|t, n_s, n_g, s, g| {
                        if s.is_nan() || g.is_nan() {
                            return Vec4::ZERO;
                        }
                        let (i, j, fx, fy) = coords(n_s, n_g, s, g);
                        let at = |i: usize, j: usize| t[(i * n_g + j).min(t.len() - 1)];
                        let row = |j: usize| at(i, j).lerp(at(i + 1, j), fx);
                        row(j).lerp(row(j + 1), fy)
                    })),
                ),
                mistake(
                    "weights along g reversed",
                    &["weights along g are reversed"],
                    Box::new(Lookup(|t, n_s, n_g, s, g| {
                        if s.is_nan() || g.is_nan() {
                            return Vec4::ZERO;
                        }
                        let (i, j, fx, fy) = coords(n_s, n_g, s, g);
                        let row = |j: usize| t[j * n_s + i].lerp(t[j * n_s + i + 1], fx);
                        row(j).lerp(row(j + 1), 1.0 - fy)
                    })),
                ),
                mistake(
                    "no clamp: s or g outside [0, 1] reads past the table",
                    &["clamp"],
                    Box::new(Lookup(|t, n_s, n_g, s, g| {
                        if s.is_nan() || g.is_nan() {
                            return Vec4::ZERO;
                        }
                        let x = (s * (n_s - 1) as f32).max(0.0);
                        let y = (g * (n_g - 1) as f32).max(0.0);
                        let (i, j) = ((x as usize).min(n_s - 2), y as usize);
                        let row =
                            |j: usize| t[j * n_s + i].lerp(t[j * n_s + i + 1], x - i as f32);
                        row(j).lerp(row(j + 1), y - j as f32)
                    })),
                ),
                mistake(
                    "NaN not tested",
                    &["NaN"],
                    Box::new(Lookup(|t, n_s, n_g, s, g| {
                        let (i, j, fx, fy) = coords(n_s, n_g, s, g);
                        let (fx, fy) = (
                            if fx.is_nan() { 0.0 } else { fx },
                            if fy.is_nan() { 0.0 } else { fy },
                        );
                        let row = |j: usize| t[j * n_s + i].lerp(t[j * n_s + i + 1], fx);
                        row(j).lerp(row(j + 1), fy)
                    })),
                ),
            ],
        );
    }
}
