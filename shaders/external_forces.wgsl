// User forces on a few particles (constant, or a spring towards a target: dragging), added to
// the accelerations before the step integrates them.
// One thread per entry; the host lists each particle at most once, so no two threads write
// the same element.
//
// Index safety: `e < count` and the host sizes the list buffer to at least `count` entries;
// the host rejects particle indices at or above the particle count.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> forces: array<ExternalForce>;
@group(0) @binding(2) var<storage, read> positions: array<Particle>;
@group(0) @binding(3) var<storage, read_write> accelerations: array<Force>;

@compute @workgroup_size(64)
fn external_forces(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let e = thread_index(gid, groups);
    if e >= params.mode.y {
        return;
    }
    let entry = forces[e];
    let i = entry.index;
    let bits = positions[i].bits;
    let body = body_of(bits);
    if (bits & FLAG_ACTIVE) == 0u {
        return;
    }
    let f = entry.force + entry.stiffness * (entry.anchor - positions[i].x);
    accelerations[i].a = accelerations[i].a + f * inverse_mass(bits, params.bodies[body].rest.w);
}
