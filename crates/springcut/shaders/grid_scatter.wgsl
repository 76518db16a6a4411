// Contact grid, 4 of 4: writes every surface particle to its bucket's start plus its rank. The
// positions are those `grid_enter` hashed (nothing moves in between), so each lands in the slot
// counted for it.
//
// Index safety: `i` is checked against the particle count, the length of `particles`, `ranks`
// and `sorted`; start + rank is below the number of surface particles (the counts), at most the
// particle count; the hash is below the table size.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read> particles: array<ParticleRecord>;
@group(0) @binding(2) var<storage, read> starts: array<u32>;
@group(0) @binding(3) var<storage, read> ranks: array<u32>;
@group(0) @binding(4) var<storage, read_write> sorted: array<u32>;

@compute @workgroup_size(64)
fn grid_scatter(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.particle_count {
        return;
    }
    if !on_surface(particles[i].bits) {
        return;
    }
    sorted[starts[grid_hash(grid_cell(particles[i].x))] + ranks[i]] = i;
}
