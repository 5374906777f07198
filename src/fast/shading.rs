//! Shading on the fast path: Phong's coefficients prepared once a frame ([`Prepared`]), a
//! headlight's four samples lit at once in lanes, and the lit colour of one sample with
//! the zero-gradient guard.

use super::*;
use crate::illumination::Phong;

/// Shading's inputs for a frame, copied out of the settings and prepared once.
#[derive(Clone, Copy)]
pub(super) struct Lighting {
    pub(super) phong: Prepared,
    pub(super) light: Light,
    /// The field's zero-gradient guard ([`crate::gradient::zero_gradient`]).
    pub(super) zero_gradient: f32,
    /// Whether a zero gradient's sample keeps its unlit colour (else the ray is flagged).
    pub(super) guard: bool,
}

/// What shading knows and has met along one ray.
pub(super) struct RayShading {
    /// The ray's unit light and eye directions (zero for none).
    pub(super) to_light: Vec3,
    pub(super) to_eye: Vec3,
    /// Whether a sample met the guard off (the pixel is then GUARD_WARNING).
    pub(super) guard_hit: bool,
    /// Whether a sample met the guard on.
    pub(super) guarded: bool,
}

impl RayShading {
    /// Along a ray of direction `dir` under `light`.
    pub(super) fn new(dir: Vec3, light: Light) -> RayShading {
        let to_eye = -dir;
        RayShading {
            to_light: light.to_light(to_eye).normalize_or_zero(),
            to_eye: to_eye.normalize_or_zero(),
            guard_hit: false,
            guarded: false,
        }
    }
}

/// The colour α_Δ·rgb a visible sample v = (α_Δ·rgb, α_Δ) with gradient `g` adds: lit where
/// there is `lighting`, `None` where the guard is off and the gradient is zero (the sample
/// is then left out).
#[inline(always)]
pub(super) fn lit_colour(
    lighting: Option<&Lighting>,
    g: Vec3,
    v: Vec4,
    ray: &mut RayShading,
) -> Option<Vec3> {
    let c = v.truncate();
    let Some(lighting) = lighting else {
        return Some(c);
    };
    let lit = match lighting.light {
        // Under a headlight N·V alone shades: (∇s·V)/‖∇s‖, N itself never formed, and the
        // colour shaded premultiplied.
        Light::Headlight => normal_length(g, lighting.zero_gradient).map(|len| {
            let cos = g.dot(ray.to_eye) / len;
            lighting.phong.shade_headlight_premultiplied(c, v.w, cos)
        }),
        Light::Directional(_) => normal(g, lighting.zero_gradient).map(|n| {
            lighting
                .phong
                .shade_unit(c / v.w, n, ray.to_light, ray.to_eye)
                * v.w
        }),
    };
    match lit {
        Some(c) => Some(c),
        None if lighting.guard => {
            ray.guarded = true;
            Some(c)
        }
        None => {
            ray.guard_hit = true;
            None
        }
    }
}

/// [`lit_colour`] under a headlight for four samples at once (gradients `g` as (∇s, 0),
/// values `v`, unit `to_eye`), for a [`Lighting`] whose shininess has lanes: per lane, the
/// colour with its α, (α_Δ·rgb lit, α_Δ), and, as a bit mask, which lanes have a normal
/// (those without are `lit_colour`'s guard cases, for the caller). Normals, N·V and Phong
/// in lanes, with the same operations as `lit_colour`, so the same colours to the bit.
#[inline(always)]
pub(super) fn headlight_colours4(
    lighting: &Lighting,
    g: [Vec4; 4],
    v: [Vec4; 4],
    to_eye: Vec3,
) -> (Mat4, u32) {
    let lanes = |a: [Vec4; 4]| Mat4::from_cols(a[0], a[1], a[2], a[3]).transpose();
    let gm = lanes(g);
    let (gx, gy, gz) = (gm.x_axis, gm.y_axis, gm.z_axis);
    // `normal_length`: ‖g‖ finite and above the zero-gradient threshold; then N·V as
    // (g·V)/‖g‖.
    let len = (gx * gx + gy * gy + gz * gz).sqrt();
    let has_normal =
        (len.cmplt(Vec4::INFINITY) & len.cmpgt(Vec4::splat(lighting.zero_gradient))).bitmask();
    let e = to_eye;
    let cos = (gx * e.x + gy * e.y + gz * e.z) / len;
    let vm = lanes(v);
    let w = vm.w_axis;
    let [r, gr, b] = lighting
        .phong
        .shade_headlight4([vm.x_axis, vm.y_axis, vm.z_axis], w, cos)
        .unwrap_or_else(|| unreachable!("a whole shininess"));
    (lanes([r, gr, b, w]), has_normal)
}

