// Velocity Verlet's second half-kick, v ← v + ½a′·dt, with the acceleration that the spring
// and user-force passes just computed for the new positions. Runs last in a step, only for
// velocity Verlet, so the velocity a step ends with is the full-step one.
//
// Index safety: `i` is checked against the particle count, the length of every buffer here.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> positions: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> velocities: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> accelerations: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> flags: array<u32>;
@group(0) @binding(5) var<storage, read> labels: array<u32>;
@group(0) @binding(6) var<storage, read> status: StatusView;

@compute @workgroup_size(64)
fn kick(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.dims.w {
        return;
    }
    if positions[i].w == 0.0 || (flags[i] & FLAG_ACTIVE) == 0u {
        return;
    }
    // A sleeping bin (`sleep_bin`) keeps its velocities.
    if status.asleep != 0u && in_sleeping_bin(status.asleep, labels[i]) {
        return;
    }
    let dt = params.gravity_dt.w;
    let v = velocities[i].xyz + 0.5 * accelerations[i].xyz * dt;
    velocities[i] = vec4(v, 0.0);
}
