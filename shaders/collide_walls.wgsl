// Puts particles that left the room back on the wall with the wall impulse (restitution on
// the normal velocity, Coulomb friction on the tangential), then lets the watchdog look at
// the result: the first step with a non-finite value or a speed over the limit is recorded.
//
// Index safety: `i` is checked against the particle count, the length of every buffer here;
// `axis < 3` indexes vec3s.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read_write> positions: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> velocities: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> flags: array<u32>;
@group(0) @binding(4) var<storage, read_write> status: Status;

// Reflects the outward normal component scaled by `e` and takes μ·(1 + e)·|vn| off the
// tangential speed, never reversing it.
fn wall_impulse(v_in: vec3<f32>, axis: u32, e: f32, mu: f32) -> vec3<f32> {
    var v = v_in;
    let vn = v[axis];
    v[axis] = -e * vn;
    let t1 = (axis + 1u) % 3u;
    let t2 = (axis + 2u) % 3u;
    let vt = sqrt(v[t1] * v[t1] + v[t2] * v[t2]);
    if vt > 0.0 {
        let scale = max(1.0 - mu * (1.0 + e) * abs(vn) / vt, 0.0);
        v[t1] = v[t1] * scale;
        v[t2] = v[t2] * scale;
    }
    return v;
}

@compute @workgroup_size(64)
fn collide_walls(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.dims.w {
        return;
    }
    let p = positions[i];
    if p.w == 0.0 || (flags[i] & FLAG_ACTIVE) == 0u {
        return;
    }
    let lo = params.room_min_restitution;
    let hi = params.room_max_friction;
    var x = p.xyz;
    var v = velocities[i].xyz;
    for (var axis = 0u; axis < 3u; axis++) {
        if x[axis] < lo[axis] {
            x[axis] = lo[axis];
            if v[axis] < 0.0 {
                v = wall_impulse(v, axis, lo.w, hi.w);
            }
        }
        if x[axis] > hi[axis] {
            x[axis] = hi[axis];
            if v[axis] > 0.0 {
                v = wall_impulse(v, axis, lo.w, hi.w);
            }
        }
    }
    positions[i] = vec4(x, p.w);
    velocities[i] = vec4(v, 0.0);

    var verdict = 0u;
    if non_finite(x) || non_finite(v) {
        verdict = 2u;
    } else if dot(v, v) > params.limits.x * params.limits.x {
        verdict = 1u;
    }
    if verdict != 0u {
        atomicMin(&status.first_bad_step, status.clock);
        atomicMax(&status.bad_kind, verdict);
    }
}
