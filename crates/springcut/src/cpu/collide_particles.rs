//! CPU twin of `shaders/collide_particles.wgsl` and `shaders/apply_contacts.wgsl`: the same
//! pairs (overlapping spheres of surface particles that no alive link joins, found in the grid
//! cells within reach), the same impulse, friction and overlap push per pair and particle, then
//! applied. Each particle gathers its own, as on the GPU, unless every surface particle searches:
//! then each pair is found once and gives both ends their sides (see [`collide_particles`]).

use rayon::prelude::*;

use super::Sleep;
use super::grid::{Grid, grid_cell, grid_hash};
use crate::state::{State, flags};
use crate::uniforms::KernelParams;

/// Fraction of a contact's overlap removed in one step (`CONTACT_CORRECTION` in WGSL): half, so
/// that a particle pressed by several neighbours at once is not pushed past all of them and
/// resting contacts settle within a few steps instead of jittering.
pub(crate) const CONTACT_CORRECTION: f32 = 0.5;

/// Fastest a contact's overlap push may move a particle, m/s (`CONTACT_PUSH_SPEED` in WGSL):
/// the push of one contact per step is at most this × dt. A push is a position change the
/// springs behind the particle then answer, so an unbounded one turns a deep overlap into
/// elastic and then kinetic energy (two bodies placed inside each other's reach blew apart with
/// 649 J in 10 steps); bounded, the bodies separate at about this speed. Like the largest
/// depenetration speed of rigid-body engines. (0.1 and 0.3 m/s let a rigid cube dropped on
/// another sink by over a tenth of the spacing on impact; a push that may also match the
/// approach speed fed back on the rebound its own push caused.)
pub(crate) const CONTACT_PUSH_SPEED: f32 = 1.0;

/// The responses of a step, only of the particles in contact (nearly always few: a record per
/// searcher would be written and read back by every step, and evict the spring pass's data).
#[derive(Debug, Clone, Default)]
pub(crate) struct Contacts {
    pub(crate) responses: Vec<Response>,
}

/// One particle's contacts: how many, its position and velocity changes.
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub(crate) struct Response {
    pub(crate) particle: u32,
    pub(crate) count: u32,
    pub(crate) dx: [f32; 3],
    pub(crate) dv: [f32; 3],
}

fn merge(a: ContactStats, b: ContactStats) -> ContactStats {
    ContactStats { pairs: a.pairs + b.pairs, max_penetration: a.max_penetration.max(b.max_penetration) }
}

/// Contact pairs of a step and the deepest overlap.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct ContactStats {
    pub(crate) pairs: u32,
    pub(crate) max_penetration: f32,
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Whether an alive link joins i to j: slot k's bit set and j at i + offset k (a mask only has
/// bits for neighbours inside i's body, so j is then of i's body). One compare per slot, no
/// early exit: the 24 vectorise.
fn linked(mask: u32, offsets: &[i32; 24], i: usize, j: usize) -> bool {
    let offset = j as i32 - i as i32;
    let hits = (0..24).fold(0u32, |m, k| m | (((offsets[k] == offset) as u32) << k));
    hits & mask != 0
}

/// Whether j is i's structural neighbour by an alive link (the only links short enough to be in
/// reach at rest, so the cheap test that rejects most candidates in reach); `nx`, `nxy` are
/// the index offsets of a step along y and z.
#[inline(always)]
fn structural(mask: u32, nx: u32, nxy: u32, i: usize, j: usize) -> bool {
    let offset = j as i64 - i as i64;
    let a = offset.unsigned_abs();
    let axis = if a == 1 {
        0
    } else if a == nx as u64 {
        1
    } else if a == nxy as u64 {
        2
    } else {
        return false;
    };
    mask >> (2 * axis + (offset < 0) as u32) & 1 != 0
}

/// A searcher's window of cells and the runs of sorted slots it covers.
#[derive(Default)]
struct Window {
    /// `lo` and `hi`, once a window was searched.
    key: Option<([i32; 3], [i32; 3])>,
    runs: [std::ops::Range<usize>; 18],
    len: usize,
}

