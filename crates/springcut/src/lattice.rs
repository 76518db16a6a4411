//! The regular particle lattice and its 24 link slots.
//!
//! Particle `i` sits at lattice coordinates `(x, y, z)` with `i = x + nx·(y + ny·z)`. Its links
//! are not stored as a list: slot `k` always points at the neighbour `(x, y, z) + OFFSETS[k]`, so
//! the only topology in memory is one 32-bit alive mask per particle. Slots come in opposite
//! pairs `(2m, 2m + 1)`, so the slot a neighbour uses to point back is `k ^ 1`. The two bits of a
//! link always change together (the intact masks are symmetric and a cut clears both ends), so
//! the kernels read only a particle's own bit; anything that ever removes links or particles must
//! keep that invariant (the cutting tests check it). The same tables
//! are written out in `shaders/common/lattice.wgsl`; a test keeps the two equal.
//!
//! A lattice is either a full box (a cuboid body: every point of `dims`, the index above) or a
//! [`Sparse`] set of its points (a mesh body: only the points inside the shape, compacted in the
//! same z, y, x order, with per-[`Segment`] index offsets; see [`Sparse`]).

use glam::IVec3;
use std::sync::Arc;

/// The three spring families, each with its own rest length and stiffness.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Family {
    /// The 6 axis neighbours, rest length p.
    Structural = 0,
    /// The 12 face diagonals, rest length p·√2.
    Shear = 1,
    /// The 6 second neighbours along the axes, rest length 2p.
    Bend = 2,
}

impl Family {
    /// All families, in the order of their index.
    pub const ALL: [Family; 3] = [Family::Structural, Family::Shear, Family::Bend];

    /// Rest length of a link of this family on a lattice of spacing `p`.
    pub fn rest_length(self, p: f32) -> f32 {
        match self {
            Family::Structural => p,
            Family::Shear => p * std::f32::consts::SQRT_2,
            Family::Bend => 2.0 * p,
        }
    }
}

/// Number of link slots per particle.
pub const SLOTS: usize = 24;

/// The bits of an alive mask: one per slot.
pub const FULL_MASK: u32 = (1 << SLOTS) - 1;

/// Neighbour offset of each slot, in lattice units. Opposite slots are adjacent (`k ^ 1`).
pub const OFFSETS: [[i32; 3]; SLOTS] = [
    // structural
    [1, 0, 0],
    [-1, 0, 0],
    [0, 1, 0],
    [0, -1, 0],
    [0, 0, 1],
    [0, 0, -1],
    // shear: face diagonals of the xy, xz and yz planes
    [1, 1, 0],
    [-1, -1, 0],
    [1, -1, 0],
    [-1, 1, 0],
    [1, 0, 1],
    [-1, 0, -1],
    [1, 0, -1],
    [-1, 0, 1],
    [0, 1, 1],
    [0, -1, -1],
    [0, 1, -1],
    [0, -1, 1],
    // bend
    [2, 0, 0],
    [-2, 0, 0],
    [0, 2, 0],
    [0, -2, 0],
    [0, 0, 2],
    [0, 0, -2],
];

/// Family of slot `k`.
pub const fn family(k: usize) -> Family {
    match k {
        0..6 => Family::Structural,
        6..18 => Family::Shear,
        _ => Family::Bend,
    }
}

/// The slot a neighbour uses to point back along the same link.
pub const fn opposite(k: usize) -> usize {
    k ^ 1
}

/// A body's lattice: the box of `dims` points, all of them (a cuboid) or only those a
/// [`Sparse`] set lists (a mesh body).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Lattice {
    /// Particles along x, y and z of the box (for a sparse lattice, of its bounding box).
    pub dims: [u32; 3],
    sparse: Option<Arc<Sparse>>,
}

/// A run of particles of a sparse lattice that are consecutive along x in one row (y, z) and
/// whose neighbours in every slot sit at one index offset: inside it, slot `k`'s neighbour of
/// particle `i` is `i + offsets[k]`, exactly as in a full box with the box's offsets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Segment {
    /// Index (local to the body) of the segment's first particle.
    pub first: u32,
    /// Number of particles.
    pub len: u32,
    /// Lattice coordinates of the first particle; particle `first + n` is at `start + (n, 0, 0)`.
    pub start: IVec3,
    /// Index offset of each slot's neighbour; 0 where no particle of the segment has one.
    pub offsets: [i32; SLOTS],
}

