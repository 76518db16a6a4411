//! CPU twin of `shaders/spring_forces.wgsl`: the acceleration of every particle from its alive
//! links, gravity and drag, and its reach (longest alive link), on the current state.
//!
//! The GPU runs one thread per particle over its 24 slots; here the particles are split into
//! blocks (in parallel), and for each block the loop runs over slots outside and particles
//! inside. Slot `k`'s neighbour of particle `i` is always `i + offset_k`, so for one slot a block
//! reads two straight runs of memory and the inner loop vectorises without gathers. A slot's
//! bit is set only where its neighbour exists (the lattice's full masks, then cuts only clear
//! bits), so the alive bit alone decides and no coordinates are computed; lanes whose
//! neighbour would fall outside the arrays are dead by that rule and are left out of the run.
//! Each particle still adds its slots in the order 0..24, the order of the GPU loop, so both
//! sum the same terms in the same order.
//!
//! A mesh body's neighbours sit at one offset only within a segment, so its slots follow a
//! [`Plan`] made once per engine: per block and slot, in place when one offset serves the whole
//! share, else copied run by run into lane order first, then the same link loop.
//!
//! A weighted body (an elastic material) scales each link's force by its share of the cells it
//! borders ([`Lattice::link_weight`](crate::Lattice::link_weight), `link_weight` in
//! `shaders/common/mass.wgsl`): a power of two, so the product is exact. The share differs from
//! 1 only on the body's boundary, so each slot's run is split into stretches ([`Weights`]):
//! the boundary's lanes go through the loop with a weight per lane, the rest (and every lane of
//! an unweighted body) through the loop without; × 1 being exact, the forces are bit for bit
//! those of weighing every lane. The weights are made once per run, row by row, instead of per
//! lane and slot from coordinates divided out of the index (on a body narrower than about 50
//! particles the slots that do not move along x still weigh every lane, their row ends being
//! too close together to split at).

use rayon::prelude::*;

use crate::lattice::{self, Layout, SLOTS};
use crate::passes::Scheme;
use crate::state::{State, flags};
use crate::uniforms::KernelParams;

use super::Sleep;

/// Accelerations, struct of arrays.
pub(crate) type Accelerations = [Vec<f32>; 3];

/// Particles per block: long runs for the vector units, and a block's 16 input runs and four
/// outputs stay in the L1 and L2 caches.
const BLOCK: usize = 1024;

/// Returns the longest alive link of any body. `plan` is [`Plan::new`] of `layout`; `scheme` says
/// whether the springs are forces here or XPBD's constraints.
#[expect(clippy::too_many_arguments, reason = "a kernel's twin takes what its bindings hold, one argument each")]
pub(crate) fn spring_forces(
    p: &KernelParams,
    scheme: Scheme,
    sleep: Sleep<'_>,
    layout: &Layout,
    plan: &Plan,
    s: &State,
    acc: &mut Accelerations,
    reach: &mut [f32],
) -> f32 {
    weighed_spring_forces::<false>(p, scheme, sleep, layout, plan, s, acc, reach)
}

