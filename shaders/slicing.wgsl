// Texture slicing (lesson 7; book chapter "Hardware volume rendering"): proxy polygons
// sample the volume texture, the transfer function classifies each fragment, and the
// fixed-function blender composites the polygons — the blend equation is the discrete
// volume rendering integral.
//
// Reconstruction and the TF lookup are done by hand with textureLoad, exactly as the CPU
// renderer does them: R32Float textures are not filterable without a device feature, and
// by-hand filtering keeps the GPU and CPU images comparable to float precision.

struct Params {
    clip_from_world: mat4x4<f32>,
    // xyz: the eye; w: 1 for perspective, 0 for orthographic.
    eye: vec4<f32>,
    // xyz: the viewing direction (unit); w: the distance between slice planes along `normal`.
    forward: vec4<f32>,
    // xyz: the slice planes' unit normal; w: Δ₀, the reference length of the TF's opacity.
    normal: vec4<f32>,
    // xyz: voxel spacing; w: 1 for 2-D slicing (sample the nearest data slice), else 0.
    spacing: vec4<f32>,
    // xyz: nodes per axis; w: LUT entries.
    dims: vec4<u32>,
    // x: filter (0 nearest, 1 trilinear); y: classification (0 post, 1 pre-classified
    // volume, 2 pre-integrated, 3 a 2-D TF); z: the 2-D stack's axis; w: the 2-D TF's
    // entries along g.
    options: vec4<u32>,
    // x: pre-integrated: the table's segment length d, world units. 2-D TF: y g₉₉.₅ (s per
    // Δ₀; 0: every g is 0), z the gradient's step h (voxels), w 1 for forward differences.
    table: vec4<f32>,
    // Clipping. xyz: the crop box's low corner (world); w: 1 if there is a crop box.
    crop_lo: vec4<f32>,
    // xyz: the crop box's high corner; w: 1 if there is a clipping plane.
    crop_hi: vec4<f32>,
    // xyz: the plane's unit normal N; w: D. The half-space N·x ≤ D is kept.
    clip_plane: vec4<f32>,
    // Half-angle slicing: the light buffer's clip transform, an orthographic view along the
    // light's direction of travel.
    light_clip_from_world: mat4x4<f32>,
    // The light buffer's texel coordinates of a world point x, dot(xyz, x) + w, along its
    // width (u) and its height (v); texel centres at whole numbers.
    light_u: vec4<f32>,
    light_v: vec4<f32>,
    // xyz: the direction toward a directional light; w: 1 for it, 0 for the headlight.
    light: vec4<f32>,
    // Phong's I_a, I_p, k_d, k_s.
    phong: vec4<f32>,
    // x: Phong's n; y: the zero-gradient guard (s per world unit); z: the light's path through
    // one slab, ℓ_L = spacing / |n·L|, over Δ₀.
    shading: vec4<f32>,
    // x: 1 to shade (Phong); y: 1 for shadows (read the light buffer); z: 1 for two-sided.
    lighting: vec4<u32>,
};

@group(0) @binding(0) var<uniform> params: Params;
// r: s ∈ [0,1] (negative marks an empty voxel), or premultiplied (α·rgb, α) if pre-classified.
@group(0) @binding(1) var volume: texture_3d<f32>;
// One row of LUT entries at s = i/(n−1), non-premultiplied RGBA; pre-integrated: the n×n
// table, texel (i, j) = premultiplied (C, α) of a segment from s = i/(n−1) to s = j/(n−1).
@group(0) @binding(2) var lut: texture_2d<f32>;
// 2-D slicing: the stack of 2-D slices along `options.z` (layer k = data slice k; texel
// (x, y) = the node at the two other axes in increasing order). A 1×1×1 dummy otherwise.
@group(0) @binding(3) var stack: texture_2d_array<f32>;
// Half-angle slicing's light buffer: α accumulated from the light by the slices drawn so far
// (a 1×1 stand-in otherwise, and while the light pass draws into it).
@group(0) @binding(4) var light_buffer: texture_2d<f32>;

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    // The plane's share of the spacing: ½ for a 2-D stack's end planes, else 1.
    @location(1) @interpolate(flat) weight: f32,
};