impl Window {
    /// The window of cells `lo..=hi`: its runs of slots, each bucket once (a particle lies in
    /// one bucket, so it is met once, and one that lies in a bucket's other cells fails the
    /// distance test). A row's two cells are one stretch of slots when their buckets are
    /// consecutive and new (nearly always). Kept as they are when the cells are the same as the
    /// last searcher's (particles next to each other in index order often share them).
    fn set(&mut self, p: &KernelParams, grid: &Grid, lo: [i32; 3], hi: [i32; 3]) {
        if self.key == Some((lo, hi)) {
            return;
        }
        (self.key, self.len) = (Some((lo, hi)), 0);
        let mut visited = [u32::MAX; 18];
        let mut seen = 0;
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                let h0 = grid_hash(p, [lo[0], y, z]);
                let h1 = grid_hash(p, [hi[0], y, z]);
                let new0 = !visited[..seen].contains(&h0);
                let new1 = h1 != h0 && !visited[..seen].contains(&h1);
                let runs = if new0 && new1 && h1 == h0 + 1 {
                    [grid.starts[h0 as usize] as usize..grid.starts[h0 as usize + 2] as usize, 0..0]
                } else {
                    [if new0 { grid.slots(h0) } else { 0..0 }, if new1 { grid.slots(h1) } else { 0..0 }]
                };
                for (h, new) in [(h0, new0), (h1, new1)] {
                    if new {
                        visited[seen] = h;
                        seen += 1;
                    }
                }
                for run in runs.into_iter().filter(|r| !r.is_empty()) {
                    // Each run's first points requested now: the rows' cache misses overlap
                    // instead of coming one after the other.
                    #[cfg(target_arch = "x86_64")]
                    // SAFETY: a prefetch is a hint, valid for any address; this one is
                    // inside `points`.
                    unsafe {
                        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
                        _mm_prefetch::<_MM_HINT_T0>(grid.points.as_ptr().add(run.start).cast());
                    }
                    self.runs[self.len] = run;
                    self.len += 1;
                }
            }
        }
    }
}

/// One particle's side of a pair: its changes of position and velocity, from its own view (the
/// same as `shaders/collide_respond.wgsl` computes for it).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn side(
    d: [f32; 3],
    d2: f32,
    reach: f32,
    v: [f32; 3],
    w_self: f32,
    w_other: f32,
    e: f32,
    mu: f32,
    dt: f32,
) -> ([f32; 3], [f32; 3]) {
    let len = d2.sqrt();
    let inv = 1.0 / len;
    let nrm = d.map(|c| c * inv);
    let overlap = reach - len;
    let w = w_self + w_other;
    let mut dv = [0.0f32; 3];
    let vn = dot(v, nrm);
    if vn < 0.0 {
        let jn = -(1.0 + e) * vn / w;
        for a in 0..3 {
            dv[a] += (w_self * jn) * nrm[a];
        }
        let vt = [v[0] - vn * nrm[0], v[1] - vn * nrm[1], v[2] - vn * nrm[2]];
        let vt_len = dot(vt, vt).sqrt();
        if vt_len > 0.0 {
            let jt = (mu * jn).min(vt_len / w);
            for a in 0..3 {
                dv[a] -= (w_self * jt / vt_len) * vt[a];
            }
        }
    }
    let push = (CONTACT_CORRECTION * overlap).min(CONTACT_PUSH_SPEED * dt);
    (nrm.map(|c| (push * w_self / w) * c), dv)
}

/// Searchers per parallel task.
const SEARCH_CHUNK: usize = 256;

/// Gathers every responding particle's contacts; returns the stats and the sleep bins that
/// moved: those of sleeping particles that were hit (to wake), and, given the start positions
/// of the step (`start`, explicit integrators), those whose particles moved over the step,
/// contacts included.
///
/// When every surface particle searches (none pinned or asleep), a pair is found once, by its
/// end with the lower sorted slot, which computes both ends' sides exactly as each would (so
/// the stretches of slots below a searcher's own are skipped: half the candidates); the sides
/// are then summed per particle. Otherwise each responding particle gathers its own, as on the
/// GPU.
pub(crate) fn collide_particles(
    p: &KernelParams,
    layout: &crate::lattice::Layout,
    sleep: Sleep<'_>,
    s: &State,
    grid: &Grid,
    start: Option<&[[f32; 3]]>,
    out: &mut Contacts,
) -> (ContactStats, u32) {
    let found = search_contacts(p, layout, sleep, s, grid, start, &|_| true);
    finish_contacts(p, sleep, s, grid, start, found, out)
}

/// What one chunk of searchers found: the sides in the order found, the pairs, the moving bins.
#[derive(Debug, Clone, Default)]
pub(crate) struct Found {
    pub(crate) sides: Vec<Response>,
    pub(crate) stats: ContactStats,
    pub(crate) moved: u32,
}