/// [`spring_forces`]; with `EVERY_LANE`, a weighted body's every lane goes through the weighted
/// loop (the tests' reference for the split into stretches).
#[expect(clippy::too_many_arguments, reason = "spring_forces' arguments")]
fn weighed_spring_forces<const EVERY_LANE: bool>(
    p: &KernelParams,
    scheme: Scheme,
    sleep: Sleep<'_>,
    layout: &Layout,
    plan: &Plan,
    s: &State,
    acc: &mut Accelerations,
    reach: &mut [f32],
) -> f32 {
    let n = s.len();
    let bodies: Vec<([isize; SLOTS], &lattice::Span)> =
        layout.spans().iter().map(|b| (std::array::from_fn(|k| b.lattice.index_offset(k)), b)).collect();
    // XPBD enforces the springs as constraints: here only the reach and body forces.
    let xpbd = matches!(scheme, Scheme::Xpbd { .. });
    let [ax, ay, az] = acc;
    ax.par_chunks_mut(BLOCK)
        .zip(ay.par_chunks_mut(BLOCK))
        .zip(az.par_chunks_mut(BLOCK))
        .zip(reach.par_chunks_mut(BLOCK))
        .enumerate()
        .map(|(block, (((ax, ay), az), reach))| {
            let base = block * BLOCK;
            let len = ax.len();
            // A block that only sleeps keeps what it had, as on the GPU (whose threads skip
            // sleeping particles one by one); the host refreshes everything on waking. A block
            // of inactive particles has nothing to compute.
            let inactive = |i: usize| s.flags[i] & flags::ACTIVE == 0;
            if (base..base + len).all(inactive) {
                ax.fill(0.0);
                ay.fill(0.0);
                az.fill(0.0);
                reach.fill(0.0);
                return 0.0;
            }
            if sleep.asleep_bins != 0 && (base..base + len).all(|i| sleep.asleep(i) || inactive(i)) {
                return reach.iter().fold(0.0f32, |m, &r| m.max(r));
            }
            ax.fill(0.0);
            ay.fill(0.0);
            az.fill(0.0);
            reach.fill(0.0);
            let mut weights = Weights::default();
            let mut gathered = Gathered::default();
            // Each body's share of the block, with its own offsets and constants: a full box's
            // share is one run, a mesh body's is planned slot by slot (`Plan`).
            for (b, (offsets, span)) in bodies.iter().enumerate() {
                let body = &p.bodies[b];
                if span.lattice.as_sparse().is_some() {
                    debug_assert_eq!(body.weighted, 0, "mesh bodies are unweighted (`BodyDesc::constants`)");
                    let Some(share) = plan.blocks[block].iter().find(|share| share.body == b) else { continue };
                    let (start, end) = (share.range.start, share.range.end);
                    let (lo, hi) = (start - base, end - base);
                    let own = Lanes::of(s, start, end - start);
                    gathered.start(end - start);
                    for k in 0..SLOTS {
                        let family = lattice::family(k) as usize;
                        let constants = Constants {
                            bit: k as u32,
                            rest: body.rest[family],
                            stiffness: if xpbd { 0.0 } else { body.stiffness[family] },
                            damping: if xpbd { 0.0 } else { body.damping[family] },
                        };
                        let out = (&mut ax[lo..hi], &mut ay[lo..hi], &mut az[lo..hi], &mut reach[lo..hi]);
                        let masks = &s.masks[start..end];
                        match share.slots[k] {
                            SlotPlan::Dead => {}
                            SlotPlan::Straight(o) => {
                                let other = Lanes::of(s, (start as isize + o as isize) as usize, end - start);
                                links::<false>(constants, &own, &other, masks, &[], out);
                            }
                            SlotPlan::Runs(ref runs) => {
                                gathered.fill(s, start, &share.runs[runs.clone()]);
                                links::<false>(constants, &own, &gathered.lanes(), masks, &[], out);
                            }
                        }
                    }
                    continue;
                }
                super::slots::runs(span, base..base + len, offsets, |run, offsets| {
                    let (start, end) = (run.start, run.end);
                    // Where the run's links need their weights (weighted bodies only).
                    let weighted = body.weighted != 0;
                    if weighted {
                        weights.plan(body, start, end, EVERY_LANE);
                    }
                    for k in 0..SLOTS {
                        // Particles of this run whose slot-k neighbour index lies in 0..n.
                        let o = offsets[k];
                        let (from, to) = ((start - base) as isize, (end - base) as isize);
                        let lo = (-(base as isize) - o).clamp(from, to) as usize;
                        let hi = (n as isize - o - base as isize).clamp(lo as isize, to) as usize;
                        if hi <= lo {
                            continue;
                        }
                        let family = lattice::family(k) as usize;
                        let i0 = base + lo;
                        let run = Run {
                            i0,
                            j0: (i0 as isize + o) as usize,
                            len: hi - lo,
                            bit: k as u32,
                            rest: body.rest[family],
                            stiffness: if xpbd { 0.0 } else { body.stiffness[family] },
                            damping: if xpbd { 0.0 } else { body.damping[family] },
                        };
                        if !weighted {
                            let out = (&mut ax[lo..hi], &mut ay[lo..hi], &mut az[lo..hi], &mut reach[lo..hi]);
                            row_links::<false>(run, &[], s, out);
                            continue;
                        }
                        // The lanes of weight 1 through the unweighted loop, the others through
                        // the weighted one: × 1 is exact, so the forces are those of weighing
                        // every lane.
                        let fixed = fixed_axes(k);
                        let first = base + lo - start;
                        let mut lanes = |a: usize, b: usize, weighted: bool| {
                            let (from, to) = (lo + a - first, lo + b - first);
                            let part = Run { i0: run.i0 + a - first, j0: run.j0 + a - first, len: b - a, ..run };
                            let out = (&mut ax[from..to], &mut ay[from..to], &mut az[from..to], &mut reach[from..to]);
                            if weighted {
                                row_links::<true>(part, &weights.of(fixed)[a..b], s, out);
                            } else {
                                row_links::<false>(part, &[], s, out);
                            }
                        };
                        let last = first + (hi - lo);
                        let mut t = first;
                        for r in weights.stretches(fixed, first..last) {
                            if r.start > t {
                                lanes(t, r.start, false);
                            }
                            lanes(r.start, r.end, true);
                            t = r.end;
                        }
                        if t < last {
                            lanes(t, last, false);
                        }
                    }
                });
            }
            finish_block(p, s, base, (ax, ay, az), reach);
            reach.iter().fold(0.0f32, |m, &r| m.max(r))
        })
        .reduce(|| 0.0, f32::max)
}