/// `grad(p, at)`, out of line: the gradient at a sample the node gradients do not give (near
/// the grid's faces, or another estimator), which is rare enough that the loops calling it
/// are better off without its code.
#[cold]
#[inline(never)]
pub(super) fn gradient_out_of_line(
    grad: &dyn Fn(Vec3, Located) -> Vec3,
    p: Vec3,
    at: Located,
) -> Vec3 {
    grad(p, at)
}

/// Four premultiplied samples (α·rgb, α), front to back, composited over the ray's (C, A):
/// among themselves first, as a tree — (c₀ over c₁) over (c₂ over c₃), where a over b = a +
/// (1 − α_a)·b — and then over (C, A). "Over" is associative, so this is compositing them
/// one after another up to rounding, but the ray's chain of dependent sums takes one step
/// instead of four: the sums within the group do not wait for the ray's.
#[inline(always)]
pub(super) fn over4(ca: Vec4, [c0, c1, c2, c3]: [Vec4; 4]) -> Vec4 {
    let over = |front: Vec4, back: Vec4| front + (1.0 - front.w) * back;
    over(ca, over(over(c0, c1), over(c2, c3)))
}

/// A [`Phong`] prepared for shading many samples (once a frame): its coefficients' products
/// and the kind of its shininess, shading to the same values as [`Phong::shade`] for unit
/// directions but for the power's rounding (tested).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prepared {
    /// I_a·k_d.
    ambient: f32,
    /// I_p·k_d.
    diffuse: f32,
    /// I_p·k_s.
    specular: f32,
    /// The shininess, where it is a whole number up to 64 (raised by multiplication).
    whole: Option<i32>,
    /// The shininess n.
    n: f32,
    two_sided: bool,
}

impl Prepared {
    /// `p` prepared.
    #[inline]
    pub fn new(p: &Phong) -> Prepared {
        // Whole: the round trip through i32 keeps n (NaN and huge n do not round-trip).
        let whole = p.n as i32;
        Prepared {
            ambient: p.i_a * p.k_d,
            diffuse: p.i_p * p.k_d,
            specular: p.i_p * p.k_s,
            whole: (whole as f32 == p.n && p.n <= 64.0).then_some(whole),
            n: p.n,
            two_sided: p.two_sided,
        }
    }

    /// [`Phong::shade`] for directions already normalised — `normal` unit, `to_light` and
    /// `to_eye` unit or zero (none) — as the fast path calls it once per sample with the
    /// ray's directions normalised once; a whole-number shininess up to 64 is raised by
    /// multiplication. Agrees with `shade` to 1e-5 for n up to 25, 4e-7·n beyond (tested).
    #[inline]
    pub fn shade_unit(&self, rgb: Vec3, normal: Vec3, to_light: Vec3, to_eye: Vec3) -> Vec3 {
        let n = if self.two_sided && normal.dot(to_eye) < 0.0 {
            -normal
        } else {
            normal
        };
        let n_dot_l = n.dot(to_light);
        let (diffuse, specular) = if n_dot_l <= 0.0 || to_eye == Vec3::ZERO {
            (0.0, 0.0)
        } else {
            let r = 2.0 * n_dot_l * n - to_light;
            self.lit(n_dot_l, r.dot(to_eye))
        };
        (rgb * (self.ambient + diffuse) + Vec3::splat(specular)).clamp(Vec3::ZERO, Vec3::ONE)
    }

    /// [`Prepared::shade_unit`] under a headlight (L = V), from `cos` = N·V alone (N and V
    /// unit). With L = V the reflection R = 2(N·L)N − L gives R·V = 2(N·V)² − 1, so neither
    /// R nor a second dot product is needed. Agrees with `shade_unit(rgb, n, v, v)` to 1e-5
    /// for n up to 25, 4e-7·n beyond (tested).
    #[inline]
    pub fn shade_headlight(&self, rgb: Vec3, cos: f32) -> Vec3 {
        // Two-sided lighting flips N to face the viewer: N·V becomes |N·V|.
        let d = if self.two_sided { cos.abs() } else { cos };
        let (diffuse, specular) = if d <= 0.0 {
            (0.0, 0.0)
        } else {
            self.lit(d, 2.0 * d * d - 1.0)
        };
        (rgb * (self.ambient + diffuse) + Vec3::splat(specular)).clamp(Vec3::ZERO, Vec3::ONE)
    }

