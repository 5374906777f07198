//! The acceleration lesson: the same images as [`crate::render::render`] for the common
//! settings, faster (issue "Performance"; book chapter "Acceleration"). Three ideas, each
//! exact or nearly so:
//!
//! - **Empty-space skipping.** The grid's cells are grouped into blocks of [`BLOCK`]³; each
//!   block keeps the min and max of s over its nodes (borders included, so every trilinear
//!   tap of a sample inside it is covered). For a transfer function, a block whose s-range
//!   maps to zero opacity everywhere is invisible: rays jump over it, and since every sample
//!   there would contribute exactly nothing, the image does not change. MIP skips a block
//!   whose max cannot beat the ray's current maximum, also exactly. A ray walks the block
//!   grid (`BlockWalk`), so it knows where it leaves each block instead of testing each
//!   sample, and along a visible stretch takes four samples at once in SIMD lanes, on
//!   through the blocks until one that is not visible.
//! - **A corrected, premultiplied lookup table.** The reference corrects each sample's α for
//!   the step with a `powf` and premultiplies its colour; here the table holds
//!   (α_Δ·rgb, α_Δ) for the nominal step, so a sample is one lerp. Interpolating corrected
//!   entries differs from correcting the interpolated α; [`corrected_table`] refines the
//!   table (m entries per LUT interval) until at most one interval in 64 misses
//!   [`TABLE_TOLERANCE`] (1/255 per Δ₀ of ray) at ¼, ½ and ¾ of it, and lookups in the intervals that still
//!   miss — an abrupt TF, or the singularity of the correction's (1 − α)^k at α = 1 for a
//!   step below Δ₀ — correct exactly, as the reference does. The ray's last segment, and a
//!   jittered first one — both shorter — are corrected exactly.
//! - **Direct trilinear taps**: one flat index and three strides instead of eight clamped
//!   lookups.
//!
//! With NaN (empty) voxels the two paths can differ at a sample that lies within rounding of
//! a NaN cell's face: positions here are stepped in voxel coordinates, the reference's in
//! world ones, and the NaN policy (any NaN tap makes the sample empty) is discontinuous there.
//!
//! Early ray termination is the reference's. [`render`] returns `None` where a setting is
//! outside the fast path (the caller then renders the reference way).

// ANCHOR: skip
/// A ray's `after(d, from)`: the first segment index from `from` on whose start (`start(i)`)
/// lies at or beyond t = d, for a ray of `n` segments placed by `positions`, `inv_step` = 1/Δ. A macro,
/// so that each mode's ray loop holds it as a closure over its own locals, which stay in
/// registers (as a function taking them it cost the MIP walk more).
macro_rules! after {
    ($positions:ident, $n:ident, $inv_step:ident, $start:ident) => {
        |d: f32, from: u32| {
            if !d.is_finite() {
                return $n;
            }
            // Jump close (never past the answer), then step to the first start at or past d.
            let guess =
                ((d * $inv_step + 1.0 - $positions.offset).max(0.0) as u32).saturating_sub(1);
            let mut i = from.max(guess).min($n);
            while i < $n && $start(i) < d {
                i += 1;
            }
            i
        }
    };
}
// ANCHOR_END: skip

mod composite;
mod mip;
mod shading;
mod table;
mod taps;
#[cfg(test)]
mod tests;
mod walk;

pub use crate::blocks::{BLOCK, BRICK, Blocks, clearance};
pub use shading::Prepared;
pub use table::{CorrectedTable, MAX_REFINE, TABLE_TOLERANCE, corrected_table};

use crate::blocks::*;
use composite::*;
use mip::*;
use shading::*;
use table::*;
use taps::*;
use walk::*;

