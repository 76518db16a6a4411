// Shared by the two contact kernels: `collide_particles` (every sorted slot: which cells of its
// window may hold a contact) and `collide_respond` (the slots that may: their response). Needs
// `params`, `forces`, `corrections` and `status`.

// The alive-link bits of slots 4q..4q+3, one lane each (with `slot_offsets[q]`, a link test is
// four compares).
fn link_bits(bits: u32, q: u32) -> vec4<bool> {
    return ((vec4(bits) >> (vec4(4u * q) + vec4(0u, 1u, 2u, 3u))) & vec4(1u)) != vec4(0u);
}

// Moves this step: free, active and awake.
fn responds(j: u32, bits: u32) -> bool {
    return moves(bits) && !asleep(j);
}

// The end of particle i's response (sorted slot `slot`): position change dx, velocity change
// dv, `count` contacts, the sleep bins of the sleepers it touched.
fn finish_contacts(i: u32, slot: u32, xi: vec3<f32>, vi: vec3<f32>, dx: vec3<f32>, dv: vec3<f32>, count: u32, touched: u32) {
    // Sleeping asks whether the particle moved over the step, contacts included (`integrate`
    // left the start position; for XPBD and implicit Euler, which sleep only as a whole scene,
    // its velocity as `collide_walls` judges it). A moving particle wakes the sleepers it
    // touches; a resting one pressing on them does not.
    let dt = params.dt;
    var speed2 = 0.0;
    if params.integrator <= INTEGRATOR_VELOCITY_VERLET {
        let moved = xi + dx - forces[i].a;
        speed2 = dot(moved, moved) / (dt * dt);
        mark_moving(i, speed2);
    } else {
        let v = vi + dv;
        speed2 = dot(v, v);
    }
    let sleep_speed = params.sleep_speed;
    if touched != 0u && sleep_speed > 0.0 && speed2 > sleep_speed * sleep_speed {
        var bins = touched;
        while bins != 0u {
            atomicMax(&status.last_moved[firstTrailingBit(bins)], status.clock);
            bins &= bins - 1u;
        }
    }
    forces[i].a = dv;
    corrections[slot] = vec4(dx, f32(count));
}