/// The points of a box that a shape holds, in z, y, x order (index order as in a full box, with
/// the missing points left out), cut into [`Segment`]s of constant neighbour offsets, and the
/// links of the intact shape. Per particle it keeps its segment's number (4 bytes) and its
/// intact mask; per segment 112 bytes (segments are about one per row and x-run, a few percent
/// of the particles).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Sparse {
    segments: Vec<Segment>,
    segment_of: Vec<u32>,
    masks: Vec<u32>,
    /// Per row (y, z) of the box, `rows[z·ny + y]`, its first segment; one more at the end: a
    /// point's segment is found among its row's few (surface binding looks up thousands).
    rows: Vec<u32>,
    dims: [u32; 3],
}

impl Sparse {
    /// The sparse lattice of `points` (lattice coordinates inside `dims`, any order, no
    /// duplicates) whose intact links are those for which `link(c, k)` holds with the neighbour
    /// `c + OFFSETS[k]` among the points. `link` must be symmetric (the same answer from both
    /// ends); the masks are made symmetric anyway (a link is kept when both ends say so).
    pub fn new(dims: [u32; 3], mut points: Vec<IVec3>, link: impl Fn(IVec3, usize) -> bool) -> Self {
        points.sort_by_key(|c| (c.z, c.y, c.x));
        points.dedup();
        let find = |c: IVec3| points.binary_search_by_key(&(c.z, c.y, c.x), |p| (p.z, p.y, p.x)).ok();
        let n = points.len();
        let mut masks = vec![0u32; n];
        let mut neighbours = vec![[None::<u32>; SLOTS]; n];
        for (i, &c) in points.iter().enumerate() {
            for k in 0..SLOTS {
                let d = c + IVec3::from_array(OFFSETS[k]);
                if let Some(j) = find(d)
                    && link(c, k)
                    && link(d, opposite(k))
                {
                    masks[i] |= 1 << k;
                    neighbours[i][k] = Some(j as u32);
                }
            }
        }
        let mut segments: Vec<Segment> = Vec::new();
        let mut segment_of = Vec::with_capacity(n);
        for (i, &c) in points.iter().enumerate() {
            let own: [Option<i32>; SLOTS] = neighbours[i].map(|j| j.map(|j| j as i32 - i as i32));
            let extends = segments.last().is_some_and(|s| {
                let last = s.start + IVec3::new(s.len as i32 - 1, 0, 0);
                c == last + IVec3::X
                    && (0..SLOTS).all(|k| own[k].is_none_or(|o| s.offsets[k] == 0 || s.offsets[k] == o))
            });
            if !extends {
                segments.push(Segment { first: i as u32, len: 0, start: c, offsets: [0; SLOTS] });
            }
            let s = segments.last_mut().expect("a segment was just pushed");
            s.len += 1;
            for k in 0..SLOTS {
                if let Some(o) = own[k] {
                    s.offsets[k] = o;
                }
            }
            segment_of.push(segments.len() as u32 - 1);
        }
        let row_count = dims[1] as usize * dims[2] as usize;
        let row = |c: IVec3| c.z as usize * dims[1] as usize + c.y as usize;
        let rows = (0..=row_count).map(|r| segments.partition_point(|s| row(s.start) < r) as u32).collect();
        Self { segments, segment_of, masks, rows, dims }
    }

    /// Bytes of the row table.
    pub fn rows_bytes(&self) -> usize {
        std::mem::size_of_val(&self.rows[..])
    }

    /// The segments, in index order.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The segment of each particle, by local index.
    pub fn segment_of(&self) -> &[u32] {
        &self.segment_of
    }

    /// The intact links' masks, by local index.
    pub fn masks(&self) -> &[u32] {
        &self.masks
    }

    fn len(&self) -> usize {
        self.segment_of.len()
    }

    fn coord(&self, i: usize) -> IVec3 {
        let s = &self.segments[self.segment_of[i] as usize];
        s.start + IVec3::new((i - s.first as usize) as i32, 0, 0)
    }

