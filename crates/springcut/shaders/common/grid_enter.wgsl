// Enters particle i, at x, into the contact grid (`grid.wgsl`): counts it in its bucket and keeps
// its rank there for `grid_scatter`. Called by `integrate` and `collide_walls`, whichever ends a
// step's motion, for every particle, moving or not, as soon as its position is final: one pass
// over the particles fewer. Needs `params`, the counters `starts` (atomic) and `ranks`.
//
// Index safety: `grid_hash` masks with the table size, below the length of `starts` (table + 1);
// `i` is below the particle count, the length of `ranks`.

fn grid_enter(i: u32, x: vec3<f32>, bits: u32) {
    if params.contacts_on == 1u && on_surface(bits) {
        ranks[i] = atomicAdd(&starts[grid_hash(grid_cell(x))], 1u);
    }
}
