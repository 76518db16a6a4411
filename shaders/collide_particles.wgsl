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

// Whether an alive link joins i to j (a particle of the same body).
fn linked(i: u32, j: u32, bits: u32, body: u32) -> bool {
    let offset = i32(j) - i32(i);
    for (var k = 0u; k < SLOTS; k++) {
        if ((bits >> k) & 1u) != 0u && params.bodies[body].slot_offsets[k / 4u][k % 4u] == offset {
            return true;
        }
    }
    return false;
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
    var dx = vec3(0.0);
    var dv = vec3(0.0);
    var count = 0u;
    var touched = 0u; // sleep bins of the sleeping particles in contact
    for (var c = 0u; c < 8u; c++) {
        let corner = vec3<i32>(vec3(c & 1u, (c >> 1u) & 1u, c >> 2u));
        if any(corner > span) {
            continue;
        }
        let cell = lo + corner;
        let h = grid_hash(cell);
        let end = starts[h + 1u];
        for (var s = starts[h]; s < end; s++) {
            let j = sorted[s];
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
            if body_j == body && linked(i, j, bits, body) {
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
                atomicAdd(&stats.pairs, 1u);
                // A pair just inside reach can have a rounded overlap a few ulps below zero, whose
                // bits would win the unsigned maximum.
                atomicMax(&stats.max_penetration, bitcast<u32>(max(overlap, 0.0)));
            }
        }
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
        for (var b = 0u; b < 32u; b++) {
            if (touched & (1u << b)) != 0u {
                atomicMax(&status.last_moved[b], status.clock);
            }
        }
    }
    accelerations[i].a = dv;
    corrections[slot] = vec4(dx, f32(count));
}
