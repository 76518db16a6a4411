// One round of piece labelling: each active particle takes the smallest label among itself
// and its alive neighbours, then jumps to its label's label (pointer jumping, which halves
// chains). Labels only decrease and always name a particle of the same piece, so repeating
// until no label changes leaves every piece labelled by its smallest particle index (a link's
// two mask bits always agree, so the own bit says whether it is alive), the
// fixed point the CPU twin reaches too. Labels are atomics: a thread may read a neighbour's
// label while that neighbour lowers it, and either value is a valid bound.
//
// Index safety: `i` is checked against the particle count; neighbour indices are only formed
// for alive slots (`slot_neighbour`), below the count; an active particle's label is an index below the
// count (it starts as its own index and only takes smaller ones), so `label(m)` is in range.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read> particles: array<ParticleRecord>;
// The acceleration records seen as words: the label of particle i is word 4i + 3.
@group(0) @binding(2) var<storage, read_write> labels: array<atomic<u32>>;
@group(0) @binding(3) var<storage, read_write> stats: CutStats;
// The segment table and each particle's row in it (`common/slots.wgsl`; mesh bodies only).
@group(0) @binding(4) var<storage, read> segments: array<Segment>;
@group(0) @binding(5) var<storage, read> segment_of: array<u32>;

fn label(i: u32) -> u32 {
    return atomicLoad(&labels[4u * i + 3u]);
}

@compute @workgroup_size(64)
fn label_pieces(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.particle_count {
        return;
    }
    let mask = particles[i].bits;
    let body = body_of(mask);
    if (mask & FLAG_ACTIVE) == 0u {
        return;
    }
    let old = label(i);
    var m = old;
    for (var k = 0u; k < SLOTS; k++) {
        if ((mask >> k) & 1u) == 0u {
            continue;
        }
        let j = slot_neighbour(i, body, k);
        if (particles[j].bits & FLAG_ACTIVE) == 0u {
            continue;
        }
        m = min(m, label(j));
    }
    m = min(m, label(m));
    if m < old {
        atomicMin(&labels[4u * i + 3u], m);
        atomicStore(&stats.labels_changed, 1u);
    }
}