use crate::camera::{Camera, Ray};
use crate::classification::{Classify, Lut};
use crate::compositing::{Accumulator, opacity_correction};
use crate::gradient::{gradient, normal, normal_length};
use crate::illumination::Light;
use crate::integral::Rule;
use crate::reconstruction::Filter;
use crate::render::{Buffer, Classification, Image, RenderSettings, RenderStats, ScalarColour};
use crate::traversal::{Mode, Order, Segments, jitter_offset};
use crate::volume::ScalarField;
use glam::{Mat4, Vec3, Vec4};

/// Whether the fast path draws these settings exactly as the reference would (up to the
/// documented table tolerance). Its lanes are built around trilinear's eight taps from one
/// brick, so the cubic and sinc filters (64 and up to 4096 taps) stay on the reference.
pub fn supports(settings: &RenderSettings) -> bool {
    let s = settings;
    matches!(s.mode, Mode::Composite | Mode::Mip)
        && s.filter == Filter::Trilinear
        && s.classification == Classification::Post
        && s.planes.is_none()
        && s.rule == Rule::Left
        && s.order == Order::FrontToBack
        && s.gradient_opacity.is_none()
        && s.buffer == Buffer::F32
        && s.opacity_correction
        && (s.mode == Mode::Composite || s.shading.is_none())
        && !(s.shadows && s.shading.is_some())
}

/// Renders like [`crate::render::render`], faster, where [`supports`] says so; `None`
/// otherwise. `blocks` is the field's [`Blocks`] (build it once per volume).
pub fn render(
    field: &ScalarField,
    lut: &Lut,
    blocks: &Blocks,
    camera: &Camera,
    settings: &RenderSettings,
) -> Option<(Image, RenderStats)> {
    render_counted(field, lut, blocks, camera, settings).map(|(image, stats, _)| (image, stats))
}

/// What every ray of a frame reads, prepared once by [`render_counted`].
struct Frame<'a> {
    field: &'a ScalarField,
    lut: &'a Lut,
    blocks: &'a Blocks,
    camera: &'a Camera,
    settings: &'a RenderSettings,
    /// The corrected table for the nominal step.
    table: &'a CorrectedTable,
    taps: Taps<'a>,
    /// Per block (composite): may it be seen, and its clearance to the nearest that may.
    visible: &'a [bool],
    clear: &'a [u8],
    /// Per block (MIP): its max beside its group's.
    tops: &'a [(f32, f32)],
    /// The node gradients, where Phong reads ∇s from them.
    node_gradients: Option<&'a [Vec4]>,
    lighting: Option<Lighting>,
    /// The lighting, where a group's four lanes are lit at once (a headlight and a whole
    /// shininess).
    headlight4: Option<Lighting>,
    /// Whether four samples may be located at once (a grid of at most 2²⁴ bricks).
    lanes: bool,
    /// The tight loop of unshaded full-length segments, where it applies.
    unshaded: Option<Unshaded<'a>>,
    box_max: Vec3,
    spacing: Vec3,
    inv_spacing: Vec3,
    step_len: f32,
    inv_step: f32,
    delta0: f32,
    /// Central differences of the trilinear interpolant (the node gradients' estimator).
    central: bool,
    /// The gradient's step h, in voxels.
    h: f32,
    /// The last node's voxel coordinates.
    top: Vec3,
    /// The corner of the interior where ∇s needs no clipped offset.
    interior_hi: Vec3,
}

/// One ray's samples: the segments from its entry, in voxel coordinates.
struct March {
    entry_v: Vec3,
    dir_v: Vec3,
    segments: Segments,
    /// The segment count.
    n: u32,
    positions: Positions,
    offset: f32,
    inv_step: f32,
    /// The start of the last segment: a block entered past it holds no sample.
    t_last: f32,
}

