// Implicit Euler, finish: v += Δv, x += dt·v.
//
// Index safety: `i` is checked against the particle count, the length of every buffer here.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read_write> positions: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> velocities: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> dv: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> flags: array<u32>;

@compute @workgroup_size(64)
fn implicit_finish(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.dims.w {
        return;
    }
    let p = positions[i];
    if p.w == 0.0 || (flags[i] & FLAG_ACTIVE) == 0u {
        return;
    }
    let v = velocities[i].xyz + dv[i].xyz;
    velocities[i] = vec4(v, 0.0);
    positions[i] = vec4(p.xyz + v * params.gravity_dt.w, p.w);
}