    fn find(&self, c: IVec3) -> Option<usize> {
        let [_, ny, nz] = self.dims.map(|d| d as i32);
        if c.y < 0 || c.y >= ny || c.z < 0 || c.z >= nz {
            return None;
        }
        let r = (c.z * ny + c.y) as usize;
        let row = &self.segments[self.rows[r] as usize..self.rows[r + 1] as usize];
        let s = row.iter().find(|s| c.x >= s.start.x && c.x < s.start.x + s.len as i32)?;
        Some(s.first as usize + (c.x - s.start.x) as usize)
    }
}

impl Lattice {
    /// The full box of `dims` particles (a cuboid body).
    pub fn cuboid(dims: [u32; 3]) -> Self {
        Self { dims, sparse: None }
    }

    /// The sparse lattice `sparse` inside the box `dims` (a mesh body).
    pub fn sparse(dims: [u32; 3], sparse: Sparse) -> Self {
        Self { dims, sparse: Some(Arc::new(sparse)) }
    }

    /// The sparse set, for a mesh body; `None` for a full box.
    pub fn as_sparse(&self) -> Option<&Sparse> {
        self.sparse.as_deref()
    }

    /// Total particle count: nx·ny·nz for a box, the points held for a sparse lattice.
    pub fn len(&self) -> usize {
        match &self.sparse {
            Some(s) => s.len(),
            None => self.dims.iter().map(|&d| d as usize).product(),
        }
    }

    /// Particles on the surface of the intact lattice (those missing an axis link): for a box
    /// all but the interior (nx−2)(ny−2)(nz−2).
    pub fn surface_len(&self) -> usize {
        match &self.sparse {
            Some(s) => s.masks.iter().filter(|&&m| m & 0x3f != 0x3f).count(),
            None => self.len() - self.dims.iter().map(|&d| d.saturating_sub(2) as usize).product::<usize>(),
        }
    }

    /// True when the lattice has no particles (never for a valid body).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Linear index of lattice coordinates known to be a particle ([`Lattice::find`] otherwise).
    pub fn index(&self, c: IVec3) -> usize {
        if let Some(s) = &self.sparse {
            return s.find(c).expect("Lattice::index of a point the sparse lattice does not hold");
        }
        let [nx, ny, _] = self.dims;
        c.x as usize + nx as usize * (c.y as usize + ny as usize * c.z as usize)
    }

    /// Linear index of the particle at lattice coordinates `c`, if there is one.
    pub fn find(&self, c: IVec3) -> Option<usize> {
        match &self.sparse {
            Some(s) => s.find(c),
            None => self.contains_box(c).then(|| self.index(c)),
        }
    }

    /// Lattice coordinates of particle `i`.
    pub fn coord(&self, i: usize) -> IVec3 {
        if let Some(s) = &self.sparse {
            return s.coord(i);
        }
        let [nx, ny, _] = self.dims;
        let (nx, ny) = (nx as usize, ny as usize);
        IVec3::new((i % nx) as i32, ((i / nx) % ny) as i32, (i / (nx * ny)) as i32)
    }

    /// Whether lattice coordinates are a particle of the lattice.
    pub fn contains(&self, c: IVec3) -> bool {
        match &self.sparse {
            Some(s) => s.find(c).is_some(),
            None => self.contains_box(c),
        }
    }

    fn contains_box(&self, c: IVec3) -> bool {
        let d = IVec3::new(self.dims[0] as i32, self.dims[1] as i32, self.dims[2] as i32);
        c.cmpge(IVec3::ZERO).all() && c.cmplt(d).all()
    }

    /// Index of the neighbour of `i` in slot `k`, if the intact lattice links them.
    pub fn neighbour(&self, i: usize, k: usize) -> Option<usize> {
        if let Some(s) = &self.sparse {
            let seg = &s.segments[s.segment_of[i] as usize];
            return (s.masks[i] & (1 << k) != 0).then(|| (i as isize + seg.offsets[k] as isize) as usize);
        }
        let n = self.coord(i) + IVec3::from_array(OFFSETS[k]);
        self.contains_box(n).then(|| self.index(n))
    }

    /// Signed difference in linear index between a particle and its neighbour in slot `k`, in
    /// a full box (a sparse lattice has one per [`Segment`]).
    pub fn index_offset(&self, k: usize) -> isize {
        let [nx, ny, _] = self.dims;
        let [dx, dy, dz] = OFFSETS[k];
        dx as isize + nx as isize * (dy as isize + ny as isize * dz as isize)
    }

