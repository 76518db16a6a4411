// Contact grid, 2 of 4: one workgroup turns the block totals into each block's start (each
// thread a run of blocks, then a scan of the runs), writes the particle total after the last
// bucket, the workgroups of `collide_particles` (one thread per sorted particle) and
// `apply_contacts` (and per bucket) as indirect dispatches, and resets the contact counters of
// the step.
//
// Index safety: the runs cover blocks below table size / SCAN_BLOCK, the length of
// `block_sums`; `starts` holds table size + 1 entries; `lid < THREADS` indexes `scratch`.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read_write> block_sums: array<u32>;
@group(0) @binding(2) var<storage, read_write> starts: array<u32>;
@group(0) @binding(3) var<storage, read_write> stats: ContactStats;
@group(0) @binding(4) var<storage, read_write> respond: IndirectDispatch;
@group(0) @binding(5) var<storage, read_write> passes: array<vec4<u32>, 2>;

const THREADS: u32 = 256u;

var<workgroup> scratch: array<u32, THREADS>;

// Workgroups (x, y, 1) for `threads` threads, as `ComputeKernel::record` splits them.
fn workgroups(threads: u32) -> vec4<u32> {
    let groups = max((threads + WORKGROUP - 1u) / WORKGROUP, 1u);
    let x = min(groups, MAX_GROUPS);
    return vec4(x, (groups + x - 1u) / x, 1u, 0u);
}

@compute @workgroup_size(256)
fn grid_scan_sums(@builtin(local_invocation_id) lid: vec3<u32>) {
    let blocks = params.grid_table_size / SCAN_BLOCK;
    let run = (blocks + THREADS - 1u) / THREADS;
    let first = lid.x * run;
    let last = min(first + run, blocks);
    var own = 0u;
    for (var b = first; b < last; b++) {
        own += block_sums[b];
    }
    scratch[lid.x] = own;
    workgroupBarrier();
    for (var offset = 1u; offset < THREADS; offset *= 2u) {
        var add = 0u;
        if lid.x >= offset {
            add = scratch[lid.x - offset];
        }
        workgroupBarrier();
        scratch[lid.x] += add;
        workgroupBarrier();
    }
    var running = scratch[lid.x] - own;
    for (var b = first; b < last; b++) {
        let count = block_sums[b];
        block_sums[b] = running;
        running += count;
    }
    if lid.x == THREADS - 1u {
        let sorted = scratch[lid.x];
        starts[params.grid_table_size] = sorted;
        passes[0] = workgroups(sorted);
        passes[1] = workgroups(max(sorted, params.grid_table_size));
    }
    if lid.x == 0u {
        atomicStore(&stats.pairs, 0u);
        atomicStore(&stats.max_penetration, 0u);
        atomicStore(&stats.responders, 0u);
        atomicStore(&respond.x, 0u);
        respond.y = 1u;
        respond.z = 1u;
    }
}
