// GPU ray casting: one compute invocation per pixel marches its ray through the volume's
// 3-D texture, as the CPU reference does (`render::cast_ray`): the same camera ray, the same
// segments (the first ending at the pixel's jitter offset, the last shorter), one sample per
// segment where the rule places it, the trilinear or nearest taps fetched and weighted here
// (a texture unit's filter weights are fixed point, too coarse for parity), the LUT read as
// `lut_lookup` reads it, gradient-magnitude opacity, Phong shading with the CPU's gradient
// estimators and zero-gradient rule, opacity correction, front-to-back compositing with
// early ray termination, or back to front; the scalar modes (MIP, MinIP, average,
// additive) and the threshold modes with their bisection.

struct Params {
    // Eye point (perspective) or image-plane centre (orthographic); w: 1 for perspective.
    eye: vec4<f32>,
    // Image right; w: half the image plane's width.
    right: vec4<f32>,
    // Image up; w: half its height.
    up: vec4<f32>,
    // Viewing direction; w: 1 where pixels sit on node columns (`Camera::voxel_columns`).
    forward: vec4<f32>,
    // The box's far corner (its near corner is the origin); w: Δ₀.
    box_max: vec4<f32>,
    // Node spacing; w: the segment length Δ in world units.
    spacing: vec4<f32>,
    // Background I₀; w: early termination's A_max.
    background: vec4<f32>,
    // Node columns' spacing along right and up, the rule's offset in a segment, the most
    // segments a ray may have.
    extra: vec4<f32>,
    // Dims; w: LUT entries.
    dims: vec4<u32>,
    // Image width and height, the pre-integration table's side; w: the 2-D TF's entries
    // along g.
    frame: vec4<u32>,
    // Phong's I_a, I_p, k_d, k_s.
    phong: vec4<f32>,
    // Phong's n, the zero-gradient guard (s per world unit), the gradient's step h (voxels),
    // gradient-magnitude opacity's G.
    shading: vec4<f32>,
    // The direction toward a directional light; w: 1 for it, 0 for the headlight.
    light: vec4<f32>,
    // The threshold modes' isovalue and bisection count (as a float), the pre-integration
    // table's segment length (units of Δ₀), the 2-D TF's g₉₉.₅ (s per Δ₀; 0: every g is 0).
    threshold: vec4<f32>,
    // Blocks of BLOCK³ cells per axis; w: the 2-D TF's entries along s.
    blocks: vec4<u32>,
    // The crop box's corners in world units (w unused).
    crop_lo: vec4<f32>,
    crop_hi: vec4<f32>,
    // The clipping plane: the kept half-space N·x ≤ D as (N, D).
    plane: vec4<f32>,
};

const MODE_COMPOSITE: u32 = 0u;
const MODE_ABSORPTION: u32 = 1u;
const MODE_MIP: u32 = 2u;
const MODE_MINIP: u32 = 3u;
const MODE_AVERAGE: u32 = 4u;
const MODE_ADDITIVE: u32 = 5u;
const MODE_THRESHOLD: u32 = 6u;
const MODE_THRESHOLD_ACCUMULATE: u32 = 7u;

// What a pipeline draws, fixed when it is created (`RayCaster` makes one per combination
// it meets): the driver then compiles only the code a frame runs, where branches on uniform
// values would keep every path (shading, Sobel's 54 samples, the thresholds) in the loop.
override MODE: u32 = MODE_COMPOSITE;
override OPACITY_CORRECTION: bool = true;
override TRILINEAR: bool = true;
override JITTER: bool = false;
override BACK_TO_FRONT: bool = false;
override TF_COLOUR: bool = false;
override RULE_LEFT: bool = true;
override RULE_RIGHT: bool = false;
override SHADING: bool = false;
override TWO_SIDED: bool = true;
override GUARD: bool = true;
override HIGHLIGHT_GUARDED: bool = false;
override GRADIENT_TRILINEAR: bool = true;
// The volume's layout: bricks of BRICK_CELLS³ cells, each stored with its far faces, so that a
// cell's eight corners lie in one brick and a ray's next samples a few kilobytes away; or,
// where the bricked copy does not fit the device, x fastest (false).
override BRICKED: bool = true;
// Pre-classification (trilinear): the cell's corners classified, premultiplied, interpolated.
override PRE_CLASSIFICATION: bool = false;
// Pre-integrated classification: each segment's (C, α) from the table, by its ends' s.
override PREINTEGRATED: bool = false;
override GRADIENT_OPACITY: bool = false;
override FORWARD_DIFFERENCES: bool = false;
override SOBEL: bool = false;
// Empty-space skipping (composite and absorption): samples in blocks the TF cannot show
// are not taken, and front to back the ray leaps over them.
override SKIP: bool = true;
// Clipping (`clipping::Clip`): the crop box, the plane, and the cap on the plane's cut.
override CROP: bool = false;
override PLANE: bool = false;
override CAP: bool = false;
// A 2-D transfer function (`tf2d`) classifies by s and the gradient magnitude g.
override TF2D: bool = false;

// Cells per block edge of the min–max grid (`blocks::BLOCK`).
const BLOCK: u32 = 4u;

// The colour of a pixel whose ray met a zero gradient with the guard off.
const GUARD_WARNING: vec3<f32> = vec3<f32>(1.0, 0.0, 1.0);

