// The lattice cells' volume term (elastic bodies with ν > 1/4), 2 of 2: each particle's force
// gathered from the up to 8 cells it is a corner of. A cell's energy is ½·κV₀·(J − 1)², J = det F
// with F the deformation gradient at the cell's centre, column α = (1/(4p))·Σ over the cell's 4
// edges along α of (x_high − x_low). Corner r = a + 2b + 4c of the cell with minimum corner m
// sits at m + (a, b, c); its gradient is ∂J/∂x_r = cof(F)·g_r with g_r = (±1, ±1, ±1)/(4p) (− on
// the low side), and its force −[κV₀·(J − 1) + c_V·dJ/dt]·cof(F)·g_r, dJ/dt = Σ_α cof(F)_α·Ḟ_α.
// `cell_terms` has just written cof(F) and the pressure of each cell at its minimum corner, or
// "not intact" where one of its 12 edges and 12 face diagonals is broken (a cut switches it
// off). A full box finds a cell's minimum corner by coordinates, a mesh body by links
// (`cell_minimum_corner` in `common/cells.wgsl`). Runs after `spring_forces` (which wrote the
// accelerations) and adds f·w (w the inverse mass) to them; not dispatched when no body has a
// volume term (`KernelParams.volume_on`). The thread adds its cells' forces in the order of its
// corner number in them, skipping those not intact: the arithmetic, operation for operation, of
// `src/cpu/volume_forces.rs`, which computes the cells once into the same scratch and gathers
// the same way. Pinned, inactive and sleeping particles get nothing; the thread writes only its
// own `ForceRecord.a`.
//
// Index safety (the engine may build this module without runtime bounds checks): `i` is
// checked against the particle count, the length of every per-particle buffer (`cells`
// included when a body has a volume term); a cell's minimum corner is below it
// (`common/cells.wgsl`); `body_of` is below MAX_BODIES.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read> particles: array<ParticleRecord>;
@group(0) @binding(2) var<storage, read> cells: array<CellTerm>;
@group(0) @binding(3) var<storage, read_write> forces: array<ForceRecord>;
@group(0) @binding(4) var<storage, read> status: StepStatusView;
// The segment table and each particle's row in it (`common/slots.wgsl`; mesh bodies only).
@group(0) @binding(5) var<storage, read> segments: array<Segment>;
@group(0) @binding(6) var<storage, read> segment_of: array<u32>;

@compute @workgroup_size(64)
fn volume_forces(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.particle_count {
        return;
    }
    let bits = particles[i].bits;
    if !moves(bits) {
        return;
    }
    // A sleeping bin keeps what it had, as in `spring_forces`.
    if status.asleep != 0u && in_sleeping_bin(status.asleep, forces[i].label) {
        return;
    }
    let body = body_of(bits);
    if params.bodies[body].volume_stiffness <= 0.0 {
        return;
    }
    var f = vec3(0.0);
    for (var q = 0u; q < 8u; q++) {
        let m = cell_minimum_corner(body, i, q);
        if m == NO_PARTICLE {
            continue;
        }
        let cell = cells[m];
        if cell.intact == 0u {
            continue;
        }
        f += corner_gradient(body, mat3x3(cell.cof0, cell.cof1, cell.cof2), q) * -cell.pressure;
    }
    forces[i].a = forces[i].a + f * particle_inverse_mass(i, bits);
}
