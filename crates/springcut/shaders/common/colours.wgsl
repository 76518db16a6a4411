// Colours the render shaders share.

// A well-spread colour per piece label (golden-ratio hues).
fn piece_colour(label: u32) -> vec3<f32> {
    let h = fract(f32(label % 4096u) * 0.618034 + 0.08);
    let k = vec3(0.0, 2.0 / 3.0, 1.0 / 3.0);
    let rgb = clamp(abs(fract(vec3(h) + k) * 6.0 - 3.0) - 1.0, vec3(0.0), vec3(1.0));
    return mix(vec3(0.35), rgb, 0.65);
}
