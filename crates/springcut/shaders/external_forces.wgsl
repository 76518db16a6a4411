// User forces on a few particles (constant, or a spring towards a target: dragging), added to
// the accelerations before the step integrates them.
// One thread per entry; the host lists each particle at most once, so no two threads write
// the same element.
//
// Index safety: `e < count` and the host sizes the list buffer to at least `count` entries;
// the host rejects particle indices at or above the particle count.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read> user_forces: array<ExternalForce>;
@group(0) @binding(2) var<storage, read> particles: array<ParticleRecord>;
@group(0) @binding(3) var<storage, read_write> forces: array<ForceRecord>;

@compute @workgroup_size(64)
fn external_forces(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let e = thread_index(gid, groups);
    if e >= params.external_force_count {
        return;
    }
    let entry = user_forces[e];
    let i = entry.index;
    let bits = particles[i].bits;
    if (bits & FLAG_ACTIVE) == 0u {
        return;
    }
    let f = entry.force + entry.stiffness * (entry.anchor - particles[i].x);
    forces[i].a = forces[i].a + f * particle_inverse_mass(i, bits);
}
