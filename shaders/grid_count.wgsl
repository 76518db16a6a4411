// Contact grid, 1 of 5: counts the surface particles of every bucket (`common/grid.wgsl`) and
// gives each particle its rank among them. The counters are the `starts` array itself, zeroed
// by `apply_contacts` at the end of the previous step (and at creation).
//
// Index safety: `i` is checked against the particle count, the length of `positions` and
// `ranks`; `grid_hash` masks with the table size, below the length of `starts` (table + 1).

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> positions: array<Particle>;
@group(0) @binding(2) var<storage, read_write> starts: array<atomic<u32>>;
@group(0) @binding(3) var<storage, read_write> ranks: array<u32>;

@compute @workgroup_size(64)
fn grid_count(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.counts.x {
        return;
    }
    if !on_surface(positions[i].bits) {
        return;
    }
    ranks[i] = atomicAdd(&starts[grid_hash(grid_cell(positions[i].x))], 1u);
}