// ANCHOR: vertex
@vertex
fn vs_main(@location(0) world: vec3<f32>, @location(1) weight: f32) -> VertexOut {
    return VertexOut(params.clip_from_world * vec4<f32>(world, 1.0), world, weight);
}
// ANCHOR_END: vertex

// The light pass draws the same polygons as seen from the light.
@vertex
fn vs_light(@location(0) world: vec3<f32>, @location(1) weight: f32) -> VertexOut {
    return VertexOut(params.light_clip_from_world * vec4<f32>(world, 1.0), world, weight);
}

fn node(i: vec3<i32>) -> vec4<f32> {
    let top = vec3<i32>(params.dims.xyz) - vec3<i32>(1);
    return textureLoad(volume, clamp(i, vec3<i32>(0), top), 0);
}

// Nearest node, or trilinear as seven lerps over the cell (clamp-to-edge), in voxel
// coordinates; an empty (negative) tap makes the result empty.
fn reconstruct(p: vec3<f32>) -> vec4<f32> {
    let top = vec3<f32>(params.dims.xyz) - vec3<f32>(1.0);
    if params.options.x == 0u {
        return node(vec3<i32>(floor(clamp(p, vec3<f32>(0.0), top) + vec3<f32>(0.5))));
    }
    let cell_top = max(top - vec3<f32>(1.0), vec3<f32>(0.0));
    let i0 = min(floor(max(p, vec3<f32>(0.0))), cell_top);
    let f = clamp(p - i0, vec3<f32>(0.0), vec3<f32>(1.0));
    let i = vec3<i32>(i0);
    let one = vec3<i32>(select(vec3<f32>(1.0), vec3<f32>(0.0), top < vec3<f32>(0.5)));
    let c000 = node(i);
    let c100 = node(i + vec3<i32>(one.x, 0, 0));
    let c010 = node(i + vec3<i32>(0, one.y, 0));
    let c110 = node(i + vec3<i32>(one.x, one.y, 0));
    let c001 = node(i + vec3<i32>(0, 0, one.z));
    let c101 = node(i + vec3<i32>(one.x, 0, one.z));
    let c011 = node(i + vec3<i32>(0, one.y, one.z));
    let c111 = node(i + one);
    if params.options.y == 0u {
        let lowest = min(min(min(c000.r, c100.r), min(c010.r, c110.r)), min(min(c001.r, c101.r), min(c011.r, c111.r)));
        if lowest < 0.0 {
            return vec4<f32>(-1.0);
        }
    }
    let c00 = c000 + f.x * (c100 - c000);
    let c10 = c010 + f.x * (c110 - c010);
    let c01 = c001 + f.x * (c101 - c001);
    let c11 = c011 + f.x * (c111 - c011);
    let c0 = c00 + f.y * (c10 - c00);
    let c1 = c01 + f.y * (c11 - c01);
    return c0 + f.z * (c1 - c0);
}

fn stack_texel(i: vec2<i32>, layer: i32) -> vec4<f32> {
    let size = vec2<i32>(textureDimensions(stack));
    return textureLoad(stack, clamp(i, vec2<i32>(0), size - vec2<i32>(1)), layer, 0);
}

