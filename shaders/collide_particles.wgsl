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
// a loop's body at least once: the first scans every candidate with only the loads and tests
// each needs (in reach of the largest contact distance, not the particle itself, not a
// structural neighbour — the only links short enough to be in reach at rest) and notes which
// cells hold a possible contact; the second walks just those cells' particles, as one flat loop,
// with the whole response. Between touching pieces both run; on a lone body (nearly every
// particle of a scene, nearly every step) the second does nothing and the kernel costs a third
// of what one full loop over the candidates did on lavapipe.
//
// Index safety: the slot is checked against the number sorted (`starts[table]`), at most the
// particle count, the length of `sorted` and `corrections`; `sorted` holds particle indices,
// below the length of every per-particle buffer; bucket hashes are below the table size and `starts` holds table size + 1 entries;
// sorted slots between two starts are below the active count, and `sorted` holds particle
// indices; body indices come from `body_of`.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> positions: array<Particle>;
@group(0) @binding(2) var<storage, read> velocities: array<Motion>;
@group(0) @binding(3) var<storage, read_write> accelerations: array<Force>;
@group(0) @binding(4) var<storage, read> starts: array<u32>;
@group(0) @binding(5) var<storage, read> sorted: array<u32>;
@group(0) @binding(6) var<storage, read_write> corrections: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> status: Status;
@group(0) @binding(8) var<storage, read_write> stats: ContactStats;

// The alive-link bits of slots 4q..4q+3, one lane each (with `slot_offsets[q]`, a link test is
// four compares).
fn link_bits(bits: u32, q: u32) -> vec4<bool> {
    return ((vec4(bits) >> (vec4(4u * q) + vec4(0u, 1u, 2u, 3u))) & vec4(1u)) != vec4(0u);
}

// Moves this step: free, active and awake.
fn responds(j: u32, bits: u32) -> bool {
    return moves(bits) && !asleep(j);
}