/// Chunks of searchers in the grid's surface order: [`search_contacts`] returns one [`Found`]
/// per chunk, in this order.
pub(crate) fn search_chunks(grid: &Grid) -> usize {
    grid.surface.len().div_ceil(SEARCH_CHUNK)
}

/// The search of [`collide_particles`] over the chunks `take` accepts (by index; the others
/// are left empty): the part a distributed rank does, whose chunks put together in order are
/// what one process finds.
pub(crate) fn search_contacts(
    p: &KernelParams,
    layout: &crate::lattice::Layout,
    sleep: Sleep<'_>,
    s: &State,
    grid: &Grid,
    start: Option<&[[f32; 3]]>,
    take: &(dyn Fn(usize) -> bool + Sync),
) -> Vec<Found> {
    let once = grid.all_free && sleep.asleep_bins == 0;
    let responds = |j: usize| s.inv_mass[j] > 0.0 && s.flags[j] & flags::ACTIVE != 0 && !sleep.asleep(j);
    let (reach_max, e, mu) = (p.contact_distance, p.contact_restitution, p.contact_friction);
    let position = |j: usize| [s.pos[0][j], s.pos[1][j], s.pos[2][j]];
    let velocity = |j: usize| [s.vel[0][j], s.vel[1][j], s.vel[2][j]];
    let dt = p.dt;
    grid.surface
        .par_chunks(SEARCH_CHUNK)
        .zip(grid.own_slot.par_chunks(SEARCH_CHUNK))
        .enumerate()
        .map(|(c, (chunk, own_slots))| {
            if !take(c) {
                return Found::default();
            }
            let mut window = Window::default();
            let mut sides = Vec::new();
            let (mut stats, mut moved) = (ContactStats::default(), 0u32);
            for (&i, &own) in chunk.iter().zip(own_slots) {
                let i = i as usize;
                if !responds(i) {
                    continue;
                }
                let body = flags::body_of(s.flags[i]);
                let ri = p.bodies[body].collision_radius;
                // Its own inverse mass (per particle: weighted bodies' boundary particles are lighter).
                let wi = s.inv_mass[i];
                let mask = s.masks[i];
                // A mesh body: its segment's offsets, and the structural test by them alone (nx
                // = nxy = 0 leaves `structural` only the ±x step, which is ±1 there too).
                let span = &layout.spans()[body];
                let sparse = span.lattice.as_sparse().is_some();
                let [nx, ny, _] = if sparse { [0; 3] } else { p.bodies[body].dims };
                let offsets = super::slots::offsets(span, i, bytemuck::cast_ref(&p.bodies[body].slot_offsets));
                let (xi, vi) = (position(i), velocity(i));
                let lo = grid_cell(p, xi.map(|c| c - reach_max));
                let hi = grid_cell(p, xi.map(|c| c + reach_max));
                window.set(p, grid, lo, hi);
                let (mut dx, mut dv, mut count) = ([0.0f32; 3], [0.0f32; 3], 0u32);
                // Sleep bins of the sleeping particles in contact.
                let mut touched = 0u32;
                // Slots from which this searcher takes pairs.
                let first = if once { own as usize + 1 } else { 0 };
                for run in &window.runs[..window.len] {
                    for slot in run.start.max(first)..run.end {
                        let [x0, x1, x2, rj] = grid.points[slot];
                        let reach = ri + rj;
                        let d = [xi[0] - x0, xi[1] - x1, xi[2] - x2];
                        let d2 = dot(d, d);
                        // Out of reach, or the particle itself (d² = 0, skipped as on the GPU).
                        if d2 >= reach * reach || d2 == 0.0 {
                            continue;
                        }
                        let j = grid.sorted[slot] as usize;
                        if j == i || structural(mask, nx, nx * ny, i, j) || linked(mask, offsets, i, j) {
                            continue;
                        }
                        let sleeping = sleep.asleep(j);
                        if sleeping {
                            touched |= super::sleep_bin(sleep.labels[j]);
                        }
                        let wj = if sleeping { 0.0 } else { s.inv_mass[j] };
                        let vj = velocity(j);
                        let v = [vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]];
                        let (ddx, ddv) = side(d, d2, reach, v, wi, wj, e, mu, dt);
                        for a in 0..3 {
                            dx[a] += ddx[a];
                            dv[a] += ddv[a];
                        }
                        count += 1;
                        if once {
                            // j's side from j's view: the distance and relative velocity negated
                            // (exactly), the inverse masses swapped.
                            let wj_self = s.inv_mass[j];
                            let (jdx, jdv) =
                                side(d.map(|c| -c), d2, reach, v.map(|c| -c), wj_self, s.inv_mass[i], e, mu, dt);
                            sides.push(Response { particle: j as u32, count: 1, dx: jdx, dv: jdv });
                        }
                        if once || i < j || !responds(j) {
                            stats.pairs += 1;
                            stats.max_penetration = stats.max_penetration.max((reach - d2.sqrt()).max(0.0));
                        }
                    }
                }
                if count > 0 {
                    sides.push(Response { particle: i as u32, count, dx, dv });
                }
                if once {
                    // The motion needs every side of i: judged once they are summed.
                    continue;
                }
                // Motion over the step, contacts included (from the start positions, or for XPBD
                // and implicit Euler the velocity); a moving particle wakes the sleepers it touches.
                let speed2 = match start {
                    Some(start) => {
                        let moved_by: [f32; 3] = std::array::from_fn(|a| xi[a] + dx[a] - start[i][a]);
                        let speed2 = dot(moved_by, moved_by) / (dt * dt);
                        moved |= sleep.moving(i, speed2);
                        speed2
                    }
                    None => {
                        let v: [f32; 3] = std::array::from_fn(|a| vi[a] + dv[a]);
                        dot(v, v)
                    }
                };
                if touched != 0 && sleep.speed > 0.0 && speed2 > sleep.speed * sleep.speed {
                    moved |= touched;
                }
            }
            Found { sides, stats, moved }
        })
        .collect()
}

