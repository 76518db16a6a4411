// Implicit Euler, finish: v += Δv, x += dt·v.
//
// Index safety: `i` is checked against the particle count, the length of every buffer here.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read_write> particles: array<ParticleRecord>;
@group(0) @binding(2) var<storage, read_write> motions: array<MotionRecord>;
@group(0) @binding(3) var<storage, read> dv: array<vec4<f32>>;

@compute @workgroup_size(64)
fn implicit_finish(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.particle_count {
        return;
    }
    if !moves(particles[i].bits) {
        return;
    }
    let v = motions[i].v + dv[i].xyz;
    motions[i].v = v;
    particles[i].x = particles[i].x + v * params.dt;
}