// Set when the guard kept a sample's unshaded colour, and when a sample met a zero gradient
// with the guard off (the pixel is then GUARD_WARNING).
var<private> guarded: bool;
var<private> guard_hit: bool;

@group(0) @binding(0) var<uniform> params: Params;
// s at the nodes, x fastest; empty voxels are −1.
@group(0) @binding(1) var<storage, read> volume: array<f32>;
@group(0) @binding(2) var<storage, read> lut: array<vec4<f32>>;
// Each pixel's jitter offset u ∈ (0, 1] (one entry when there is no jitter).
@group(0) @binding(3) var<storage, read> offsets: array<f32>;
// Per block of BLOCK³ cells (x fastest), its chessboard distance in blocks to the nearest
// block the TF may show: 0 for one it may show (`blocks::clearance`).
@group(0) @binding(5) var<storage, read> clearance: array<u32>;
// The image: premultiplied colour is resolved here, so each pixel is final RGB (w unused).
@group(0) @binding(4) var<storage, read_write> image: array<vec4<f32>>;
// The pre-integration table (side n = frame.z, for segments threshold.z·Δ₀ long): row j =
// s_back, column i = s_front, (C, α); one unused entry where there is none.
@group(0) @binding(6) var<storage, read> table: array<vec4<f32>>;
// The 2-D TF's table as a 2-D texture, texel (i, j) the entry at s = i/(n_s − 1) (blocks.w
// along s) and g = j/(n_g − 1) (frame.w along g), straight RGBA; 1×1 where there is none.
@group(0) @binding(7) var tf2d: texture_2d<f32>;

// `clamp_index` on each axis: x ≤ 0 → 0, else ⌊x⌋ capped at n − 1.
fn clamp_index(x: vec3<f32>, n: vec3<u32>) -> vec3<u32> {
    return select(min(vec3<u32>(max(x, vec3<f32>(0.0))), n - 1u), vec3<u32>(0u), x <= vec3<f32>(0.0));
}

fn lerp(a: f32, b: f32, t: f32) -> f32 {
    return a + t * (b - a);
}

// The reconstructed s at voxel position p, or −1 where a tap is empty (the CPU's NaN).
fn sample(p: vec3<f32>) -> f32 {
    return reconstruct(p, TRILINEAR);
}

const BRICK_CELLS: u32 = 8u;
const BRICK_NODES: u32 = 9u;

// Bricks per axis: ⌈cells / BRICK_CELLS⌉ (one cell along an axis of one node).
fn brick_counts() -> vec3<u32> {
    return (max(params.dims.xyz, vec3<u32>(2u)) + BRICK_CELLS - 2u) / BRICK_CELLS;
}

// The flat index of local node l of brick b.
fn in_brick(b: vec3<u32>, l: vec3<u32>) -> u32 {
    let nb = brick_counts();
    let brick = (b.z * nb.y + b.y) * nb.x + b.x;
    return brick * (BRICK_NODES * BRICK_NODES * BRICK_NODES) + l.x + BRICK_NODES * (l.y + BRICK_NODES * l.z);
}

// The flat index of node i (a brick's far face holds the next brick's first nodes).
fn node_index(i: vec3<u32>) -> u32 {
    let n = params.dims.xyz;
    if BRICKED {
        let b = min(i / BRICK_CELLS, brick_counts() - 1u);
        return in_brick(b, i - b * BRICK_CELLS);
    }
    return i.x + n.x * i.y + n.x * n.y * i.z;
}

// A trilinear cell: the flat index of its first corner, the steps to the next corner along
// x, y and z (0 along an axis of one node), and the fraction in it.
struct Cell {
    base: u32,
    step: vec3<u32>,
    f: vec3<f32>,
};

// `cell_corners`' cell at voxel position p: i ∈ [0, n − 2] (0 and a zero fraction where
// n = 1) and the fraction in it.
fn cell_at(p: vec3<f32>) -> Cell {
    let n = params.dims.xyz;
    let row = n.x;
    let slab = n.x * n.y;
    let flat = n < vec3<u32>(2u);
    let i = select(min(clamp_index(floor(p), n - 1u), n - 2u), vec3<u32>(0u), flat);
    let f = select(clamp(p - vec3<f32>(i), vec3<f32>(0.0), vec3<f32>(1.0)), vec3<f32>(0.0), flat);
    if BRICKED {
        let b = i / BRICK_CELLS;
        let step = select(vec3<u32>(1u, BRICK_NODES, BRICK_NODES * BRICK_NODES), vec3<u32>(0u), flat);
        return Cell(in_brick(b, i - b * BRICK_CELLS), step, f);
    }
    let step = select(vec3<u32>(1u, row, slab), vec3<u32>(0u), flat);
    return Cell(i.x + row * i.y + slab * i.z, step, f);
}

