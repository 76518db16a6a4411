// The room's walls and the watchdog, shared by `integrate` (explicit integrators, fused into
// the one pass that moves the particles) and `collide_walls` (the solvers with their own
// kernels). Needs `params`, `status` and `forces` (for the piece labels) bindings.

struct Moved {
    x: vec3<f32>,
    v: vec3<f32>,
}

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

// Puts a particle that left the room back on the wall with the wall impulse.
fn collide_with_walls(x_in: vec3<f32>, v_in: vec3<f32>) -> Moved {
    let lo = params.room_min;
    let hi = params.room_max;
    let e = params.wall_restitution;
    let mu = params.wall_friction;
    var x = x_in;
    var v = v_in;
    for (var axis = 0u; axis < 3u; axis++) {
        if x[axis] < lo[axis] {
            x[axis] = lo[axis];
            if v[axis] < 0.0 {
                v = wall_impulse(v, axis, e, mu);
            }
        }
        if x[axis] > hi[axis] {
            x[axis] = hi[axis];
            if v[axis] > 0.0 {
                v = wall_impulse(v, axis, e, mu);
            }
        }
    }
    return Moved(x, v);
}

// Whether particle i belongs to a sleeping bin (`sleep_bin`).
fn asleep(i: u32) -> bool {
    return status.asleep != 0u && in_sleeping_bin(status.asleep, forces[i].label);
}

// Stamps particle i's sleep bin with this step when its speed² is over the sleep speed's
// (one atomic per bin and step at most: the stamp is read first).
fn mark_moving(i: u32, speed2: f32) {
    let sleep_speed = params.sleep_speed;
    if sleep_speed > 0.0 && speed2 > sleep_speed * sleep_speed {
        let b = forces[i].label % 32u;
        let now = status.clock;
        if atomicLoad(&status.last_moved[b]) != now {
            atomicMax(&status.last_moved[b], now);
        }
    }
}

// Records the first step with a non-finite value or a speed over the limit.
fn watchdog(m: Moved) {
    var verdict = 0u;
    if non_finite(m.x) || non_finite(m.v) {
        verdict = 2u;
    } else if dot(m.v, m.v) > params.speed_limit * params.speed_limit {
        verdict = 1u;
    }
    if verdict != 0u {
        atomicMin(&status.first_bad_step, status.clock);
        atomicMax(&status.bad_kind, verdict);
    }
}