// Nearest or bilinear reconstruction inside data slice `layer` of the 2-D stack at in-slice
// coordinates `q` (clamp-to-edge; an empty tap makes the result empty).
fn reconstruct_2d(q: vec2<f32>, layer: i32) -> vec4<f32> {
    let top = vec2<f32>(textureDimensions(stack)) - vec2<f32>(1.0);
    if params.options.x == 0u {
        return stack_texel(vec2<i32>(floor(clamp(q, vec2<f32>(0.0), top) + vec2<f32>(0.5))), layer);
    }
    let cell_top = max(top - vec2<f32>(1.0), vec2<f32>(0.0));
    let i0 = min(floor(max(q, vec2<f32>(0.0))), cell_top);
    let f = clamp(q - i0, vec2<f32>(0.0), vec2<f32>(1.0));
    let i = vec2<i32>(i0);
    let one = vec2<i32>(select(vec2<f32>(1.0), vec2<f32>(0.0), top < vec2<f32>(0.5)));
    let c00 = stack_texel(i, layer);
    let c10 = stack_texel(i + vec2<i32>(one.x, 0), layer);
    let c01 = stack_texel(i + vec2<i32>(0, one.y), layer);
    let c11 = stack_texel(i + one, layer);
    if params.options.y == 0u && min(min(c00.r, c10.r), min(c01.r, c11.r)) < 0.0 {
        return vec4<f32>(-1.0);
    }
    let c0 = c00 + f.x * (c10 - c00);
    let c1 = c01 + f.x * (c11 - c01);
    return c0 + f.y * (c1 - c0);
}

// The LUT read back by linear interpolation between entries, as `Lut::classify` does.
fn classify(s: f32) -> vec4<f32> {
    if s < 0.0 {
        return vec4<f32>(0.0);
    }
    let n = params.dims.w;
    let x = clamp(s, 0.0, 1.0) * f32(n - 1u);
    let i = min(u32(x), n - 2u);
    let a = textureLoad(lut, vec2<u32>(i, 0u), 0);
    let b = textureLoad(lut, vec2<u32>(i + 1u, 0u), 0);
    return a + (x - f32(i)) * (b - a);
}

// `gradient::gradient` with central or forward differences at voxel position p, in s per
// world unit; w is 0 where a tap is empty (the CPU's NaN).
fn gradient(p: vec3<f32>) -> vec4<f32> {
    let h = params.table.z;
    let forward = params.table.w > 0.5;
    var g = vec3<f32>(0.0);
    var filled = true;
    for (var axis = 0; axis < 3; axis++) {
        let top = f32(params.dims[axis] - 1u);
        let x = clamp(p[axis], 0.0, top);
        var range = vec2<f32>(max(x - h, 0.0), min(x + h, top));
        if forward {
            if x + h <= top {
                range = vec2<f32>(x, x + h);
            } else if x - h >= 0.0 {
                range = vec2<f32>(x - h, x);
            } else {
                range = vec2<f32>(0.0, top);
            }
        }
        let dx = (range.y - range.x) * params.spacing[axis];
        if dx <= 0.0 {
            continue;
        }
        var a = p;
        var b = p;
        a[axis] = range.x;
        b[axis] = range.y;
        let sa = reconstruct(a).r;
        let sb = reconstruct(b).r;
        g[axis] = (sb - sa) / dx;
        filled = filled && sa >= 0.0 && sb >= 0.0;
    }
    return vec4<f32>(g, select(0.0, 1.0, filled));
}

// `Tf2dLut::lookup` at s for the gradient g (w = 0: empty): g is ‖∇s‖·Δ₀ over g₉₉.₅, clamped
// to [0, 1]; bilinear in the n_s×n_g table, along s first, lerping as glam does.
fn classify_2d(s: f32, g: vec4<f32>) -> vec4<f32> {
    if s < 0.0 || g.w == 0.0 {
        return vec4<f32>(0.0);
    }
    let scale = params.table.y;
    var gn = 0.0;
    if scale > 0.0 {
        gn = clamp(length(g.xyz) * params.normal.w / scale, 0.0, 1.0);
    }
    let n_s = params.dims.w;
    let n_g = params.options.w;
    let x = clamp(s, 0.0, 1.0) * f32(n_s - 1u);
    let y = gn * f32(n_g - 1u);
    let i = min(u32(x), n_s - 2u);
    let j = min(u32(y), n_g - 2u);
    let tx = x - f32(i);
    let ty = y - f32(j);
    let row0 = textureLoad(lut, vec2<u32>(i, j), 0) * (1.0 - tx) + textureLoad(lut, vec2<u32>(i + 1u, j), 0) * tx;
    let row1 = textureLoad(lut, vec2<u32>(i, j + 1u), 0) * (1.0 - tx) + textureLoad(lut, vec2<u32>(i + 1u, j + 1u), 0) * tx;
    return row0 * (1.0 - ty) + row1 * ty;
}

