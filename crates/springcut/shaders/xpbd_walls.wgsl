// XPBD, after each sweep: the room's walls as constraints, each moving particle's position
// clamped into the room. Inside the sweeps the links and cells see the floor hold their lower
// layers, instead of the walls acting only after the solve (`collide_walls`), where the sweeps
// had driven the bottom layer through the floor every step and a ball at dt = 1/60 s rolled
// away. The velocity follows from the positions in `xpbd_finish`; `collide_walls` then applies
// the restitution and friction as for every integrator. CPU twin: `xpbd::walls`.
//
// Index safety: `i` is checked against the particle count, the length of `particles`.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read_write> particles: array<ParticleRecord>;

@compute @workgroup_size(64)
fn xpbd_walls(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.particle_count {
        return;
    }
    if !moves(particles[i].bits) {
        return;
    }
    particles[i].x = clamp(particles[i].x, params.room_min, params.room_max);
}