// s at voxel position p through the trilinear or the nearest filter; −1 where empty. The
// volume is a storage buffer (a plain load per tap, where a software driver's texel fetch
// goes through its format conversion), bricked or x fastest.
fn reconstruct(p: vec3<f32>, trilinear: bool) -> f32 {
    let n = params.dims.xyz;
    if !trilinear {
        let i = clamp_index(floor(p + vec3<f32>(0.5)), n);
        return volume[node_index(i)];
    }
    let cell = cell_at(p);
    let base = cell.base;
    let step = cell.step;
    let f = cell.f;
    let c0 = volume[base];
    let c1 = volume[base + step.x];
    let c2 = volume[base + step.y];
    let c3 = volume[base + step.x + step.y];
    let c4 = volume[base + step.z];
    let c5 = volume[base + step.x + step.z];
    let c6 = volume[base + step.y + step.z];
    let c7 = volume[base + step.x + step.y + step.z];
    if min(min(min(c0, c1), min(c2, c3)), min(min(c4, c5), min(c6, c7))) < 0.0 {
        return -1.0;
    }
    // The lecture's seven linear interpolations, in the CPU's order.
    let c00 = lerp(c0, c1, f.x);
    let c10 = lerp(c2, c3, f.x);
    let c01 = lerp(c4, c5, f.x);
    let c11 = lerp(c6, c7, f.x);
    let c_0 = lerp(c00, c10, f.y);
    let c_1 = lerp(c01, c11, f.y);
    return lerp(c_0, c_1, f.z);
}

// A corner classified and premultiplied: (α·rgb, α); empty is zero.
fn premultiplied(s: f32) -> vec4<f32> {
    let v = classify(s);
    return vec4<f32>(v.xyz * v.w, v.w);
}

fn lerp4(a: vec4<f32>, b: vec4<f32>, t: f32) -> vec4<f32> {
    return a + (b - a) * t;
}

// Pre-classification at voxel position p: the cell's corners classified and premultiplied,
// each channel interpolated as s is, then the colour divided by α again.
fn pre_classified(p: vec3<f32>) -> vec4<f32> {
    let cell = cell_at(p);
    let base = cell.base;
    let step = cell.step;
    let f = cell.f;
    let c00 = lerp4(premultiplied(volume[base]), premultiplied(volume[base + step.x]), f.x);
    let c10 = lerp4(premultiplied(volume[base + step.y]), premultiplied(volume[base + step.x + step.y]), f.x);
    let c01 = lerp4(premultiplied(volume[base + step.z]), premultiplied(volume[base + step.x + step.z]), f.x);
    let c11 = lerp4(premultiplied(volume[base + step.y + step.z]), premultiplied(volume[base + step.x + step.y + step.z]), f.x);
    let v = lerp4(lerp4(c00, c10, f.y), lerp4(c01, c11, f.y), f.z);
    if v.w > 0.0 {
        return vec4<f32>(v.xyz / v.w, v.w);
    }
    return vec4<f32>(0.0);
}

// The first node of the cell `cell_at` reads at voxel position p, and per axis whether the
// cell has a second node along it (not where n = 1).
fn cell_origin(p: vec3<f32>) -> vec3<f32> {
    let n = params.dims.xyz;
    let flat = n < vec3<u32>(2u);
    return vec3<f32>(select(min(clamp_index(floor(p), n - 1u), n - 2u), vec3<u32>(0u), flat));
}

// A corner classified by the 2-D TF with its node's own gradient, premultiplied.
fn premultiplied_2d(s: f32, node: vec3<f32>) -> vec4<f32> {
    let v = classify_2d(s, gradient(node));
    return vec4<f32>(v.xyz * v.w, v.w);
}

// Straight RGBA at voxel position p by the 2-D TF, `g` the gradient there (post): pre-
// classification classifies the cell's corners (nearest: the node) with their own gradients.
fn rgba_2d(p: vec3<f32>, g: vec4<f32>) -> vec4<f32> {
    if !PRE_CLASSIFICATION {
        return classify_2d(reconstruct(p, TRILINEAR), g);
    }
    if !TRILINEAR {
        return classify_2d(reconstruct(p, false), gradient(floor(p + vec3<f32>(0.5))));
    }
    let cell = cell_at(p);
    let base = cell.base;
    let step = cell.step;
    let f = cell.f;
    let o = cell_origin(p);
    let d = vec3<f32>(select(vec3<u32>(0u), vec3<u32>(1u), step > vec3<u32>(0u)));
    let c0 = premultiplied_2d(volume[base], o);
    let c1 = premultiplied_2d(volume[base + step.x], o + vec3<f32>(d.x, 0.0, 0.0));
    let c2 = premultiplied_2d(volume[base + step.y], o + vec3<f32>(0.0, d.y, 0.0));
    let c3 = premultiplied_2d(volume[base + step.x + step.y], o + vec3<f32>(d.x, d.y, 0.0));
    let c4 = premultiplied_2d(volume[base + step.z], o + vec3<f32>(0.0, 0.0, d.z));
    let c5 = premultiplied_2d(volume[base + step.x + step.z], o + vec3<f32>(d.x, 0.0, d.z));
    let c6 = premultiplied_2d(volume[base + step.y + step.z], o + vec3<f32>(0.0, d.y, d.z));
    let c7 = premultiplied_2d(volume[base + step.x + step.y + step.z], o + d);
    let v = lerp4(lerp4(lerp4(c0, c1, f.x), lerp4(c2, c3, f.x), f.y), lerp4(lerp4(c4, c5, f.x), lerp4(c6, c7, f.x), f.y), f.z);
    if v.w > 0.0 {
        return vec4<f32>(v.xyz / v.w, v.w);
    }
    return vec4<f32>(0.0);
}

// Straight RGBA at world point p, post- or pre-classified.
fn sample_rgba(p_world: vec3<f32>) -> vec4<f32> {
    if PRE_CLASSIFICATION && TRILINEAR {
        return pre_classified(p_world / params.spacing.xyz);
    }
    return classify(sample_world(p_world));
}

