//! CPU twin of the contact grid (`shaders/common/grid.wgsl`, `grid_enter`, the three scans and
//! `grid_scatter`): the same surface particles, cells, hash and starts. The counting sort runs in
//! index order, so a bucket lists its particles in ascending order (the GPU's atomics leave any
//! order; the contacts found are the same set either way).

use crate::state::{State, flags};
use crate::uniforms::KernelParams;

/// The axis links (`AXIS_LINKS`): a particle missing one is on a surface.
pub(crate) const AXIS_LINKS: u32 = 0x3f;

/// `on_surface`: active, with an axis link missing; only these collide.
#[inline(always)]
pub(crate) fn on_surface(s: &State, i: usize) -> bool {
    surface(s.flags[i], s.masks[i])
}

/// [`on_surface`] from a particle's flags and mask.
#[inline(always)]
pub(crate) fn surface(flags: u32, mask: u32) -> bool {
    flags & flags::ACTIVE != 0 && mask & AXIS_LINKS != AXIS_LINKS
}

/// The cell of a position (`grid_cell`).
#[inline(always)]
pub(crate) fn grid_cell(p: &KernelParams, x: [f32; 3]) -> [i32; 3] {
    std::array::from_fn(|a| floor((x[a] - p.room_min[a]) * p.inverse_cell_size))
}

/// ⌊v⌋ for the cell coordinates of a room (|v| < 2³¹), without the `floorf` call the baseline
/// x86-64 target makes of `f32::floor`.
#[inline(always)]
fn floor(v: f32) -> i32 {
    let t = v as i32;
    if (t as f32) > v { t - 1 } else { t }
}

/// Cells hashed together along x (`ROW_RUN`): two cells of a run side by side have consecutive
/// buckets, so the two cells of a search window's row are one stretch of sorted slots.
pub(crate) const ROW_RUN: u32 = 8;

/// The bucket of a cell (`grid_hash`).
#[inline(always)]
pub(crate) fn grid_hash(p: &KernelParams, c: [i32; 3]) -> u32 {
    let [x, y, z] = c.map(|v| v as u32);
    let run = (x / ROW_RUN).wrapping_mul(73856093) ^ y.wrapping_mul(19349663) ^ z.wrapping_mul(83492791);
    (run.wrapping_mul(ROW_RUN) + x % ROW_RUN) & (p.grid_table_size - 1)
}

/// Every active particle sorted by bucket.
#[derive(Debug, Clone, Default)]
pub(crate) struct Grid {
    /// First sorted slot of each bucket, then the number of particles sorted (table + 1).
    pub(crate) starts: Vec<u32>,
    /// Particle indices, bucket after bucket.
    pub(crate) sorted: Vec<u32>,
    /// The bucket of each particle of `surface` while sorting, then its sorted slot (the CPU
    /// takes a pair from the end with the lower slot).
    pub(crate) own_slot: Vec<u32>,
    /// Every surface particle has mass (none pinned): with nobody asleep either, every one of
    /// them searches, and a pair can be left to the end with the lower slot.
    pub(crate) all_free: bool,
    /// The particles sorted, in index order: the order the CPU searches in, so that their own
    /// records are read as streams instead of one cache miss each (the GPU's threads take the
    /// sorted order instead, whose neighbouring lanes search the same cells).
    pub(crate) surface: Vec<u32>,
    /// Position and radius of each sorted particle, in sorted order: a bucket's candidates are
    /// one straight run of memory instead of three gathers each.
    pub(crate) points: Vec<[f32; 4]>,
}

impl Grid {
    /// Bytes per particle: the starts (at most one per particle, plus one), the sorted list, the
    /// buckets and the index-order list (the sorted points add 16 per surface particle).
    pub(crate) const BYTES_PER_PARTICLE: u64 = 16;

    /// Sorts the surface particles of `s` into the buckets of `p`'s table.
    pub(crate) fn build(&mut self, p: &KernelParams, s: &State) {
        // The surface particles 64 at a time: a branch-free test that vectorises, then the set
        // bits (the faces make the pattern too irregular for a branch per particle).
        self.surface.clear();
        for (block, (f, m)) in s.flags.chunks(64).zip(s.masks.chunks(64)).enumerate() {
            let mut bits = f.iter().zip(m).enumerate().fold(0u64, |b, (k, (&f, &m))| b | (surface(f, m) as u64) << k);
            while bits != 0 {
                self.surface.push((block * 64) as u32 + bits.trailing_zeros());
                bits &= bits - 1;
            }
        }
        self.sort(p, s);
    }

    /// [`Grid::build`] on the surface particles `surface` (increasing: what `build` finds), known
    /// to the caller: a distributed rank keeps the list between cuts instead of scanning every
    /// particle of the scene each step.
    pub(crate) fn build_on(&mut self, p: &KernelParams, s: &State, surface: &[u32]) {
        self.surface.clear();
        self.surface.extend_from_slice(surface);
        self.sort(p, s);
    }

