// Advances every particle by one step from the accelerations of the spring pass, then resolves
// the walls, lets the watchdog look (`common/walls.wgsl`) and enters the particle into the
// contact grid (`common/grid_enter.wgsl`): one pass over the particles instead of three. The integrator is a uniform switch, so all threads take the same branch.
// Codes: INTEGRATOR_* in `common/params.wgsl`, the same as `Integrator::code`.
//
// Index safety: `i` is checked against the particle count, the length of every buffer here;
// `axis < 3` indexes vec3s.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read_write> particles: array<ParticleRecord>;
@group(0) @binding(2) var<storage, read_write> motions: array<MotionRecord>;
@group(0) @binding(3) var<storage, read_write> forces: array<ForceRecord>;
@group(0) @binding(4) var<storage, read_write> status: StepStatus;
@group(0) @binding(5) var<storage, read_write> starts: array<atomic<u32>>;
@group(0) @binding(6) var<storage, read_write> ranks: array<u32>;

@compute @workgroup_size(64)
fn integrate(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.particle_count {
        return;
    }
    let bits = particles[i].bits;
    if !moves(bits) || asleep(i) {
        grid_enter(i, particles[i].x, bits);
        return;
    }
    let dt = params.dt;
    let a = forces[i].a;
    let x0 = particles[i].x;
    var x = x0;
    var v = motions[i].v;
    switch params.integrator {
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
    particles[i].x = m.x;
    motions[i].v = m.v;
    grid_enter(i, m.x, bits);
    watchdog(m);
    // Sleeping asks whether the particle moves, so the displacement of the step: a particle
    // resting on the floor keeps bouncing off it at restitution × (its load)·dt in velocity
    // while its position stays put.
    if params.contacts_on == 1u && on_surface(bits) {
        // A surface particle may yet be pushed back by a contact, as the walls push back above:
        // `collide_particles` measures its displacement over the whole step, from the start
        // position left in its acceleration record (no longer needed in this step).
        forces[i].a = x0;
    } else {
        let moved = m.x - x0;
        mark_moving(i, dot(moved, moved) / (dt * dt));
    }
}