// `PreIntegrated::lookup`: bilinear between the table's entries, along s_front first; empty
// if either end is.
fn table_lookup(s_front: f32, s_back: f32) -> vec4<f32> {
    if s_front < 0.0 || s_back < 0.0 {
        return vec4<f32>(0.0);
    }
    let n = params.frame.z;
    let x = clamp(vec2<f32>(s_front, s_back), vec2<f32>(0.0), vec2<f32>(1.0)) * f32(n - 1u);
    let i = min(vec2<u32>(x), vec2<u32>(n - 2u));
    let t = x - vec2<f32>(i);
    let row0 = lerp4(table[i.y * n + i.x], table[i.y * n + i.x + 1u], t.x);
    let row1 = lerp4(table[(i.y + 1u) * n + i.x], table[(i.y + 1u) * n + i.x + 1u], t.x);
    return lerp4(row0, row1, t.y);
}

fn sample_world(p_world: vec3<f32>) -> f32 {
    return sample(p_world / params.spacing.xyz);
}

// `lut_lookup`: s clamped to [0, 1], linear between the two entries around it; empty is 0.
fn classify(s: f32) -> vec4<f32> {
    if s < 0.0 {
        return vec4<f32>(0.0);
    }
    let n = params.dims.w;
    let x = clamp(s, 0.0, 1.0) * f32(n - 1u);
    let i = min(u32(x), n - 2u);
    let t = x - f32(i);
    return lut[i] + (lut[i + 1u] - lut[i]) * t;
}

// `Tf2dLut::lookup` at s for the gradient g (w = 0: a tap was empty, the CPU's NaN): g is
// ‖∇s‖·Δ₀ over g₉₉.₅, clamped to [0, 1]; bilinear, along s first, lerping as glam does.
fn classify_2d(s: f32, g: vec4<f32>) -> vec4<f32> {
    if s < 0.0 || g.w == 0.0 {
        return vec4<f32>(0.0);
    }
    let scale = params.threshold.w;
    var gn = 0.0;
    if scale > 0.0 {
        gn = clamp(length(g.xyz) * params.box_max.w / scale, 0.0, 1.0);
    }
    let n_s = params.blocks.w;
    let n_g = params.frame.w;
    let x = clamp(s, 0.0, 1.0) * f32(n_s - 1u);
    let y = gn * f32(n_g - 1u);
    let i = min(u32(x), n_s - 2u);
    let j = min(u32(y), n_g - 2u);
    let tx = x - f32(i);
    let ty = y - f32(j);
    let row0 = textureLoad(tf2d, vec2<u32>(i, j), 0) * (1.0 - tx) + textureLoad(tf2d, vec2<u32>(i + 1u, j), 0) * tx;
    let row1 = textureLoad(tf2d, vec2<u32>(i, j + 1u), 0) * (1.0 - tx) + textureLoad(tf2d, vec2<u32>(i + 1u, j + 1u), 0) * tx;
    return row0 * (1.0 - ty) + row1 * ty;
}

// `offsets`: along one axis of n nodes, x ± h clipped to [0, n − 1]; forward differences
// step ahead, backward at the far face, the whole axis where it is shorter than h.
fn difference_offsets(x_in: f32, h: f32, n: u32, forward: bool) -> vec2<f32> {
    let top = f32(n - 1u);
    let x = clamp(x_in, 0.0, top);
    if forward {
        if x + h <= top {
            return vec2<f32>(x, x + h);
        } else if x - h >= 0.0 {
            return vec2<f32>(x - h, x);
        }
        return vec2<f32>(0.0, top);
    }
    return vec2<f32>(max(x - h, 0.0), min(x + h, top));
}

// A gradient component and whether both its samples were filled (the CPU's NaN otherwise).
struct Derivative {
    value: f32,
    filled: bool,
};

// `difference`: one axis's difference quotient at p between the offsets lo and hi.
fn difference(p: vec3<f32>, axis: i32, range: vec2<f32>, world_per_voxel: f32) -> Derivative {
    var a = p;
    var b = p;
    a[axis] = range.x;
    b[axis] = range.y;
    let dx = (range.y - range.x) * world_per_voxel;
    if dx <= 0.0 {
        return Derivative(0.0, true);
    }
    let trilinear = GRADIENT_TRILINEAR;
    let sa = reconstruct(a, trilinear);
    let sb = reconstruct(b, trilinear);
    return Derivative((sb - sa) / dx, sa >= 0.0 && sb >= 0.0);
}

// ∇s at voxel position p in s per world unit (`gradient::gradient`); w is 0 where a sample
// it needs is empty, so that it has no normal.
fn gradient(p: vec3<f32>) -> vec4<f32> {
    let dims = params.dims.xyz;
    let spacing = params.spacing.xyz;
    let h = params.shading.z;
    let forward = FORWARD_DIFFERENCES;
    var g = vec3<f32>(0.0);
    var filled = true;
    for (var axis = 0; axis < 3; axis++) {
        let range = difference_offsets(p[axis], h, dims[axis], forward);
        if !SOBEL {
            let d = difference(p, axis, range, spacing[axis]);
            g[axis] = d.value;
            filled = filled && d.filled;
            continue;
        }
        // Sobel: the central difference smoothed by [1, 2, 1]/4 along each other axis.
        let u = (axis + 1) % 3;
        let v = (axis + 2) % 3;
        let offsets = array<vec2<f32>, 3>(
            vec2<f32>(-1.0, 1.0), vec2<f32>(0.0, 2.0), vec2<f32>(1.0, 1.0),
        );
        var sum = 0.0;
        for (var iu = 0; iu < 3; iu++) {
            for (var iv = 0; iv < 3; iv++) {
                var q = p;
                q[u] = clamp(p[u] + offsets[iu].x * h, 0.0, f32(dims[u] - 1u));
                q[v] = clamp(p[v] + offsets[iv].x * h, 0.0, f32(dims[v] - 1u));
                let d = difference(q, axis, range, spacing[axis]);
                sum += offsets[iu].y * offsets[iv].y * d.value;
                filled = filled && d.filled;
            }
        }
        g[axis] = sum / 16.0;
    }
    return vec4<f32>(g, select(0.0, 1.0, filled));
}