    /// Share of the cells beside coordinate `c` along `axis` that the lattice holds: 1 inside,
    /// 1/2 on a face layer, 0 when the axis has a single layer (no cells at all).
    pub fn axis_share(&self, c: i32, axis: usize) -> f32 {
        if self.sparse.is_some() {
            // A mesh body's particles stand for the voxels around them: nothing is weighed.
            return 1.0;
        }
        let n = self.dims[axis] as i32;
        if n < 2 { 0.0 } else { ((c > 0) as u8 + (c < n - 1) as u8) as f32 * 0.5 }
    }

    /// Fraction of particle `c`'s 8 cells inside the lattice (1, 1/2, 1/4 or 1/8): the share
    /// of a full particle's mass it carries when masses are weighed by volume.
    pub fn mass_weight(&self, c: IVec3) -> f32 {
        (0..3).map(|a| self.axis_share(c[a], a)).product()
    }

    /// Fraction of the cells around slot `k`'s link from `c` (the 4 cells around a structural or
    /// bend segment, the 2 beside a face diagonal) inside the lattice: the share of its family's
    /// stiffness the link carries when links are weighed by the cells they border. The product
    /// of [`Lattice::axis_share`] over the axes the link does not move along, so both ends of a
    /// link give the same weight, and every weight is a power of two (scaling by it is exact).
    pub fn link_weight(&self, c: IVec3, k: usize) -> f32 {
        let o = OFFSETS[k];
        (0..3).filter(|&a| o[a] == 0).map(|a| self.axis_share(c[a], a)).product()
    }

    /// The alive masks of the intact lattice: every slot whose neighbour exists.
    pub fn full_masks(&self) -> Vec<u32> {
        if let Some(s) = &self.sparse {
            return s.masks.clone();
        }
        (0..self.len())
            .map(|i| (0..SLOTS).filter(|&k| self.neighbour(i, k).is_some()).fold(0u32, |m, k| m | (1 << k)))
            .collect()
    }

    /// Number of alive springs, each counted once (see [`Layout::spring_count`]).
    pub fn spring_count(&self, masks: &[u32]) -> usize {
        Layout::new([self.clone()]).spring_count(masks)
    }

    /// Springs of a full n×n×n cube, from the closed form 3n²(n−1) + 6n(n−1)² + 3n²(n−2).
    pub fn full_cube_spring_count(n: u64) -> u64 {
        let bend = if n >= 2 { 3 * n * n * (n - 2) } else { 0 };
        3 * n * n * (n.saturating_sub(1)) + 6 * n * (n.saturating_sub(1)).pow(2) + bend
    }
}

/// One body's lattice and where its particles start in the simulation's arrays.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Span {
    /// Index of the body's first particle.
    pub base: usize,
    /// The body's own lattice (its indices are local: global = `base` + local).
    pub lattice: Lattice,
}

impl Span {
    /// The global indices of the body's particles.
    pub fn range(&self) -> std::ops::Range<usize> {
        self.base..self.base + self.lattice.len()
    }
}

/// Every body's lattice, laid out one after the other: body `b` owns a consecutive run of
/// indices, so inside a body slot `k`'s neighbour is still `i + offset_k` (with that body's
/// offsets) and the kernels need only the body's index to find its constants. No link joins
/// two bodies: a mask only has bits for neighbours inside the particle's own lattice.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    spans: Vec<Span>,
}

impl Layout {
    /// The bodies' lattices in order.
    pub fn new(lattices: impl IntoIterator<Item = Lattice>) -> Self {
        let mut base = 0;
        let spans = lattices
            .into_iter()
            .map(|lattice| {
                base += lattice.len();
                Span { base: base - lattice.len(), lattice }
            })
            .collect();
        Self { spans }
    }

    /// Every body, in index order.
    pub fn spans(&self) -> &[Span] {
        &self.spans
    }

    /// Total particle count.
    pub fn len(&self) -> usize {
        self.spans.last().map_or(0, |s| s.base + s.lattice.len())
    }

    /// Particles on the faces of the intact bodies.
    pub fn surface_len(&self) -> usize {
        self.spans.iter().map(|s| s.lattice.surface_len()).sum()
    }

    /// True without particles.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The body particle `i` belongs to.
    pub fn body_of(&self, i: usize) -> usize {
        self.spans.partition_point(|s| s.base <= i) - 1
    }