/// One slot over a contiguous run of particles.
#[derive(Clone, Copy)]
struct Run {
    i0: usize,
    j0: usize,
    len: usize,
    /// The slot's bit: a link's two bits always agree, so the own bit says whether it is alive.
    bit: u32,
    rest: f32,
    stiffness: f32,
    damping: f32,
}

/// What one slot's links share: its bit and its family's constants.
#[derive(Clone, Copy)]
struct Constants {
    bit: u32,
    rest: f32,
    stiffness: f32,
    damping: f32,
}

/// Positions and velocities of a run of particles, one slice per component.
struct Lanes<'a> {
    x: [&'a [f32]; 3],
    v: [&'a [f32]; 3],
}

impl<'a> Lanes<'a> {
    /// Particles `i0..i0 + n` of `s`.
    fn of(s: &'a State, i0: usize, n: usize) -> Self {
        Lanes { x: s.pos.each_ref().map(|c| &c[i0..][..n]), v: s.vel.each_ref().map(|c| &c[i0..][..n]) }
    }
}

/// How the CPU spring pass walks the mesh bodies: per block, each mesh body's share and, per
/// slot, where its neighbours lie. Inside a segment slot `k`'s neighbours are one straight run
/// of memory; consecutive segments with the same offset make one longer run. Planned once per
/// engine (the lattice never changes; cuts only clear mask bits), since walking the segments
/// every step cost as much as the copies themselves on a small torus.
#[derive(Debug, Default)]
pub(crate) struct Plan {
    /// Per block of [`BLOCK`] particles, the mesh bodies' shares of it.
    blocks: Vec<Vec<Share>>,
}

/// One mesh body's particles in one block.
#[derive(Debug)]
struct Share {
    body: usize,
    /// Global indices.
    range: std::ops::Range<usize>,
    slots: [SlotPlan; SLOTS],
    /// The runs of the slots that have them, each slot's a consecutive range.
    runs: Vec<NeighbourRun>,
}

/// Where one slot's neighbours of a share lie.
#[derive(Debug, Clone, Default)]
enum SlotPlan {
    /// No particle of the share has a neighbour in the slot.
    #[default]
    Dead,
    /// At one offset for the whole share (within the arrays): the links read them in place.
    Straight(i32),
    /// In these runs of the share's `runs`: copied into lane order first.
    Runs(std::ops::Range<usize>),
}

/// Lanes `lane .. lane + len` of a share have their neighbours at `offset`.
#[derive(Debug, Clone, Copy)]
struct NeighbourRun {
    lane: u16,
    len: u16,
    offset: i32,
}

impl Plan {
    pub(crate) fn new(layout: &Layout) -> Self {
        let n = layout.len();
        let mut blocks: Vec<Vec<Share>> = (0..n.div_ceil(BLOCK)).map(|_| Vec::new()).collect();
        for (body, span) in layout.spans().iter().enumerate() {
            if span.lattice.as_sparse().is_none() {
                continue;
            }
            let range = span.range();
            for (block, shares) in blocks.iter_mut().enumerate() {
                let (start, end) = (range.start.max(block * BLOCK), range.end.min((block + 1) * BLOCK));
                if start < end {
                    shares.push(Share::new(span, body, start..end, n));
                }
            }
        }
        Plan { blocks }
    }

    /// Host bytes the plan holds.
    pub(crate) fn bytes(&self) -> usize {
        let share = |s: &Share| std::mem::size_of::<Share>() + std::mem::size_of_val(&s.runs[..]);
        self.blocks.iter().flatten().map(share).sum()
    }
}

impl Share {
    /// The plan of the particles `range` (global indices) of mesh body `body` (`span`), among
    /// `n` particles in all; its segments' shares of `range` from [`super::slots::runs`].
    fn new(span: &lattice::Span, body: usize, range: std::ops::Range<usize>, n: usize) -> Self {
        // The share's pieces, one per segment it crosses: first lane, length, offsets.
        let mut pieces = Vec::new();
        super::slots::runs(span, range.clone(), &[0; SLOTS], |run, offsets| {
            pieces.push((run.start - range.start, run.len(), offsets.map(|o| o as i32)));
        });
        let mut runs: Vec<NeighbourRun> = Vec::new();
        let slots = std::array::from_fn(|k| {
            let first = runs.len();
            for &(lane, len, ref offsets) in &pieces {
                let offset = offsets[k];
                if offset == 0 {
                    continue;
                }
                match runs[first..].last_mut() {
                    Some(last) if last.offset == offset && last.lane as usize + last.len as usize == lane => {
                        last.len += len as u16
                    }
                    _ => runs.push(NeighbourRun { lane: lane as u16, len: len as u16, offset }),
                }
            }
            let mine = &runs[first..];
            let (start, end) = (range.start as isize, range.end as isize);
            match mine {
                [] => SlotPlan::Dead,
                // One offset wherever there is a neighbour: the lanes without one are dead, and
                // reading them in place only needs the whole run inside the arrays.
                [one, rest @ ..]
                    if rest.iter().all(|r| r.offset == one.offset)
                        && start + one.offset as isize >= 0
                        && end + one.offset as isize <= n as isize =>
                {
                    let offset = one.offset;
                    runs.truncate(first);
                    SlotPlan::Straight(offset)
                }
                _ => SlotPlan::Runs(first..runs.len()),
            }
        });
        Share { body, range, slots, runs }
    }
}

/// Lanes a neighbour copy moves at once (two SSE registers).
const CHUNK: usize = 8;

/// A mesh body's slot-`k` neighbours of a share copied into lane order, run by run, so that
/// the links then read straight runs as a box's do.
#[derive(Default)]
struct Gathered {
    x: [Vec<f32>; 3],
    v: [Vec<f32>; 3],
    /// Lanes in use.
    len: usize,
}

impl Gathered {
    /// Starts on a share of `len` particles.
    fn start(&mut self, len: usize) {
        self.len = len;
        for c in self.x.iter_mut().chain(self.v.iter_mut()) {
            c.resize(len + CHUNK, 0.0);
        }
    }

    /// The neighbours of `runs` of the share whose first particle is `first`, each run in
    /// whole chunks of [`CHUNK`] lanes (fixed-size moves instead of a loop of a few scalar
    /// ones: a chunk running past its run writes lanes a later run overwrites, runs coming in
    /// lane order, and the buffers have a chunk of room at the end). Lanes no run covers keep
    /// what they held: their links are dead, and a dead lane only has to hold finite values.
    fn fill(&mut self, s: &State, first: usize, runs: &[NeighbourRun]) {
        let n = s.len() as isize;
        let ([xs, ys, zs], [us, vs, ws]) = (&s.pos, &s.vel);
        for run in runs {
            let (t, len) = (run.lane as usize, run.len as usize);
            let j = (first + t) as isize + run.offset as isize;
            let chunked = len.next_multiple_of(CHUNK);
            let pairs = self.x.iter_mut().chain(self.v.iter_mut()).zip([xs, ys, zs, us, vs, ws]);
            if j >= 0 && j + chunked as isize <= n {
                let j = j as usize;
                for (to, from) in pairs {
                    let (to, from) = (&mut to[t..][..chunked], &from[j..][..chunked]);
                    for (to, from) in to.chunks_exact_mut(CHUNK).zip(from.chunks_exact(CHUNK)) {
                        to.copy_from_slice(from);
                    }
                }
            } else {
                // At an end of the arrays: a dead lane's index only has to be in range.
                for (to, from) in pairs {
                    for (u, to) in to[t..][..len].iter_mut().enumerate() {
                        *to = from[(j + u as isize).clamp(0, n - 1) as usize];
                    }
                }
            }
        }
    }

    fn lanes(&self) -> Lanes<'_> {
        let n = self.len;
        Lanes { x: self.x.each_ref().map(|c| &c[..n]), v: self.v.each_ref().map(|c| &c[..n]) }
    }
}

