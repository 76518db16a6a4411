// Slot k's neighbour of particle i of body `body`, for the kernels that walk a particle's alive
// links: a full box's slot offset (`BodyParams.slot_offsets`), a mesh body's from i's segment
// (`Segment`; the branch is uniform over a body's particles). Only for alive slots: a slot's bit
// is set only where its neighbour exists (the lattice's full masks; cuts only clear bits), so no
// coordinates or bounds tests are needed and the index is below the particle count. Needs
// `params`, `segments` (the segment table) and `segment_of` (each particle's row in it; both
// one element long while no body is sparse, and then never read).
fn slot_neighbour(i: u32, body: u32, k: u32) -> u32 {
    if params.bodies[body].first_segment == NOT_SPARSE {
        return neighbour_at(i, params.bodies[body].slot_offsets[k / 4u][k % 4u]);
    }
    return neighbour_at(i, segments[segment_of[i]].offsets[k / 4u][k % 4u]);
}

// The 24 slot offsets of particle i of body `body`: its box's, or its segment's.
fn slot_offsets_of(i: u32, body: u32) -> array<vec4<i32>, 6> {
    if params.bodies[body].first_segment == NOT_SPARSE {
        return params.bodies[body].slot_offsets;
    }
    return segments[segment_of[i]].offsets;
}

// Lattice coordinates of particle i in its body's own lattice.
fn body_coord(i: u32, body: u32) -> vec3<i32> {
    if params.bodies[body].first_segment == NOT_SPARSE {
        return lattice_coord(i - params.bodies[body].base, params.bodies[body].dims);
    }
    let s = segments[segment_of[i]];
    return s.start + vec3(i32(i - s.first), 0, 0);
}
