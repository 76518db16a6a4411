// The lattice cells' volume term (elastic bodies with ν > 1/4): each intact cell's energy
// ½·κV₀·(J − 1)², J = det F with F the deformation gradient at the cell's centre, column α =
// (1/(4p))·Σ over the cell's 4 edges along α of (x_high − x_low). Corner r = a + 2b + 4c of the
// cell with minimum corner m sits at m + (a, b, c); its gradient is ∂J/∂x_r = cof(F)·g_r with
// g_r = (±1, ±1, ±1)/(4p) (− on the low side), and its force
// −[κV₀·(J − 1) + c_V·dJ/dt]·cof(F)·g_r, dJ/dt = Σ_α cof(F)_α·Ḟ_α (Ḟ from the velocities as F
// from the positions). A cell counts while intact: its 12 edges and 12 face diagonals alive
// (`corner_links`); a cut that breaks one switches it off. A full box finds a cell's corners by
// coordinates, a mesh body by links (`sparse_cell_corners` in `common/cells.wgsl`): a cell
// counts only where all 8 corners exist, with the same 24 links alive. Runs after
// `spring_forces` (which wrote the accelerations) and adds f·w (w the inverse mass) to them;
// not dispatched when no body has a volume term (`KernelParams.volume_on`), nor for XPBD,
// which projects the term as constraints (`xpbd_volume`). One thread per particle gathers over its up
// to 8 cells, in the order of its corner number in them, each cell's F from its 8 corners in
// order: the arithmetic of `src/cpu/volume_forces.rs`. Pinned, inactive and sleeping particles
// get nothing; the thread writes only its own `ForceRecord.a`.
//
// Index safety (the engine may build this module without runtime bounds checks): `i` is
// checked against the particle count, the length of every per-particle buffer; a cell is used
// only when its minimum corner m has 0 ≤ m and m + 1 < dims on every axis, so its 8 corners
// lie inside the particle's own body and base + lattice_index(corner) is below the particle
// count; a mesh body's corners are neighbours of alive slots (`slot_neighbour`), below the count; `body_of` is below MAX_BODIES; the private corner arrays are indexed by loop counters
// below 8.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read> particles: array<ParticleRecord>;
@group(0) @binding(2) var<storage, read> motions: array<MotionRecord>;
@group(0) @binding(3) var<storage, read_write> forces: array<ForceRecord>;
@group(0) @binding(4) var<storage, read> status: StepStatusView;
// The segment table and each particle's row in it (`common/slots.wgsl`; mesh bodies only).
@group(0) @binding(5) var<storage, read> segments: array<Segment>;
@group(0) @binding(6) var<storage, read> segment_of: array<u32>;

// The volume term's force on corner q of the cell whose corners are the particles `corners`
// (corner r = a + 2b + 4c at the minimum corner + (a, b, c)); zero when the cell is not intact.
fn cell_force(body: u32, corners: array<u32, 8>, q: u32) -> vec3<f32> {
    var x: array<vec3<f32>, 8>;
    var v: array<vec3<f32>, 8>;
    for (var r = 0u; r < 8u; r++) {
        let j = corners[r];
        let need = corner_links(r);
        if (particles[j].bits & need) != need {
            return vec3(0.0);
        }
        x[r] = particles[j].x;
        v[r] = motions[j].v;
    }
    let inv4p = 1.0 / (4.0 * params.bodies[body].rest.x);
    let f = cell_gradient(x, inv4p);
    let d = cell_gradient(v, inv4p);
    // The columns of cof(F): ∂J/∂F.
    let c0 = cross3(f[1], f[2]);
    let c1 = cross3(f[2], f[0]);
    let c2 = cross3(f[0], f[1]);
    let jac = dot3(f[0], c0);
    let rate = (dot3(c0, d[0]) + dot3(c1, d[1])) + dot3(c2, d[2]);
    let pressure = params.bodies[body].volume_stiffness * (jac - 1.0) + params.bodies[body].volume_damping * rate;
    return corner_gradient(c0, c1, c2, q, inv4p) * -pressure;
}

// A mesh body's cell of which particle i is corner q: its corners by links, the minimum corner
// down the cell's edges from i (x, then y, then z), the others up its edges and face diagonals
// from there (`sparse_cell_corners`). A missing link (the cell is not intact) gives zero.
fn sparse_cell_force(body: u32, i: u32, q: u32) -> vec3<f32> {
    var m = i;
    for (var a = 0u; a < 3u; a++) {
        if ((q >> a) & 1u) == 1u {
            m = linked(m, body, 2u * a + 1u);
            if m == NO_PARTICLE {
                return vec3(0.0);
            }
        }
    }
    let corners = sparse_cell_corners(body, m);
    if corners[0] == NO_PARTICLE {
        return vec3(0.0);
    }
    return cell_force(body, corners, q);
}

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
    if params.bodies[body].first_segment != NOT_SPARSE {
        for (var q = 0u; q < 8u; q++) {
            f += sparse_cell_force(body, i, q);
        }
    } else {
        let dims = params.bodies[body].dims;
        let c = lattice_coord(i - params.bodies[body].base, dims);
        let high = vec3<i32>(dims) - 1;
        for (var q = 0u; q < 8u; q++) {
            let m = c - corner_of(q);
            if any(m < vec3(0)) || any(m >= high) {
                continue;
            }
            f += cell_force(body, box_cell_corners(body, m), q);
        }
    }
    forces[i].a = forces[i].a + f * particle_inverse_mass(i, bits);
}
