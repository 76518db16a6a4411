// Contacts between particles (`src/cpu/collide_particles.rs` is its twin): every pair of
// surface particles whose spheres overlap and that no alive link joins — particles of different
// pieces or bodies, or of one piece folding onto itself. One thread per sorted slot of the grid
// (so only surface particles, neighbours in space next to each other, keep threads busy) gathers
// its particle's contacts from the grid cells within reach (`common/grid.wgsl`) and writes only its own
// response, so the pairs need no atomics: with n from j to i, overlap δ = rᵢ + rⱼ − |xᵢ − xⱼ| and
// v = vᵢ − vⱼ, an approaching pair (v·n < 0) exchanges the normal impulse
// J = −(1 + e)(v·n)/(wᵢ + wⱼ) and a Coulomb friction impulse of at most μJ against the tangential
// velocity, and the overlap is pushed apart by a fraction β, shared by inverse mass. Particle j
// computes the same pair with n and v negated: equal and opposite impulses, so momentum is kept.
// A sleeping particle is an immovable wall for this step (wⱼ = 0); when the particle touching
// it moves, its sleep bin is stamped so that its piece wakes in the next step. The velocity change is left in
// the acceleration record (`spring_forces` overwrites it later in the step) and the position
// change with the contact count in the slot's `corrections`; `apply_contacts` adds both.
//
// Two phases, because lanes run a branch's code whenever any lane of their group takes it, and
// a loop's body at least once: this kernel scans every candidate with only the loads and tests
// each needs (in reach of the largest contact distance, not the particle itself, not a
// structural neighbour — the only links short enough to be in reach at rest) and notes which
// cells of the window hold a possible contact; a particle without any is answered here (no
// contact), one with some is listed, its cells kept in its rank record (`cells_of`, free once
// `grid_scatter` has run), for `collide_respond`, an indirect dispatch of just the listed,
// which walks those cells' particles with the whole response. On a lone body (nearly every
// particle of a scene, nearly every step) no response runs at all.
//
// Index safety: the slot is checked against the number sorted (`starts[table]`), at most the
// particle count, the length of `sorted` and `corrections`; `sorted` holds particle indices,
// below the length of every per-particle buffer; bucket hashes are below the table size and `starts` holds table size + 1 entries;
// sorted slots between two starts are below the active count, and `sorted` holds particle
// indices; body indices come from `body_of`.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read> particles: array<ParticleRecord>;
@group(0) @binding(2) var<storage, read> motions: array<MotionRecord>;
@group(0) @binding(3) var<storage, read_write> forces: array<ForceRecord>;
@group(0) @binding(4) var<storage, read> starts: array<u32>;
@group(0) @binding(5) var<storage, read> sorted: array<u32>;
@group(0) @binding(6) var<storage, read_write> corrections: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> status: StepStatus;
@group(0) @binding(8) var<storage, read_write> stats: ContactStats;
@group(0) @binding(9) var<storage, read_write> cells_of: array<u32>;
@group(0) @binding(10) var<storage, read_write> responders: array<u32>;
@group(0) @binding(11) var<storage, read_write> respond: IndirectDispatch;
// The segment table and each particle's row in it (`common/slots.wgsl`; mesh bodies only).
@group(0) @binding(12) var<storage, read> segments: array<Segment>;
@group(0) @binding(13) var<storage, read> segment_of: array<u32>;

@compute @workgroup_size(64)
fn collide_particles(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let slot = thread_index(gid, groups);
    if slot >= starts[params.grid_table_size] {
        return;
    }
    let i = sorted[slot];
    let bits = particles[i].bits;
    if !responds(i, bits) {
        corrections[slot] = vec4(0.0);
        return;
    }
    let body = body_of(bits);
    let xi = particles[i].x;
    let vi = motions[i].v;
    let lo = grid_cell(xi - params.contact_distance);
    let span = grid_cell(xi + params.contact_distance) - lo; // 0 or 1 per axis
    // Phase 1. A set structural bit of i pointing at j means j is that neighbour (a mask only has
    // bits for neighbours inside i's body), so the test is exact where it rejects.
    let reach_max = params.contact_distance;
    let nx = params.bodies[body].dims.x;
    let nxy = nx * params.bodies[body].dims.y;
    // A mesh body's structural offsets are its segment's (slots 0..5).
    let sparse = params.bodies[body].first_segment != NOT_SPARSE;
    var near = vec4(0);
    var near_z = vec2(0);
    if sparse {
        let offsets = segments[segment_of[i]].offsets;
        near = offsets[0];
        near_z = offsets[1].xy;
    }
    var hit_cells = 0u;
    for (var r = 0u; r < 4u; r++) {
        let row = vec2<i32>(vec2(r & 1u, r >> 1u));
        if any(row > span.yz) {
            continue;
        }
        let y = lo.y + row.x;
        let z = lo.z + row.y;
        let h0 = grid_hash(vec3(lo.x, y, z));
        let h1 = grid_hash(vec3(lo.x + span.x, y, z));
        // The row's cells: one stretch when the buckets are consecutive (or the same cell), else
        // the second bucket after the first. Slots from `second` on are the second cell's.
        var second = starts[h0 + 1u];
        var s = starts[h0];
        var end = select(second, starts[h1 + 1u], span.x == 1 && h1 == h0 + 1u);
        var apart = span.x == 1 && h1 != h0 + 1u;
        loop {
            if s >= end {
                if !apart {
                    break;
                }
                apart = false;
                s = starts[h1];
                end = starts[h1 + 1u];
                second = 0u;
                continue;
            }
            let j = sorted[s];
            let d = xi - particles[j].x;
            let d2 = dot(d, d);
            let o = i32(j) - i32(i);
            var structural = false;
            if sparse {
                structural = any((vec4(o) == near) & link_bits(bits, 0u)) || any((vec2(o) == near_z) & link_bits(bits, 1u).xy);
            } else {
                let a = u32(abs(o));
                let axis = select(select(select(3u, 2u, a == nxy), 1u, a == nx), 0u, a == 1u);
                structural = axis < 3u && ((bits >> (2u * axis + select(0u, 1u, o < 0))) & 1u) != 0u;
            }
            if d2 < reach_max * reach_max && d2 > 0.0 && !structural {
                hit_cells |= 1u << (select(0u, 1u, s >= second) | (r << 1u));
            }
            s++;
        }
    }
    if hit_cells == 0u {
        finish_contacts(i, slot, xi, vi, vec3(0.0), vec3(0.0), 0u, 0u);
        return;
    }
    // `collide_respond` takes it from here: listed, with its cells, and one more workgroup
    // dispatched when it opens one.
    let k = atomicAdd(&stats.responders, 1u);
    responders[k] = slot;
    cells_of[i] = hit_cells;
    atomicMax(&respond.x, min(k / WORKGROUP + 1u, MAX_GROUPS));
}
