//! Lab 6's bonus: the crop box's slab test in the ray caster.
//!
//! A failing check ends with what a handful of probe rays show (a ray going the negative way,
//! an interval inside the box, a miss, a ray along a face): each probe isolates one typical
//! mistake.

use crate::camera::{self, Ray};
use crate::labs::check::{Lab, Property, Reference, call, cases, fail, num, vec3};
use glam::Vec3;
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

/// Lab 6's bonus: the crop box in the ray caster (f32 by design, as the renderer's rays are).
pub trait CropRay {
    /// The part of `ray`'s interval [`t0`, `t1`] inside the axis-aligned box [`lo`, `hi`]
    /// (world), or `None` where nothing is left; a ray parallel to a face and lying on it is
    /// inside, and no input makes a NaN.
    fn crop_interval(
        &self,
        ray: &Ray,
        lo: Vec3,
        hi: Vec3,
        t0: f32,
        t1: f32,
    ) -> Option<(f32, f32)>;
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

/// The lab.
pub const LAB: Lab = Lab {
    number: 6,
    bonus: true,
    crate_name: "lab06b_crop_box",
    title: "The crop box in the ray caster",
    task: "Write `crop_interval`: the part of the ray's interval [t0, t1] (the stretch the ray \
           spends in the volume) that lies inside the axis-aligned crop box [lo, hi], or `None` \
           where nothing is left. A ray parallel to a face and lying on it is inside, and no \
           input may produce a NaN. f32 by design, as the renderer's rays are.",
    maths: "The box is the intersection of three slabs, lo_a ≤ p_a ≤ hi_a for each axis a, and \
            the ray's points are p(t) = o + t·d. Work out, per axis, the interval of t that a \
            slab keeps; the box keeps what all three keep and the volume's interval allows. \
            What does a slab keep when d_a = 0, and what does IEEE arithmetic make of \
            (lo_a − o_a)/d_a there?",
    chapter: "06-traversal.md",
    picture: "Marschner–Lobb cut by a crop box with your slab test beside the crate's, with the \
              PSNR between them: 60 dB or more counts as the same image.",
    trait_path: "dvrlab::labs::CropRay",
    method: "crop_interval",
    imports: "use dvrlab::camera::Ray;\nuse glam::Vec3;",
    solution_imports: "",
    source: ("src/camera.rs", "lab_crop"),
    stage: "crop",
    checks: "crop_properties",
    shader: None,
};

fn interval(i: Option<(f32, f32)>) -> String {
    match i {
        Some((a, b)) => format!("[{}, {}]", num(a as f64), num(b as f64)),
        None => "None".into(),
    }
}

fn near(a: Option<(f32, f32)>, b: Option<(f32, f32)>) -> bool {
    match (a, b) {
        (Some((a0, a1)), Some((b0, b1))) => (a0 - b0).abs() < 1e-5 && (a1 - b1).abs() < 1e-5,
        (None, None) => true,
        _ => false,
    }
}

/// One probe: a ray into the unit box with an interval, what it isolates, and the mistake
/// named when the answer differs.
struct Probe {
    what: &'static str,
    origin: Vec3,
    dir: Vec3,
    t: (f32, f32),
    named: &'static str,
}

const PROBES: [Probe; 5] = [
    Probe {
        what: "a ray through the box along +x, from x = −2",
        origin: Vec3::new(-2.0, 0.4, 0.6),
        dir: Vec3::X,
        t: (0.0, 10.0),
        named: "keep the largest entry and the smallest exit over the three axes: the interval only ever shrinks",
    },
    Probe {
        what: "a ray through the box along −x, from x = 3",
        origin: Vec3::new(3.0, 0.4, 0.6),
        dir: Vec3::NEG_X,
        t: (0.0, 10.0),
        named: "going the negative way, a ray meets the face at hi before the one at lo: order each axis's two crossings, nearer first",
    },
    Probe {
        what: "a ray along +x whose interval [2.5, 2.8] lies inside the box",
        origin: Vec3::new(-2.0, 0.4, 0.6),
        dir: Vec3::X,
        t: (2.5, 2.8),
        named: "start from the t0 and t1 you are given (the volume's interval), not from 0 and infinity: the crop box only cuts it further",
    },
    Probe {
        what: "a ray along +x passing beside the box (y = 2)",
        origin: Vec3::new(-2.0, 2.0, 0.6),
        dir: Vec3::X,
        t: (0.0, 10.0),
        named: "where the largest entry comes after the smallest exit nothing is left: answer None, not an empty interval",
    },
    Probe {
        what: "a ray along +x lying on the face y = 0",
        origin: Vec3::new(-2.0, 0.0, 0.6),
        dir: Vec3::X,
        t: (0.0, 10.0),
        named: "a ray parallel to a slab crosses neither of its faces: (lo − o)/0 is ±infinity, or NaN (0/0) where the origin lies on a face, so test the origin against the two faces instead of dividing",
    },
];

/// What the probes show: the first one answered wrongly, or `None`.
fn probes(imp: &dyn CropRay) -> Result<Option<String>, String> {
    let (lo, hi) = (Vec3::ZERO, Vec3::ONE);
    for p in &PROBES {
        let ray = Ray {
            origin: p.origin,
            dir: p.dir,
        };
        let yours = call(|| imp.crop_interval(&ray, lo, hi, p.t.0, p.t.1))?;
        let expected = camera::slab_interval(&ray, lo, hi, p.t.0, p.t.1);
        if near(yours, expected) {
            continue;
        }
        let nan = yours.is_some_and(|(a, b)| a.is_nan() || b.is_nan());
        let named = if nan {
            "your interval holds a NaN: 0·∞ or 0/0 where a direction component is zero and the origin lies on a face; test the origin against the faces of a parallel slab instead of dividing"
        } else {
            p.named
        };
        return Ok(Some(format!(
            "{} into the unit box, t in [{}, {}]: yours {}, expected {}\n{named}",
            p.what,
            num(p.t.0 as f64),
            num(p.t.1 as f64),
            interval(yours),
            interval(expected)
        )));
    }
    Ok(None)
}

/// A failure's diagnosis: what the case showed, then what the probes name.
fn diagnose(imp: &dyn CropRay, seen: String) -> TestCaseError {
    match probes(imp) {
        Ok(Some(named)) => fail(format!("{seen}\n{named}")),
        Ok(None) => fail(seen),
        Err(why) => fail(format!("{seen}\n{why}")),
    }
}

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
///
/// Long because it is a list: one check per law, in the order a student meets them.
pub fn crop_properties() -> Vec<Property<dyn CropRay>> {
    vec![
        Property {
            name: "probe_rays",
            law: "five rays into the unit box, each isolating one case: through it either way, an interval inside it, a miss, along a face",
            run: |imp| probes(imp)?.map_or(Ok(()), Err),
        },
        Property {
            name: "keeps_exactly_the_points_inside",
            law: "along the ray, every point of [t0, t1] inside the box is kept and every point outside is cut (65 points per ray, 1e-3 from the faces)",
            run: |imp| {
                cases(crop_case(), |(ray, lo, hi, t0, t1)| {
                    let kept =
                        call(|| imp.crop_interval(&ray, lo, hi, t0, t1)).map_err(fail)?;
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
                        if inside != is_kept && (inside || outside) {
                            return Err(diagnose(
                                imp,
                                format!(
                                    "the ray from {} along {}, t in [{}, {}], box [{}, {}]: t = {} at {} is {} the box, and yours {} it (yours {}, expected {})",
                                    vec3(ray.origin),
                                    vec3(ray.dir),
                                    num(t0 as f64),
                                    num(t1 as f64),
                                    vec3(lo),
                                    vec3(hi),
                                    num(t as f64),
                                    vec3(p),
                                    if inside { "inside" } else { "outside" },
                                    if is_kept { "keeps" } else { "cuts" },
                                    interval(kept),
                                    interval(camera::slab_interval(&ray, lo, hi, t0, t1))
                                ),
                            ));
                        }
                    }
                    Ok(())
                })
            },
        },
        Property {
            name: "stays_within_the_ray_interval",
            law: "what is kept is a non-empty part of [t0, t1]: t0 <= a <= b <= t1, never NaN",
            run: |imp| {
                cases(crop_case(), |(ray, lo, hi, t0, t1)| {
                    let kept =
                        call(|| imp.crop_interval(&ray, lo, hi, t0, t1)).map_err(fail)?;
                    match kept {
                        Some((a, b)) if !(t0 <= a && a <= b && b <= t1) => Err(diagnose(
                            imp,
                            format!(
                                "the ray from {} along {}, box [{}, {}]: [{}, {}] became yours {}, expected a part of it ({})",
                                vec3(ray.origin),
                                vec3(ray.dir),
                                vec3(lo),
                                vec3(hi),
                                num(t0 as f64),
                                num(t1 as f64),
                                interval(kept),
                                interval(camera::slab_interval(&ray, lo, hi, t0, t1))
                            ),
                        )),
                        _ => Ok(()),
                    }
                })
            },
        },
        Property {
            name: "a_box_around_the_interval_changes_nothing",
            law: "a crop box holding the whole of [t0, t1] gives back exactly (t0, t1): a crop box as large as the volume changes nothing",
            run: |imp| {
                cases(
                    (crop_case(), prop::array::uniform3(0.0f32..1.0)),
                    |((ray, _, _, t0, t1), margin)| {
                        let (p0, p1) = (ray.origin + ray.dir * t0, ray.origin + ray.dir * t1);
                        let margin = Vec3::from_array(margin) + Vec3::splat(0.01);
                        let (lo, hi) = (p0.min(p1) - margin, p0.max(p1) + margin);
                        let kept =
                            call(|| imp.crop_interval(&ray, lo, hi, t0, t1)).map_err(fail)?;
                        if kept == Some((t0, t1)) {
                            return Ok(());
                        }
                        Err(diagnose(
                            imp,
                            format!(
                                "the ray from {} along {}, box [{}, {}] around all of [{}, {}]: yours {}, expected it unchanged",
                                vec3(ray.origin),
                                vec3(ray.dir),
                                vec3(lo),
                                vec3(hi),
                                num(t0 as f64),
                                num(t1 as f64),
                                interval(kept)
                            ),
                        ))
                    },
                )
            },
        },
        Property {
            name: "rays_along_a_face_are_inside",
            law: "a ray parallel to an axis and lying on a face of the box (or between its faces) keeps the part that crosses the box, with no NaN",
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
                        let kept = call(|| imp.crop_interval(&ray, lo, hi, 0.0, 10.0))
                            .map_err(fail)?;
                        if near(kept, Some((2.0, 3.0))) {
                            return Ok(());
                        }
                        Err(diagnose(
                            imp,
                            format!(
                                "the ray from {} along {} into the unit box, t in [0, 10]: yours {}, expected [2, 3]",
                                vec3(origin),
                                vec3(dir),
                                interval(kept)
                            ),
                        ))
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
    use crate::camera::Ray;

    use crate::labs::check::Reference;
    use glam::Vec3;

    use crate::labs::mistakes::{all_caught, mistake};

    pub(crate) type CropFn = fn(&Ray, Vec3, Vec3, f32, f32) -> Option<(f32, f32)>;
    pub(crate) struct Crop(pub(crate) CropFn);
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
    pub(crate) fn unordered(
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
}