    /// Whether [`Prepared::shade_headlight4`] shades (a whole shininess up to 64).
    pub fn has_lanes(&self) -> bool {
        self.whole.is_some()
    }

    /// [`Prepared::shade_headlight`] for a colour premultiplied by its opacity, as the fast
    /// path composites it: α·rgb in, α·(lit rgb) out, that is clamp(c·(ambient + diffuse) +
    /// α·specular, 0, α) for c = α·rgb — no division by α and none by it multiplied back.
    /// Equal to α·shade_headlight(c/α, cos) but for rounding (within 2e-6, tested).
    #[inline(always)]
    pub fn shade_headlight_premultiplied(&self, c: Vec3, alpha: f32, cos: f32) -> Vec3 {
        let d = if self.two_sided { cos.abs() } else { cos };
        let (diffuse, specular) = if d <= 0.0 {
            (0.0, 0.0)
        } else {
            self.lit(d, 2.0 * d * d - 1.0)
        };
        (c * (self.ambient + diffuse) + Vec3::splat(alpha * specular))
            .clamp(Vec3::ZERO, Vec3::splat(alpha))
    }

    /// [`Prepared::shade_headlight_premultiplied`] for four samples at once, one per lane:
    /// the premultiplied channels `c`, the opacities `alpha` and N·V `cos` in lanes, the lit
    /// channels returned in lanes — the same operations lane by lane, so the same values to
    /// the bit. Only for a whole shininess up to 64 (`None` otherwise: its `powf` has no lane
    /// form here).
    #[inline(always)]
    pub fn shade_headlight4(
        &self,
        [r, g, b]: [Vec4; 3],
        alpha: Vec4,
        cos: Vec4,
    ) -> Option<[Vec4; 3]> {
        let k = self.whole?;
        let d = if self.two_sided { cos.abs() } else { cos };
        // R·V = 2(N·V)² − 1, and max(0, R·V) as f32::max takes it (a NaN gives 0).
        let base = (2.0 * d * d - 1.0).max(Vec4::ZERO);
        // Raised as one lane is: the same multiplications in the same order.
        let power = powi(base, k, Vec4::ONE);
        // Where N·V ≤ 0 neither term lights.
        let dark = d.cmple(Vec4::ZERO);
        let diffuse = Vec4::select(dark, Vec4::ZERO, Vec4::splat(self.diffuse) * d);
        let specular =
            alpha * Vec4::select(dark, Vec4::ZERO, Vec4::splat(self.specular) * power);
        let shade = |c: Vec4| {
            (c * (Vec4::splat(self.ambient) + diffuse) + specular).clamp(Vec4::ZERO, alpha)
        };
        Some([shade(r), shade(g), shade(b)])
    }

    /// The diffuse and specular intensities for N·L > 0 and R·V: I_p·k_d·(N·L) and
    /// I_p·k_s·max(0, R·V)^n.
    #[inline(always)]
    fn lit(&self, n_dot_l: f32, r_dot_v: f32) -> (f32, f32) {
        let base = r_dot_v.max(0.0);
        let power = match self.whole {
            Some(k) => powi(base, k, 1.0),
            None => base.powf(self.n),
        };
        (self.diffuse * n_dot_l, self.specular * power)
    }
}

