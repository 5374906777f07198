
// Phong's terms, shared by the slicer and the ray caster (appended to each module).

// glam's `try_normalize`: v scaled by 1/‖v‖ where that is finite and positive, else zero.
fn try_normalize(v: vec3<f32>) -> vec3<f32> {
    let rcp = 1.0 / length(v);
    if rcp > 0.0 && rcp < 3.0e38 {
        return v * rcp;
    }
    return vec3<f32>(0.0);
}

// `phong_terms`: (ambient, diffuse, specular) for the coefficients k = (I_a, I_p, k_d, k_s)
// and shininess n; a zero vector among N, L, V leaves ambient only.
fn phong_terms(k: vec4<f32>, n_exp: f32, two_sided: bool, normal: vec3<f32>, to_light: vec3<f32>, to_eye: vec3<f32>) -> vec3<f32> {
    let ambient = k.x * k.z;
    var n = try_normalize(normal);
    let l = try_normalize(to_light);
    let v = try_normalize(to_eye);
    var diffuse = 0.0;
    var specular = 0.0;
    if any(n != vec3<f32>(0.0)) && any(l != vec3<f32>(0.0)) && any(v != vec3<f32>(0.0)) {
        if two_sided && dot(n, v) < 0.0 {
            n = -n;
        }
        let n_dot_l = dot(n, l);
        if n_dot_l > 0.0 {
            // R is L mirrored about N.
            let r = 2.0 * n_dot_l * n - l;
            diffuse = k.y * k.z * n_dot_l;
            specular = k.y * k.w * pow(max(dot(r, v), 0.0), n_exp);
        }
    }
    return vec3<f32>(ambient, diffuse, specular);
}

// `shadows::shade`: rgb·(ambient + T_L·diffuse) + T_L·specular, clamped to [0, 1], for the
// terms `t` and the light's transmittance `t_light` (1: `Phong::shade`).
fn phong_shade(rgb: vec3<f32>, t: vec3<f32>, t_light: f32) -> vec3<f32> {
    return clamp(rgb * (t.x + t_light * t.y) + vec3<f32>(t_light * t.z), vec3<f32>(0.0), vec3<f32>(1.0));
}
