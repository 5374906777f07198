// Lab 10's solution: the GPU ray caster's march loop, front to back (chapter 6's sum).
// ANCHOR: lab_march
fn march_ray(entry: vec3<f32>, dir: vec3<f32>, length: f32) -> vec3<f32> {
    let delta = segment_length();
    let n = u32(ceil(length / delta));
    var c = vec3<f32>(0.0);
    var a = 0.0;
    for (var i = 0u; i < n; i++) {
        // Segment i starts at i·Δ; the last one ends at the exit.
        let t = f32(i) * delta;
        let rgba = classify(sample_world(entry + dir * t));
        let alpha = 1.0 - pow(1.0 - min(rgba.w, 1.0), min(delta, length - t) / reference_length());
        c += (1.0 - a) * alpha * rgba.xyz;
        a += (1.0 - a) * alpha;
        if a >= termination() {
            break;
        }
    }
    return c + (1.0 - a) * background();
}
// ANCHOR_END: lab_march
