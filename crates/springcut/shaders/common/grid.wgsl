// The contact grid (`src/cpu/grid.rs` is its twin). Only surface particles take part: one
// with all six axis links alive is enclosed by its own lattice neighbours, and anything
// reaching it meets one of them first (a cut or a lattice face leaves a particle with at
// least one axis link missing). Space is cut into cubes of twice the largest contact distance
// R (`params.inverse_cell_size` is the inverse edge) and the cells are hashed into a table of
// `params.grid_table_size` buckets (a power of two). A counting sort per step lists the particles of
// each bucket together: `grid_enter` (`integrate` or `collide_walls` calls it as a particle's
// motion for the step ends) counts them and gives each its rank, the three scans turn counts into
// starts, `grid_scatter` writes every particle to start + rank. Any number of
// particles may share a cell or a bucket: nothing has a fixed capacity. Everything within R of
// x lies in the cells from x − R to x + R, at most two per axis: eight cells to search.
// Needs `params`.

const AXIS_LINKS: u32 = 0x3fu;

// On a surface: active, with an axis link missing.
fn on_surface(bits: u32) -> bool {
    return (bits & FLAG_ACTIVE) != 0u && (bits & AXIS_LINKS) != AXIS_LINKS;
}

fn grid_cell(x: vec3<f32>) -> vec3<i32> {
    return vec3<i32>(floor((x - params.room_min) * params.inverse_cell_size));
}

// Cells are hashed in runs of ROW_RUN along x: two cells of a run side by side have consecutive
// buckets, so the two cells of a search window's row are one stretch of sorted slots.
const ROW_RUN: u32 = 8u;

fn grid_hash(c: vec3<i32>) -> u32 {
    let u = bitcast<vec3<u32>>(c);
    let run = ((u.x / ROW_RUN) * 73856093u) ^ (u.y * 19349663u) ^ (u.z * 83492791u);
    return (run * ROW_RUN + u.x % ROW_RUN) & (params.grid_table_size - 1u);
}

// Buckets per block of the scan (`grid_scan_blocks`): the table size is a multiple of it.
const SCAN_BLOCK: u32 = 64u;

// Fraction of a contact's overlap removed in one step (`CONTACT_CORRECTION` in Rust).
const CONTACT_CORRECTION: f32 = 0.5;
// Fastest a contact's overlap push may move a particle, m/s (`CONTACT_PUSH_SPEED` in Rust):
// a push per step is at most this × dt, so a deep overlap cannot become unbounded elastic and
// then kinetic energy.
const CONTACT_PUSH_SPEED: f32 = 1.0;
