// Each drawn surface point's position: the weighted sum of the particles it rides on
// (`Bindings::position` on the CPU), once per point per frame before the surfaces are drawn, so
// the vertex shader reads it instead of summing it again for every triangle corner sharing it.
// With it, what the surface shader needs of the point's heaviest particle (its anchor): its
// piece, and whether it is removed, so that shader reads nothing else per corner.

@group(0) @binding(0) var<storage, read> particles: array<ParticleRecord>;
@group(0) @binding(1) var<storage, read> points: array<vec2<u32>>;
@group(0) @binding(2) var<storage, read> entries: array<vec2<u32>>;
@group(0) @binding(3) var<storage, read_write> positions: array<SurfacePoint>;
// The simulation's acceleration records, for their piece labels.
@group(0) @binding(4) var<storage, read> forces: array<ForceRecord>;

const CUT_FACE_BIT: u32 = 0x80000000u;

@compute @workgroup_size(256)
fn surface_positions(@builtin(global_invocation_id) id: vec3<u32>) {
    let v = id.x;
    if v >= arrayLength(&points) {
        return;
    }
    let row = points[v];
    let end = row.y & ~CUT_FACE_BIT;
    var x = vec3(0.0);
    for (var e = row.x; e < end; e++) {
        x += particles[entries[e].x].x * bitcast<f32>(entries[e].y);
    }
    let anchor = entries[row.x].x;
    var word = forces[anchor].label % 4096u;
    word |= select(0u, CUT_FACE_POINT, (row.y & CUT_FACE_BIT) != 0u);
    word |= select(0u, ACTIVE_POINT, (particles[anchor].bits & FLAG_ACTIVE) != 0u);
    positions[v] = SurfacePoint(x, word);
}
