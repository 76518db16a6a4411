// Picking, pass 1 of 2: the smallest ray distance to any active particle's sphere. Distances are
// >= 0, so their f32 bits order like u32 and one atomicMin finds the nearest.
//
// Index safety: `i` is checked against the particle count, the length of both buffers.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<uniform> pick: PickParams;
@group(0) @binding(2) var<storage, read> positions: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> flags: array<u32>;
@group(0) @binding(4) var<storage, read_write> result: PickResult;

@compute @workgroup_size(64)
fn pick_nearest(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.dims.w || (flags[i] & FLAG_ACTIVE) == 0u {
        return;
    }
    let t = sphere_hit(positions[i].xyz, pick.origin_radius.xyz, pick.direction.xyz, pick.origin_radius.w);
    if t >= 0.0 {
        atomicMin(&result.distance_bits, bitcast<u32>(t));
    }
}
