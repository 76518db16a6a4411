// Particles as lit sphere impostors, read straight from the simulation's storage buffers: one
// camera-facing quad per particle (6 vertices from the vertex index, no vertex buffer), shaded
// and depth-corrected as a sphere in the fragment shader. Coloured by piece label or by strain,
// selection in its own colour; inactive particles collapse to nothing. Springs are drawn by
// `vs_spring` as lines, one per alive link, from the same buffers.

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> particles: array<ParticleRecord>;
// The simulation's acceleration records, for their piece labels.
@group(0) @binding(2) var<storage, read> forces: array<ForceRecord>;
// Mesh bodies' segment table and each particle's row in it (one element each without them).
@group(0) @binding(3) var<storage, read> segments: array<Segment>;
@group(0) @binding(4) var<storage, read> segment_of: array<u32>;

// Particle i's neighbour in slot k, for a set bit of i, or i itself where there is none (a full
// box's slot pointing out of the box).
fn drawn_neighbour(i: u32, k: u32) -> u32 {
    let body = frame.bodies[body_of(particles[i].bits)];
    if body.first_segment != NOT_SPARSE {
        return u32(i32(i) + segments[segment_of[i]].offsets[k / 4u][k % 4u]);
    }
    let n = lattice_coord(i - body.base, body.dims) + slot_offset(k);
    return select(i, body.base + lattice_index(n, body.dims), lattice_contains(n, body.dims));
}

// Largest relative stretch or compression of the particle's alive links, in its body's
// own lattice coordinates.
fn strain(i: u32) -> f32 {
    let body = frame.bodies[body_of(particles[i].bits)];
    let x = particles[i].x;
    var worst = 0.0;
    for (var k = 0u; k < SLOTS; k++) {
        if ((particles[i].bits >> k) & 1u) == 0u {
            continue;
        }
        let j = drawn_neighbour(i, k);
        if j == i {
            continue;
        }
        let rest = body.rest[slot_family(k)];
        worst = max(worst, abs(length(particles[j].x - x) - rest) / rest);
    }
    return worst;
}

// Blue (unstrained) through green to red (10 % or more).
fn strain_colour(s: f32) -> vec3<f32> {
    let t = clamp(s / 0.1, 0.0, 1.0);
    return select(mix(vec3(0.2, 0.8, 0.3), vec3(1.0, 0.2, 0.1), t * 2.0 - 1.0), mix(vec3(0.2, 0.4, 1.0), vec3(0.2, 0.8, 0.3), t * 2.0), t < 0.5);
}

struct Impostor {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) centre: vec3<f32>,
    @location(2) colour: vec3<f32>,
    @location(3) radius: f32,
}

@vertex
fn vs_particle(@builtin(vertex_index) v: u32) -> Impostor {
    var out: Impostor;
    let i = v / 6u;
    let corners = array<vec2<f32>, 6>(vec2(-1.0, -1.0), vec2(1.0, -1.0), vec2(1.0, 1.0), vec2(-1.0, -1.0), vec2(1.0, 1.0), vec2(-1.0, 1.0));
    let uv = corners[v % 6u];
    let hidden = frame.only_selected == 1u && (particles[i].bits & FLAG_SELECTED) == 0u;
    if i >= arrayLength(&particles) || (particles[i].bits & FLAG_ACTIVE) == 0u || hidden {
        out.clip = vec4(0.0, 0.0, 0.0, 1.0);
        return out;
    }
    let radius = frame.bodies[body_of(particles[i].bits)].radius;
    let centre = (frame.view * vec4(particles[i].x, 1.0)).xyz;
    out.clip = frame.projection * vec4(centre + vec3(uv * radius, 0.0), 1.0);
    out.uv = uv;
    out.centre = centre;
    out.radius = radius;
    var colour = piece_colour(forces[i].label);
    if frame.strain == 1u {
        colour = strain_colour(strain(i));
    }
    out.colour = select(colour, frame.selected_colour.rgb, (particles[i].bits & FLAG_SELECTED) != 0u);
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
    let surface = in.centre + normal * in.radius;
    let clip = frame.projection * vec4(surface, 1.0);
    let diffuse = max(dot(normal, normalize(frame.light)), 0.0);
    var out: Shaded;
    out.colour = vec4(in.colour * (0.3 + 0.7 * diffuse), 1.0);
    out.depth = clip.z / clip.w;
    return out;
}

struct Line {
    @builtin(position) clip: vec4<f32>,
    @location(0) colour: vec4<f32>,
}

// 24 vertices per particle: one line for each of its 12 "positive" slots (each link once);
// dead links and slots outside the lattice collapse to a point.
@vertex
fn vs_spring(@builtin(vertex_index) v: u32) -> Line {
    var out: Line;
    let i = v / 24u;
    let k = ((v % 24u) / 2u) * 2u;
    out.clip = vec4(0.0, 0.0, 0.0, 1.0);
    out.colour = vec4(0.8, 0.85, 0.9, 0.5);
    if i >= arrayLength(&particles) || (particles[i].bits & FLAG_ACTIVE) == 0u || ((particles[i].bits >> k) & 1u) == 0u {
        return out;
    }
    let n = drawn_neighbour(i, k);
    if n == i {
        return out;
    }
    let j = select(i, n, (v & 1u) == 1u);
    out.clip = frame.projection * frame.view * vec4(particles[j].x, 1.0);
    return out;
}

@fragment
fn fs_spring(in: Line) -> @location(0) vec4<f32> {
    return in.colour;
}
