//! Compositing: opacity correction for a segment's length and the front-to-back and
//! back-to-front recursions (lessons 1 and 6; book chapter "Compositing"; viewer panel
//! "Compositing").

use glam::Vec3;

// ANCHOR: opacity_correction
/// The opacity of a segment of length `step_len` for a TF opacity `alpha` defined over the
/// reference length `delta0`: α_Δ = 1 − (1 − α)^(Δ/Δ₀). Exact for a homogeneous medium, since
/// transparency multiplies along the ray: T(Δ) = T(Δ₀)^(Δ/Δ₀).
#[inline]
pub fn opacity_correction(alpha: f32, step_len: f32, delta0: f32) -> f32 {
    1.0 - (1.0 - alpha).powf(step_len / delta0)
}
// ANCHOR_END: opacity_correction

/// The accumulated colour C and opacity A of a ray traversed front to back.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Accumulator {
    /// Accumulated (premultiplied) colour C.
    pub c: Vec3,
    /// Accumulated opacity A ∈ [0, 1].
    pub a: f32,
}

impl Accumulator {
    /// Adds one segment behind what is already accumulated ([`front_to_back`]).
    #[inline]
    pub fn front_to_back(&mut self, c: Vec3, alpha: f32) {
        front_to_back(self, c, alpha);
    }

    /// The pixel: the background I₀ enters once, attenuated by what lies in front of it,
    /// C + (1 − A)·I₀.
    #[inline]
    pub fn finish(self, i0: Vec3) -> Vec3 {
        self.c + (1.0 - self.a) * i0
    }
}

// ANCHOR: front_to_back
/// Adds one segment behind what `acc` has accumulated, with associated colour `c = α_Δ·rgb`
/// and opacity `alpha` (the lecture's C_dst ← C_dst + (1 − α_dst)·C_src,
/// α_dst ← α_dst + (1 − α_dst)·α_src). Lab 6's solution.
#[inline]
pub fn front_to_back(acc: &mut Accumulator, c: Vec3, alpha: f32) {
    // ANCHOR: lab_front_to_back
    let t = 1.0 - acc.a;
    acc.c += t * c;
    acc.a += t * alpha;
    // ANCHOR_END: lab_front_to_back
}
// ANCHOR_END: front_to_back

/// One back-to-front ("over") step: the segment with associated colour `c` and opacity
/// `alpha` in front of `behind`: C ← c + (1 − α)·C.
#[inline]
pub fn back_to_front(behind: Vec3, c: Vec3, alpha: f32) -> Vec3 {
    c + (1.0 - alpha) * behind
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_opacity_hides_the_background() {
        let mut acc = Accumulator::default();
        acc.front_to_back(Vec3::new(0.2, 0.4, 0.6), 1.0);
        acc.front_to_back(Vec3::ONE, 1.0);
        assert_eq!(acc.finish(Vec3::ONE), Vec3::new(0.2, 0.4, 0.6));
        assert_eq!(opacity_correction(0.5, 2.0, 1.0), 0.75);
        assert_eq!(opacity_correction(0.3, 0.0, 1.0), 0.0);
    }
}
