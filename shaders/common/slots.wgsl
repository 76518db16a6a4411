// Slot k's neighbour of particle i of body `body`, by the slot's index offset (`BodyParams.slot_offsets`), for
// the kernels that walk a particle's alive links. Only for alive slots: a slot's bit is set only
// where its neighbour exists (the lattice's full masks; cuts only clear bits), so no coordinates
// or bounds tests are needed and the index is below the particle count. Needs `params`.
fn slot_neighbour(i: u32, body: u32, k: u32) -> u32 {
    return neighbour_at(i, params.bodies[body].slot_offsets[k / 4u][k % 4u]);
}
