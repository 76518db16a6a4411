// Implicit Euler's Jacobi preconditioner, the inverse of the matrix's mass part
// 1 / (m·(1 + dt·drag)), 1 for pinned and inactive particles (identity rows): with it one CG
// step moves bodies of unequal masses by their own rigid Δv, without it a few steps gain
// energy (`jacobi` in `src/cpu/implicit.rs`).
// Needs `common/mass.wgsl`.
fn jacobi(i: u32, bits: u32) -> f32 {
    if !moves(bits) {
        return 1.0;
    }
    return particle_inverse_mass(i, bits) / (1.0 + params.dt * params.drag);
}

// The axes along which a particle at x with velocity v and acceleration a rests on a wall of
// the room during the solve (Baraff and Witkin's filter): at or beyond the wall (the wall pass
// put it there) and pushed into it by the forces or not moving away from it (deciding by the
// forces alone, a particle of the bottom layer was let go every other step, while the layer
// above it pulled, and the ball chattered at 0.15 m/s). The solve fixes its velocity on those axes at 0 (Δv = −v
// there, which the filter keeps out of b and of every product), so the springs and cells above
// it see it supported instead of driving it through the wall in one long step, which flattened
// a ball dropped on the floor; and a resting particle does not bounce on the wall's
// restitution every other step. Per axis 1 free, 0 held (`wall_filter` in
// `src/cpu/implicit.rs`).
fn wall_filter(x: vec3<f32>, v: vec3<f32>, a: vec3<f32>) -> vec3<f32> {
    let low = (x <= params.room_min) & ((a < vec3(0.0)) | (v <= vec3(0.0)));
    let high = (x >= params.room_max) & ((a > vec3(0.0)) | (v >= vec3(0.0)));
    return select(vec3(1.0), vec3(0.0), low | high);
}

// The filter as bits (1 for each held axis), carried in the direction's spare lane (`p.w`).
fn filter_bits(free_axes: vec3<f32>) -> f32 {
    return (1.0 - free_axes.x) + 2.0 * (1.0 - free_axes.y) + 4.0 * (1.0 - free_axes.z);
}

// The filter from its bits.
fn filter_of(bits: f32) -> vec3<f32> {
    let b = u32(bits);
    return vec3(f32(1u - (b & 1u)), f32(1u - ((b >> 1u) & 1u)), f32(1u - ((b >> 2u) & 1u)));
}
