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
