// GPU ray casting: one compute invocation per pixel marches its ray through the volume's
// 3-D texture, as the CPU reference does (`render::cast_ray`): the same camera ray, the same
// segments (the first ending at the pixel's jitter offset, the last shorter), one sample per
// segment where the rule places it, the trilinear or nearest taps fetched and weighted here
// (a texture unit's filter weights are fixed point, too coarse for parity), the LUT read as
// `lut_lookup` reads it, opacity correction, front-to-back compositing with early ray
// termination, or back to front; and the scalar modes (MIP, MinIP, average, additive).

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
    // Image width and height, the mode, and the flags below.
    frame: vec4<u32>,
};

const MODE_COMPOSITE: u32 = 0u;
const MODE_ABSORPTION: u32 = 1u;
const MODE_MIP: u32 = 2u;
const MODE_MINIP: u32 = 3u;
const MODE_AVERAGE: u32 = 4u;
const MODE_ADDITIVE: u32 = 5u;

const FLAG_OPACITY_CORRECTION: u32 = 1u;
const FLAG_TRILINEAR: u32 = 2u;
const FLAG_JITTER: u32 = 4u;
const FLAG_BACK_TO_FRONT: u32 = 8u;
const FLAG_TF_COLOUR: u32 = 16u;
const FLAG_RULE_LEFT: u32 = 32u;
const FLAG_RULE_RIGHT: u32 = 64u;

@group(0) @binding(0) var<uniform> params: Params;
// s at the nodes; empty voxels are −1.
@group(0) @binding(1) var volume: texture_3d<f32>;
@group(0) @binding(2) var<storage, read> lut: array<vec4<f32>>;
// Each pixel's jitter offset u ∈ (0, 1] (one entry when there is no jitter).
@group(0) @binding(3) var<storage, read> offsets: array<f32>;
// The image: premultiplied colour is resolved here, so each pixel is final RGB (w unused).
@group(0) @binding(4) var<storage, read_write> image: array<vec4<f32>>;

fn flag(f: u32) -> bool {
    return (params.frame.w & f) != 0u;
}

// `clamp_index`: x ≤ 0 → 0, else ⌊x⌋ capped at n − 1.
fn clamp_index(x: f32, n: u32) -> u32 {
    if x <= 0.0 {
        return 0u;
    }
    return min(u32(x), n - 1u);
}

fn tap(i: u32, j: u32, k: u32) -> f32 {
    return textureLoad(volume, vec3<i32>(i32(i), i32(j), i32(k)), 0).r;
}

fn lerp(a: f32, b: f32, t: f32) -> f32 {
    return a + t * (b - a);
}

