// Contact response, phase 2 of 2 (`collide_particles` is phase 1, `src/cpu/collide_particles.rs`
// the twin of both): for each slot phase 1 listed, the contacts in the cells it noted, each
// answered as the header of `collide_particles.wgsl` says, then the particle's response. An
// indirect dispatch sized by phase 1: when nothing touches, no workgroup runs.
//
// Index safety: list entries below `stats.responders` were written this step and hold sorted
// slots below the number sorted; the rest as in `collide_particles.wgsl`.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read> particles: array<ParticleRecord>;
@group(0) @binding(2) var<storage, read> motions: array<MotionRecord>;
@group(0) @binding(3) var<storage, read_write> forces: array<ForceRecord>;
@group(0) @binding(4) var<storage, read> starts: array<u32>;
@group(0) @binding(5) var<storage, read> sorted: array<u32>;
@group(0) @binding(6) var<storage, read_write> corrections: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> status: StepStatus;
@group(0) @binding(8) var<storage, read_write> stats: ContactStats;
@group(0) @binding(9) var<storage, read> cells_of: array<u32>;
@group(0) @binding(10) var<storage, read> responders: array<u32>;
// The segment table and each particle's row in it (`common/slots.wgsl`; mesh bodies only).
@group(0) @binding(11) var<storage, read> segments: array<Segment>;
@group(0) @binding(12) var<storage, read> segment_of: array<u32>;

fn respond(slot: u32) {
    let i = sorted[slot];
    let bits = particles[i].bits;
    let hit_cells = cells_of[i];
    let body = body_of(bits);
    let ri = params.bodies[body].collision_radius;
    let wi = particle_inverse_mass(i, bits);
    let e = params.contact_restitution;
    let mu = params.contact_friction;
    let dt = params.dt;
    let xi = particles[i].x;
    let vi = motions[i].v;
    let lo = grid_cell(xi - params.contact_distance);
    // The noted cells' slots, as one flat loop.
    let offsets = slot_offsets_of(i, body);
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
            let xj = particles[j].x;
            // j == i, or a particle of another cell in the same bucket (met as itself when its
            // cell is in the window, or out of reach). The CPU twin visits each bucket once
            // instead: the same pairs.
            if j == i || any(grid_cell(xj) != cell) {
                continue;
            }
            let bits_j = particles[j].bits;
            let body_j = body_of(bits_j);
            let reach = ri + params.bodies[body_j].collision_radius;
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
                touched |= sleep_bin(forces[j].label);
            }
            let wj = select(particle_inverse_mass(j, bits_j), 0.0, sleeping);
            let w = wi + wj;
            let v = vi - motions[j].v;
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
            dx += (min(CONTACT_CORRECTION * overlap, CONTACT_PUSH_SPEED * dt) * wi / w) * n;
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
    finish_contacts(i, slot, xi, vi, dx, dv, count, touched);
}

@compute @workgroup_size(64)
fn collide_respond(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let listed = atomicLoad(&stats.responders);
    let stride = groups.x * groups.y * WORKGROUP;
    for (var k = thread_index(gid, groups); k < listed; k += stride) {
        respond(responders[k]);
    }
}
