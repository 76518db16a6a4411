// Each drawn surface point's position: the weighted sum of the particles it rides on
// (`Bindings::position` on the CPU), once per point per frame before the surfaces are drawn, so
// the vertex shader reads it instead of summing it again for every triangle corner sharing it.
// w holds the point's heaviest particle (its anchor: piece colour, removed or not), as bits.

@group(0) @binding(0) var<storage, read> particles: array<ParticleRecord>;
@group(0) @binding(1) var<storage, read> points: array<vec2<u32>>;
@group(0) @binding(2) var<storage, read> entries: array<vec2<u32>>;
@group(0) @binding(3) var<storage, read_write> positions: array<vec4<f32>>;

const CUT_FACE_BIT: u32 = 0x80000000u;

@compute @workgroup_size(64)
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
    positions[v] = vec4(x, bitcast<f32>(entries[row.x].x));
}
