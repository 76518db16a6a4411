// XPBD, 4 of 4: the velocity the projected positions imply, v = (x − x_prev)/dt.
//
// Index safety: `i` is checked against the particle count, the length of every buffer here.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read> particles: array<ParticleRecord>;
@group(0) @binding(2) var<storage, read_write> motions: array<MotionRecord>;
@group(0) @binding(3) var<storage, read> prev: array<vec4<f32>>;

@compute @workgroup_size(64)
fn xpbd_finish(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.particle_count {
        return;
    }
    if !moves(particles[i].bits) {
        return;
    }
    motions[i].v = (particles[i].x - prev[i].xyz) * (1.0 / params.dt);
}
