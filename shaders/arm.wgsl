// Forward kinematics: twin of src/arm/mod.rs (forward_f32, called `fk` as in
// src/sampling/kernel.rs), over trig.wgsl's sin_cos.

fn link(i: u32) -> f32 {
    return params.links[i / 4u][i % 4u];
}

fn limit(i: u32) -> f32 {
    return params.limits[i / 4u][i % 4u];
}

// forward_f32 of arm.rs, called `fk` as in kernel.rs: `beta` to `p`.
fn fk() {
    p[0] = vec2<f32>(0.0, 0.0);
    var x = 0.0;
    var y = 0.0;
    var alpha = 0.0;
    for (var i = 0u; i < N_LINKS; i++) {
        alpha += beta[i];
        let sc = sin_cos(alpha);
        x = fma(link(i), sc.y, x);
        y = fma(link(i), sc.x, y);
        p[i + 1u] = vec2<f32>(x, y);
    }
}
