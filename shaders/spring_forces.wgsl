// Acceleration of every particle from its alive links, gravity and drag, and its reach (the
// longest alive link, which the blade's culling relies on). It runs at the end of each step,
// so that both always describe the current state: the next step integrates with them and a cut
// between steps culls with them. One thread per particle; each sums its own 24 slots (gather),
// so nothing is written twice and no atomics are needed. A link is alive when both ends have
// its bit, and the bits of a link always change together (the lattice starts symmetric and a cut
// clears both ends), so a particle's own bit decides and the neighbour's mask is never read.
//
// Index safety (the engine may build this module without runtime bounds checks): `i` is
// checked against the particle count, which is the length of every per-particle buffer; a
// neighbour index is formed only for an alive slot, whose neighbour exists (`neighbour_at`),
// so it is below the particle count as well; `k < SLOTS` bounds the offset lookups and
// `slot_family` is < 3.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> positions: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> velocities: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> masks: array<u32>;
@group(0) @binding(4) var<storage, read> flags: array<u32>;
@group(0) @binding(5) var<storage, read_write> accelerations: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> reach: array<f32>;
@group(0) @binding(7) var<storage, read> labels: array<u32>;
@group(0) @binding(8) var<storage, read> status: StatusView;

@compute @workgroup_size(64)
fn spring_forces(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.dims.w {
        return;
    }
    if (flags[i] & FLAG_ACTIVE) == 0u {
        accelerations[i] = vec4(0.0);
        reach[i] = 0.0;
        return;
    }
    // A sleeping bin (`sleep_bin`) is left as it is; the host refreshes every particle's
    // acceleration when it wakes one. Its reach stays a bound: nothing in it moved.
    if status.asleep != 0u && in_sleeping_bin(status.asleep, labels[i]) {
        return;
    }
    let p = positions[i];
    let inv_mass = p.w;
    let xi = p.xyz;
    let vi = velocities[i].xyz;
    let mask = masks[i];
    var f = vec3(0.0);
    var longest = 0.0;
    for (var k = 0u; k < SLOTS; k++) {
        if ((mask >> k) & 1u) == 0u {
            continue;
        }
        let j = neighbour_at(i, params.slot_offsets[k / 4u][k % 4u]);
        let family = slot_family(k);
        let d = positions[j].xyz - xi;
        let len = sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
        longest = max(longest, len);
        let inv_len = select(0.0, 1.0 / len, len > 0.0);
        let u = d * inv_len;
        let dv = velocities[j].xyz - vi;
        let closing = dv.x * u.x + dv.y * u.y + dv.z * u.z;
        // XPBD enforces the springs as constraints: here only the reach and the body forces.
        let magnitude = select(
            params.stiffness_damping[family] * (len - params.rest[family]) + params.stiffness_damping.w * closing,
            0.0,
            params.mode.x == INTEGRATOR_XPBD,
        );
        f += magnitude * u;
    }
    reach[i] = longest;
    if inv_mass == 0.0 {
        accelerations[i] = vec4(0.0);
    } else {
        let a = f * inv_mass + params.gravity_dt.xyz - params.wind_drag.w * (vi - params.wind_drag.xyz);
        accelerations[i] = vec4(a, 0.0);
    }
}
