// Contact grid, 1 of 4: the exclusive prefix sum of the bucket counts within each block of
// SCAN_BLOCK buckets, one thread per block walking it in order (no workgroup barriers, which
// software rasterisers pay dearly for); each block's total goes to `block_sums` for
// `grid_scan_sums`.
//
// Index safety: the block is checked against table size / SCAN_BLOCK, the length of
// `block_sums`, so its buckets are below the table size.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read_write> starts: array<u32>;
@group(0) @binding(2) var<storage, read_write> block_sums: array<u32>;

@compute @workgroup_size(64)
fn grid_scan_blocks(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let block = thread_index(gid, groups);
    if block >= params.grid_table_size / SCAN_BLOCK {
        return;
    }
    var running = 0u;
    for (var e = block * SCAN_BLOCK; e < (block + 1u) * SCAN_BLOCK; e++) {
        let count = starts[e];
        starts[e] = running;
        running += count;
    }
    block_sums[block] = running;
}
