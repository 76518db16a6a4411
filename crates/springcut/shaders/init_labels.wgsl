// Starts piece labelling: every active particle is its own piece, labelled by its index.
//
// Index safety: `i` is checked against the particle count, the length of both buffers.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read> particles: array<ParticleRecord>;
// The acceleration records seen as words: the label of particle i is word 4i + 3.
@group(0) @binding(2) var<storage, read_write> labels: array<atomic<u32>>;

@compute @workgroup_size(64)
fn init_labels(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.particle_count {
        return;
    }
    atomicStore(&labels[4u * i + 3u], select(NO_LABEL, i, (particles[i].bits & FLAG_ACTIVE) != 0u));
}
