// Advances every particle by one step from the accelerations of the spring pass, then resolves
// the walls, lets the watchdog look (`common/walls.wgsl`) and enters the particle into the
// contact grid (`common/grid_enter.wgsl`): one pass over the particles instead of three. The integrator is a uniform switch, so all threads take the same branch.
// Codes: INTEGRATOR_* in `common/params.wgsl`, the same as `Integrator::code`.
//
// Index safety: `i` is checked against the particle count, the length of every buffer here;
// `axis < 3` indexes vec3s.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read_write> positions: array<Particle>;
@group(0) @binding(2) var<storage, read_write> velocities: array<Motion>;
@group(0) @binding(3) var<storage, read_write> accelerations: array<Force>;
@group(0) @binding(4) var<storage, read_write> status: Status;
@group(0) @binding(5) var<storage, read_write> starts: array<atomic<u32>>;
@group(0) @binding(6) var<storage, read_write> ranks: array<u32>;

@compute @workgroup_size(64)
fn integrate(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.counts.x {
        return;
    }
    let bits = positions[i].bits;
    if !moves(bits) || asleep(i) {
        grid_enter(i, positions[i].x, bits);
        return;
    }
    let dt = params.gravity_dt.w;
    let a = accelerations[i].a;
    let x0 = positions[i].x;
    var x = x0;
    var v = velocities[i].v;
    switch params.mode.x {
        case INTEGRATOR_SEED_VERLET: {
            // Not velocity Verlet: both updates use the acceleration at the start of the step.
            x = x + v * dt + 0.5 * a * dt * dt;
            v = v + a * dt;
        }
        case INTEGRATOR_SYMPLECTIC_EULER: {
            v = v + a * dt;
            x = x + v * dt;
        }
        case INTEGRATOR_EXPLICIT_EULER: {
            x = x + v * dt;
            v = v + a * dt;
        }
        case INTEGRATOR_VELOCITY_VERLET: {
            // Kick and drift; `kick.wgsl` adds the other half-kick with the new acceleration.
            v = v + 0.5 * a * dt;
            x = x + v * dt;
        }
        default: {}
    }
    let m = collide_with_walls(x, v);
    positions[i].x = m.x;
    velocities[i].v = m.v;
    grid_enter(i, m.x, bits);
    watchdog(m);
    // Sleeping asks whether the particle moves, so the displacement of the step: a particle
    // resting on the floor keeps bouncing off it at restitution × (its load)·dt in velocity
    // while its position stays put.
    if params.grid.y == 1u && on_surface(bits) {
        // A surface particle may yet be pushed back by a contact, as the walls push back above:
        // `collide_particles` measures its displacement over the whole step, from the start
        // position left in its acceleration record (no longer needed in this step).
        accelerations[i].a = x0;
    } else {
        let moved = m.x - x0;
        mark_moving(i, dot(moved, moved) / (dt * dt));
    }
}