// `Phong::shade` with this frame's coefficients ([`phong_terms`] in phong.wgsl).
fn phong(rgb: vec3<f32>, normal: vec3<f32>, to_light: vec3<f32>, to_eye: vec3<f32>) -> vec3<f32> {
    let t = phong_terms(params.phong, params.shading.x, TWO_SIDED, normal, to_light, to_eye);
    return phong_shade(rgb, t, 1.0);
}

// A shaded sample's colour (`Sampler::shade`), or the unshaded colour where the gradient has
// no normal; `ok` is false where the guard is off and the sample must be dropped.
struct Shaded {
    rgb: vec3<f32>,
    ok: bool,
};

// `g` is the sample's [`gradient`] (unread without shading).
fn shade(rgb: vec3<f32>, g: vec4<f32>, to_eye: vec3<f32>) -> Shaded {
    if !SHADING {
        return Shaded(rgb, true);
    }
    let len = length(g.xyz);
    if g.w > 0.0 && len < 3.0e38 && len > params.shading.y {
        var to_light = to_eye;
        if params.light.w > 0.5 {
            to_light = params.light.xyz;
        }
        return Shaded(phong(rgb, g.xyz / len, to_light, to_eye), true);
    }
    if GUARD {
        guarded = true;
        return Shaded(rgb, true);
    }
    return Shaded(rgb, false);
}

struct Ray {
    origin: vec3<f32>,
    dir: vec3<f32>,
};

// `Camera::ray`: through the pixel's centre, or down its node column.
fn camera_ray(px: u32, py: u32) -> Ray {
    let w = params.frame.x;
    let h = params.frame.y;
    let right = params.right.xyz;
    let up = params.up.xyz;
    let forward = params.forward.xyz;
    if params.forward.w > 0.5 {
        var ra = 0;
        var ua = 0;
        for (var a = 1; a < 3; a++) {
            if abs(right[a]) > abs(right[ra]) {
                ra = a;
            }
            if abs(up[a]) > abs(up[ua]) {
                ua = a;
            }
        }
        var origin = params.eye.xyz;
        let ix = select(w - 1u - px, px, right[ra] > 0.0);
        let iy_up = h - 1u - py;
        let iy = select(h - 1u - iy_up, iy_up, up[ua] > 0.0);
        origin[ra] = f32(ix) * params.extra.x;
        origin[ua] = f32(iy) * params.extra.y;
        return Ray(origin, forward);
    }
    let u = ((f32(px) + 0.5) / f32(w)) * 2.0 - 1.0;
    let v = 1.0 - ((f32(py) + 0.5) / f32(h)) * 2.0;
    let hw = params.right.w;
    let hh = params.up.w;
    if params.eye.w > 0.5 {
        return Ray(params.eye.xyz, normalize(forward + right * (u * hw) + up * (v * hh)));
    }
    return Ray(params.eye.xyz + right * (u * hw) + up * (v * hh), forward);
}

// `slab_interval`: the part of the ray's [t0, t1] inside the box [lo, hi], or t0 > t1 for
// none.
fn slab_interval(ray: Ray, lo: vec3<f32>, hi: vec3<f32>, t_from: f32, t_to: f32) -> vec2<f32> {
    var t0 = t_from;
    var t1 = t_to;
    for (var a = 0; a < 3; a++) {
        let o = ray.origin[a];
        let d = ray.dir[a];
        if d == 0.0 {
            let tol = 1e-5 * max(abs(hi[a] - lo[a]), 1.0);
            if o < lo[a] - tol || o > hi[a] + tol {
                return vec2<f32>(1.0, 0.0);
            }
            continue;
        }
        var ta = (lo[a] - o) / d;
        var tb = (hi[a] - o) / d;
        if ta > tb {
            let t = ta;
            ta = tb;
            tb = t;
        }
        t0 = max(t0, ta);
        t1 = min(t1, tb);
    }
    return vec2<f32>(t0, t1);
}

// `Segments`: the ray's length inside the box cut into segments of Δ, the first ending at
// u·Δ, the last ending at L.
struct Segments {
    length: f32,
    step_len: f32,
    offset: f32,
    count: u32,
};

fn segments(length: f32, step_len: f32, offset: f32) -> Segments {
    let step = max(step_len, length / params.extra.w);
    let u = clamp(offset, 1e-4, 1.0);
    let rest = max(ceil((length - u * step) / step - 1e-4), 0.0);
    return Segments(length, step, u, u32(rest) + 1u);
}

fn boundary(s: Segments, i: u32) -> f32 {
    if i == 0u {
        return 0.0;
    }
    return (f32(i) - 1.0 + s.offset) * s.step_len;
}