/// The axes slot `k` does not move along, as bits (bit a: axis a): its link's weight is the
/// product of the particle's shares of these axes.
fn fixed_axes(k: usize) -> usize {
    let o = lattice::OFFSETS[k];
    (0..3).filter(|&a| o[a] == 0).fold(0, |m, a| m | (1 << a))
}

/// The sets of fixed axes the 24 slots have (each slot moves along one axis or two).
const USED: [usize; 6] = [1, 2, 3, 4, 5, 6];

/// Unweighted lanes shorter than this between two weighted ones go through the weighted loop
/// too: a call per short stretch would cost more than the product by 1 it saves (a guess, not
/// tuned: at 32³ the weighted spring pass already takes the unweighted one's time).
const SHORTEST_UNWEIGHTED: usize = 48;

/// A weighted cuboid's link weights over one run of particles, per set of fixed axes
/// ([`fixed_axes`]): each lane's weight ([`Lattice::link_weight`](crate::Lattice::link_weight),
/// `link_weight` in `shaders/common/mass.wgsl`: the product of the particle's
/// [`Lattice::axis_share`](crate::Lattice::axis_share)s over those axes, 1 inside, ½ per face
/// layer) and the stretches of lanes that need it. Weights differ from 1 only on the body's
/// boundary: for the slots along x on the rows of its y and z faces; for those that do not move
/// along x also at every row's two ends, whose stretches the shortest-gap rule merges on
/// narrow bodies. Made row by row, without a division per particle.
#[derive(Default)]
struct Weights {
    /// Per set of fixed axes, each lane's weight.
    lanes: [Vec<f32>; 8],
    /// Per set of fixed axes, the lanes (from the run's first) to weigh, in order, disjoint;
    /// every other lane's weight is 1.
    stretches: [Vec<std::ops::Range<usize>>; 8],
}

