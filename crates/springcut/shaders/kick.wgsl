// Velocity Verlet's second half-kick, v ← v + ½a′·dt, with the acceleration that the spring
// and user-force passes just computed for the new positions. Runs last in a step, only for
// velocity Verlet, so the velocity a step ends with is the full-step one.
//
// Index safety: `i` is checked against the particle count, the length of every buffer here.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read> particles: array<ParticleRecord>;
@group(0) @binding(2) var<storage, read_write> motions: array<MotionRecord>;
@group(0) @binding(3) var<storage, read> forces: array<ForceRecord>;
@group(0) @binding(4) var<storage, read> status: StepStatusView;

@compute @workgroup_size(64)
fn kick(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.particle_count {
        return;
    }
    if !moves(particles[i].bits) {
        return;
    }
    // A sleeping bin (`sleep_bin`) keeps its velocities.
    if status.asleep != 0u && in_sleeping_bin(status.asleep, forces[i].label) {
        return;
    }
    let dt = params.dt;
    motions[i].v = motions[i].v + 0.5 * forces[i].a * dt;
}