    /// Body and lattice coordinates of particle `i`.
    pub fn coord(&self, i: usize) -> (usize, IVec3) {
        let b = self.body_of(i);
        let s = &self.spans[b];
        (b, s.lattice.coord(i - s.base))
    }

    /// Index of the neighbour of `i` in slot `k`, if it lies inside `i`'s body.
    pub fn neighbour(&self, i: usize, k: usize) -> Option<usize> {
        let s = &self.spans[self.body_of(i)];
        s.lattice.neighbour(i - s.base, k).map(|j| j + s.base)
    }

    /// The alive masks of the intact bodies.
    pub fn full_masks(&self) -> Vec<u32> {
        self.spans.iter().flat_map(|s| s.lattice.full_masks()).collect()
    }

    /// Number of alive springs, each counted once: slot `k` of `i` and slot `k ^ 1` of its
    /// neighbour both set.
    pub fn spring_count(&self, masks: &[u32]) -> usize {
        (0..self.len())
            .map(|i| {
                (0..SLOTS)
                    .step_by(2) // the "positive" slot of each pair, so each link once
                    .filter(|&k| self.link_alive(masks, i, k).is_some())
                    .count()
            })
            .sum()
    }

    /// The neighbour of `i` in slot `k` when the link between them is alive.
    pub fn link_alive(&self, masks: &[u32], i: usize, k: usize) -> Option<usize> {
        if masks[i] & (1 << k) == 0 {
            return None;
        }
        let j = self.neighbour(i, k)?;
        (masks[j] & (1 << opposite(k)) != 0).then_some(j)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slots_pair_with_their_opposites() {
        for k in 0..SLOTS {
            let o = opposite(k);
            let (a, b) = (OFFSETS[k], OFFSETS[o]);
            assert_eq!([a[0] + b[0], a[1] + b[1], a[2] + b[2]], [0, 0, 0], "slot {k}");
            assert_eq!(family(k), family(o));
        }
    }

    #[test]
    fn offsets_have_the_length_of_their_family() {
        let p = 0.25;
        for (k, off) in OFFSETS.iter().enumerate() {
            let len = IVec3::from_array(*off).as_vec3().length() * p;
            assert!((len - family(k).rest_length(p)).abs() < 1e-6, "slot {k}");
        }
        let count = |f| (0..SLOTS).filter(|&k| family(k) == f).count();
        assert_eq!([count(Family::Structural), count(Family::Shear), count(Family::Bend)], [6, 12, 6]);
    }

    #[test]
    fn offsets_are_distinct() {
        for a in 0..SLOTS {
            for b in a + 1..SLOTS {
                assert_ne!(OFFSETS[a], OFFSETS[b]);
            }
        }
    }

    #[test]
    fn index_and_coord_round_trip() {
        let l = Lattice::cuboid([3, 4, 5]);
        for i in 0..l.len() {
            assert_eq!(l.index(l.coord(i)), i);
        }
    }

    #[test]
    fn full_cube_spring_count_matches_brute_force() {
        for n in 1..=7u32 {
            let l = Lattice::cuboid([n; 3]);
            let masks = l.full_masks();
            assert_eq!(l.spring_count(&masks) as u64, Lattice::full_cube_spring_count(n as u64), "n = {n}");
        }
    }

    #[test]
    fn box_spring_count_matches_per_family_formula() {
        // For an a×b×c box, links along an axis with step s: (a−s)·b·c etc.
        let (a, b, c) = (4u64, 3u64, 6u64);
        let l = Lattice::cuboid([a as u32, b as u32, c as u32]);
        let structural = (a - 1) * b * c + a * (b - 1) * c + a * b * (c - 1);
        let shear = 2 * ((a - 1) * (b - 1) * c + (a - 1) * b * (c - 1) + a * (b - 1) * (c - 1));
        let bend = (a - 2) * b * c + a * (b - 2) * c + a * b * (c - 2);
        assert_eq!(l.spring_count(&l.full_masks()) as u64, structural + shear + bend);
    }

    #[test]
    fn layout_keeps_each_body_to_itself() {
        let a = Lattice::cuboid([3, 2, 2]);
        let b = Lattice::cuboid([2, 2, 4]);
        let layout = Layout::new([a.clone(), b.clone()]);
        assert_eq!(layout.len(), a.len() + b.len());
        assert_eq!(layout.spans()[1].base, 12);
        assert_eq!(layout.body_of(11), 0);
        assert_eq!(layout.body_of(12), 1);
        let masks = layout.full_masks();
        assert_eq!(layout.spring_count(&masks), a.spring_count(&a.full_masks()) + b.spring_count(&b.full_masks()));
        for i in 0..layout.len() {
            let (body, c) = layout.coord(i);
            let span = &layout.spans()[body];
            assert_eq!(span.base + span.lattice.index(c), i);
            for k in 0..SLOTS {
                let j = layout.neighbour(i, k);
                assert_eq!(j.is_some(), masks[i] & (1 << k) != 0, "particle {i} slot {k}");
                if let Some(j) = j {
                    assert_eq!(layout.body_of(j), body, "a link never leaves its body");
                    assert_eq!(j as isize - i as isize, span.lattice.index_offset(k));
                }
            }
        }
    }

    #[test]
    fn cleared_bit_on_one_end_kills_the_link() {
        let l = Lattice::cuboid([3, 1, 1]);
        let mut masks = l.full_masks();
        assert_eq!(l.spring_count(&masks), 3); // two structural, one bend
        masks[0] &= !1; // particle 0 drops its +x link
        assert_eq!(l.spring_count(&masks), 2);
        assert!(Layout::new([l.clone()]).link_alive(&masks, 1, 1).is_none(), "the other end sees it dead too");
    }

    /// A sparse lattice of every box point, each link kept, is the box: same masks, same
    /// neighbours, same coordinates, one segment per row.
    #[test]
    fn a_full_sparse_lattice_is_the_box() {
        let dims = [4, 3, 5];
        let full = Lattice::cuboid(dims);
        let points = (0..full.len()).map(|i| full.coord(i)).rev().collect();
        let sparse = Lattice::sparse(dims, Sparse::new(dims, points, |_, _| true));
        assert_eq!(sparse.len(), full.len());
        assert_eq!(sparse.full_masks(), full.full_masks());
        assert_eq!(sparse.surface_len(), full.surface_len());
        for i in 0..full.len() {
            assert_eq!(sparse.coord(i), full.coord(i));
            for k in 0..SLOTS {
                assert_eq!(sparse.neighbour(i, k), full.neighbour(i, k), "particle {i} slot {k}");
            }
        }
        assert_eq!(sparse.as_sparse().unwrap().segments().len(), 3 * 5);
    }

    /// A ball of points with a hole: every neighbour a segment's offsets give is the particle
    /// at the slot's coordinates, and links leave out what the predicate refuses.
    #[test]
    fn sparse_neighbours_are_the_points_at_the_slot_offsets() {
        let dims = [9, 9, 9];
        let centre = IVec3::splat(4);
        let points: Vec<IVec3> = (0..729)
            .map(|i| IVec3::new(i % 9, (i / 9) % 9, i / 81))
            .filter(|c| (*c - centre).length_squared() <= 16 && *c != centre + IVec3::X)
            .collect();
        let n = points.len();
        // No link from the plane x = 2 upwards in y (a predicate symmetric by construction).
        let refuse = |c: IVec3, k: usize| c.x == 2 && OFFSETS[k][0] == 0 && OFFSETS[k][1] != 0;
        let l = Lattice::sparse(dims, Sparse::new(dims, points.clone(), |c, k| !refuse(c, k)));
        assert_eq!(l.len(), n);
        let masks = l.full_masks();
        for i in 0..n {
            let c = l.coord(i);
            assert_eq!(l.index(c), i);
            assert!(points.contains(&c));
            for k in 0..SLOTS {
                let d = c + IVec3::from_array(OFFSETS[k]);
                let expected = if refuse(c, k) { None } else { l.find(d) };
                assert_eq!(l.neighbour(i, k), expected, "particle {i} at {c} slot {k}");
                assert_eq!(masks[i] & (1 << k) != 0, expected.is_some());
            }
        }
        assert!(!l.contains(centre + IVec3::X) && l.contains(centre));
        let segments = l.as_sparse().unwrap().segments();
        assert_eq!(segments.iter().map(|s| s.len as usize).sum::<usize>(), n);
    }
}