// Segment i's start and length.
fn segment(s: Segments, i: u32) -> vec2<f32> {
    let start = boundary(s, i);
    var end = s.length;
    if i + 1u != s.count {
        end = boundary(s, i + 1u);
    }
    return vec2<f32>(start, end - start);
}

// A segment's classified, shaded, opacity-corrected sample: (α_Δ·rgb, α_Δ); α_Δ = 0 for
// none, and α_Δ = −1 for a sample dropped at a zero gradient with the guard off.
fn composite_sample(p_world: vec3<f32>, len: f32, to_eye: vec3<f32>) -> vec4<f32> {
    // The gradient, once, for a 2-D TF's g (post-classification), shading and Levoy's
    // boundary emphasis; without a 2-D TF only once the sample is known to be visible.
    let p = p_world / params.spacing.xyz;
    let early = TF2D && !PRE_CLASSIFICATION;
    var g = vec4<f32>(0.0);
    if early {
        g = gradient(p);
    }
    var rgba: vec4<f32>;
    if TF2D {
        rgba = rgba_2d(p, g);
    } else {
        rgba = sample_rgba(p_world);
    }
    var alpha = rgba.w;
    if alpha <= 0.0 {
        return vec4<f32>(0.0);
    }
    // Levoy's boundary emphasis: α scaled by the gradient's magnitude per Δ₀ over G (where a
    // sample it needs is empty the CPU's factor is NaN, which `min` drops).
    if (SHADING || GRADIENT_OPACITY) && !early {
        g = gradient(p);
    }
    if GRADIENT_OPACITY && g.w > 0.0 {
        alpha *= min(length(g.xyz) * params.box_max.w / params.shading.w, 1.0);
    }
    let shaded = shade(rgba.xyz, g, to_eye);
    if !shaded.ok {
        return vec4<f32>(0.0, 0.0, 0.0, -1.0);
    }
    if OPACITY_CORRECTION {
        alpha = 1.0 - pow(1.0 - min(alpha, 1.0), len / params.box_max.w);
    }
    return vec4<f32>(shaded.rgb * alpha, alpha);
}

// `Sampler::preintegrated`: the segment from `front` to `back`, `len` long, from the table at
// its ends' s, corrected from the table's length to its own (unless opacity correction is
// off); shading shades C/α with the normal at its middle. α = −1 as for `composite_sample`.
fn preintegrated_sample(front: vec3<f32>, back: vec3<f32>, len: f32, to_eye: vec3<f32>) -> vec4<f32> {
    let d = params.threshold.z;
    var l = d;
    if OPACITY_CORRECTION {
        l = len / params.box_max.w;
    }
    let v = table_lookup(sample_world(front), sample_world(back));
    if v.w <= 0.0 {
        return vec4<f32>(0.0);
    }
    var c = v.xyz;
    var alpha = v.w;
    if l != d {
        alpha = 1.0 - pow(1.0 - min(v.w, 1.0), l / d);
        c = v.xyz * (alpha / v.w);
    }
    if !SHADING {
        return vec4<f32>(c, alpha);
    }
    let g = gradient(0.5 * (front + back) / params.spacing.xyz);
    let shaded = shade(c / alpha, g, to_eye);
    if !shaded.ok {
        return vec4<f32>(0.0, 0.0, 0.0, -1.0);
    }
    return vec4<f32>(shaded.rgb * alpha, alpha);
}

// Segment `seg` (start, length) of the ray from `entry` along `dir`: pre-integrated over the
// whole segment, or one sample where the rule puts it.
fn segment_sample(entry: vec3<f32>, dir: vec3<f32>, seg: vec2<f32>, rule: f32, to_eye: vec3<f32>) -> vec4<f32> {
    if PREINTEGRATED {
        return preintegrated_sample(entry + dir * seg.x, entry + dir * (seg.x + seg.y), seg.y, to_eye);
    }
    return composite_sample(entry + dir * (seg.x + rule * seg.y), seg.y, to_eye);
}

// `refine_crossing`: bisection of the bracket [a, b] (distance from the entry, s) on the
// reconstructed field, then linear interpolation inside the last bracket.
fn refine_crossing(entry: vec3<f32>, dir: vec3<f32>, iso: f32, a_in: vec2<f32>, b_in: vec2<f32>) -> f32 {
    let bisections = u32(params.threshold.y);
    if bisections == 0u {
        return b_in.x;
    }
    var a = a_in;
    var b = b_in;
    for (var k = 0u; k < bisections; k++) {
        let m = 0.5 * (a.x + b.x);
        let sm = sample_world(entry + dir * m);
        if sm < 0.0 {
            break;
        }
        if (a.y < iso) != (sm < iso) {
            b = vec2<f32>(m, sm);
        } else {
            a = vec2<f32>(m, sm);
        }
    }
    var t = 0.5;
    if b.y != a.y {
        t = clamp((iso - a.y) / (b.y - a.y), 0.0, 1.0);
    }
    return a.x + t * (b.x - a.x);
}