@compute @workgroup_size(64)
fn collide_particles(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let slot = thread_index(gid, groups);
    if slot >= starts[params.grid.x] {
        return;
    }
    let i = sorted[slot];
    let bits = positions[i].bits;
    if !responds(i, bits) {
        corrections[slot] = vec4(0.0);
        return;
    }
    let body = body_of(bits);
    let ri = params.bodies[body].collision.x;
    let wi = params.bodies[body].rest.w;
    let e = params.contact.z;
    let mu = params.contact.w;
    let xi = positions[i].x;
    let vi = velocities[i].v;
    let lo = grid_cell(xi - params.contact.y);
    let span = grid_cell(xi + params.contact.y) - lo; // 0 or 1 per axis
    // Phase 1. A set structural bit of i pointing at j means j is that neighbour (a mask only has
    // bits for neighbours inside i's body), so the test is exact where it rejects.
    let reach_max = params.contact.y;
    let nx = params.bodies[body].lattice.x;
    let nxy = nx * params.bodies[body].lattice.y;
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
            let d = xi - positions[j].x;
            let d2 = dot(d, d);
            let o = i32(j) - i32(i);
            let a = u32(abs(o));
            let axis = select(select(select(3u, 2u, a == nxy), 1u, a == nx), 0u, a == 1u);
            let structural = axis < 3u && ((bits >> (2u * axis + select(0u, 1u, o < 0))) & 1u) != 0u;
            if d2 < reach_max * reach_max && d2 > 0.0 && !structural {
                hit_cells |= 1u << (select(0u, 1u, s >= second) | (r << 1u));
            }
            s++;
        }
    }
    // Phase 2, over the noted cells' slots.
    let offsets = params.bodies[body].slot_offsets;
    let l0 = link_bits(bits, 0u);
    let l1 = link_bits(bits, 1u);
    let l2 = link_bits(bits, 2u);
    let l3 = link_bits(bits, 3u);
    let l4 = link_bits(bits, 4u);
    let l5 = link_bits(bits, 5u);
    var dx = vec3(0.0);
    var dv = vec3(0.0);
    var count = 0u;
    var touched = 0u; // sleep bins of the sleeping particles in contact
    var pairs = 0u;
    var deepest = 0.0;
    var cells = hit_cells;
    var cell = vec3(0);
    var s = 0u;
    var end = 0u;
    loop {
        if s == end {
            if cells == 0u {
                break;
            }
            let c = firstTrailingBit(cells);
            cells &= cells - 1u;
            cell = lo + vec3<i32>(vec3(c & 1u, (c >> 1u) & 1u, c >> 2u));
            let h = grid_hash(cell);
            s = starts[h];
            end = starts[h + 1u];
            continue;
        }
        {
            let j = sorted[s];
            s++;
            let xj = positions[j].x;
            // j == i, or a particle of another cell in the same bucket (met as itself when its
            // cell is in the window, or out of reach). The CPU twin visits each bucket once
            // instead: the same pairs.
            if j == i || any(grid_cell(xj) != cell) {
                continue;
            }
            let bits_j = positions[j].bits;
            let body_j = body_of(bits_j);
            let reach = ri + params.bodies[body_j].collision.x;
            let d = xi - xj;
            let d2 = dot(d, d);
            if d2 >= reach * reach || d2 == 0.0 {
                continue;
            }
            // An alive link to j (only ever to a particle of i's body).
            let o = vec4(i32(j) - i32(i));
            if any(((o == offsets[0]) & l0) | ((o == offsets[1]) & l1) | ((o == offsets[2]) & l2) | ((o == offsets[3]) & l3) | ((o == offsets[4]) & l4) | ((o == offsets[5]) & l5)) {
                continue;
            }
            let len = sqrt(d2);
            let n = d * (1.0 / len);
            let overlap = reach - len;
            let sleeping = asleep(j);
            if sleeping {
                touched |= sleep_bin(accelerations[j].label);
            }
            let wj = select(inverse_mass(bits_j, params.bodies[body_j].rest.w), 0.0, sleeping);
            let w = wi + wj;
            let v = vi - velocities[j].v;
            let vn = dot(v, n);
            if vn < 0.0 {
                let jn = -(1.0 + e) * vn / w;
                dv += (wi * jn) * n;
                let vt = v - vn * n;
                let vt_len = length(vt);
                if vt_len > 0.0 {
                    let jt = min(mu * jn, vt_len / w);
                    dv -= (wi * jt / vt_len) * vt;
                }

            }
            dx += (CONTACT_CORRECTION * overlap * wi / w) * n;
            count += 1u;
            // Each pair once: by the smaller index when both ends respond.
            if i < j || !responds(j, bits_j) {
                pairs += 1u;
                deepest = max(deepest, overlap);
            }
        }
    }
    if pairs != 0u {
        atomicAdd(&stats.pairs, pairs);
        // A pair just inside reach can have a rounded overlap a few ulps below zero, whose bits
        // would win the unsigned maximum: `deepest` starts at 0.
        atomicMax(&stats.max_penetration, bitcast<u32>(deepest));
    }
    // Sleeping asks whether the particle moved over the step, contacts included (`integrate`
    // left the start position; for XPBD and implicit Euler, which sleep only as a whole scene,
    // its velocity as `collide_walls` judges it). A moving particle wakes the sleepers it
    // touches; a resting one pressing on them does not.
    let dt = params.gravity_dt.w;
    var speed2 = 0.0;
    if params.mode.x <= INTEGRATOR_VELOCITY_VERLET {
        let moved = xi + dx - accelerations[i].a;
        speed2 = dot(moved, moved) / (dt * dt);
        mark_moving(i, speed2);
    } else {
        let v = vi + dv;
        speed2 = dot(v, v);
    }
    let sleep_speed = params.limits.z;
    if touched != 0u && sleep_speed > 0.0 && speed2 > sleep_speed * sleep_speed {
        var bins = touched;
        while bins != 0u {
            atomicMax(&status.last_moved[firstTrailingBit(bins)], status.clock);
            bins &= bins - 1u;
        }
    }
    accelerations[i].a = dv;
    corrections[slot] = vec4(dx, f32(count));
}
