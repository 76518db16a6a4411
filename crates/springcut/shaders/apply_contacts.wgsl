// Adds the contact response `collide_particles` left (velocity change in the acceleration
// record, position change in the slot's `corrections`, kept inside the room) to the particles that respond, one
// thread per sorted slot, and zeroes the grid counters for the next step's `grid_enter` (one
// thread per bucket as well).
//
// Index safety: the thread index is checked against the table size before clearing `starts`
// (table size + 1 entries; the count of sorted particles, `starts[table]`, is left) and against
// that count before reading its slot of `sorted` and `corrections`; `sorted` holds particle
// indices.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read_write> particles: array<ParticleRecord>;
@group(0) @binding(2) var<storage, read_write> motions: array<MotionRecord>;
@group(0) @binding(3) var<storage, read> forces: array<ForceRecord>;
@group(0) @binding(4) var<storage, read> corrections: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> starts: array<u32>;
@group(0) @binding(6) var<storage, read> sorted: array<u32>;

@compute @workgroup_size(64)
fn apply_contacts(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let e = thread_index(gid, groups);
    if e < params.grid_table_size {
        starts[e] = 0u;
    }
    if e >= starts[params.grid_table_size] {
        return;
    }
    let c = corrections[e];
    if c.w == 0.0 {
        return;
    }
    // Only particles that responded have contacts counted (the others' slots are zero).
    let i = sorted[e];
    // The push may not take a particle through a wall the walls just put it back on.
    particles[i].x = min(max(particles[i].x + c.xyz, params.room_min), params.room_max);
    motions[i].v = motions[i].v + forces[i].a;
}