// The threshold modes: the first crossing of the isovalue, or every crossing composited.
fn threshold(entry: vec3<f32>, dir: vec3<f32>, segs: Segments, rule: f32) -> vec3<f32> {
    let iso = params.threshold.x;
    let accumulate = MODE == MODE_THRESHOLD_ACCUMULATE;
    var rgba = vec4<f32>(1.0);
    if TF_COLOUR {
        rgba = classify(iso);
    }
    var acc_c = vec3<f32>(0.0);
    var acc_a = 0.0;
    var prev = vec2<f32>(0.0);
    var has_prev = false;
    for (var i = 0u; i < segs.count; i++) {
        let seg = segment(segs, i);
        let p = entry + dir * (seg.x + rule * seg.y);
        let d = length(p - entry);
        let s = sample_world(p);
        if s < 0.0 {
            has_prev = false;
            continue;
        }
        if has_prev && (prev.y < iso) != (s < iso) {
            let d_hit = refine_crossing(entry, dir, iso, prev, vec2<f32>(d, s));
            var g = vec4<f32>(0.0);
            if SHADING {
                g = gradient((entry + dir * d_hit) / params.spacing.xyz);
            }
            let shaded = shade(rgba.xyz, g, -dir);
            if !shaded.ok {
                guard_hit = true;
            }
            var alpha = 1.0;
            if accumulate {
                alpha = rgba.w;
            }
            let t = 1.0 - acc_a;
            acc_c += t * shaded.rgb * alpha;
            acc_a += t * alpha;
            if !accumulate || acc_a >= params.background.w {
                break;
            }
        }
        prev = vec2<f32>(d, s);
        has_prev = true;
    }
    return acc_c + (1.0 - acc_a) * params.background.xyz;
}

// The block a sample at voxel position v reads its taps from: its cell's (trilinear) or its
// node's (nearest; a block holds the nodes on its far faces too).
fn block_of(v: vec3<f32>) -> vec3<u32> {
    let n = params.dims.xyz;
    var cell = clamp_index(floor(v + vec3<f32>(0.5)), n);
    if TRILINEAR {
        let flat = n < vec3<u32>(2u);
        cell = select(min(clamp_index(floor(v), n - 1u), n - 2u), vec3<u32>(0u), flat);
    }
    return min(cell / BLOCK, params.blocks.xyz - 1u);
}

// The clearance of the block holding the sample at world point p (0: it may be seen).
fn clearance_at(p: vec3<f32>) -> u32 {
    let b = block_of(p / params.spacing.xyz);
    let nb = params.blocks.xyz;
    return clearance[b.x + nb.x * (b.y + nb.y * b.z)];
}

// ANCHOR: leap
// The first segment after `i` whose sample may lie outside the cube of blocks within
// clearance c − 1 of the block holding world point p, every block of which the TF cannot
// show. The exit is taken early by a margin far above rounding, so a sample is never
// skipped that lies outside the cube: at worst one inside is looked at again.
fn leap(entry: vec3<f32>, dir: vec3<f32>, p: vec3<f32>, c: u32, segs: Segments, i: u32, rule: f32) -> u32 {
    let spacing = params.spacing.xyz;
    let b = vec3<i32>(block_of(p / spacing));
    let reach = i32(c) - 1;
    let nb = vec3<i32>(params.blocks.xyz);
    // The cube in voxel coordinates (nearest: the nodes' cells shifted by half a voxel).
    var lo = vec3<f32>(max(b - vec3<i32>(reach), vec3<i32>(0)) * i32(BLOCK));
    var hi = vec3<f32>(min(b + vec3<i32>(reach + 1), nb) * i32(BLOCK));
    if !TRILINEAR {
        lo -= vec3<f32>(0.5);
        hi -= vec3<f32>(0.5);
    }
    // Where the ray, from the entry, leaves the cube (voxel coordinates: world / spacing).
    let e = entry / spacing;
    let d = dir / spacing;
    var t_out = 3.0e38;
    for (var a = 0; a < 3; a++) {
        if d[a] > 0.0 {
            t_out = min(t_out, (hi[a] - e[a]) / d[a]);
        } else if d[a] < 0.0 {
            t_out = min(t_out, (lo[a] - e[a]) / d[a]);
        }
    }
    let margin = 1e-3 * params.box_max.w + 4e-6 * length(params.box_max.xyz);
    // Segment j ≥ 1 samples at (j − 1 + u + rule)·Δ (the last one no later).
    let x = (t_out - margin) / segs.step_len + 1.0 - segs.offset - rule;
    return u32(clamp(floor(x), f32(i + 1u), f32(segs.count)));
}
// ANCHOR_END: leap

