// Bodies' embedded surfaces, lit: each vertex is the weighted sum of the particles it rides on,
// computed from the simulation's storage buffers once per point by `surface_positions.wgsl`
// just before (with its piece and flags), so the surface follows the lattice with no readback.
// Normals: each triangle's own, from the screen-space derivatives of the position (flat, the
// default); under `frame.smooth_shading` each point's from `surface_normals.wgsl`, recomputed
// every frame from the placed points, smooth within a shading group and sharp at creases and cut
// faces' rims (`surface::shading`). Coloured by the piece of the vertex's heaviest particle; cut faces
// lighter. A vertex of a removed piece collapses to nothing.

@group(0) @binding(0) var<uniform> frame: Frame;
// Per drawn vertex: its position, piece and flags (`surface_positions.wgsl`).
@group(0) @binding(1) var<storage, read> positions: array<SurfacePoint>;
// Unit normal per drawn vertex (zero where it has none), written only under `frame.smooth_shading`.
@group(0) @binding(2) var<storage, read> normals: array<vec4<f32>>;

struct Shaded {
    @builtin(position) clip: vec4<f32>,
    @location(0) eye: vec3<f32>,
    @location(1) colour: vec3<f32>,
    @location(2) normal: vec3<f32>,
}

@vertex
fn vs_surface(@builtin(vertex_index) v: u32) -> Shaded {
    var out: Shaded;
    out.clip = vec4(0.0, 0.0, 0.0, 1.0);
    let point = positions[v];
    if (point.word & ACTIVE_POINT) == 0u {
        return out;
    }
    let x = point.x;
    let eye = (frame.view * vec4(x, 1.0)).xyz;
    out.clip = frame.projection * vec4(eye, 1.0);
    out.eye = eye;
    if frame.smooth_shading != 0u {
        // The view is a rotation and a translation: directions transform by its upper 3×3.
        out.normal = (frame.view * vec4(normals[v].xyz, 0.0)).xyz;
    }
    let colour = piece_colour(point.word & 0xfffu);
    out.colour = select(colour, mix(colour, vec3(1.0, 0.92, 0.85), 0.55), (point.word & CUT_FACE_POINT) != 0u);
    return out;
}

// Off for surfaces that are all closed: their back faces are culled, so a smooth normal never
// needs turning to the eye.
override TWO_SIDED: bool = true;

@fragment
fn fs_surface(in: Shaded) -> @location(0) vec4<f32> {
    // Zero (unlit but ambient) only if a point had no normal, which no visible triangle's has.
    var n = in.normal * inverseSqrt(max(dot(in.normal, in.normal), 1e-30));
    if frame.smooth_shading == 0u || TWO_SIDED {
        // The triangle's own normal, facing the eye whichever way it is wound: the flat one, or
        // the side the smooth one is turned to (an open surface seen from behind).
        var face = normalize(cross(dpdx(in.eye), dpdy(in.eye)));
        face = select(face, -face, dot(face, in.eye) > 0.0);
        n = select(face, select(n, -n, dot(n, face) < 0.0), frame.smooth_shading != 0u);
    }
    let light = normalize(frame.light);
    let diffuse = max(dot(n, light), 0.0);
    let h = normalize(light - normalize(in.eye));
    let specular = pow(max(dot(n, h), 0.0), 40.0) * 0.25;
    return vec4(in.colour * (0.25 + 0.75 * diffuse) + vec3(specular), 1.0);
}