impl Frame<'_> {
    /// ∇s at `pv` (voxel coordinates), located at `at`: by central differences, inside the
    /// grid from the direct taps (or the node gradients), at the faces with the reference's
    /// clipped offsets; other estimators as the reference computes them.
    #[inline(always)]
    fn grad(&self, pv: Vec3, at: Located) -> Vec3 {
        if self.central
            && pv.cmpge(Vec3::splat(self.h)).all()
            && pv.cmple(self.top - self.h).all()
        {
            if let Some(nodes) = self.node_gradients {
                return self.taps.at4(nodes, at).truncate();
            }
            let d = |axis: Vec3, sp: f32| {
                (self.taps.sample(pv + axis * self.h) - self.taps.sample(pv - axis * self.h))
                    / (2.0 * self.h * sp)
            };
            Vec3::new(
                d(Vec3::X, self.spacing.x),
                d(Vec3::Y, self.spacing.y),
                d(Vec3::Z, self.spacing.z),
            )
        } else if self.central {
            // At the faces the reference's offsets x ± h are clipped to the box, making the
            // difference one-sided; the same quotients from the direct self.taps. Along an axis
            // on which the sample is still inside, the difference is a self.central one, which
            // the node gradients give as inside the grid (∂s/∂x of a node does not depend on
            // its y and z lying on a face).
            let nodes = self
                .node_gradients
                .map(|nodes| self.taps.at4(nodes, at).truncate());
            let face = FaceSample {
                taps: &self.taps,
                nodes,
                pv,
                h: self.h,
                top: self.top,
                spacing: self.spacing,
            };
            Vec3::new(face.axis::<0>(), face.axis::<1>(), face.axis::<2>())
        } else {
            gradient(self.field, pv, &self.settings.gradient)
        }
    }

    /// The colour of pixel (x, y) and the samples its ray took.
    #[inline(always)]
    fn trace(&self, seen: &mut Maxima, x: u32, y: u32) -> (Vec3, u64) {
        let Frame {
            field,
            lut,
            camera,
            settings,
            box_max,
            inv_spacing,
            step_len,
            inv_step,
            ..
        } = *self;
        let grid = field.grid();
        let ray = camera.ray(x, y);
        let Some((t_entry, t_exit)) = ray.box_interval(Vec3::ZERO, box_max) else {
            return (settings.background, 0);
        };
        let offset = settings
            .jitter
            .map_or(1.0, |seed| jitter_offset(seed, x, y));
        // Clipping as the reference clips (no clip keeps the interval); a ray whose composite
        // the cap starts is the reference's.
        let (t_entry, t_exit) = match settings.clip.interval(grid, &ray, (t_entry, t_exit), 0.0)
        {
            None => return (settings.background, 0),
            Some(c) if c.through_plane && settings.clip.cap && settings.mode != Mode::Mip => {
                let r = crate::render::cast_ray(field, lut, &ray, settings, offset);
                return (r.colour, r.samples as u64);
            }
            Some(c) => (c.t_entry, c.t_exit),
        };
        let segments = Segments::new(t_exit - t_entry, step_len, offset);
        if segments.step_len > step_len {
            // A ray so long that its step was raised (traversal::MAX_SEGMENTS): the table is
            // for the nominal step, so this ray is the reference's.
            let r = crate::render::cast_ray(field, lut, &ray, settings, offset);
            return (r.colour, r.samples as u64);
        }
        let entry = (ray.origin + ray.dir * t_entry).clamp(Vec3::ZERO, box_max);
        // The ray in voxel coordinates: sample i at entry_v + dir_v·start(i).
        let (entry_v, dir_v) = (entry * inv_spacing, ray.dir * inv_spacing);
        let n = segments.len();
        let positions = Positions::new(entry_v, dir_v, offset.clamp(1e-4, 1.0), step_len);
        let march = March {
            entry_v,
            dir_v,
            segments,
            n,
            positions,
            offset,
            inv_step,
            t_last: positions.start(n - 1),
        };
        match settings.mode {
            Mode::Mip => trace_mip(self, &march, seen, x),
            _ => trace_composite(self, &march, &ray),
        }
    }
}

