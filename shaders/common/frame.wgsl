// The per-frame uniform of the render shaders; mirrored by `FrameUniform` in src/render/mod.rs.

struct Frame {
    view: mat4x4<f32>,
    projection: mat4x4<f32>,
    light_radius: vec4<f32>,       // light direction in view space, sphere radius
    selected_colour: vec4<f32>,
    dims: vec4<u32>,               // lattice nx, ny, nz; colour by strain (1) or by piece (0)
    rest: vec4<f32>,               // rest length per spring family
}
