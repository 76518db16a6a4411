// The lattice cells' volume term (elastic bodies with ν > 1/4): each intact cell's energy
// ½·κV₀·(J − 1)², J = det F with F the deformation gradient at the cell's centre, column α =
// (1/(4p))·Σ over the cell's 4 edges along α of (x_high − x_low). Corner r = a + 2b + 4c of the
// cell with minimum corner m sits at m + (a, b, c); its gradient is ∂J/∂x_r = cof(F)·g_r with
// g_r = (±1, ±1, ±1)/(4p) (− on the low side), and its force
// −[κV₀·(J − 1) + c_V·dJ/dt]·cof(F)·g_r, dJ/dt = Σ_α cof(F)_α·Ḟ_α (Ḟ from the velocities as F
// from the positions). A cell counts while intact: its 12 edges and 12 face diagonals alive
// (`corner_links`); a cut that breaks one switches it off. A full box finds a cell's corners by
// coordinates, a mesh body by links (`sparse_cell_force`): a cell counts only where all 8
// corners exist, with the same 24 links alive. Runs after `spring_forces` (which
// wrote the accelerations) and adds f·w (w the inverse mass) to them; not dispatched when no
// body has a volume term (`KernelParams.volume_on`). One thread per particle gathers over its up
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

// Corner r's offset from the cell's minimum corner.
fn corner_of(r: u32) -> vec3<i32> {
    return vec3<i32>(vec3(r & 1u, (r >> 1u) & 1u, r >> 2u));
}

// The cell's links corner r owns (bits of their slots from r): the edges and face diagonals
// leaving it towards the cell's high sides. A link's two bits always agree, so the cell is
// intact when every corner has all of its bits (`CORNER_LINKS` in the CPU twin).
fn corner_links(r: u32) -> u32 {
    let low = corner_of(r) == vec3(0);
    var m = select(0u, 1u << 0u, low.x) | select(0u, 1u << 2u, low.y) | select(0u, 1u << 4u, low.z);
    m |= select(0u, 1u << 6u, low.x && low.y) | select(0u, 1u << 8u, low.x && !low.y);
    m |= select(0u, 1u << 10u, low.x && low.z) | select(0u, 1u << 12u, low.x && !low.z);
    m |= select(0u, 1u << 14u, low.y && low.z) | select(0u, 1u << 16u, low.y && !low.z);
    return m;
}

fn dot3(a: vec3<f32>, b: vec3<f32>) -> f32 {
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

fn cross3(a: vec3<f32>, b: vec3<f32>) -> vec3<f32> {
    return vec3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}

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
    let f0 = ((((x[1] - x[0]) + (x[3] - x[2])) + (x[5] - x[4])) + (x[7] - x[6])) * inv4p;
    let f1 = ((((x[2] - x[0]) + (x[3] - x[1])) + (x[6] - x[4])) + (x[7] - x[5])) * inv4p;
    let f2 = ((((x[4] - x[0]) + (x[5] - x[1])) + (x[6] - x[2])) + (x[7] - x[3])) * inv4p;
    let d0 = ((((v[1] - v[0]) + (v[3] - v[2])) + (v[5] - v[4])) + (v[7] - v[6])) * inv4p;
    let d1 = ((((v[2] - v[0]) + (v[3] - v[1])) + (v[6] - v[4])) + (v[7] - v[5])) * inv4p;
    let d2 = ((((v[4] - v[0]) + (v[5] - v[1])) + (v[6] - v[2])) + (v[7] - v[3])) * inv4p;
    // The columns of cof(F): ∂J/∂F.
    let c0 = cross3(f1, f2);
    let c1 = cross3(f2, f0);
    let c2 = cross3(f0, f1);
    let jac = dot3(f0, c0);
    let rate = (dot3(c0, d0) + dot3(c1, d1)) + dot3(c2, d2);
    let pressure = params.bodies[body].volume_stiffness * (jac - 1.0) + params.bodies[body].volume_damping * rate;
    let s = vec3<f32>(corner_of(q)) * 2.0 - 1.0;
    let grad = ((c0 * s.x + c1 * s.y) + c2 * s.z) * inv4p;
    return grad * -pressure;
}

// A full box's cell with minimum corner m (inside the box): its corners by coordinates.
fn box_cell_force(body: u32, m: vec3<i32>, q: u32) -> vec3<f32> {
    let base = params.bodies[body].base;
    let dims = params.bodies[body].dims;
    var corners: array<u32, 8>;
    for (var r = 0u; r < 8u; r++) {
        corners[r] = base + lattice_index(m + corner_of(r), dims);
    }
    return cell_force(body, corners, q);
}

// The neighbour of j in slot k when j's bit for it is set, else NO_PARTICLE.
fn linked(j: u32, body: u32, k: u32) -> u32 {
    return select(NO_PARTICLE, slot_neighbour(j, body, k), ((particles[j].bits >> k) & 1u) != 0u);
}

const NO_PARTICLE: u32 = 0xffffffffu;

// A mesh body's cell of which particle i is corner q: its corners by links, the minimum corner
// down the cell's edges from i (x, then y, then z), the others up its edges and face diagonals
// from there (the far corner through two). A missing link (the cell is not intact) gives zero.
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
    // Corner 0 owns the links to corners 1, 2, 4 (edges) and 3, 5, 6 (face diagonals).
    let need = corner_links(0u);
    if (particles[m].bits & need) != need {
        return vec3(0.0);
    }
    var corners: array<u32, 8>;
    corners[0] = m;
    corners[1] = slot_neighbour(m, body, 0u);
    corners[2] = slot_neighbour(m, body, 2u);
    corners[3] = slot_neighbour(m, body, 6u);
    corners[4] = slot_neighbour(m, body, 4u);
    corners[5] = slot_neighbour(m, body, 10u);
    corners[6] = slot_neighbour(m, body, 14u);
    corners[7] = linked(corners[3], body, 4u);
    if corners[7] == NO_PARTICLE {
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
            f += box_cell_force(body, m, q);
        }
    }
    forces[i].a = forces[i].a + f * particle_inverse_mass(i, bits);
}