/// [`render`], with the samples each ray took, row by row (the acceleration lesson's
/// figure). The frame's inputs are prepared once (`Frame`); each ray is traced by its
/// mode's function (`trace_mip`, `trace_composite`).
pub fn render_counted(
    field: &ScalarField,
    lut: &Lut,
    blocks: &Blocks,
    camera: &Camera,
    settings: &RenderSettings,
) -> Option<(Image, RenderStats, Vec<u32>)> {
    if !supports(settings) {
        return None;
    }
    let grid = field.grid();
    let dims = grid.dims();
    let spacing = grid.spacing();
    let box_max = grid.box_max();
    let delta0 = grid.delta0();
    let step_len = settings.step_len(delta0);
    let table = corrected_table(lut, step_len, delta0);
    let taps = Taps::new(blocks, dims);
    // Per block: may it be seen (composite: any opacity over its s-range), and how far to
    // the nearest that may; MIP's groups.
    let visibility = (settings.mode != Mode::Mip).then(|| blocks.visibility(lut));
    let (visible, clear) = visibility
        .as_deref()
        .map_or((&[][..], &[][..]), |v| (&v.visible[..], &v.clear[..]));
    let tops = match settings.mode {
        Mode::Mip => blocks.tops(),
        _ => &[],
    };
    let inv_spacing = spacing.recip();
    let inv_step = step_len.recip();
    let central = settings.gradient.estimator == crate::gradient::Estimator::Central
        && settings.gradient.filter == Filter::Trilinear;
    let h = settings.gradient.h;
    let top = Vec3::new(
        (dims[0] - 1) as f32,
        (dims[1] - 1) as f32,
        (dims[2] - 1) as f32,
    );
    // ∇s by central differences; inside the grid the direct taps, at the faces the
    // reference (whose offsets are clipped there). With offsets of one voxel (the default),
    // the central difference of the trilinear interpolant, (s(p + e) − s(p − e)) / 2h_w, is
    // the trilinear interpolant of the nodes' central differences — shifting the taps by a
    // node commutes with interpolating them — so inside the grid it is read from the
    // precomputed node gradients: one interpolation of a vector instead of six of s.
    let node_gradients =
        (settings.shading.is_some() && central && h == 1.0).then(|| blocks.gradients(field));
    let interior_hi = top - h;
    let lighting = settings.shading.as_ref().map(|sh| Lighting {
        phong: Prepared::new(&sh.phong),
        light: sh.light,
        zero_gradient: crate::gradient::zero_gradient(field),
        guard: settings.gradient_guard,
    });
    // Where the four lanes of a group are lit at once: a headlight and a whole shininess.
    let headlight4 = lighting.filter(|l| l.light == Light::Headlight && l.phong.has_lanes());
    // Whether four samples may be located at once (a grid of at most 2²⁴ bricks).
    let lanes = taps.lanes();
    let unshaded = (settings.shading.is_none() && lanes).then_some(Unshaded {
        taps,
        table: &table,
        until: settings.early_termination,
    });
    let frame = Frame {
        field,
        lut,
        blocks,
        camera,
        settings,
        table: &table,
        taps,
        visible,
        clear,
        tops,
        node_gradients,
        lighting,
        headlight4,
        lanes,
        unshaded,
        box_max,
        spacing,
        inv_spacing,
        step_len,
        inv_step,
        delta0,
        central,
        h,
        top,
        interior_hi,
    };
    let traced = crate::render::per_pixel_tiled(
        camera.width,
        camera.height,
        crate::render::TILE,
        &|_| {},
        |seen: &mut Maxima, x, y| frame.trace(seen, x, y),
    );
    let samples = traced.iter().map(|&(_, n)| n).sum();
    let counts = traced
        .iter()
        .map(|&(_, n)| n.min(u32::MAX as u64) as u32)
        .collect();
    let pixels = traced.into_iter().map(|(c, _)| c).collect();
    let stats = RenderStats {
        rays: camera.width as u64 * camera.height as u64,
        samples,
    };
    Some((
        Image {
            width: camera.width,
            height: camera.height,
            pixels,
        },
        stats,
        counts,
    ))
}