/// The chunks' finds of [`search_contacts`] (every chunk's, in order) made the step's
/// contacts, as [`collide_particles`] returns them.
pub(crate) fn finish_contacts(
    p: &KernelParams,
    sleep: Sleep<'_>,
    s: &State,
    grid: &Grid,
    start: Option<&[[f32; 3]]>,
    found: Vec<Found>,
    out: &mut Contacts,
) -> (ContactStats, u32) {
    let once = grid.all_free && sleep.asleep_bins == 0;
    let dt = p.dt;
    let (mut stats, mut moved) = (ContactStats::default(), 0u32);
    let mut responses = Vec::with_capacity(found.iter().map(|f| f.sides.len()).sum());
    for f in found {
        responses.extend(f.sides);
        (stats, moved) = (merge(stats, f.stats), moved | f.moved);
    }
    if once {
        // Each particle's sides summed (pairs are few; the order of a particle's sides differs
        // from a gather's, so its sums may differ in the last bits).
        responses.sort_unstable_by_key(|r| r.particle);
        responses.dedup_by(|r, kept| {
            if r.particle != kept.particle {
                return false;
            }
            kept.count += r.count;
            for a in 0..3 {
                kept.dx[a] += r.dx[a];
                kept.dv[a] += r.dv[a];
            }
            true
        });
        if let (Some(start), true) = (start, sleep.speed > 0.0) {
            // Motion over the step, contacts included, of every searcher (nobody sleeps, so
            // there is nobody to wake).
            let mut contacts = responses.iter().peekable();
            for &i in &grid.surface {
                let i = i as usize;
                let dx = match contacts.next_if(|r| r.particle as usize == i) {
                    Some(r) => r.dx,
                    None => [0.0; 3],
                };
                let moved_by: [f32; 3] = std::array::from_fn(|a| s.pos[a][i] + dx[a] - start[i][a]);
                moved |= sleep.moving(i, dot(moved_by, moved_by) / (dt * dt));
            }
        }
    }
    out.responses = responses;
    (stats, moved)
}

