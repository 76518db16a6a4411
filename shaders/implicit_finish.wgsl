// Implicit Euler, finish: v += Δv, x += dt·v.
//
// Index safety: `i` is checked against the particle count, the length of every buffer here.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read_write> positions: array<Particle>;
@group(0) @binding(2) var<storage, read_write> velocities: array<Motion>;
@group(0) @binding(3) var<storage, read> dv: array<vec4<f32>>;

@compute @workgroup_size(64)
fn implicit_finish(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.counts.x {
        return;
    }
    if !moves(positions[i].bits) {
        return;
    }
    let v = velocities[i].v + dv[i].xyz;
    velocities[i].v = v;
    positions[i].x = positions[i].x + v * params.gravity_dt.w;
}