    /// The surface particles in `self.surface` sorted into their buckets.
    fn sort(&mut self, p: &KernelParams, s: &State) {
        let table = p.grid_table_size as usize;
        self.starts.clear();
        self.starts.resize(table + 1, 0);
        self.own_slot.clear();
        let mut free = true;
        self.own_slot.extend(self.surface.iter().map(|&i| {
            let i = i as usize;
            free &= s.inv_mass[i] > 0.0; // as `responds` judges it
            grid_hash(p, grid_cell(p, [s.pos[0][i], s.pos[1][i], s.pos[2][i]]))
        }));
        self.all_free = free;
        for &h in &self.own_slot {
            self.starts[h as usize] += 1;
        }
        // Inclusive sums (each bucket's end), then a scatter from the back that counts every
        // end down to its start.
        let mut total = 0;
        for count in &mut self.starts[..table] {
            total += *count;
            *count = total;
        }
        self.starts[table] = total;
        self.sorted.resize(self.surface.len(), 0);
        for (&i, h) in self.surface.iter().zip(&mut self.own_slot).rev() {
            let slot = &mut self.starts[*h as usize];
            *slot -= 1;
            self.sorted[*slot as usize] = i;
            *h = *slot;
        }
        self.points.clear();
        self.points.extend(self.sorted[..total as usize].iter().map(|&i| {
            let i = i as usize;
            [s.pos[0][i], s.pos[1][i], s.pos[2][i], p.bodies[flags::body_of(s.flags[i])].collision_radius]
        }));
    }

    /// The particles of bucket `h`.
    #[cfg(test)]
    fn bucket(&self, h: u32) -> &[u32] {
        &self.sorted[self.slots(h)]
    }

    /// The sorted slots of bucket `h`.
    #[inline(always)]
    pub(crate) fn slots(&self, h: u32) -> std::ops::Range<usize> {
        self.starts[h as usize] as usize..self.starts[h as usize + 1] as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bytemuck::Zeroable;

    fn params(table: u32, cell: f32) -> KernelParams {
        let mut p = KernelParams::zeroed();
        (p.grid_table_size, p.contacts_on) = (table, 1);
        p.inverse_cell_size = 1.0 / cell;
        p.contact_distance = 0.5 * cell;
        p
    }

    fn state(points: &[[f32; 3]]) -> State {
        State {
            pos: std::array::from_fn(|a| points.iter().map(|x| x[a]).collect()),
            vel: std::array::from_fn(|_| vec![0.0; points.len()]),
            inv_mass: vec![1.0; points.len()],
            masks: vec![0; points.len()],
            flags: vec![flags::ACTIVE; points.len()],
        }
    }

    #[test]
    fn every_surface_particle_is_listed_once_in_its_bucket() {
        let points: Vec<[f32; 3]> = (0..1000)
            .map(|i| [(i * 37 % 101) as f32 * 0.013, (i * 11 % 53) as f32 * 0.029, (i % 17) as f32 * 0.07])
            .collect();
        let mut s = state(&points);
        s.flags[5] = 0;
        let p = params(256, 0.05);
        let mut g = Grid::default();
        g.build(&p, &s);
        let mut seen = vec![0; points.len()];
        for h in 0..256 {
            for &i in g.bucket(h) {
                assert_eq!(grid_hash(&p, grid_cell(&p, points[i as usize])), h);
                seen[i as usize] += 1;
            }
            assert!(g.bucket(h).windows(2).all(|w| w[0] < w[1]), "ascending within a bucket");
        }
        assert!(seen.iter().enumerate().all(|(i, &c)| c == (i != 5) as u32), "every active particle once");
        s.masks[7] = AXIS_LINKS;
        g.build(&p, &s);
        let mut seen = vec![0; points.len()];
        for h in 0..256 {
            for &i in g.bucket(h) {
                seen[i as usize] += 1;
            }
        }
        assert_eq!(seen[5], 0, "inactive particles are left out");
        assert_eq!(seen[7], 0, "so are particles with all six axis links");
        assert!(seen.iter().enumerate().all(|(i, &c)| c == (i != 5 && i != 7) as u32));
        assert_eq!(g.starts[256], 998);
    }

    #[test]
    fn all_particles_in_one_cell_overflow_nothing() {
        let s = state(&vec![[1.0, 1.0, 1.0]; 5000]);
        let p = params(256, 0.1);
        let mut g = Grid::default();
        g.build(&p, &s);
        let h = grid_hash(&p, grid_cell(&p, [1.0; 3]));
        assert_eq!(g.bucket(h).len(), 5000);
        assert_eq!(g.bucket(h), (0..5000).collect::<Vec<u32>>().as_slice());
    }
}
