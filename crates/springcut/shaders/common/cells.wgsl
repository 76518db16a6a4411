// The lattice cells of the volume term, for `volume_forces` and `xpbd_volume` (twins in
// `src/cpu/volume_forces.rs`). Corner r = a + 2b + 4c of the cell with minimum corner m sits at
// m + (a, b, c). Needs `params`, `particles`, `segments` and `segment_of` (`common/slots.wgsl`).
//
// Index safety: the callers pass particle indices below the particle count; `box_cell_corners`
// is called only for a minimum corner with m + 1 < dims on every axis (its corners lie in the
// body); `slot_neighbour` is taken only on alive slots (checked bits), whose neighbours exist;
// the private arrays are indexed by constants or loop counters below 8.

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

// (1/(4p))·Σ of the 4 edge differences along each axis of the corner values `x`: the columns of
// F from the positions (Ḟ from the velocities).
fn cell_gradient(x: array<vec3<f32>, 8>, inv4p: f32) -> array<vec3<f32>, 3> {
    return array<vec3<f32>, 3>(
        ((((x[1] - x[0]) + (x[3] - x[2])) + (x[5] - x[4])) + (x[7] - x[6])) * inv4p,
        ((((x[2] - x[0]) + (x[3] - x[1])) + (x[6] - x[4])) + (x[7] - x[5])) * inv4p,
        ((((x[4] - x[0]) + (x[5] - x[1])) + (x[6] - x[2])) + (x[7] - x[3])) * inv4p,
    );
}

// ∂J/∂x_q = cof(F)·g_q of corner q, from the columns c0, c1, c2 of cof(F).
fn corner_gradient(c0: vec3<f32>, c1: vec3<f32>, c2: vec3<f32>, q: u32, inv4p: f32) -> vec3<f32> {
    let s = vec3<f32>(corner_of(q)) * 2.0 - 1.0;
    return ((c0 * s.x + c1 * s.y) + c2 * s.z) * inv4p;
}

// A full box's cell with minimum corner m (0 ≤ m, m + 1 < dims): its corners by coordinates.
fn box_cell_corners(body: u32, m: vec3<i32>) -> array<u32, 8> {
    let base = params.bodies[body].base;
    let dims = params.bodies[body].dims;
    var corners: array<u32, 8>;
    for (var r = 0u; r < 8u; r++) {
        corners[r] = base + lattice_index(m + corner_of(r), dims);
    }
    return corners;
}

// The neighbour of j in slot k when j's bit for it is set, else NO_PARTICLE.
fn linked(j: u32, body: u32, k: u32) -> u32 {
    return select(NO_PARTICLE, slot_neighbour(j, body, k), ((particles[j].bits >> k) & 1u) != 0u);
}

const NO_PARTICLE: u32 = 0xffffffffu;

// A mesh body's cell with minimum corner m: its corners by links, up the cell's edges and face
// diagonals from m (the far corner through two); corners[0] = NO_PARTICLE when a link is missing.
fn sparse_cell_corners(body: u32, m: u32) -> array<u32, 8> {
    var corners: array<u32, 8>;
    // Corner 0 owns the links to corners 1, 2, 4 (edges) and 3, 5, 6 (face diagonals).
    let need = corner_links(0u);
    if (particles[m].bits & need) != need {
        corners[0] = NO_PARTICLE;
        return corners;
    }
    corners[0] = m;
    corners[1] = slot_neighbour(m, body, 0u);
    corners[2] = slot_neighbour(m, body, 2u);
    corners[3] = slot_neighbour(m, body, 6u);
    corners[4] = slot_neighbour(m, body, 4u);
    corners[5] = slot_neighbour(m, body, 10u);
    corners[6] = slot_neighbour(m, body, 14u);
    corners[7] = linked(corners[3], body, 4u);
    if corners[7] == NO_PARTICLE {
        corners[0] = NO_PARTICLE;
    }
    return corners;
}