// ANCHOR: preintegrated
// The table entry of the segment from s_front to s_back, bilinear between entries (along
// s_front first, as `PreIntegrated::lookup`); empty if either end is empty.
fn preintegrated(s_front: f32, s_back: f32) -> vec4<f32> {
    if s_front < 0.0 || s_back < 0.0 {
        return vec4<f32>(0.0);
    }
    let n = params.dims.w;
    let x = clamp(s_front, 0.0, 1.0) * f32(n - 1u);
    let y = clamp(s_back, 0.0, 1.0) * f32(n - 1u);
    let i = min(u32(x), n - 2u);
    let j = min(u32(y), n - 2u);
    let fx = x - f32(i);
    let r0 = textureLoad(lut, vec2<u32>(i, j), 0);
    let r0b = textureLoad(lut, vec2<u32>(i + 1u, j), 0);
    let r1 = textureLoad(lut, vec2<u32>(i, j + 1u), 0);
    let r1b = textureLoad(lut, vec2<u32>(i + 1u, j + 1u), 0);
    let a = r0 + fx * (r0b - r0);
    let b = r1 + fx * (r1b - r1);
    return a + (y - f32(j)) * (b - a);
}
// ANCHOR_END: preintegrated

// Whether a fragment is outside the crop box or the kept half-space (it adds nothing).
fn clipped(world: vec3<f32>) -> bool {
    if params.crop_lo.w > 0.5 && (any(world < params.crop_lo.xyz) || any(world > params.crop_hi.xyz)) {
        return true;
    }
    return params.crop_hi.w > 0.5 && dot(params.clip_plane.xyz, world) > params.clip_plane.w;
}

// The non-premultiplied RGBA of the reconstructed `c` at voxel position p with gradient g
// (read by a 2-D TF only): the LUT, the 2-D TF, or the pre-classified colour un-premultiplied.
fn classified(c: vec4<f32>, p: vec3<f32>, g: vec4<f32>) -> vec4<f32> {
    if params.options.y == 1u {
        return vec4<f32>(select(vec3<f32>(0.0), c.rgb / c.a, c.a > 0.0), c.a);
    }
    if params.options.y == 3u {
        return classify_2d(c.r, g);
    }
    return classify(c.r);
}

// ANCHOR: light_transmittance
// T_L at a world point of the slice being drawn: 1 − A from the light buffer (what the slices
// before it let through, bilinear between texels), times the light's path through the
// sample's own half slab, (1 − α)^(ℓ_L/2Δ₀): the buffer ends half a slab before the slice.
fn light_transmittance(world: vec3<f32>, alpha: f32) -> f32 {
    let uv = vec2<f32>(dot(params.light_u.xyz, world) + params.light_u.w, dot(params.light_v.xyz, world) + params.light_v.w);
    let size = vec2<i32>(textureDimensions(light_buffer));
    let top = vec2<f32>(size - vec2<i32>(1));
    let q = clamp(uv, vec2<f32>(0.0), top);
    let i0 = min(floor(q), max(top - vec2<f32>(1.0), vec2<f32>(0.0)));
    let f = q - i0;
    let i = vec2<i32>(i0);
    let one = vec2<i32>(select(vec2<f32>(1.0), vec2<f32>(0.0), top < vec2<f32>(0.5)));
    let a00 = textureLoad(light_buffer, i, 0).a;
    let a10 = textureLoad(light_buffer, i + vec2<i32>(one.x, 0), 0).a;
    let a01 = textureLoad(light_buffer, i + vec2<i32>(0, one.y), 0).a;
    let a11 = textureLoad(light_buffer, i + one, 0).a;
    let a0 = a00 + f.x * (a10 - a00);
    let a1 = a01 + f.x * (a11 - a01);
    let a = a0 + f.y * (a1 - a0);
    return (1.0 - a) * pow(1.0 - alpha, 0.5 * params.shading.z);
}
// ANCHOR_END: light_transmittance

