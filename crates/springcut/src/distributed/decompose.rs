//! The scene's particles split into slabs, one per rank: planes of lattice points across the
//! scene's longest extent, each plane (of each body) owned by one rank, the ranks' shares
//! balanced by particle count. A rank steps its own planes and a halo of the planes within
//! `halo_planes` of them, owned by others: a lattice of its own (`Subdomain`), with the same
//! links the whole body has between the points it holds.

use glam::IVec3;

use crate::error::Error;
use crate::lattice::{Lattice, Layout, SLOTS, Sparse};
use crate::scene::Scene;

/// Which rank owns each plane of each body, for every rank.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Slabs {
    /// The axis the slabs are stacked along (0 x, 1 y, 2 z): the scene's longest extent.
    pub(crate) axis: usize,
    /// Per body, per plane along `axis`: its rank.
    pub(crate) owner: Vec<Vec<u32>>,
    /// Particles each rank owns.
    pub(crate) counts: Vec<usize>,
    /// Distinct plane positions along `axis` over every body.
    pub(crate) positions: usize,
}

/// The planes of `layout`'s bodies split among `ranks` ranks.
pub(crate) fn slabs(scene: &Scene, layout: &Layout, ranks: usize) -> Slabs {
    let spans = layout.spans();
    // The longest extent of the rest lattice's box; ties go to z.
    let (mut lo, mut hi) = (glam::Vec3::splat(f32::INFINITY), glam::Vec3::splat(f32::NEG_INFINITY));
    for (body, span) in scene.bodies.iter().zip(spans) {
        let o = body.lattice_origin();
        let d = glam::UVec3::from_array(span.lattice.dims).as_vec3() - 1.0;
        lo = lo.min(o);
        hi = hi.max(o + d * body.spacing);
    }
    let extent = hi - lo;
    let axis = [0, 1, 2].into_iter().max_by(|&a, &b| extent[a].total_cmp(&extent[b])).expect("three axes");
    // Every plane of every body, with its position and particle count, in position order.
    let mut planes = Vec::new();
    for (b, (body, span)) in scene.bodies.iter().zip(spans).enumerate() {
        let l = &span.lattice;
        let mut count = vec![0usize; l.dims[axis] as usize];
        match l.as_sparse() {
            None => {
                let per_plane: usize = (0..3).filter(|&a| a != axis).map(|a| l.dims[a] as usize).product();
                count.iter_mut().for_each(|c| *c = per_plane);
            }
            Some(_) => (0..l.len()).for_each(|i| count[l.coord(i)[axis] as usize] += 1),
        }
        let origin = body.lattice_origin()[axis];
        for (c, n) in count.into_iter().enumerate() {
            planes.push((origin + c as f32 * body.spacing, b, c, n));
        }
    }
    planes.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    let total: usize = planes.iter().map(|p| p.3).sum();
    let mut owner: Vec<Vec<u32>> = spans.iter().map(|s| vec![0; s.lattice.dims[axis] as usize]).collect();
    let mut counts = vec![0usize; ranks];
    let mut before = 0usize;
    for &(_, b, c, n) in &planes {
        // A plane goes to the rank its middle particle falls in, by count.
        let rank = (((2 * before + n) * ranks) / (2 * total.max(1))).min(ranks - 1);
        owner[b][c] = rank as u32;
        counts[rank] += n;
        before += n;
    }
    let mut positions: Vec<f32> = planes.iter().map(|p| p.0).collect();
    positions.dedup();
    Slabs { axis, owner, counts, positions: positions.len() }
}

impl Slabs {
    /// Refuses a split that cannot work: a rank without particles, or fewer planes along the
    /// axis than every rank's share plus a halo of `halo_planes` needs.
    pub(crate) fn check(&self, halo_planes: u32, rank: usize) -> Result<(), Error> {
        let ranks = self.counts.len();
        let axis = ["x", "y", "z"][self.axis];
        let most = self.positions / halo_planes.max(1) as usize;
        if self.positions < ranks * halo_planes as usize || self.counts.contains(&0) {
            return Err(Error::Distributed {
                rank,
                message: format!(
                    "{ranks} ranks cannot split this scene: its bodies have {} planes of particles along {axis} (its \
                     longest extent), and each rank needs at least {halo_planes} (its halo's width); run at most {} ranks",
                    self.positions,
                    most.max(1)
                ),
            });
        }
        Ok(())
    }

