// What a replacement march loop (`RayCaster::with_march`, lab 10) is given, besides the ray
// caster's own `sample_world(p) -> f32` (s at world point p, −1 where the volume is empty)
// and `classify(s) -> vec4<f32>` (the LUT's straight RGBA for a segment Δ₀ long; 0 for
// empty). The march function itself is
//   fn march_ray(entry: vec3<f32>, dir: vec3<f32>, length: f32) -> vec3<f32>
// the pixel's colour for the ray from `entry` along the unit `dir`, `length` world units
// inside the volume (after clipping).

// Δ: the segment length, in world units.
fn segment_length() -> f32 {
    return params.spacing.w;
}

// Δ₀: the length the TF's opacities are given for, in world units.
fn reference_length() -> f32 {
    return params.box_max.w;
}

// I₀: the background, seen through what the ray leaves transparent.
fn background() -> vec3<f32> {
    return params.background.xyz;
}

// The accumulated opacity at which a ray stops (`--early-termination`).
fn termination() -> f32 {
    return params.background.w;
}