/// `apply_contacts`: adds the responses to their particles, keeping them inside the room.
pub(crate) fn apply_contacts(p: &KernelParams, s: &mut State, c: &Contacts) {
    for r in &c.responses {
        let i = r.particle as usize;
        for a in 0..3 {
            let x = s.pos[a][i] + r.dx[a];
            s.pos[a][i] = x.max(p.room_min[a]).min(p.room_max[a]);
            s.vel[a][i] += r.dv[a];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::{Lattice, SLOTS};
    use bytemuck::Zeroable;

    /// Finding each pair once (every surface particle free and awake) gives every particle the
    /// contacts, position and velocity changes it gathers itself when one particle is pinned,
    /// on a dense random cloud of unlinked particles (about twenty in reach of each).
    #[test]
    fn pairs_found_once_give_what_each_end_gathers() {
        let n = 600;
        let reach = 0.1f32;
        let mut p = KernelParams::zeroed();
        (p.grid_table_size, p.contacts_on) = (256, 1);
        p.inverse_cell_size = 1.0 / (2.02 * reach);
        p.contact_distance = reach;
        (p.contact_restitution, p.contact_friction) = (0.5, 0.3);
        p.room_max = [10.0; 3];
        p.dt = 1e-3;
        p.bodies[0].collision_radius = reach / 2.0;
        p.bodies[0].inverse_mass = 1.0;
        p.bodies[0].dims = [n as u32 + 1, 1, 1];
        let mut seed = 12345u32;
        let mut random = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1 << 24) as f32
        };
        let points: Vec<[f32; 3]> = (0..n).map(|_| std::array::from_fn(|_| 1.0 + 0.5 * random())).collect();
        let velocities: Vec<[f32; 3]> = (0..n).map(|_| std::array::from_fn(|_| 2.0 * random() - 1.0)).collect();
        // With `pinned`, one more particle far away and without mass: everybody gathers.
        let run = |pinned: bool| {
            let len = n + pinned as usize;
            let extra = |value: f32| pinned.then_some(value);
            let s = State {
                pos: std::array::from_fn(|a| points.iter().map(|x| x[a]).chain(extra(9.0)).collect()),
                vel: std::array::from_fn(|a| velocities.iter().map(|v| v[a]).chain(extra(0.0)).collect()),
                inv_mass: (0..len).map(|i| if i < n { 1.0 } else { 0.0 }).collect(),
                masks: vec![0; len],
                flags: vec![flags::ACTIVE; len],
            };
            let mut grid = Grid::default();
            grid.build(&p, &s);
            assert_eq!(grid.all_free, !pinned);
            let labels = vec![0; len];
            let mut out = Contacts::default();
            let layout = crate::lattice::Layout::new([Lattice::cuboid([len as u32, 1, 1])]);
            let (stats, _) = collide_particles(&p, &layout, Sleep::new(&p, 0, &labels), &s, &grid, None, &mut out);
            out.responses.sort_by_key(|r| r.particle);
            (stats, out.responses)
        };
        let (once, found_once) = run(false);
        let (gather, gathered) = run(true);
        assert!(once.pairs > 2 * n as u32, "a dense cloud: {} pairs", once.pairs);
        assert_eq!(once, gather);
        assert_eq!(found_once.len(), gathered.len());
        for (a, b) in found_once.iter().zip(&gathered) {
            assert_eq!((a.particle, a.count), (b.particle, b.count));
            for k in 0..3 {
                assert!((a.dx[k] - b.dx[k]).abs() < 1e-6, "{a:?} {b:?}");
                assert!((a.dv[k] - b.dv[k]).abs() < 1e-5, "{a:?} {b:?}");
            }
        }
    }

    /// Both link tests against the lattice's own neighbours, on thick and one-particle-thick
    /// lattices (whose index offsets coincide) with some links cut.
    #[test]
    fn link_tests_agree_with_the_lattice() {
        for dims in [[4, 3, 5], [1, 4, 3], [3, 1, 4], [4, 3, 1], [1, 1, 5], [2, 2, 2]] {
            let l = Lattice::cuboid(dims);
            let offsets: [i32; 24] = std::array::from_fn(|k| l.index_offset(k) as i32);
            let masks: Vec<u32> = l
                .full_masks()
                .iter()
                .enumerate()
                .map(|(i, &m)| m & !(0x2492_4925u32.rotate_left(i as u32) & 0xff_ffff))
                .collect();
            for i in 0..l.len() {
                for j in 0..l.len() {
                    let alive = (0..SLOTS).any(|k| masks[i] & 1 << k != 0 && l.neighbour(i, k) == Some(j));
                    let [nx, ny, _] = dims;
                    assert_eq!(linked(masks[i], &offsets, i, j), alive, "{dims:?} {i} {j}");
                    if structural(masks[i], nx, nx * ny, i, j) {
                        assert!(alive, "structural says linked: {dims:?} {i} {j}");
                    }
                    let axis = (0..6).any(|k| masks[i] & 1 << k != 0 && l.neighbour(i, k) == Some(j));
                    if axis && dims.iter().all(|&d| d > 1) {
                        assert!(structural(masks[i], nx, nx * ny, i, j), "axis link missed: {dims:?} {i} {j}");
                    }
                }
            }
        }
    }
}
