// Weighted bodies (elastic materials, `BodyParams.weighted`): each particle's mass and each
// link's stiffness and damping are weighed by the share of the cells they border inside the
// body, computed here from the particle's lattice coordinate (nothing stored). Per axis a
// particle's share is 1 inside and 1/2 on a face layer (`Lattice::axis_share`); its mass
// weight is the product of the three (`Lattice::mass_weight`), a link's weight the product over
// the axes the link does not move along (`Lattice::link_weight`). Every weight is a power of
// two, so scaling by one is exact and the CPU twin (`State::inv_mass`,
// `src/cpu/spring_forces.rs`) gets the same bits. Needs `params`.

// Per axis, particle i's share of its cells: (1, 1, 1) for an unweighted body.
fn axis_shares(i: u32, body: u32) -> vec3<f32> {
    if params.bodies[body].weighted == 0u {
        return vec3(1.0);
    }
    let dims = params.bodies[body].dims;
    let c = lattice_coord(i - params.bodies[body].base, dims);
    let sides = vec3<f32>(c > vec3(0)) + vec3<f32>(vec3<u32>(c) + 1u < dims);
    return select(sides * 0.5, vec3(0.0), dims < vec3(2u));
}

// Slot k's weight from its particle's `axis_shares`: the product of the shares of the axes it
// does not move along, x, y, z in order.
fn link_weight(shares: vec3<f32>, k: u32) -> f32 {
    let w = select(vec3(1.0), shares, slot_offset(k) == vec3(0));
    return w.x * w.y * w.z;
}

// Particle i's inverse mass (topology word `bits`): 0 when pinned, else its body's interior
// inverse mass (`BodyParams.inverse_mass`) over its mass weight (× 1, 2, 4 or 8).
fn particle_inverse_mass(i: u32, bits: u32) -> f32 {
    let body = body_of(bits);
    let s = axis_shares(i, body);
    let free = params.bodies[body].inverse_mass / (s.x * s.y * s.z);
    return select(free, 0.0, (bits & FLAG_PINNED) != 0u);
}