impl Weights {
    /// Plans the particles `start..end` (global indices) of cuboid `body`; with `every_lane`,
    /// one stretch of all of them for each set of axes.
    fn plan(&mut self, body: &crate::uniforms::BodyParams, start: usize, end: usize, every_lane: bool) {
        let lattice = lattice::Lattice::cuboid(body.dims);
        let nx = body.dims[0] as usize;
        let first = start - body.base as usize;
        let c = lattice.coord(first);
        let (x0, mut y, mut z) = (c.x as usize, c.y, c.z);
        let share = |c: i32, a: usize| lattice.axis_share(c, a);
        for fixed in USED {
            self.lanes[fixed].clear();
            self.lanes[fixed].resize(end - start, 1.0);
            self.stretches[fixed].clear();
        }
        // Row by row: lanes `t .. t + row` hold x = x0 .. x0 + row of row (y, z).
        let (mut t, mut x) = (0, x0);
        while t < end - start {
            let row = (nx - x).min(end - start - t);
            let (sy, sz) = (share(y, 1), share(z, 2));
            for fixed in USED {
                let pick = |a: usize, s: f32| if fixed & (1 << a) != 0 { s } else { 1.0 };
                let lanes = &mut self.lanes[fixed][t..t + row];
                let inner = pick(1, sy) * pick(2, sz);
                if inner != 1.0 {
                    lanes.fill(inner);
                    push_stretch(&mut self.stretches[fixed], t..t + row);
                }
                if fixed & 1 == 0 {
                    continue;
                }
                // The row's ends on the x faces (inside the run), in the x, y, z order of the
                // product.
                for end_x in [0, nx - 1] {
                    if (x..x + row).contains(&end_x) {
                        let lane = t + end_x - x;
                        let w = share(end_x as i32, 0) * pick(1, sy) * pick(2, sz);
                        lanes[end_x - x] = w;
                        if w != 1.0 {
                            push_stretch(&mut self.stretches[fixed], lane..lane + 1);
                        }
                    }
                }
            }
            t += row;
            x = 0;
            y += 1;
            if y == body.dims[1] as i32 {
                y = 0;
                z += 1;
            }
        }
        if every_lane {
            for fixed in USED {
                self.stretches[fixed].clear();
                self.stretches[fixed].push(0..end - start);
            }
        }
    }

