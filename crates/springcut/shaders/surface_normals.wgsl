// Each drawn surface point's normal, after `surface_positions.wgsl` has placed the points: the
// sum of the doubled area vectors of the triangles around it that it is shaded with (its fan,
// built by `surface::shading`, whose `Shading::normals` is the CPU twin), normalised; zero where
// they have no area. Corners across a crease or a cut face's rim are other points.

@group(0) @binding(0) var<storage, read> positions: array<SurfacePoint>;
// Per point, its first fan entry; the next point's is one past its last.
@group(0) @binding(1) var<storage, read> rows: array<u32>;
// Far corners in fan order; the top bit opens an arc.
@group(0) @binding(2) var<storage, read> fan: array<u32>;
@group(0) @binding(3) var<storage, read_write> normals: array<vec4<f32>>;

const ARC_START: u32 = 0x80000000u;

@compute @workgroup_size(256)
fn surface_normals(@builtin(global_invocation_id) id: vec3<u32>) {
    let v = id.x;
    if v >= arrayLength(&normals) {
        return;
    }
    let p = positions[v].x;
    var n = vec3(0.0);
    // The last corner, relative to p: each corner is read once.
    var previous = vec3(0.0);
    let end = rows[v + 1u];
    for (var e = rows[v]; e < end; e++) {
        let entry = fan[e];
        let here = positions[entry & ~ARC_START].x - p;
        if (entry & ARC_START) == 0u {
            n += cross(previous, here);
        }
        previous = here;
    }
    normals[v] = vec4(select(vec3(0.0), normalize(n), dot(n, n) > 0.0), 0.0);
}
