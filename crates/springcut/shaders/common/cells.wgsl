// The lattice cells of the volume term (`cell_terms` and `volume_forces`; implicit Euler's `implicit_rhs` and
// `cg_apply`, which hold its Gauss–Newton blocks; XPBD's `xpbd_volume`, its constraints): the cell of which a particle is corner q,
// and the columns of cof(F) that give each corner's ∂J/∂x. Corner r = a + 2b + 4c of a cell
// sits at its minimum corner + (a, b, c). The CPU twin is `src/cpu/volume_forces.rs`. Needs
// `params`, `particles` (positions and link bits) and, for mesh bodies, `segments` and
// `segment_of` (`common/slots.wgsl`).
//
// Index safety: a full box's cell is used only when its minimum corner m has 0 ≤ m and
// m + 1 < dims on every axis, so its 8 corners lie inside the particle's own body and
// base + lattice_index(corner) is below the particle count; a mesh body's corners are
// neighbours of alive slots (`slot_neighbour`), below the count; the private corner arrays are
// indexed by loop counters below 8.

const NO_PARTICLE: u32 = 0xffffffffu;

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

// The neighbour of j in slot k when j's bit for it is set, else NO_PARTICLE.
fn linked(j: u32, body: u32, k: u32) -> u32 {
    return select(NO_PARTICLE, slot_neighbour(j, body, k), ((particles[j].bits >> k) & 1u) != 0u);
}

// A cell's corners, where it exists.
struct CellCorners {
    found: bool,
    corners: array<u32, 8>,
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

// A mesh body's minimum corner of the cell of which particle i is corner q: down the cell's
// edges from i (x, then y, then z); NO_PARTICLE where a link on the way is missing (the cell
// is not intact).
fn sparse_minimum_corner(body: u32, i: u32, q: u32) -> u32 {
    var m = i;
    for (var a = 0u; a < 3u; a++) {
        if ((q >> a) & 1u) == 1u {
            m = linked(m, body, 2u * a + 1u);
            if m == NO_PARTICLE {
                return NO_PARTICLE;
            }
        }
    }
    return m;
}

// The cell of which particle i (of body `body`) is corner q. A full box's by coordinates; a
// mesh body's by links (`sparse_minimum_corner`). Not found where the box has no such cell or
// a link on the way is missing (the cell is not intact).
fn cell_corners(body: u32, i: u32, q: u32) -> CellCorners {
    var out: CellCorners;
    out.found = false;
    if params.bodies[body].first_segment == NOT_SPARSE {
        let dims = params.bodies[body].dims;
        let m = lattice_coord(i - params.bodies[body].base, dims) - corner_of(q);
        if any(m < vec3(0)) || any(m >= vec3<i32>(dims) - 1) {
            return out;
        }
        out.corners = box_cell_corners(body, m);
        out.found = true;
        return out;
    }
    let m = sparse_minimum_corner(body, i, q);
    if m == NO_PARTICLE {
        return out;
    }
    out.corners = sparse_cell_corners(body, m);
    out.found = out.corners[0] != NO_PARTICLE;
    return out;
}

// The index of the minimum corner of the cell of which particle i is corner q (the cell whose
// term `cell_terms` wrote there), or NO_PARTICLE where the box has no such cell or, in a mesh
// body, a link down to it is missing.
fn cell_minimum_corner(body: u32, i: u32, q: u32) -> u32 {
    if params.bodies[body].first_segment == NOT_SPARSE {
        let dims = params.bodies[body].dims;
        let m = lattice_coord(i - params.bodies[body].base, dims) - corner_of(q);
        if any(m < vec3(0)) || any(m >= vec3<i32>(dims) - 1) {
            return NO_PARTICLE;
        }
        return params.bodies[body].base + lattice_index(m, dims);
    }
    return sparse_minimum_corner(body, i, q);
}

// One cell's part of its corners' volume forces, written by `cell_terms` at the cell's minimum
// corner and gathered by `volume_forces` (`CellTerm` in `src/cpu/volume_forces.rs`): the
// columns of cof(F) and the pressure κV₀·(J − 1) + c_V·dJ/dt; corner q's force is
// −pressure·cof(F)·g_q. 48 bytes (`CELL_TERM_BYTES` in `src/gpu/buffers.rs`).
struct CellTerm {
    cof0: vec3<f32>,
    pressure: f32,
    cof1: vec3<f32>,
    // 1 when all 24 of the cell's links are alive, else 0 (and the rest is not read).
    intact: u32,
    cof2: vec3<f32>,
    // J, which no kernel reads: written so that `cell_terms` rounds J − 1 as the CPU twin does.
    jacobian: f32,
}

// Whether every one of the cell's 24 links is alive.
fn cell_intact(corners: array<u32, 8>) -> bool {
    for (var r = 0u; r < 8u; r++) {
        let need = corner_links(r);
        if (particles[corners[r]].bits & need) != need {
            return false;
        }
    }
    return true;
}

// (1/(4p))·Σ of the 4 edge differences along each axis of the corner values `x`: F for the
// positions, Ḟ for the velocities.
fn cell_gradient(x: array<vec3<f32>, 8>, inv4p: f32) -> mat3x3<f32> {
    let f0 = ((((x[1] - x[0]) + (x[3] - x[2])) + (x[5] - x[4])) + (x[7] - x[6])) * inv4p;
    let f1 = ((((x[2] - x[0]) + (x[3] - x[1])) + (x[6] - x[4])) + (x[7] - x[5])) * inv4p;
    let f2 = ((((x[4] - x[0]) + (x[5] - x[1])) + (x[6] - x[2])) + (x[7] - x[3])) * inv4p;
    return mat3x3(f0, f1, f2);
}

// The columns of cof(F) (∂J/∂F) of F's columns.
fn cofactors(f: mat3x3<f32>) -> mat3x3<f32> {
    return mat3x3(cross3(f[1], f[2]), cross3(f[2], f[0]), cross3(f[0], f[1]));
}

// The cell's cof(F) from its corners' positions now.
fn cell_cofactors(body: u32, corners: array<u32, 8>) -> mat3x3<f32> {
    var x: array<vec3<f32>, 8>;
    for (var r = 0u; r < 8u; r++) {
        x[r] = particles[corners[r]].x;
    }
    return cofactors(cell_gradient(x, 1.0 / (4.0 * params.bodies[body].rest.x)));
}

// Corner q's row of a cell's Gauss–Newton block times `values` (the cell's corners' entries of
// the vector multiplied): ∇_q J·(coefficient·Σ_r ∇_r J·values[r]), at the cell's positions now
// (implicit Euler's `implicit_rhs` and `cg_apply`; `volume_row` in `src/cpu/implicit.rs`).
fn cell_block_row(body: u32, corners: array<u32, 8>, q: u32, values: array<vec3<f32>, 8>, coefficient: f32) -> vec3<f32> {
    let cof = cell_cofactors(body, corners);
    var sum = 0.0;
    for (var r = 0u; r < 8u; r++) {
        sum += dot3(corner_gradient(body, cof, r), values[r]);
    }
    return corner_gradient(body, cof, q) * (coefficient * sum);
}

// ∂J/∂x_q = cof(F)·g_q, g_q = (±1, ±1, ±1)/(4p) (− on the low side).
fn corner_gradient(body: u32, cof: mat3x3<f32>, q: u32) -> vec3<f32> {
    let inv4p = 1.0 / (4.0 * params.bodies[body].rest.x);
    let s = vec3<f32>(corner_of(q)) * 2.0 - 1.0;
    return ((cof[0] * s.x + cof[1] * s.y) + cof[2] * s.z) * inv4p;
}
