// Particles as lit sphere impostors, read straight from the simulation's storage buffers: one
// camera-facing quad per particle (6 vertices from the vertex index, no vertex buffer), shaded
// and depth-corrected as a sphere in the fragment shader. Coloured by piece label, selection in
// its own colour; inactive particles collapse to nothing.

struct Frame {
    view: mat4x4<f32>,
    projection: mat4x4<f32>,
    light_radius: vec4<f32>,       // light direction in view space, sphere radius
    selected_colour: vec4<f32>,
}

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> positions: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> flags: array<u32>;
@group(0) @binding(3) var<storage, read> labels: array<u32>;

struct Impostor {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) centre: vec3<f32>,
    @location(2) colour: vec3<f32>,
}

// A well-spread colour per piece label (golden-ratio hues).
fn piece_colour(label: u32) -> vec3<f32> {
    let h = fract(f32(label % 4096u) * 0.618034 + 0.08);
    let k = vec3(0.0, 2.0 / 3.0, 1.0 / 3.0);
    let rgb = clamp(abs(fract(vec3(h) + k) * 6.0 - 3.0) - 1.0, vec3(0.0), vec3(1.0));
    return mix(vec3(0.35), rgb, 0.65);
}

@vertex
fn vs_particle(@builtin(vertex_index) v: u32) -> Impostor {
    var out: Impostor;
    let i = v / 6u;
    let corners = array<vec2<f32>, 6>(vec2(-1.0, -1.0), vec2(1.0, -1.0), vec2(1.0, 1.0), vec2(-1.0, -1.0), vec2(1.0, 1.0), vec2(-1.0, 1.0));
    let uv = corners[v % 6u];
    if i >= arrayLength(&positions) || (flags[i] & FLAG_ACTIVE) == 0u {
        out.clip = vec4(0.0, 0.0, 0.0, 1.0);
        return out;
    }
    let radius = frame.light_radius.w;
    let centre = (frame.view * vec4(positions[i].xyz, 1.0)).xyz;
    out.clip = frame.projection * vec4(centre + vec3(uv * radius, 0.0), 1.0);
    out.uv = uv;
    out.centre = centre;
    out.colour = select(piece_colour(labels[i]), frame.selected_colour.rgb, (flags[i] & FLAG_SELECTED) != 0u);
    return out;
}

struct Shaded {
    @location(0) colour: vec4<f32>,
    @builtin(frag_depth) depth: f32,
}

@fragment
fn fs_particle(in: Impostor) -> Shaded {
    let r2 = dot(in.uv, in.uv);
    if r2 > 1.0 {
        discard;
    }
    let normal = vec3(in.uv, sqrt(1.0 - r2));
    let surface = in.centre + normal * frame.light_radius.w;
    let clip = frame.projection * vec4(surface, 1.0);
    let diffuse = max(dot(normal, normalize(frame.light_radius.xyz)), 0.0);
    var out: Shaded;
    out.colour = vec4(in.colour * (0.3 + 0.7 * diffuse), 1.0);
    out.depth = clip.z / clip.w;
    return out;
}