fn march(ray: Ray, t_entry: f32, t_exit: f32, offset: f32, through_plane: bool) -> vec3<f32> {
    let background = params.background.xyz;
    let segs = segments(t_exit - t_entry, params.spacing.w, offset);
    let entry = clamp(ray.origin + ray.dir * t_entry, vec3<f32>(0.0), params.box_max.xyz);
    let rule = params.extra.z;
    let n = segs.count;
    let mode = MODE;
    let to_eye = -ray.dir;
    // The cap: a ray entering through the clipping plane meets the cut face first, painted
    // opaque with the TF's colour of s there wherever the TF is not transparent.
    if CAP && through_plane && mode == MODE_COMPOSITE {
        var rgba = classify(sample_world(entry));
        if TF2D {
            let p = entry / params.spacing.xyz;
            rgba = classify_2d(sample_world(entry), gradient(p));
        }
        if rgba.w > 0.0 {
            return rgba.xyz;
        }
    }
    if mode == MODE_THRESHOLD || mode == MODE_THRESHOLD_ACCUMULATE {
        return threshold(entry, ray.dir, segs, rule);
    }
    if mode == MODE_COMPOSITE || mode == MODE_ABSORPTION {
        // Absorption multiplies transmittances, which commute: always front to back.
        if mode == MODE_COMPOSITE && BACK_TO_FRONT {
            var c_dst = background;
            for (var k = 0u; k < n; k++) {
                let i = n - 1u - k;
                let seg = segment(segs, i);
                let p = entry + ray.dir * (seg.x + rule * seg.y);
                if SKIP && clearance_at(p) > 0u {
                    continue;
                }
                let c = segment_sample(entry, ray.dir, seg, rule, to_eye);
                if c.w < 0.0 {
                    guard_hit = true;
                } else if c.w > 0.0 {
                    c_dst = c.xyz + (1.0 - c.w) * c_dst;
                }
            }
            return c_dst;
        }
        var acc_c = vec3<f32>(0.0);
        var acc_a = 0.0;
        var i = 0u;
        while i < n {
            let seg = segment(segs, i);
            let p = entry + ray.dir * (seg.x + rule * seg.y);
            if SKIP {
                let c = clearance_at(p);
                if c > 0u {
                    i = leap(entry, ray.dir, p, c, segs, i, rule);
                    continue;
                }
            }
            let c = segment_sample(entry, ray.dir, seg, rule, to_eye);
            if c.w < 0.0 {
                guard_hit = true;
            } else if c.w > 0.0 {
                let t = 1.0 - acc_a;
                acc_c += t * c.xyz;
                acc_a += t * c.w;
            }
            if acc_a >= params.background.w {
                break;
            }
            i++;
        }
        if mode == MODE_ABSORPTION {
            return background * (1.0 - acc_a);
        }
        return acc_c + (1.0 - acc_a) * background;
    }
    // The scalar modes. MIP and MinIP also see every segment boundary, the exit included,
    // as the CPU does.
    var max_s = -3.0e38;
    var min_s = 3.0e38;
    var seen = false;
    var sum = 0.0;
    var weight = 0.0;
    for (var k = 0u; k < n; k++) {
        var i = k;
        if BACK_TO_FRONT {
            i = n - 1u - k;
        }
        let seg = segment(segs, i);
        let s = sample_world(entry + ray.dir * (seg.x + rule * seg.y));
        if !RULE_LEFT {
            let b = sample_world(entry + ray.dir * seg.x);
            if b >= 0.0 {
                max_s = max(max_s, b);
                min_s = min(min_s, b);
                seen = true;
            }
        }
        if i + 1u == n && !RULE_RIGHT {
            let e = sample_world(entry + ray.dir * segs.length);
            if e >= 0.0 {
                max_s = max(max_s, e);
                min_s = min(min_s, e);
                seen = true;
            }
        }
        if s < 0.0 {
            continue;
        }
        max_s = max(max_s, s);
        min_s = min(min_s, s);
        seen = true;
        sum += s * seg.y;
        weight += seg.y;
    }
    if !seen {
        return background;
    }
    var v = max_s;
    if mode == MODE_MINIP {
        v = min_s;
    } else if mode == MODE_AVERAGE && weight > 0.0 {
        v = sum / weight;
    } else if mode == MODE_ADDITIVE {
        v = sum / max(length(params.box_max.xyz), 1.17549435e-38);
    }
    if TF_COLOUR {
        return classify(v).xyz;
    }
    return vec3<f32>(clamp(v, 0.0, 1.0));
}

// ANCHOR: entry
@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let w = params.frame.x;
    let h = params.frame.y;
    if id.x >= w || id.y >= h {
        return;
    }
    let ray = camera_ray(id.x, id.y);
    var t = slab_interval(ray, vec3<f32>(0.0), params.box_max.xyz, 0.0, 3.0e38);
    // Clipping cuts the interval analytically (`Clip::interval`): the crop box is one more
    // slab test; the plane cuts the line at t* = (D − N·o)/(N·d), keeping N·x ≤ D.
    if CROP && t.x <= t.y {
        t = slab_interval(ray, params.crop_lo.xyz, params.crop_hi.xyz, t.x, t.y);
    }
    var through_plane = false;
    if PLANE && t.x <= t.y {
        let n_dot_d = dot(params.plane.xyz, ray.dir);
        let n_dot_o = dot(params.plane.xyz, ray.origin);
        if n_dot_d == 0.0 {
            if n_dot_o > params.plane.w {
                t = vec2<f32>(1.0, 0.0);
            }
        } else {
            let t_star = (params.plane.w - n_dot_o) / n_dot_d;
            if n_dot_d > 0.0 {
                t.y = min(t.y, t_star);
            } else if t_star > t.x {
                t.x = t_star;
                through_plane = true;
            }
        }
    }
    var colour = params.background.xyz;
    if t.x <= t.y {
        var offset = 1.0;
        if JITTER {
            offset = offsets[id.y * w + id.x];
        }
        colour = march(ray, t.x, t.y, offset, through_plane);
    }
    // `guard_pixel`: where the guard was off and needed, or where it acted and is shown.
    if guard_hit {
        colour = GUARD_WARNING;
    } else if guarded && HIGHLIGHT_GUARDED {
        colour = colour + (GUARD_WARNING - colour) * 0.5;
    }
    image[id.y * w + id.x] = vec4<f32>(colour, 1.0);
}
// ANCHOR_END: entry
