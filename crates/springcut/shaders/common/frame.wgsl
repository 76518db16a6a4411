// The per-frame uniform of the render shaders; mirrored by `FrameUniform` in src/render/mod.rs.

// What drawing needs of one body (`FrameBody`).
struct FrameBody {
    dims: vec3<u32>,               // particles along x, y, z
    base: u32,                     // index of the body's first particle
    rest: vec3<f32>,               // rest length per spring family
    radius: f32,                   // of the spheres drawn
    first_segment: u32,            // NOT_SPARSE for a full box; else a mesh body (`segments`)
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

struct Frame {
    view: mat4x4<f32>,
    projection: mat4x4<f32>,
    light: vec3<f32>,              // light direction in view space
    _pad0: f32,
    selected_colour: vec4<f32>,    // RGBA
    strain: u32,                   // colour by strain (1) or by piece (0)
    only_selected: u32,            // draw only the selected particles (1: surfaces instead)
    smooth_shading: u32,           // shade surfaces smoothly (1) or each triangle flat (0)
    _pad3: u32,
    bodies: array<FrameBody, 16>,  // MAX_BODIES
}