// The reconstructed s at voxel position p, or −1 where a tap is empty (the CPU's NaN).
fn sample(p: vec3<f32>) -> f32 {
    let n = params.dims.xyz;
    if !flag(FLAG_TRILINEAR) {
        let q = p + vec3<f32>(0.5);
        return tap(clamp_index(floor(q.x), n.x), clamp_index(floor(q.y), n.y), clamp_index(floor(q.z), n.z));
    }
    // The cell: i ∈ [0, n − 2] (0 when n = 1) and the fraction in it.
    var i0 = vec3<u32>(0u);
    var i1 = vec3<u32>(0u);
    var f = vec3<f32>(0.0);
    for (var a = 0; a < 3; a++) {
        if n[a] > 1u {
            let i = min(clamp_index(floor(p[a]), n[a] - 1u), n[a] - 2u);
            i0[a] = i;
            i1[a] = i + 1u;
            f[a] = clamp(p[a] - f32(i), 0.0, 1.0);
        }
    }
    let c = array<f32, 8>(
        tap(i0.x, i0.y, i0.z), tap(i1.x, i0.y, i0.z),
        tap(i0.x, i1.y, i0.z), tap(i1.x, i1.y, i0.z),
        tap(i0.x, i0.y, i1.z), tap(i1.x, i0.y, i1.z),
        tap(i0.x, i1.y, i1.z), tap(i1.x, i1.y, i1.z),
    );
    for (var k = 0; k < 8; k++) {
        if c[k] < 0.0 {
            return -1.0;
        }
    }
    // The lecture's seven linear interpolations, in the CPU's order.
    let c00 = lerp(c[0], c[1], f.x);
    let c10 = lerp(c[2], c[3], f.x);
    let c01 = lerp(c[4], c[5], f.x);
    let c11 = lerp(c[6], c[7], f.x);
    let c0 = lerp(c00, c10, f.y);
    let c1 = lerp(c01, c11, f.y);
    return lerp(c0, c1, f.z);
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

// `slab_interval` over [0, ∞): the part of the ray inside the box, or t0 > t1 for none.
fn box_interval(ray: Ray) -> vec2<f32> {
    let lo = vec3<f32>(0.0);
    let hi = params.box_max.xyz;
    var t0 = 0.0;
    var t1 = 3.0e38;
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

// A segment's classified, opacity-corrected sample: (α_Δ·rgb, α_Δ).
fn composite_sample(p_world: vec3<f32>, len: f32) -> vec4<f32> {
    let rgba = classify(sample_world(p_world));
    var alpha = rgba.w;
    if alpha <= 0.0 {
        return vec4<f32>(0.0);
    }
    if flag(FLAG_OPACITY_CORRECTION) {
        alpha = 1.0 - pow(1.0 - min(alpha, 1.0), len / params.box_max.w);
    }
    return vec4<f32>(rgba.xyz * alpha, alpha);
}

fn march(ray: Ray, t_entry: f32, t_exit: f32, offset: f32) -> vec3<f32> {
    let background = params.background.xyz;
    let segs = segments(t_exit - t_entry, params.spacing.w, offset);
    let entry = clamp(ray.origin + ray.dir * t_entry, vec3<f32>(0.0), params.box_max.xyz);
    let rule = params.extra.z;
    let n = segs.count;
    let mode = params.frame.z;
    if mode == MODE_COMPOSITE || mode == MODE_ABSORPTION {
        // Absorption multiplies transmittances, which commute: always front to back.
        if mode == MODE_COMPOSITE && flag(FLAG_BACK_TO_FRONT) {
            var c_dst = background;
            for (var k = 0u; k < n; k++) {
                let i = n - 1u - k;
                let seg = segment(segs, i);
                let c = composite_sample(entry + ray.dir * (seg.x + rule * seg.y), seg.y);
                if c.w > 0.0 {
                    c_dst = c.xyz + (1.0 - c.w) * c_dst;
                }
            }
            return c_dst;
        }
        var acc_c = vec3<f32>(0.0);
        var acc_a = 0.0;
        for (var i = 0u; i < n; i++) {
            let seg = segment(segs, i);
            let c = composite_sample(entry + ray.dir * (seg.x + rule * seg.y), seg.y);
            if c.w > 0.0 {
                let t = 1.0 - acc_a;
                acc_c += t * c.xyz;
                acc_a += t * c.w;
            }
            if acc_a >= params.background.w {
                break;
            }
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
        if flag(FLAG_BACK_TO_FRONT) {
            i = n - 1u - k;
        }
        let seg = segment(segs, i);
        let s = sample_world(entry + ray.dir * (seg.x + rule * seg.y));
        if !flag(FLAG_RULE_LEFT) {
            let b = sample_world(entry + ray.dir * seg.x);
            if b >= 0.0 {
                max_s = max(max_s, b);
                min_s = min(min_s, b);
                seen = true;
            }
        }
        if i + 1u == n && !flag(FLAG_RULE_RIGHT) {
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
    if flag(FLAG_TF_COLOUR) {
        return classify(v).xyz;
    }
    return vec3<f32>(clamp(v, 0.0, 1.0));
}

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let w = params.frame.x;
    let h = params.frame.y;
    if id.x >= w || id.y >= h {
        return;
    }
    let ray = camera_ray(id.x, id.y);
    let t = box_interval(ray);
    var colour = params.background.xyz;
    if t.x <= t.y {
        var offset = 1.0;
        if flag(FLAG_JITTER) {
            offset = offsets[id.y * w + id.x];
        }
        colour = march(ray, t.x, t.y, offset);
    }
    image[id.y * w + id.x] = vec4<f32>(colour, 1.0);
}
