// Bodies' embedded surfaces, lit: each vertex is the weighted sum of the particles it rides on,
// computed from the simulation's storage buffers once per point by `surface_positions.wgsl`
// just before, so the surface follows the lattice with no readback. Normals are the triangle's own, recomputed
// every frame from the screen-space derivatives of the position (flat shading). Coloured by the
// piece of the vertex's heaviest particle; cut faces lighter. A vertex of a removed piece
// collapses to nothing.

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> particles: array<ParticleRecord>;
// The simulation's acceleration records, for their piece labels.
@group(0) @binding(2) var<storage, read> forces: array<ForceRecord>;
// Per drawn vertex: its first and one-past-last entry, the top bit of the second set on a cut face.
@group(0) @binding(3) var<storage, read> points: array<vec2<u32>>;
// (particle, weight as f32 bits), heaviest first within a vertex.
@group(0) @binding(4) var<storage, read> positions: array<vec4<f32>>;

const CUT_FACE: u32 = 0x80000000u;

struct Shaded {
    @builtin(position) clip: vec4<f32>,
    @location(0) eye: vec3<f32>,
    @location(1) colour: vec3<f32>,
}

@vertex
fn vs_surface(@builtin(vertex_index) v: u32) -> Shaded {
    var out: Shaded;
    out.clip = vec4(0.0, 0.0, 0.0, 1.0);
    let row = points[v];
    let position = positions[v];
    let anchor = bitcast<u32>(position.w);
    if (particles[anchor].bits & FLAG_ACTIVE) == 0u {
        return out;
    }
    let x = position.xyz;
    let eye = (frame.view * vec4(x, 1.0)).xyz;
    out.clip = frame.projection * vec4(eye, 1.0);
    out.eye = eye;
    let colour = piece_colour(forces[anchor].label);
    out.colour = select(colour, mix(colour, vec3(1.0, 0.92, 0.85), 0.55), (row.y & CUT_FACE) != 0u);
    return out;
}

@fragment
fn fs_surface(in: Shaded) -> @location(0) vec4<f32> {
    // Facing the eye whichever way the triangle is wound.
    var n = normalize(cross(dpdx(in.eye), dpdy(in.eye)));
    n = select(n, -n, dot(n, in.eye) > 0.0);
    let light = normalize(frame.light);
    let diffuse = max(dot(n, light), 0.0);
    let h = normalize(light - normalize(in.eye));
    let specular = pow(max(dot(n, h), 0.0), 40.0) * 0.25;
    return vec4(in.colour * (0.25 + 0.75 * diffuse) + vec3(specular), 1.0);
}