// `Sampler::shade` with the zero-gradient guard on: Phong along this fragment's ray, its
// light-dependent terms scaled by T_L with shadows; the unshaded colour where the gradient has
// no normal.
fn shaded(rgba: vec4<f32>, g: vec4<f32>, world: vec3<f32>, dir: vec3<f32>) -> vec3<f32> {
    let len = length(g.xyz);
    if !(g.w > 0.0 && len < 3.0e38 && len > params.shading.y) {
        return rgba.rgb;
    }
    let to_eye = -dir;
    var to_light = to_eye;
    if params.light.w > 0.5 {
        to_light = params.light.xyz;
    }
    var t_light = 1.0;
    if params.lighting.y == 1u {
        t_light = light_transmittance(world, rgba.a);
    }
    let t = phong_terms(params.phong, params.shading.x, params.lighting.z == 1u, g.xyz / len, to_light, to_eye);
    return phong_shade(rgba.rgb, t, t_light);
}

// ANCHOR: fragment
@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    if clipped(in.world) {
        discard;
    }
    let p = in.world / params.spacing.xyz;
    // The segment this slice stands for: its share of the plane spacing along this
    // fragment's ray.
    var dir = params.forward.xyz;
    if params.eye.w > 0.5 {
        dir = normalize(in.world - params.eye.xyz);
    }
    let seg_len = in.weight * params.forward.w / abs(dot(dir, params.normal.xyz));
    if params.options.y == 2u {
        // Pre-integrated: s here and where the ray meets the next slice, the table's (C, α)
        // for that pair, corrected from the table's length d to this segment's.
        let back = (in.world + dir * seg_len) / params.spacing.xyz;
        let v = preintegrated(reconstruct(p).r, reconstruct(back).r);
        if v.a <= 0.0 {
            return vec4<f32>(0.0);
        }
        let alpha = 1.0 - pow(1.0 - min(v.a, 1.0), seg_len / params.table.x);
        return vec4<f32>(v.rgb * (alpha / v.a), alpha);
    }
    var c: vec4<f32>;
    if params.spacing.w > 0.5 {
        // 2-D slicing: the polygon lies on data slice `layer` of the stack along axis a;
        // reconstruct bilinearly within that 2-D slice.
        let a = params.options.z;
        let layer = i32(floor(p[a] + 0.5));
        var q = vec2<f32>(p.y, p.z);
        if a == 1u {
            q = vec2<f32>(p.x, p.z);
        } else if a == 2u {
            q = vec2<f32>(p.x, p.y);
        }
        c = reconstruct_2d(q, layer);
    } else {
        c = reconstruct(p);
    }
    // The gradient, once, for a 2-D TF's g and for shading.
    var g = vec4<f32>(0.0);
    if params.options.y == 3u || params.lighting.x == 1u {
        g = gradient(p);
    }
    let rgba = classified(c, p, g);
    // Opacity correction α_Δ = 1 − (1 − α)^(Δ/Δ₀); the output is premultiplied for blending.
    let alpha = 1.0 - pow(1.0 - rgba.a, seg_len / params.normal.w);
    var rgb = rgba.rgb;
    if params.lighting.x == 1u && alpha > 0.0 {
        rgb = shaded(rgba, g, in.world, dir);
    }
    return vec4<f32>(rgb * alpha, alpha);
}
// ANCHOR_END: fragment

// ANCHOR: light_pass
// The light pass: the slice's opacity over the light's path through its slab, ℓ_L, composited
// front to back from the light into the light buffer. Clipping does not apply: what the eye
// does not see still casts its shadow, as in the reference's light volume.
@fragment
fn fs_light(in: VertexOut) -> @location(0) vec4<f32> {
    let p = in.world / params.spacing.xyz;
    var g = vec4<f32>(0.0);
    if params.options.y == 3u {
        g = gradient(p);
    }
    let rgba = classified(reconstruct(p), p, g);
    return vec4<f32>(1.0 - pow(1.0 - rgba.a, params.shading.z));
}
// ANCHOR_END: light_pass
