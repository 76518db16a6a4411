// Acceleration of every particle from its alive links, gravity and drag, and its reach (the
// longest alive link, which the blade's culling relies on). It runs at the end of each step,
// so that both always describe the current state: the next step integrates with them and a cut
// between steps culls with them. One thread per particle; each sums its own 24 slots (gather),
// so nothing is written twice and no atomics are needed. A link is alive when both ends have
// its bit, and the bits of a link always change together (the lattice starts symmetric and a cut
// clears both ends), so a particle's own bit decides and the neighbour's mask is never read.
// The reach goes to the particle's own `MotionRecord.reach` while neighbours read `MotionRecord.v`, and the
// acceleration to `ForceRecord.a`, leaving the piece label beside it alone.
//
// Index safety (the engine may build this module without runtime bounds checks): `i` is
// checked against the particle count, which is the length of every per-particle buffer; a
// neighbour index is formed only for an alive slot, whose neighbour exists (`slot_neighbour`),
// so it is below the particle count as well; `k < SLOTS` bounds the offset lookups and
// `slot_family` is < 3.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read> particles: array<ParticleRecord>;
@group(0) @binding(2) var<storage, read_write> motions: array<MotionRecord>;
@group(0) @binding(3) var<storage, read_write> forces: array<ForceRecord>;
@group(0) @binding(4) var<storage, read> status: StepStatusView;
// The segment table and each particle's row in it (`common/slots.wgsl`; mesh bodies only).
@group(0) @binding(5) var<storage, read> segments: array<Segment>;
@group(0) @binding(6) var<storage, read> segment_of: array<u32>;

@compute @workgroup_size(64)
fn spring_forces(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.particle_count {
        return;
    }
    let mask = particles[i].bits;
    let body = body_of(mask);
    if (mask & FLAG_ACTIVE) == 0u {
        forces[i].a = vec3(0.0);
        motions[i].reach = 0.0;
        return;
    }
    // A sleeping bin (`sleep_bin`) is left as it is; the host refreshes every particle's
    // acceleration when it wakes one. Its reach stays a bound: nothing in it moved.
    if status.asleep != 0u && in_sleeping_bin(status.asleep, forces[i].label) {
        return;
    }
    let xi = particles[i].x;
    let vi = motions[i].v;
    // A weighted body's links carry their share of the cells they border (`link_weight`).
    let shares = axis_shares(i, body);
    var f = vec3(0.0);
    var longest = 0.0;
    for (var k = 0u; k < SLOTS; k++) {
        if ((mask >> k) & 1u) == 0u {
            continue;
        }
        let j = slot_neighbour(i, body, k);
        let family = slot_family(k);
        let d = particles[j].x - xi;
        let len = sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
        longest = max(longest, len);
        let inv_len = select(0.0, 1.0 / len, len > 0.0);
        let u = d * inv_len;
        let dv = motions[j].v - vi;
        let closing = dv.x * u.x + dv.y * u.y + dv.z * u.z;
        // XPBD enforces the springs as constraints: here only the reach and the body forces.
        let magnitude = select(
            params.bodies[body].stiffness[family] * (len - params.bodies[body].rest[family]) + params.bodies[body].damping[family] * closing,
            0.0,
            params.integrator == INTEGRATOR_XPBD,
        );
        f += (magnitude * link_weight(shares, k)) * u;
    }
    motions[i].reach = longest;
    if moves(mask) {
        let inv_mass = particle_inverse_mass(i, mask);
        forces[i].a = f * inv_mass + params.gravity - params.drag * (vi - params.wind);
    } else {
        forces[i].a = vec3(0.0);
    }
}
