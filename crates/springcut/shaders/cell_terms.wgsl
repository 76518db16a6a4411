// The lattice cells' volume term, 1 of 2: each cell's part of its corners' forces, computed
// once. Thread m writes the cell whose minimum corner is particle m (`CellTerm` in
// `common/cells.wgsl`): its F from its 8 corners in order, Ḟ from their velocities, cof(F),
// J = F₀·cof(F)₀ and the pressure κV₀·(J − 1) + c_V·dJ/dt, or "not intact" where one of its 24
// links is broken or m is no cell's minimum corner (a full box's far faces; a mesh body's
// corner without the links up the cell). `volume_forces` then gathers each particle's force
// from its up to 8 cells. The arithmetic, operation for operation, of `cell_term` in
// `src/cpu/volume_forces.rs`, which computes each cell once into the same scratch. Every
// particle of a body with a volume term writes its cell, pinned, inactive or asleep: the cell's
// other corners may gather it (the CPU twin computes every cell too). Not dispatched when no
// body has a volume term (`KernelParams.volume_on`).
//
// Index safety (the engine may build this module without runtime bounds checks): `m` is
// checked against the particle count, the length of every per-particle buffer (`cells`
// included when a body has a volume term); the cells' corners are below it
// (`common/cells.wgsl`); `body_of` is below MAX_BODIES.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read> particles: array<ParticleRecord>;
@group(0) @binding(2) var<storage, read> motions: array<MotionRecord>;
@group(0) @binding(3) var<storage, read_write> cells: array<CellTerm>;
// The segment table and each particle's row in it (`common/slots.wgsl`; mesh bodies only).
@group(0) @binding(4) var<storage, read> segments: array<Segment>;
@group(0) @binding(5) var<storage, read> segment_of: array<u32>;

// The term of the cell whose corners are the particles `corners`; not intact when one of its
// links is broken.
fn cell_term(body: u32, corners: array<u32, 8>) -> CellTerm {
    var out: CellTerm;
    out.intact = 0u;
    var x: array<vec3<f32>, 8>;
    var v: array<vec3<f32>, 8>;
    for (var r = 0u; r < 8u; r++) {
        let j = corners[r];
        let need = corner_links(r);
        if (particles[j].bits & need) != need {
            return out;
        }
        x[r] = particles[j].x;
        v[r] = motions[j].v;
    }
    let inv4p = 1.0 / (4.0 * params.bodies[body].rest.x);
    let f = cell_gradient(x, inv4p);
    let d = cell_gradient(v, inv4p);
    let c = cofactors(f);
    let jac = dot3(f[0], c[0]);
    let rate = (dot3(c[0], d[0]) + dot3(c[1], d[1])) + dot3(c[2], d[2]);
    out.pressure = params.bodies[body].volume_stiffness * (jac - 1.0) + params.bodies[body].volume_damping * rate;
    out.cof0 = c[0];
    out.cof1 = c[1];
    out.cof2 = c[2];
    // J itself too. Its second use keeps the shader compiler from moving the −1 of J − 1 into
    // J's sum: with J = a·b used once, lavapipe computes J − 1 as ((a.x·b.x − 1) + a.y·b.y) +
    // a.z·b.z, which rounds differently from the CPU twin's (a.x·b.x + a.y·b.y + a.z·b.z) − 1
    // (measured: 124 of 128 cells' pressures differed; the old per-corner kernel did the same).
    out.jacobian = jac;
    out.intact = 1u;
    return out;
}

@compute @workgroup_size(64)
fn cell_terms(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let m = thread_index(gid, groups);
    if m >= params.particle_count {
        return;
    }
    let body = body_of(particles[m].bits);
    // No particle of a body without the term reads its cells.
    if params.bodies[body].volume_stiffness <= 0.0 {
        return;
    }
    var out: CellTerm;
    out.intact = 0u;
    if params.bodies[body].first_segment == NOT_SPARSE {
        let dims = params.bodies[body].dims;
        let c = lattice_coord(m - params.bodies[body].base, dims);
        if all(c < vec3<i32>(dims) - 1) {
            out = cell_term(body, box_cell_corners(body, c));
        }
    } else {
        let corners = sparse_cell_corners(body, m);
        if corners[0] != NO_PARTICLE {
            out = cell_term(body, corners);
        }
    }
    cells[m] = out;
}
