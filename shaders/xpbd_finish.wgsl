// XPBD, 3 of 3: the velocity the projected positions imply, v = (x − x_prev)/dt.
//
// Index safety: `i` is checked against the particle count, the length of every buffer here.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> positions: array<Particle>;
@group(0) @binding(2) var<storage, read_write> velocities: array<Motion>;
@group(0) @binding(3) var<storage, read> prev: array<vec4<f32>>;

@compute @workgroup_size(64)
fn xpbd_finish(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.counts.x {
        return;
    }
    if !moves(positions[i].bits) {
        return;
    }
    velocities[i].v = (positions[i].x - prev[i].xyz) * (1.0 / params.gravity_dt.w);
}