/// `x` raised to the whole power `k` by repeated squaring: the algorithm of the runtime
/// routine behind `f32::powi` (`__powisf2`), so the same value to the bit, but inlined —
/// the call made every shaded sample of the fast path spill its vector registers. For an
/// f32 (`one` = 1) or four lanes at once (`one` = `Vec4::ONE`).
#[inline(always)]
fn powi<T: Copy + std::ops::MulAssign + std::ops::Div<Output = T>>(
    mut x: T,
    k: i32,
    one: T,
) -> T {
    let mut left = k.unsigned_abs();
    let mut r = one;
    loop {
        if left & 1 == 1 {
            r *= x;
        }
        left >>= 1;
        if left == 0 {
            break;
        }
        x *= x;
    }
    if k < 0 { one / r } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::illumination::{direction, phong};
    use proptest::prelude::*;

    /// How far two ways of forming R·V may shade apart: R·V differs by a few ulp (some
    /// 10⁻⁷ relative) between them, and raising it to the n-th power multiplies that relative
    /// error by n — 1e-5 holds to n ≈ 25 (found by proptest: 1.6e-5 at n = 97.5), so the
    /// bound grows as 4e-7·n beyond.
    fn power_tolerance(n: f32) -> f32 {
        1e-5f32.max(4e-7 * n)
    }

    proptest! {
        /// The inlined power is `f32::powi` to the bit (the same multiplications in the same
        /// order), for any base and whole exponent up to ±64.
        #[test]
        fn inlined_powi_is_powi(x in -4.0f32..4.0, k in -64i32..=64) {
            prop_assert_eq!(powi(x, k, 1.0).to_bits(), x.powi(k).to_bits(), "{}^{}", x, k);
        }

        /// The fast path's `shade_unit` is `shade` for unit directions (tolerance
        /// [`power_tolerance`]: powi against powf, and one normalisation fewer), a zero light
        /// or eye included.
        #[test]
        fn shade_unit_is_shade(
            p in phong(),
            n in direction(),
            l in direction(),
            v in direction(),
            rgb in prop::array::uniform3(0.0f32..=1.0),
            none in 0u8..4,
        ) {
            let (n, rgb) = (n.normalize(), Vec3::from_array(rgb));
            let l = if none == 1 { Vec3::ZERO } else { l.normalize() };
            let v = if none == 2 { Vec3::ZERO } else { v.normalize() };
            let (a, b) = (p.shade(rgb, n, l, v), Prepared::new(&p).shade_unit(rgb, n, l, v));
            prop_assert!((a - b).abs().max_element() < power_tolerance(p.n), "{a} vs {b}");
        }

        /// `shade_headlight` is `shade_unit` with the light at the eye (tolerance
        /// [`power_tolerance`]: R·V from 2(N·V)² − 1 instead of from R).
        #[test]
        fn shade_headlight_is_shade_unit(
            p in phong(),
            n in direction(),
            v in direction(),
            rgb in prop::array::uniform3(0.0f32..=1.0),
        ) {
            let (n, v, rgb) = (n.normalize(), v.normalize(), Vec3::from_array(rgb));
            let (a, b) = (Prepared::new(&p).shade_unit(rgb, n, v, v), Prepared::new(&p).shade_headlight(rgb, n.dot(v)));
            prop_assert!((a - b).abs().max_element() < power_tolerance(p.n), "{a} vs {b}");
        }
    }

    proptest! {
        /// Four lanes under a headlight are four `shade_headlight_premultiplied`s, to the
        /// bit (any coefficients with a whole shininess, either side, N·V in [−1, 1]).
        #[test]
        fn four_lanes_are_four_headlights(
            p in phong(),
            k in 1i32..=64,
            cos in prop::array::uniform4(-1.0f32..=1.0),
            rgb in prop::array::uniform4(prop::array::uniform3(0.0f32..=1.0)),
            alpha in prop::array::uniform4(0.0f32..=1.0),
        ) {
            let p = Prepared::new(&Phong { n: k as f32, ..p });
            let c = |l: usize| Vec3::from_array(rgb[l]) * alpha[l];
            let lanes = |a: usize| Vec4::from_array([0, 1, 2, 3].map(|l| c(l)[a]));
            let four = p
                .shade_headlight4([lanes(0), lanes(1), lanes(2)], Vec4::from_array(alpha), Vec4::from_array(cos))
                .expect("a whole shininess");
            for l in 0..4 {
                let one = p.shade_headlight_premultiplied(c(l), alpha[l], cos[l]);
                for a in 0..3 {
                    prop_assert_eq!(four[a][l].to_bits(), one[a].to_bits(), "lane {} channel {}", l, a);
                }
            }
        }

        /// Shading the premultiplied colour is premultiplying the shaded colour: within 2e-6,
        /// a few ulps of a value in [0, 1] from the division and multiplication it leaves out
        /// and the clamp at α instead of at 1 (both sides raise the same power).
        #[test]
        fn premultiplied_shading_is_shading_premultiplied(
            p in phong(),
            cos in -1.0f32..=1.0,
            rgb in prop::array::uniform3(0.0f32..=1.0),
            alpha in 1e-3f32..=1.0,
        ) {
            let c = Vec3::from_array(rgb) * alpha;
            let a = Prepared::new(&p).shade_headlight_premultiplied(c, alpha, cos);
            let b = Prepared::new(&p).shade_headlight(c / alpha, cos) * alpha;
            prop_assert!((a - b).abs().max_element() < 2e-6, "{a} vs {b}");
        }
    }
}
