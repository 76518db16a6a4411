// Contact grid, 3 of 4: adds each block's start to its buckets, leaving in `starts[h]` the first
// sorted slot of bucket h (and in `starts[h + 1]` the end).
//
// Index safety: `e` is checked against the table size; `e / SCAN_BLOCK` is below the number of
// blocks, the length of `block_sums`.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read_write> starts: array<u32>;
@group(0) @binding(2) var<storage, read> block_sums: array<u32>;

@compute @workgroup_size(64)
fn grid_scan_add(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let e = thread_index(gid, groups);
    if e >= params.grid_table_size {
        return;
    }
    starts[e] += block_sums[e / SCAN_BLOCK];
}
