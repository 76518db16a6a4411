// The per-frame uniform of the render shaders; mirrored by `FrameUniform` in src/render/mod.rs.

// What drawing needs of one body (`FrameBody`).
struct FrameBody {
    lattice: vec4<u32>,            // nx, ny, nz, index of the body's first particle
    rest_radius: vec4<f32>,        // rest length per spring family, sphere radius
}

struct Frame {
    view: mat4x4<f32>,
    projection: mat4x4<f32>,
    light: vec4<f32>,              // light direction in view space
    selected_colour: vec4<f32>,
    mode: vec4<u32>,               // colour by strain (1) or by piece (0), -, -, -
    bodies: array<FrameBody, 16>,  // MAX_BODIES
}
