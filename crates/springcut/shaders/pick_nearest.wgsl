// Picking in one pass: each thread scans PICK_PER_THREAD particles (strided by the workgroup
// size, so a workgroup's loads stay contiguous) and writes its nearest hit, (distance bits,
// index), to its own candidate slot. The host reduces the few candidates, smallest distance
// then smallest index, like the CPU twin. No atomics and no second pass: on lavapipe the
// atomic two-pass version cost 4 ms at 64³, mostly in the pass that compared every particle
// with a shared atomic.
//
// Index safety: every particle index is checked against the particle count, the length of
// `particles` and `flags`; a workgroup starting past the last particle returns before writing,
// so `candidates` (WORKGROUP slots per workgroup that holds a particle) is written in range.

const PICK_PER_THREAD: u32 = 32u;
const NO_HIT: vec2<u32> = vec2<u32>(0xffffffffu, 0xffffffffu);

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<uniform> pick: PickParams;
@group(0) @binding(2) var<storage, read> particles: array<ParticleRecord>;
@group(0) @binding(3) var<storage, read_write> candidates: array<vec2<u32>>;

@compute @workgroup_size(64)
fn pick_nearest(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
    @builtin(num_workgroups) groups: vec3<u32>,
) {
    let group = wid.x + wid.y * groups.x;
    let first = group * WORKGROUP * PICK_PER_THREAD;
    let n = params.particle_count;
    if first >= n {
        return;
    }
    var best = NO_HIT;
    for (var j = 0u; j < PICK_PER_THREAD; j++) {
        let i = first + j * WORKGROUP + lane;
        if i >= n {
            break;
        }
        let t = sphere_hit(particles[i].x, pick.origin, pick.direction, pick.radius);
        // Distances are >= 0, so their bits order like the values; indices rise with j, so a
        // strict comparison keeps the smallest index among equal distances.
        let bits = bitcast<u32>(t);
        let better = t >= 0.0 && bits < best.x && (particles[i].bits & FLAG_ACTIVE) != 0u;
        best = select(best, vec2<u32>(bits, i), better);
    }
    candidates[group * WORKGROUP + lane] = best;
}
