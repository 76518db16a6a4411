// Starts piece labelling: every active particle is its own piece, labelled by its index.
//
// Index safety: `i` is checked against the particle count, the length of both buffers.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> flags: array<u32>;
@group(0) @binding(2) var<storage, read_write> labels: array<atomic<u32>>;

@compute @workgroup_size(64)
fn init_labels(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.dims.w {
        return;
    }
    atomicStore(&labels[i], select(NO_LABEL, i, (flags[i] & FLAG_ACTIVE) != 0u));
}
