// Lines and translucent triangles from a small vertex buffer: the room's wireframe, the blade's
// rectangle, edge and direction arrow.

@group(0) @binding(0) var<uniform> frame: Frame;

struct Vertex {
    @location(0) position: vec3<f32>,
    @location(1) colour: vec4<f32>,
}

struct Varying {
    @builtin(position) clip: vec4<f32>,
    @location(0) colour: vec4<f32>,
}

@vertex
fn vs_line(v: Vertex) -> Varying {
    var out: Varying;
    out.clip = frame.projection * frame.view * vec4(v.position, 1.0);
    out.colour = v.colour;
    return out;
}

@fragment
fn fs_line(in: Varying) -> @location(0) vec4<f32> {
    return in.colour;
}
