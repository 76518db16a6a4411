// XPBD, 1 of 4 (Macklin, Müller & Chentanez 2016): remember the positions, clear the link and
// cell multipliers, and move every free particle by its velocity after the body and user forces
// (gravity, drag, wind, dragging; the spring pass leaves the springs out for XPBD, and the
// volume term is projected, not a force).
//
// Index safety: `i` is checked against the particle count, the length of every per-particle
// buffer; `lambda` holds XPBD_MULTIPLIERS entries per particle.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read_write> particles: array<ParticleRecord>;
@group(0) @binding(2) var<storage, read_write> motions: array<MotionRecord>;
@group(0) @binding(3) var<storage, read> forces: array<ForceRecord>;
@group(0) @binding(4) var<storage, read_write> prev: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> lambda: array<f32>;

@compute @workgroup_size(64)
fn xpbd_predict(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.particle_count {
        return;
    }
    for (var d = 0u; d < XPBD_MULTIPLIERS; d++) {
        lambda[i * XPBD_MULTIPLIERS + d] = 0.0;
    }
    let x = particles[i].x;
    prev[i] = vec4(x, 0.0);
    if !moves(particles[i].bits) {
        return;
    }
    let dt = params.dt;
    let v = motions[i].v + forces[i].a * dt;
    motions[i].v = v;
    particles[i].x = x + v * dt;
}
