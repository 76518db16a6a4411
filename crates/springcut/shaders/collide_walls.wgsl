// Puts particles that left the room back on the wall with the wall impulse (restitution on
// the normal velocity, Coulomb friction on the tangential), then lets the watchdog look at
// the result: the first step with a non-finite value or a speed over the limit is recorded.
// XPBD and implicit Euler run it after their solve; the explicit integrators do the same in
// `integrate`.
//
// Index safety: `i` is checked against the particle count, the length of every buffer here;
// `axis < 3` indexes vec3s.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read_write> particles: array<ParticleRecord>;
@group(0) @binding(2) var<storage, read_write> motions: array<MotionRecord>;
@group(0) @binding(3) var<storage, read> forces: array<ForceRecord>;
@group(0) @binding(4) var<storage, read_write> status: StepStatus;
@group(0) @binding(5) var<storage, read_write> starts: array<atomic<u32>>;
@group(0) @binding(6) var<storage, read_write> ranks: array<u32>;

@compute @workgroup_size(64)
fn collide_walls(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.particle_count {
        return;
    }
    let bits = particles[i].bits;
    if !moves(bits) || asleep(i) {
        grid_enter(i, particles[i].x, bits);
        return;
    }
    let m = collide_with_walls(particles[i].x, motions[i].v);
    particles[i].x = m.x;
    motions[i].v = m.v;
    grid_enter(i, m.x, bits);
    watchdog(m);
    mark_moving(i, dot(m.v, m.v));
}
