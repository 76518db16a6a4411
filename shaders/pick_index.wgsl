// Picking, pass 2 of 2: among the particles at the nearest distance found by `pick_nearest`,
// the smallest index (so ties resolve as in the CPU twin).
//
// Index safety: `i` is checked against the particle count, the length of both buffers.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<uniform> pick: PickParams;
@group(0) @binding(2) var<storage, read> positions: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> flags: array<u32>;
@group(0) @binding(4) var<storage, read_write> result: PickResult;

@compute @workgroup_size(64)
fn pick_index(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.dims.w || (flags[i] & FLAG_ACTIVE) == 0u {
        return;
    }
    let t = sphere_hit(positions[i].xyz, pick.origin_radius.xyz, pick.direction.xyz, pick.origin_radius.w);
    if t >= 0.0 && bitcast<u32>(t) == atomicLoad(&result.distance_bits) {
        atomicMin(&result.index, i);
    }
}
