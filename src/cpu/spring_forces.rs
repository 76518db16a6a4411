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
//! A weighted body (an elastic material) scales each link's force by its share of the cells it
//! borders ([`Lattice::link_weight`](crate::Lattice::link_weight), `link_weight` in
//! `shaders/common/mass.wgsl`): a power of two, so the product is exact, and an unweighted body
//! runs the loop without it, as before.

use rayon::prelude::*;

use crate::lattice::{self, Layout, SLOTS};
use crate::state::{State, flags};
use crate::uniforms::KernelParams;

use super::Sleep;

/// Accelerations, struct of arrays.
pub(crate) type Accelerations = [Vec<f32>; 3];

/// Particles per block: long runs for the vector units, and a block's 16 input runs and four
/// outputs stay in the L1 and L2 caches.
const BLOCK: usize = 1024;

/// Returns the longest alive link of any body.
pub(crate) fn spring_forces(
    p: &KernelParams,
    sleep: Sleep<'_>,
    layout: &Layout,
    s: &State,
    acc: &mut Accelerations,
    reach: &mut [f32],
) -> f32 {
    let n = s.len();
    let bodies: Vec<([isize; SLOTS], &lattice::Span)> =
        layout.spans().iter().map(|b| (std::array::from_fn(|k| b.lattice.index_offset(k)), b)).collect();
    // XPBD enforces the springs as constraints: here only the reach and body forces.
    let xpbd = p.integrator == crate::params::Integrator::Xpbd.code();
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
            let mut weights = Vec::new();
            let mut gathered = Gathered::default();
            // Each body's share of the block, with its own offsets and constants: a full box's
            // share is one run, a mesh body's one per segment.
            for (b, (offsets, span)) in bodies.iter().enumerate() {
                let body = &p.bodies[b];
                // An unweighted mesh body's share in one pass per slot, its neighbours gathered
                // (`gathered_links`): its segments are rows of a few particles, too short for a
                // pass per segment and slot.
                if let Some(sparse) = span.lattice.as_sparse().filter(|_| body.weighted == 0) {
                    let (start, end) = (base.max(span.base), (base + len).min(span.base + span.lattice.len()));
                    if start >= end {
                        continue;
                    }
                    let (lo, hi) = (start - base, end - base);
                    let own = Lanes::of(s, start, end - start);
                    gathered.start(sparse, span.base, start..end);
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
                        match gathered.along_rows(sparse, k, n) {
                            Some(dx) => {
                                links::<false>(constants, &own, &Lanes::of(s, dx, end - start), masks, &[], out)
                            }
                            None => {
                                gathered.fill(s, sparse, k);
                                links::<false>(constants, &own, &gathered.lanes(), masks, &[], out);
                            }
                        }
                    }
                    continue;
                }
                super::slots::runs(span, base..base + len, offsets, |run, offsets| {
                    let (start, end) = (run.start, run.end);
                    // The axis shares of the run's particles (weighted bodies only).
                    let shares = (body.weighted != 0).then(|| axis_shares(body, start, end));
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
                        let out = (&mut ax[lo..hi], &mut ay[lo..hi], &mut az[lo..hi], &mut reach[lo..hi]);
                        match &shares {
                            None => row_links::<false>(run, &[], s, out),
                            Some(shares) => {
                                let first = base + lo - start;
                                weights.clear();
                                weights.extend((first..first + (hi - lo)).map(|t| slot_weight(shares, t, k)));
                                row_links::<true>(run, &weights, s, out);
                            }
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

/// A mesh body's slot-`k` neighbours of a run of particles copied into lane order: within a
/// segment they are a straight run of memory (the segment's one offset), so each segment is
/// one copy per component, and the links then run over straight runs as a box's do.
#[derive(Default)]
struct Gathered {
    /// The run's pieces, one per segment it crosses: first particle, length, segment.
    pieces: Vec<(usize, usize, u32)>,
    x: [Vec<f32>; 3],
    v: [Vec<f32>; 3],
}

impl Gathered {
    /// Starts on the body's particles `range` (global indices; the body's first is `base`).
    fn start(&mut self, sparse: &lattice::Sparse, base: usize, range: std::ops::Range<usize>) {
        let (segments, segment_of) = (sparse.segments(), sparse.segment_of());
        self.pieces.clear();
        let mut i = range.start;
        while i < range.end {
            let row = segment_of[i - base];
            let segment = &segments[row as usize];
            let end = (base + (segment.first + segment.len) as usize).min(range.end);
            self.pieces.push((i, end - i, row));
            i = end;
        }
        for c in self.x.iter_mut().chain(self.v.iter_mut()) {
            c.resize(range.len(), 0.0);
        }
    }

    /// The slot-`k` neighbours of the run [`Gathered::start`] began. A dead slot's lane reads
    /// whatever its index holds (its link is masked), clamped into the arrays.
    fn fill(&mut self, s: &State, sparse: &lattice::Sparse, k: usize) {
        let n = s.len() as isize;
        let segments = sparse.segments();
        let first = self.pieces.first().map_or(0, |p| p.0);
        let [tx, ty, tz] = &mut self.x;
        let [tu, tv, tw] = &mut self.v;
        let ([xs, ys, zs], [us, vs, ws]) = (&s.pos, &s.vel);
        for &(i, len, row) in &self.pieces {
            let j = i as isize + segments[row as usize].offsets[k] as isize;
            let o = i - first;
            if j >= 0 && j + len as isize <= n {
                // All six components in one loop: pieces are a few particles long, too short
                // for six calls to a copy routine each (measured: 15 % of a torus's step in
                // `memmove`).
                let j = j as usize;
                let (xs, ys, zs, us, vs, ws) = (
                    &xs[j..][..len],
                    &ys[j..][..len],
                    &zs[j..][..len],
                    &us[j..][..len],
                    &vs[j..][..len],
                    &ws[j..][..len],
                );
                let (tx, ty, tz) = (&mut tx[o..][..len], &mut ty[o..][..len], &mut tz[o..][..len]);
                let (tu, tv, tw) = (&mut tu[o..][..len], &mut tv[o..][..len], &mut tw[o..][..len]);
                #[allow(clippy::manual_memcpy)]
                for t in 0..len {
                    tx[t] = xs[t];
                    ty[t] = ys[t];
                    tz[t] = zs[t];
                    tu[t] = us[t];
                    tv[t] = vs[t];
                    tw[t] = ws[t];
                }
            } else {
                // At an end of the arrays: a dead lane's index only has to be in range.
                for t in 0..len {
                    let j = (j + t as isize).clamp(0, n - 1) as usize;
                    (tx[o + t], ty[o + t], tz[o + t]) = (xs[j], ys[j], zs[j]);
                    (tu[o + t], tv[o + t], tw[o + t]) = (us[j], vs[j], ws[j]);
                }
            }
        }
    }

    /// Where slot `k`'s neighbours of the whole run start when they are one straight run
    /// already: a slot along x (a row's own neighbours, `i + dx` wherever the link exists,
    /// since a link's midpoint is inside the shape too) whose every piece has that offset or
    /// none, and whose run stays inside the `n` particles. No copy is then needed.
    fn along_rows(&self, sparse: &lattice::Sparse, k: usize, n: usize) -> Option<usize> {
        let [dx, 0, 0] = lattice::OFFSETS[k] else { return None };
        let segments = sparse.segments();
        let along = |&(_, _, row): &(usize, usize, u32)| {
            matches!(segments[row as usize].offsets[k], 0) || segments[row as usize].offsets[k] == dx
        };
        let (first, last) = (self.pieces.first()?, self.pieces.last()?);
        let (from, to) = (first.0 as isize + dx as isize, (last.0 + last.1) as isize + dx as isize);
        (from >= 0 && to <= n as isize && self.pieces.iter().all(along)).then_some(from as usize)
    }

    fn lanes(&self) -> Lanes<'_> {
        Lanes { x: self.x.each_ref().map(|c| &c[..]), v: self.v.each_ref().map(|c| &c[..]) }
    }
}

/// Per axis, [`Lattice::axis_share`](crate::Lattice::axis_share) of each particle of
/// `start..end` (one body's): 1 inside, 1/2 on a face layer (`axis_shares` in
/// `shaders/common/mass.wgsl`).
fn axis_shares(body: &crate::uniforms::BodyParams, start: usize, end: usize) -> [Vec<f32>; 3] {
    let lattice = lattice::Lattice::cuboid(body.dims);
    let coords: Vec<glam::IVec3> = (start..end).map(|i| lattice.coord(i - body.base as usize)).collect();
    std::array::from_fn(|a| coords.iter().map(|c| lattice.axis_share(c[a], a)).collect())
}

/// `link_weight` of `shaders/common/mass.wgsl`: the product of the shares of the axes slot `k`
/// does not move along, in the order x, y, z.
#[inline(always)]
fn slot_weight(shares: &[Vec<f32>; 3], t: usize, k: usize) -> f32 {
    let o = lattice::OFFSETS[k];
    let w = |a: usize| if o[a] == 0 { shares[a][t] } else { 1.0 };
    w(0) * w(1) * w(2)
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