    /// The weights of the lanes for the slots with these fixed axes.
    fn of(&self, fixed: usize) -> &[f32] {
        &self.lanes[fixed]
    }

    /// The stretches to weigh for the slots with these fixed axes, clipped to `lanes`.
    fn stretches(&self, fixed: usize, lanes: std::ops::Range<usize>) -> impl Iterator<Item = std::ops::Range<usize>> {
        let list = &self.stretches[fixed];
        let from = list.partition_point(|r| r.end <= lanes.start);
        list[from..]
            .iter()
            .take_while(move |r| r.start < lanes.end)
            .map(move |r| r.start.max(lanes.start)..r.end.min(lanes.end))
    }
}

/// Appends `r` to the ordered stretches, merged with the last one when the unweighted gap
/// between them is shorter than [`SHORTEST_UNWEIGHTED`].
fn push_stretch(list: &mut Vec<std::ops::Range<usize>>, r: std::ops::Range<usize>) {
    match list.last_mut() {
        Some(last) if r.start < last.end + SHORTEST_UNWEIGHTED => last.end = last.end.max(r.end),
        _ => list.push(r),
    }
}

/// The links of one slot over a run; with `WEIGHTED`, each link's force × `weights[t]`.
#[inline(always)]
fn row_links<const WEIGHTED: bool>(
    r: Run,
    weights: &[f32],
    s: &State,
    out: (&mut [f32], &mut [f32], &mut [f32], &mut [f32]),
) {
    let constants = Constants { bit: r.bit, rest: r.rest, stiffness: r.stiffness, damping: r.damping };
    let (own, other) = (Lanes::of(s, r.i0, r.len), Lanes::of(s, r.j0, r.len));
    links::<WEIGHTED>(constants, &own, &other, &s.masks[r.i0..][..r.len], weights, out);
}

/// The links of one slot between lane `t` of `own` and lane `t` of `other`, alive where bit
/// `c.bit` of `masks[t]` is set: forces added to the outputs, the reach raised to the length.
#[inline(always)]
fn links<const WEIGHTED: bool>(
    c: Constants,
    own: &Lanes<'_>,
    other: &Lanes<'_>,
    masks: &[u32],
    weights: &[f32],
    (fx, fy, fz, reach): (&mut [f32], &mut [f32], &mut [f32], &mut [f32]),
) {
    let n = masks.len();
    let weights = if WEIGHTED { &weights[..n] } else { weights };
    let ([xi, yi, zi], [ui, vi, wi]) = (own.x.map(|c| &c[..n]), own.v.map(|c| &c[..n]));
    let ([xj, yj, zj], [uj, vj, wj]) = (other.x.map(|c| &c[..n]), other.v.map(|c| &c[..n]));
    let (fx, fy, fz, reach) = (&mut fx[..n], &mut fy[..n], &mut fz[..n], &mut reach[..n]);
    for t in 0..n {
        let alive = (masks[t] >> c.bit) & 1;
        let (dx, dy, dz) = (xj[t] - xi[t], yj[t] - yi[t], zj[t] - zi[t]);
        let length = (dx * dx + dy * dy + dz * dz).sqrt();
        let inv_length = if length > 0.0 { 1.0 / length } else { 0.0 };
        let (ux, uy, uz) = (dx * inv_length, dy * inv_length, dz * inv_length);
        let closing = (uj[t] - ui[t]) * ux + (vj[t] - vi[t]) * uy + (wj[t] - wi[t]) * uz;
        let f = c.stiffness * (length - c.rest) + c.damping * closing;
        let f = if WEIGHTED { f * weights[t] } else { f };
        let f = if alive != 0 { f } else { 0.0 };
        let l = if alive != 0 { length } else { 0.0 };
        reach[t] = if l > reach[t] { l } else { reach[t] };
        fx[t] += f * ux;
        fy[t] += f * uy;
        fz[t] += f * uz;
    }
}