    /// The rank that owns particle `i` of `layout`.
    pub(crate) fn owner_of(&self, layout: &Layout, i: usize) -> usize {
        let (b, c) = layout.coord(i);
        self.owner[b][c[self.axis] as usize] as usize
    }
}

/// One rank's part: its own lattice of the planes it owns and their halo.
#[derive(Debug, Clone)]
pub(crate) struct Subdomain {
    /// The rank's bodies' lattices (a part of each global body it owns planes of).
    pub(crate) layout: Layout,
    /// Per local body, the global body.
    pub(crate) bodies: Vec<usize>,
    /// Per local particle, its global index (increasing).
    pub(crate) global: Vec<u32>,
    /// Whether the rank owns each local particle (else it is a halo particle).
    pub(crate) owned: Vec<bool>,
}

impl Subdomain {
    /// Rank `rank`'s planes of `layout` by `slabs`, with `halo_planes` planes either side, the
    /// first at a multiple of `align` (XPBD's colours follow the coordinates modulo 4: a bend
    /// link's parity is that of c / 2; from a multiple of 4 the part's colours are the body's).
    pub(crate) fn new(layout: &Layout, slabs: &Slabs, rank: usize, halo_planes: u32, align: usize) -> Self {
        let axis = slabs.axis;
        let (mut lattices, mut bodies, mut global, mut owned) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (b, span) in layout.spans().iter().enumerate() {
            let mine: Vec<usize> = (0..slabs.owner[b].len()).filter(|&c| slabs.owner[b][c] as usize == rank).collect();
            let (Some(&first), Some(&last)) = (mine.first(), mine.last()) else { continue };
            let n = span.lattice.dims[axis] as usize;
            let lo = first.saturating_sub(halo_planes as usize) / align * align;
            let hi = (last + 1 + halo_planes as usize).min(n);
            let lattice = part_of(&span.lattice, axis, lo as i32, hi as i32);
            let mut shift = IVec3::ZERO;
            shift[axis] = lo as i32;
            for j in 0..lattice.len() {
                let c = lattice.coord(j) + shift;
                global.push((span.base + span.lattice.index(c)) as u32);
                owned.push(slabs.owner[b][c[axis] as usize] as usize == rank);
            }
            lattices.push(lattice);
            bodies.push(b);
        }
        Self { layout: Layout::new(lattices), bodies, global, owned }
    }

    /// The local index of global particle `i`, if the rank holds it.
    pub(crate) fn local_of(&self, i: u32) -> Option<usize> {
        self.global.binary_search(&i).ok()
    }
}

/// Planes `lo..hi` along `axis` of `lattice`, as a lattice of their own whose coordinates
/// start at 0: the same points and, between them, the same intact links.
fn part_of(lattice: &Lattice, axis: usize, lo: i32, hi: i32) -> Lattice {
    let mut dims = lattice.dims;
    dims[axis] = (hi - lo) as u32;
    let Some(sparse) = lattice.as_sparse() else { return Lattice::cuboid(dims) };
    let mut shift = IVec3::ZERO;
    shift[axis] = lo;
    let points: Vec<IVec3> = (0..lattice.len())
        .map(|i| lattice.coord(i))
        .filter(|c| (lo..hi).contains(&c[axis]))
        .map(|c| c - shift)
        .collect();
    let masks = sparse.masks();
    let link = |c: IVec3, k: usize| lattice.find(c + shift).is_some_and(|i| masks[i] & (1 << k) != 0);
    const { assert!(SLOTS <= 32) };
    Lattice::sparse(dims, Sparse::new(dims, points, link))
}