/// Turns the block's spring forces into accelerations and adds gravity and drag; inactive
/// particles have neither acceleration nor reach.
fn finish_block(
    p: &KernelParams,
    s: &State,
    base: usize,
    (ax, ay, az): (&mut [f32], &mut [f32], &mut [f32]),
    reach: &mut [f32],
) {
    let (g, w, drag) = (&p.gravity, &p.wind, p.drag);
    for t in 0..ax.len() {
        let i = base + t;
        let im = s.inv_mass[i];
        let active = s.flags[i] & flags::ACTIVE != 0;
        if !active {
            reach[t] = 0.0;
        }
        let moving = im > 0.0 && active;
        let a = [
            ax[t] * im + g[0] - drag * (s.vel[0][i] - w[0]),
            ay[t] * im + g[1] - drag * (s.vel[1][i] - w[1]),
            az[t] * im + g[2] - drag * (s.vel[2][i] - w[2]),
        ];
        let a = if moving { a } else { [0.0; 3] };
        ax[t] = a[0];
        ay[t] = a[1];
        az[t] = a[2];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::BodyDesc;
    use crate::material::Material;
    use crate::mesh::TriMesh;
    use crate::scene::Scene;

    /// Weighted (elastic) cuboids: a wide one (rows of 70, so the x faces' stretches stay apart),
    /// a narrow one (rows of 9 that blocks start and end inside) and a flat one (one layer in
    /// z: its z shares are 0), one after the other, each particle moved and given a velocity.
    fn weighted_bodies() -> (Scene, Layout, KernelParams, State) {
        let p = 0.1;
        let material = Material::elastic(1.0e5, 0.25, 1000.0).with_viscosity(2.0);
        let sizes = [[6.9, 0.3, 0.4], [0.8, 1.0, 2.6], [0.5, 0.6, 0.0]];
        let mut bodies = sizes.iter().enumerate().map(|(b, &size)| {
            BodyDesc::cuboid(size, p)
                .unwrap()
                .with_origin(glam::Vec3::new(0.5, 0.5 + 3.0 * b as f32, 0.5))
                .with_material(material)
        });
        let mut scene = Scene::new(bodies.next().unwrap());
        scene.room.max = glam::Vec3::splat(12.0);
        scene.bodies.extend(bodies);
        let layout = scene.layout().unwrap();
        let params = KernelParams::new(&scene, &layout);
        let mut state = State::from_scene(&scene, &layout);
        let mut seed = 0x2545f4914f6cdd1du64;
        let mut noise = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            ((seed >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.02
        };
        for axis in 0..3 {
            for i in 0..state.len() {
                state.pos[axis][i] += noise();
                state.vel[axis][i] = noise() * 10.0;
            }
        }
        (scene, layout, params, state)
    }

    /// Each lane's weight as the plan gives it is the lattice's `link_weight` for every slot,
    /// over runs that start and end anywhere in a row, and every lane outside the stretches to
    /// weigh has weight 1.
    #[test]
    fn the_weights_are_the_lattices_link_weights_and_one_outside_the_stretches() {
        let (_, layout, params, _) = weighted_bodies();
        let mut weights = Weights::default();
        for (b, span) in layout.spans().iter().enumerate() {
            let body = &params.bodies[b];
            assert_ne!(body.weighted, 0);
            let range = span.range();
            for (start, end) in
                [(range.start, range.end), (range.start + 5, range.end - 3), (range.start + 17, range.start + 40)]
            {
                weights.plan(body, start, end, false);
                for k in 0..SLOTS {
                    let fixed = fixed_axes(k);
                    let stretches: Vec<_> = weights.stretches(fixed, 0..end - start).collect();
                    for t in 0..end - start {
                        let c = span.lattice.coord(start + t - span.base);
                        let want = span.lattice.link_weight(c, k);
                        assert_eq!(weights.of(fixed)[t], want, "body {b}, particle {}, slot {k}", start + t);
                        if !stretches.iter().any(|r| r.contains(&t)) {
                            assert_eq!(want, 1.0, "body {b}, particle {} left unweighted in slot {k}", start + t);
                        }
                    }
                }
            }
        }
    }

    /// The stretches: weighted and unweighted lanes give the forces and reach of weighing every
    /// lane, bit for bit (a product by 1 is exact).
    #[test]
    fn weighing_only_the_boundary_gives_the_forces_of_weighing_every_lane() {
        let (scene, layout, params, state) = weighted_bodies();
        let plan = Plan::new(&layout);
        let labels = state.initial_labels(&params);
        let sleep = Sleep::new(&params, 0, &labels);
        let scheme = Scheme::of(scene.sim.integrator, 1);
        let n = state.len();
        let run = |params: &KernelParams, every: bool| {
            let mut acc: Accelerations = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
            let mut reach = vec![0.0; n];
            if every {
                weighed_spring_forces::<true>(params, scheme, sleep, &layout, &plan, &state, &mut acc, &mut reach);
            } else {
                spring_forces(params, scheme, sleep, &layout, &plan, &state, &mut acc, &mut reach);
            }
            (acc, reach)
        };
        let ((split, split_reach), (every, every_reach)) = (run(&params, false), run(&params, true));
        // And the weights do weigh: the same links unweighted give the inner particles' forces
        // (all their weights are 1) and not all of the boundary's.
        let mut unweighted = params;
        unweighted.bodies.iter_mut().for_each(|b| b.weighted = 0);
        let (plain, _) = run(&unweighted, false);
        let (mut boundary, mut weighed) = (0, 0);
        let bits = |a: &Accelerations, i: usize| [0, 1, 2].map(|axis| a[axis][i].to_bits());
        for i in 0..n {
            assert_eq!(bits(&split, i), bits(&every, i), "particle {i}'s acceleration");
            assert_eq!(split_reach[i].to_bits(), every_reach[i].to_bits(), "particle {i}'s reach");
            let (b, c) = layout.coord(i);
            let lattice = &layout.spans()[b].lattice;
            if (0..3).any(|a| lattice.axis_share(c[a], a) != 1.0) {
                boundary += 1;
                weighed += (bits(&split, i) != bits(&plain, i)) as usize;
            } else {
                assert_eq!(bits(&split, i), bits(&plain, i), "inner particle {i}");
            }
        }
        assert!(boundary < n && weighed > boundary / 2, "{weighed} of {boundary} boundary particles of {n} weighed");
    }

    /// A cuboid and two tori laid out one after the other (so shares start and end inside
    /// blocks): for every mesh-body particle and slot, the plan reads the neighbour at the
    /// offset its segment gives where it has one, in exactly one run or in place, and a lane
    /// without one is in no run.
    #[test]
    fn the_plan_reads_each_neighbour_where_its_segment_says() {
        let p = 0.02;
        let ring = BodyDesc::from_mesh(&TriMesh::torus(10.0 * p, 4.0 * p, 64, 24), "torus", 1.0, p)
            .and_then(|b| b.lattice())
            .unwrap();
        let layout = Layout::new([lattice::Lattice::cuboid([7, 5, 3]), ring.clone(), ring]);
        let plan = Plan::new(&layout);
        let (mut straight, mut copied) = (0, 0);
        for (b, span) in layout.spans().iter().enumerate() {
            let Some(sparse) = span.lattice.as_sparse() else { continue };
            for i in span.range() {
                let share = plan.blocks[i / BLOCK].iter().find(|s| s.body == b).expect("a share");
                let lane = i - share.range.start;
                let want = sparse.segments()[sparse.segment_of()[i - span.base] as usize].offsets;
                for (k, &want) in want.iter().enumerate() {
                    match &share.slots[k] {
                        SlotPlan::Dead => assert_eq!(want, 0, "particle {i}, slot {k}"),
                        &SlotPlan::Straight(o) => {
                            assert!(want == 0 || want == o, "particle {i}, slot {k}: {o} for {want}");
                            straight += 1;
                        }
                        SlotPlan::Runs(runs) => {
                            let covering: Vec<i32> = share.runs[runs.clone()]
                                .iter()
                                .filter(|r| (r.lane as usize..(r.lane + r.len) as usize).contains(&lane))
                                .map(|r| r.offset)
                                .collect();
                            let expected = if want == 0 { vec![] } else { vec![want] };
                            assert_eq!(covering, expected, "particle {i}, slot {k}");
                            copied += 1;
                        }
                    }
                }
            }
        }
        assert!(straight > 0 && copied > 0, "both kinds of slot occur ({straight} in place, {copied} copied)");
    }
}
