//! [`DistributedEngine`]: one rank's share of a body, behind the [`Engine`] interface. Each rank
//! steps a [`CpuEngine`] on its subdomain (its slab and a halo of `2m` planes) and exchanges the
//! halo's positions and velocities every `m` steps, between the motion and the force passes; the
//! facade above it is the same on every rank and sees the whole scene: what it reads (positions,
//! masks, labels, snapshots) is gathered, what it changes (cuts, user forces, motion) every rank
//! applies to the particles it holds.
//!
//! Why `2m` planes: a particle's force reads neighbours up to 2 planes away (bend links), so a
//! halo particle `d` planes from the subdomain's edge is wrong after `⌈d / 2⌉` steps without an
//! exchange; a halo `2m` wide keeps every owned particle exact for `m` steps, and so the same,
//! bit for bit, as one process: the same arithmetic on the same numbers.

use std::sync::Arc;
use std::time::Instant;

use glam::Vec3;

use crate::blade::Region;
use crate::cpu::grid::surface;
use crate::cpu::{
    ContactStats, Contacts, CpuEngine, Found, Grid, Response, Sleep, Verdict, apply_contacts, finish_contacts,
    label_pieces, pick_nearest, search_chunks, search_contacts,
};
use crate::engine::{Diagnostics, Engine, Stepped};
use crate::error::Error;
use crate::geometry::Ray;
use crate::lattice::Layout;
use crate::params::Integrator;
use crate::report::{ContactReport, DistributionReport, Hit, SolverReport};
use crate::scene::Scene;
use crate::snapshot::EngineState;
use crate::state::{State, flags};
use crate::uniforms::{CutStats, ExternalForce, KernelParams};

use super::comm::Communicator;
use super::decompose::{Slabs, Subdomain, slabs};

/// Planes a bend link reaches: a halo holds this many per step between exchanges.
const REACH_PLANES: u32 = 2;
/// The most steps between exchanges the engine takes.
const MAX_STEPS_PER_EXCHANGE: u32 = 8;
/// Cost of one particle's step on one core of the CPU engine (seconds; measured with `springcut
/// bench` at 64³ on the development VM, docs/distributed.md): the redundant work of a wider
/// halo, weighed against the exchange's latency when choosing `m`.
const PARTICLE_STEP_SECONDS: f64 = 60e-9;
/// Bytes a halo particle costs an exchange: position and velocity.
const HALO_RECORD: usize = 24;

/// One rank's engine of a body split across ranks.
pub(crate) struct DistributedEngine {
    comm: Arc<dyn Communicator>,
    local: CpuEngine,
    part: Subdomain,
    /// The whole scene's layout (labels are computed on it).
    layout: Layout,
    /// Per rank, the local indices of owned particles it holds in its halo, in its order.
    send: Vec<Vec<u32>>,
    /// Per rank, the local indices of halo particles it owns, in the order it sends them.
    recv: Vec<Vec<u32>>,
    /// Per rank, the global indices it owns, in the order it sends gathered values.
    owned_by: Vec<Vec<u32>>,
    /// The local indices this rank owns, increasing.
    mine: Vec<u32>,
    /// The intact links of the local lattice: what a global mask keeps locally.
    intact: Vec<u32>,
    /// The whole scene's masks, flags and labels, as of the last change.
    masks: Vec<u32>,
    flags: Vec<u32>,
    labels: Vec<u32>,
    /// Contacts on the whole scene's surface, resolved alike on every rank.
    contacts: Option<Box<SceneContacts>>,
    /// `m`: steps between halo exchanges.
    steps_per_exchange: u32,
    /// Steps left before the next exchange is due (0: at the next step).
    left: u32,
    /// The host changed the state: the halo is made exact before the next step refreshes the
    /// forces (mid-cycle, the velocities of its inner planes are a step stale under velocity
    /// Verlet, and the damping of the owned edge reads them).
    resync: bool,
    /// The watchdog's verdict and the moving sleep bins since the last exchange.
    pending: (Verdict, u32),
    report: DistributionReport,
}

impl DistributedEngine {
    /// Rank `comm.rank()`'s share of the scene whose whole `layout`, `params` and `state` every
    /// rank builds alike; `asked`: the steps between exchanges the caller wants, if any.
    pub(crate) fn new(
        scene: &Scene,
        layout: &Layout,
        params: KernelParams,
        state: State,
        comm: Arc<dyn Communicator>,
        asked: Option<u32>,
    ) -> Result<Self, Error> {
        let (rank, ranks) = (comm.rank(), comm.size());
        let refuse = |message: String| Err(Error::Distributed { rank, message });
        let integrator = scene.sim.integrator;
        if integrator == Integrator::ImplicitEuler {
            return refuse(format!(
                "the {integrator} integrator is not distributed yet (its conjugate gradients couple every \
                 particle in every iteration); use an explicit integrator (seed-verlet, symplectic-euler, \
                 explicit-euler, velocity-verlet), xpbd, or one process"
            ));
        }
        agree_on_scene(&*comm, &params, &state)?;
        let latency = exchange_latency(&*comm)?;
        let whole = slabs(scene, layout, ranks);
        // Contacts and sleeping need every step's motion of every rank: an exchange a step.
        // XPBD exchanges after every colour as well.
        let every_step = params.contacts() || params.sleep_speed > 0.0 || integrator == Integrator::Xpbd;
        if let Some(m) = asked.filter(|m| !(1..=MAX_STEPS_PER_EXCHANGE).contains(m)) {
            return refuse(format!(
                "{m} steps per exchange is out of range; ask for 1 to {MAX_STEPS_PER_EXCHANGE}, or leave the choice to the engine"
            ));
        }
        let steps_per_exchange = match asked {
            _ if every_step => 1,
            Some(m) => m,
            None => choose_steps_per_exchange(&whole, layout.len(), latency),
        };
        let halo_planes = REACH_PLANES * steps_per_exchange;
        whole.check(halo_planes, rank)?;
        let align = if integrator == Integrator::Xpbd { 4 } else { 1 };
        let part = Subdomain::new(layout, &whole, rank, halo_planes, align);

        // Who sends what to whom: each rank asks the owners of its halo particles for them.
        let mut asks = vec![Vec::<u32>::new(); ranks];
        let mut recv = vec![Vec::<u32>::new(); ranks];
        for (j, (&g, &own)) in part.global.iter().zip(&part.owned).enumerate() {
            if !own {
                let q = whole.owner_of(layout, g as usize);
                asks[q].push(g);
                recv[q].push(j as u32);
            }
        }
        let asked = comm.exchange(asks.iter().map(|a| bytemuck::cast_slice(a).to_vec()).collect())?;
        let mut send = Vec::with_capacity(ranks);
        for (q, bytes) in asked.iter().enumerate() {
            let wanted: Vec<u32> = bytemuck::pod_collect_to_vec(bytes);
            let locals = wanted
                .iter()
                .map(|&g| part.local_of(g).filter(|&j| part.owned[j]).map(|j| j as u32))
                .collect::<Option<Vec<u32>>>();
            match locals {
                Some(l) => send.push(l),
                None => return refuse(format!("rank {q} asked for particles this rank does not own")),
            }
        }
        let mine: Vec<u32> = (0..part.global.len() as u32).filter(|&j| part.owned[j as usize]).collect();
        let my_globals: Vec<u32> = mine.iter().map(|&j| part.global[j as usize]).collect();
        let owned_by: Vec<Vec<u32>> = comm
            .all_gather(bytemuck::cast_slice(&my_globals))?
            .iter()
            .map(|b| bytemuck::pod_collect_to_vec(b))
            .collect();

        let contacts = params.contacts().then(|| Box::new(SceneContacts::new(params, layout, &state)));
        let intact = part.layout.full_masks();
        let labels = state.initial_labels(&params);
        let local_state = local_state_of(&state, &part, &intact);
        let local_params = params.for_part(&part.layout, &part.bodies);
        let mut local = CpuEngine::new(part.layout.clone(), local_params, integrator, local_state);
        local.set_halo(part.owned.iter().map(|&o| !o).collect());
        if integrator == Integrator::Xpbd {
            let (c, out, into) = (comm.clone(), send.clone(), recv.clone());
            local.set_colour_sync(Box::new(move |s| exchange_positions(&*c, &out, &into, s)));
        }
        local.set_labels(part.global.iter().map(|&g| labels[g as usize]).collect());

        let halo_bytes_per_exchange = comm
            .all_gather(&((send.iter().map(Vec::len).sum::<usize>() * HALO_RECORD) as u64).to_le_bytes())?
            .iter()
            .map(|b| u64::from_le_bytes(b[..8].try_into().expect("8 bytes")))
            .sum();
        let halo = part.owned.iter().filter(|&&o| !o).count();
        let report = DistributionReport {
            ranks,
            axis: ["x", "y", "z"][whole.axis],
            owned: whole.counts.clone(),
            halo_particles: halo,
            halo_planes,
            steps_per_exchange,
            halo_bytes_per_exchange,
            exchange_latency_s: latency,
        };
        let mut engine = Self {
            comm,
            local,
            contacts,
            part,
            layout: layout.clone(),
            send,
            recv,
            owned_by,
            mine,
            intact,
            masks: state.masks,
            flags: state.flags,
            labels,
            steps_per_exchange,
            left: 0,
            resync: false,
            pending: (0, 0),
            report,
        };
        engine.surface_changed();
        Ok(engine)
    }

    /// The values of the whole scene, by global index, from every rank's owned ones.
    fn gather<T: bytemuck::Pod + Default>(&self, local: impl Fn(usize) -> T) -> Result<Vec<T>, Error> {
        let mine: Vec<T> = self.mine.iter().map(|&j| local(j as usize)).collect();
        let all = self.comm.all_gather(bytemuck::cast_slice(&mine))?;
        let mut out = vec![T::default(); self.layout.len()];
        for (bytes, globals) in all.iter().zip(&self.owned_by) {
            let values: Vec<T> = bytemuck::pod_collect_to_vec(bytes);
            for (&g, v) in globals.iter().zip(values) {
                out[g as usize] = v;
            }
        }
        Ok(out)
    }

    fn gather_axes(&self, axes: &[Vec<f32>; 3]) -> Result<[Vec<f32>; 3], Error> {
        let all = self.gather(|j| [axes[0][j], axes[1][j], axes[2][j]])?;
        Ok(std::array::from_fn(|a| all.iter().map(|v| v[a]).collect()))
    }

    /// The local copy of a whole-scene mask: the links the subdomain holds.
    fn local_masks(&self) -> Vec<u32> {
        self.part.global.iter().zip(&self.intact).map(|(&g, &m)| self.masks[g as usize] & m).collect()
    }

    /// The halo made exact now (before a cut reads it).
    fn sync_halo(&mut self) -> Result<(), Error> {
        let wire = Wire { comm: &*self.comm, send: &self.send, recv: &self.recv, surface: None };
        wire.exchange(&mut self.local, (0, 0))?;
        Ok(())
    }

    /// After the masks or flags changed: the contacts' copy of them, and which particles each
    /// rank sends as its surface.
    fn surface_changed(&mut self) {
        let Some(c) = self.contacts.as_mut() else { return };
        c.scene.masks.clone_from(&self.masks);
        c.scene.flags.clone_from(&self.flags);
        let on = |g: u32| surface(self.flags[g as usize], self.masks[g as usize]);
        c.surface_by = self.owned_by.iter().map(|list| list.iter().copied().filter(|&g| on(g)).collect()).collect();
        c.mine = self.mine.iter().copied().filter(|&j| on(self.part.global[j as usize])).collect();
        c.all = c.surface_by.concat();
        c.all.sort_unstable();
    }

    /// After the host changed the state: exchange at the next step.
    fn changed(&mut self) {
        self.left = 0;
        self.resync = true;
    }

    /// `f` of the scene with the body bits of `flags` naming the local body.
    fn local_flags(&self, j: usize, f: u32) -> u32 {
        let b = self.part.layout.body_of(j);
        (f & !(0xf << flags::BODY_SHIFT)) | ((b as u32) << flags::BODY_SHIFT)
    }
}

/// Every rank built the same scene with the same build: a digest of the kernels' parameters,
/// the rest state and the library's version, compared across ranks.
fn agree_on_scene(comm: &dyn Communicator, params: &KernelParams, state: &State) -> Result<(), Error> {
    let mut h = crc32fast::Hasher::new();
    h.update(env!("CARGO_PKG_VERSION").as_bytes());
    h.update(bytemuck::bytes_of(params));
    for axis in &state.pos {
        h.update(bytemuck::cast_slice(axis));
    }
    h.update(bytemuck::cast_slice(&state.inv_mass));
    h.update(bytemuck::cast_slice(&state.masks));
    let digest = h.finalize();
    let all = comm.all_gather(&digest.to_le_bytes())?;
    if let Some(q) = all.iter().position(|b| b[..4] != digest.to_le_bytes()) {
        return Err(Error::Distributed {
            rank: q,
            message: format!(
                "rank {q} built a different scene or springcut build than rank {} (digest {:08x} against {digest:08x}); \
                 start every rank with the same binary, scene file and flags",
                comm.rank(),
                u32::from_le_bytes(all[q][..4].try_into().expect("4 bytes"))
            ),
        });
    }
    Ok(())
}

/// The time of one empty exchange, the largest any rank measured (the median of 9, seconds).
fn exchange_latency(comm: &dyn Communicator) -> Result<f64, Error> {
    let mut times = Vec::new();
    for _ in 0..9 {
        let t = Instant::now();
        comm.exchange(vec![Vec::new(); comm.size()])?;
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let ns = (times[4] * 1e9).min(u32::MAX as f64) as u32;
    Ok(comm.max_u32(ns)? as f64 * 1e-9)
}

/// `m`, the steps between exchanges: a halo `2m` planes wide costs `2m` planes of redundant
/// steps a side, an exchange costs `latency` once per `m` steps; the sum is least at
/// `m = √(latency / (2 · sides · plane · t))`. At most what the planes allow (every rank
/// keeps `2m` planes) and [`MAX_STEPS_PER_EXCHANGE`].
fn choose_steps_per_exchange(s: &Slabs, particles: usize, latency: f64) -> u32 {
    let ranks = s.counts.len();
    let plane = particles as f64 / s.positions.max(1) as f64;
    let sides = if ranks > 2 { 2.0 } else { 1.0 };
    let best = (latency / (REACH_PLANES as f64 * sides * plane * PARTICLE_STEP_SECONDS)).sqrt().round();
    let room = (s.positions / (ranks * REACH_PLANES as usize)).max(1) as u32;
    (best as u32).clamp(1, MAX_STEPS_PER_EXCHANGE).min(room)
}

/// The positions of the owned particles each rank holds in its halo (`send`), sent; those the
/// owners sent written into this rank's halo (`recv`).
fn exchange_positions(
    comm: &dyn Communicator,
    send: &[Vec<u32>],
    recv: &[Vec<u32>],
    s: &mut State,
) -> Result<(), Error> {
    let outgoing = send
        .iter()
        .map(|list| {
            let m: Vec<f32> =
                list.iter().flat_map(|&j| (0..3).map(move |a| (a, j as usize))).map(|(a, j)| s.pos[a][j]).collect();
            bytemuck::cast_slice(&m).to_vec()
        })
        .collect();
    let inbox = comm.exchange(outgoing)?;
    for (bytes, list) in inbox.iter().zip(recv) {
        let m: Vec<f32> = bytemuck::pod_collect_to_vec(bytes);
        for (&j, x) in list.iter().zip(m.chunks_exact(3)) {
            for a in 0..3 {
                s.pos[a][j as usize] = x[a];
            }
        }
    }
    Ok(())
}

/// The subdomain's particles of the whole `state`: links to particles outside it dropped, the
/// body bits of the flags naming local bodies.
fn local_state_of(state: &State, part: &Subdomain, intact: &[u32]) -> State {
    let g = |j: usize| part.global[j] as usize;
    let n = part.global.len();
    State {
        pos: std::array::from_fn(|a| (0..n).map(|j| state.pos[a][g(j)]).collect()),
        vel: std::array::from_fn(|a| (0..n).map(|j| state.vel[a][g(j)]).collect()),
        inv_mass: (0..n).map(|j| state.inv_mass[g(j)]).collect(),
        masks: (0..n).map(|j| state.masks[g(j)] & intact[j]).collect(),
        flags: (0..n)
            .map(|j| {
                let b = part.layout.body_of(j) as u32;
                (state.flags[g(j)] & !(0xf << flags::BODY_SHIFT)) | (b << flags::BODY_SHIFT)
            })
            .collect(),
    }
}

/// The whole scene's surface for the contacts: every rank resolves every contact alike (the
/// CPU engine's grid and pairs on the whole scene's surface particles, gathered each step) and
/// applies those of the particles it holds, so a contact between subdomains is the same as in
/// one process. Its cost is the surface's, on every rank (docs/distributed.md).
struct SceneContacts {
    params: KernelParams,
    layout: Layout,
    /// The scene's state, current for its surface particles only (what the grid reads).
    scene: State,
    /// Start-of-step positions of the surface particles, by global index, when motion is judged.
    start: Vec<[f32; 3]>,
    grid: Grid,
    found: Contacts,
    stats: ContactStats,
    /// Per rank, the global indices of its owned surface particles, in the order it sends them.
    surface_by: Vec<Vec<u32>>,
    /// This rank's owned surface particles, local indices.
    mine: Vec<u32>,
    /// The scene's surface particles, increasing (the grid's, found at the last change).
    all: Vec<u32>,
}

impl SceneContacts {
    fn new(params: KernelParams, layout: &Layout, state: &State) -> Self {
        Self {
            params,
            layout: layout.clone(),
            scene: state.clone(),
            start: Vec::new(),
            grid: Grid::default(),
            found: Contacts::default(),
            stats: ContactStats::default(),
            surface_by: Vec::new(),
            mine: Vec::new(),
            all: Vec::new(),
        }
    }

    /// Position, velocity and start position of each of this rank's surface particles.
    fn records(&self, local: &CpuEngine) -> Vec<f32> {
        let (s, start) = (local.state(), local.start());
        let mut out = Vec::with_capacity(9 * self.mine.len());
        for &j in &self.mine {
            let j = j as usize;
            let x0 = start.get(j).copied().unwrap_or([0.0; 3]);
            out.extend([s.pos[0][j], s.pos[1][j], s.pos[2][j], s.vel[0][j], s.vel[1][j], s.vel[2][j]]);
            out.extend(x0);
        }
        out
    }

    /// The contacts of the scene's surface as every rank sent it; applied to the particles
    /// `part` holds; the bins of the sleepers they hit.
    #[allow(clippy::too_many_arguments)]
    fn resolve(
        &mut self,
        comm: &dyn Communicator,
        from: &[&[f32]],
        judged: bool,
        asleep: u32,
        labels: &[u32],
        part: &Subdomain,
        local: &mut CpuEngine,
    ) -> Result<u32, Error> {
        if judged {
            self.start.resize(self.scene.len(), [0.0; 3]);
        }
        for (records, globals) in from.iter().zip(&self.surface_by) {
            for (r, &g) in records.chunks_exact(9).zip(globals) {
                let g = g as usize;
                for a in 0..3 {
                    self.scene.pos[a][g] = r[a];
                    self.scene.vel[a][g] = r[3 + a];
                }
                if judged {
                    self.start[g] = [r[6], r[7], r[8]];
                }
            }
        }
        let p = &self.params;
        self.grid.build_on(p, &self.scene, &self.all);
        let sleep = Sleep::new(p, asleep, labels);
        let start = judged.then_some(&self.start[..]);
        // The search split: rank r takes chunks r, r + R, …; every rank puts all of them
        // together in order, as one process finds them.
        let (rank, ranks) = (comm.rank(), comm.size());
        let take = |c: usize| c % ranks == rank;
        let mine = search_contacts(p, &self.layout, sleep, &self.scene, &self.grid, start, &take);
        let chunks = search_chunks(&self.grid);
        let mut found = vec![Found::default(); chunks];
        for (q, bytes) in comm.all_gather(&found_to_words(&mine, &take))?.iter().enumerate() {
            words_to_found(&bytemuck::pod_collect_to_vec(bytes), &mut found, q)?;
        }
        let (stats, hit) = finish_contacts(p, sleep, &self.scene, &self.grid, start, found, &mut self.found);
        self.stats = stats;
        let responses = self
            .found
            .responses
            .iter()
            .filter_map(|r| part.local_of(r.particle).map(|j| Response { particle: j as u32, ..*r }))
            .collect();
        let params = local.params();
        apply_contacts(&params, local.state_mut(), &Contacts { responses });
        Ok(hit)
    }
}

/// The chunks `take` accepted of `found`, as words: per chunk its index, pairs, deepest
/// overlap, moving bins and sides' count, then the sides.
fn found_to_words(found: &[Found], take: &dyn Fn(usize) -> bool) -> Vec<u8> {
    let mut words: Vec<u32> = Vec::new();
    for (c, f) in found.iter().enumerate().filter(|(c, _)| take(*c)) {
        let head = [c as u32, f.stats.pairs, f.stats.max_penetration.to_bits(), f.moved, f.sides.len() as u32];
        words.extend(head);
        words.extend_from_slice(bytemuck::cast_slice(&f.sides));
    }
    bytemuck::cast_slice(&words).to_vec()
}

/// Rank `q`'s chunks from [`found_to_words`], put in their places.
fn words_to_found(mut words: &[u32], found: &mut [Found], q: usize) -> Result<(), Error> {
    let side = std::mem::size_of::<Response>() / 4;
    let bad = || Error::Distributed { rank: q, message: "the rank sent contacts this rank cannot read".to_string() };
    while let [c, pairs, deepest, moved, n, rest @ ..] = words {
        let n = *n as usize * side;
        let (sides, after) = (rest.get(..n).ok_or_else(bad)?, &rest[n..]);
        let slot = found.get_mut(*c as usize).ok_or_else(bad)?;
        *slot = Found {
            sides: bytemuck::pod_collect_to_vec(sides),
            stats: ContactStats { pairs: *pairs, max_penetration: f32::from_bits(*deepest) },
            moved: *moved,
        };
        words = after;
    }
    if words.is_empty() { Ok(()) } else { Err(bad()) }
}

/// What an exchange heard: the worst verdict and every rank's moving bins, and what each rank
/// sent after its halo records.
type Heard = ((Verdict, u32), Vec<Vec<f32>>);

/// Who sends what to whom at an exchange.
struct Wire<'a> {
    comm: &'a dyn Communicator,
    send: &'a [Vec<u32>],
    recv: &'a [Vec<u32>],
    /// With contacts: this rank's surface records, sent to every rank.
    surface: Option<&'a [f32]>,
}

impl Wire<'_> {
    /// Sends each rank the positions and velocities of the owned particles in its halo (and
    /// the surface records to all), with this rank's watchdog verdict and moving bins, and
    /// writes what the owners sent into the halo; returns the worst verdict, every rank's
    /// moving bins and what each rank sent after its halo records.
    fn exchange(&self, local: &mut CpuEngine, (verdict, moving): (Verdict, u32)) -> Result<Heard, Error> {
        let s = local.state();
        let outgoing = self
            .send
            .iter()
            .map(|list| {
                let extra = self.surface.unwrap_or(&[]);
                let mut m: Vec<f32> = Vec::with_capacity(2 + 6 * list.len() + extra.len());
                m.extend([f32::from_bits(verdict), f32::from_bits(moving)]);
                for &j in list {
                    let j = j as usize;
                    m.extend([s.pos[0][j], s.pos[1][j], s.pos[2][j], s.vel[0][j], s.vel[1][j], s.vel[2][j]]);
                }
                m.extend_from_slice(extra);
                bytemuck::cast_slice(&m).to_vec()
            })
            .collect();
        let inbox = self.comm.exchange(outgoing)?;
        let s = local.state_mut();
        let (mut worst, mut bins) = (verdict, moving);
        let mut rest = Vec::with_capacity(inbox.len());
        for (bytes, list) in inbox.iter().zip(self.recv) {
            let m: Vec<f32> = bytemuck::pod_collect_to_vec(bytes);
            worst = worst.max(m[0].to_bits());
            bins |= m[1].to_bits();
            let halo = &m[2..2 + 6 * list.len()];
            for (&j, r) in list.iter().zip(halo.chunks_exact(6)) {
                let j = j as usize;
                for a in 0..3 {
                    s.pos[a][j] = r[a];
                    s.vel[a][j] = r[3 + a];
                }
            }
            rest.push(m[2 + 6 * list.len()..].to_vec());
        }
        Ok(((worst, bins), rest))
    }
}

impl Engine for DistributedEngine {
    /// Steps every rank's subdomain, exchanging the halo every `m` steps before the forces;
    /// every rank stops at the first step any rank's watchdog rejected (found at the next
    /// exchange, at the latest when the call ends).
    fn step(&mut self, n: u64) -> Result<Stepped, Error> {
        if n > 0 && std::mem::take(&mut self.resync) {
            self.sync_halo()?;
        }
        let Self { comm, local, part, send, recv, steps_per_exchange, left, pending, contacts, labels, .. } = self;
        let m = *steps_per_exchange;
        let before = local.clock();
        let hook_contacts = contacts.is_some();
        let mut stepped = local.step_hooked(n, hook_contacts, &mut |engine, verdict, moving| {
            *pending = (pending.0.max(verdict), pending.1 | moving);
            if *left > 0 {
                *left -= 1;
                return Ok((0, 0));
            }
            *left = m - 1;
            let records = contacts.as_ref().map(|c| c.records(engine));
            let wire = Wire { comm: &**comm, send, recv, surface: records.as_deref() };
            let (worst, rest) = wire.exchange(engine, std::mem::take(pending))?;
            let Some(c) = contacts.as_mut() else { return Ok(worst) };
            let from: Vec<&[f32]> = rest.iter().map(Vec::as_slice).collect();
            let judged = !engine.start().is_empty();
            let hit = c.resolve(&**comm, &from, judged, engine.asleep_bins(), labels, part, engine)?;
            Ok((worst.0, worst.1 | hit))
        })?;
        // A verdict no exchange carried yet: every rank learns it before the call returns.
        let worst = comm.max_u32(std::mem::take(pending).0)?;
        if worst != 0 && stepped.diverged.is_none() {
            stepped.diverged = Some((before + stepped.ran, worst));
        }
        Ok(stepped)
    }

    fn wake(&mut self, steps: u64) {
        self.local.wake(steps);
        self.changed();
    }

    fn positions(&self) -> Result<Vec<Vec3>, Error> {
        let s = self.local.state();
        self.gather(|j| s.position(j).to_array()).map(|v| v.into_iter().map(Vec3::from_array).collect())
    }

    fn velocities(&self) -> Result<Vec<Vec3>, Error> {
        let s = self.local.state();
        self.gather(|j| s.velocity(j).to_array()).map(|v| v.into_iter().map(Vec3::from_array).collect())
    }

    fn set_motion(&mut self, positions: &[Vec3], velocities: &[Vec3]) -> Result<(), Error> {
        let p: Vec<Vec3> = self.part.global.iter().map(|&g| positions[g as usize]).collect();
        let v: Vec<Vec3> = self.part.global.iter().map(|&g| velocities[g as usize]).collect();
        self.changed();
        self.local.set_motion(&p, &v)
    }

    fn masks(&self) -> &[u32] {
        &self.masks
    }

    fn flags(&self) -> &[u32] {
        &self.flags
    }

    fn set_flags(&mut self, particle: usize, f: u32) {
        self.flags[particle] = f;
        if let Some(j) = self.part.local_of(particle as u32) {
            let local = self.local_flags(j, f);
            self.local.set_flags(j, local);
        }
        self.surface_changed();
    }

    fn deactivate(&mut self, particles: &[usize]) -> Result<(), Error> {
        for &i in particles {
            self.flags[i] &= !flags::ACTIVE;
            self.masks[i] = 0;
        }
        let local: Vec<usize> = particles.iter().filter_map(|&i| self.part.local_of(i as u32)).collect();
        self.changed();
        self.surface_changed();
        self.local.deactivate(&local)
    }

    fn export_state(&self) -> Result<EngineState, Error> {
        let e = self.local.export_state()?;
        Ok(EngineState {
            pos: self.gather_axes(&e.pos)?,
            vel: self.gather_axes(&e.vel)?,
            acc: self.gather_axes(&e.acc)?,
            reach: self.gather(|j| e.reach[j])?,
            masks: self.masks.clone(),
            flags: self.flags.clone(),
            labels: self.labels.clone(),
            ..e
        })
    }

    fn import_state(&mut self, s: &EngineState) -> Result<(), Error> {
        self.masks.clone_from(&s.masks);
        self.flags.clone_from(&s.flags);
        self.labels.clone_from(&s.labels);
        let pick = |values: &[f32]| -> Vec<f32> { self.part.global.iter().map(|&g| values[g as usize]).collect() };
        let local = EngineState {
            pos: std::array::from_fn(|a| pick(&s.pos[a])),
            vel: std::array::from_fn(|a| pick(&s.vel[a])),
            acc: std::array::from_fn(|a| pick(&s.acc[a])),
            reach: pick(&s.reach),
            masks: self.local_masks(),
            flags: (0..self.part.global.len())
                .map(|j| self.local_flags(j, s.flags[self.part.global[j] as usize]))
                .collect(),
            labels: self.part.global.iter().map(|&g| s.labels[g as usize]).collect(),
            stale: s.stale,
            reach_valid: s.reach_valid,
            clock: s.clock,
            asleep: s.asleep,
            last_moved: s.last_moved,
        };
        self.changed();
        self.surface_changed();
        self.local.import_state(&local)
    }

    /// Every rank cuts the links it holds (the halo made exact first, so both ends of a link
    /// between subdomains decide alike); the owners' masks are gathered into the scene's, and
    /// the halo takes them back.
    fn cut(&mut self, region: &Region, culling: bool) -> Result<CutStats, Error> {
        self.sync_halo()?;
        let stats = self.local.cut(region, culling)?;
        let s = self.local.state();
        let masks = self.gather(|j| s.masks[j])?;
        let before: u64 = self.masks.iter().map(|m| m.count_ones() as u64).sum();
        let after: u64 = masks.iter().map(|m| m.count_ones() as u64).sum();
        self.masks = masks;
        let local = self.local_masks();
        self.local.state_mut().masks = local;
        self.surface_changed();
        let tested = self.comm.all_gather(bytemuck::cast_slice(&[stats.particles_tested, stats.links_tested]))?;
        let sum = |k: usize| tested.iter().map(|b| bytemuck::pod_collect_to_vec::<u8, u32>(b)[k]).sum();
        self.changed();
        Ok(CutStats {
            particles_tested: sum(0),
            links_tested: sum(1),
            links_cut: ((before - after) / 2) as u32,
            labels_changed: 0,
        })
    }

    /// The whole scene's labelling (the CPU twin's), on every rank alike.
    fn label_pieces(&mut self) -> Result<(), Error> {
        self.labels = label_pieces(&self.layout, &self.masks, &self.flags);
        self.local.set_labels(self.part.global.iter().map(|&g| self.labels[g as usize]).collect());
        Ok(())
    }

    fn labels(&self) -> &[u32] {
        &self.labels
    }

    fn set_external_forces(&mut self, forces: &[ExternalForce]) {
        let local: Vec<ExternalForce> = forces
            .iter()
            .filter_map(|f| self.part.local_of(f.index).map(|j| ExternalForce { index: j as u32, ..*f }))
            .collect();
        self.changed();
        self.local.set_external_forces(&local);
    }

    /// The nearest hit among each rank's own particles, then the nearest of those (ties to the
    /// lower index, as one process breaks them).
    fn pick(&self, ray: &Ray, radius: f32) -> Result<Option<Hit>, Error> {
        let mut own = self.local.state().clone();
        for (f, &o) in own.flags.iter_mut().zip(&self.part.owned) {
            if !o {
                *f &= !flags::ACTIVE;
            }
        }
        let found = pick_nearest(&own, ray, radius).map(|(j, d)| (self.part.global[j as usize], d));
        let (index, distance) = found.unwrap_or((u32::MAX, f32::INFINITY));
        let all = self.comm.all_gather(bytemuck::cast_slice(&[index, distance.to_bits()]))?;
        let best = all
            .iter()
            .map(|b| bytemuck::pod_collect_to_vec::<u8, u32>(b))
            .map(|v| (v[0], f32::from_bits(v[1])))
            .filter(|&(i, _)| i != u32::MAX)
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        Ok(best.map(|(particle, distance)| Hit { particle, distance }))
    }

    fn distribution(&self) -> Option<DistributionReport> {
        Some(self.report.clone())
    }
}

impl Diagnostics for DistributedEngine {
    fn contacts(&self) -> Result<ContactReport, Error> {
        let s = self.contacts.as_ref().map(|c| c.stats).unwrap_or_default();
        Ok(ContactReport { pairs: s.pairs, max_penetration: s.max_penetration })
    }

    fn contact_counts(&self) -> Result<Vec<u32>, Error> {
        let mut counts = vec![0; self.layout.len()];
        for r in self.contacts.iter().flat_map(|c| &c.found.responses) {
            counts[r.particle as usize] = r.count;
        }
        Ok(counts)
    }

    fn solver_report(&self) -> Result<Option<SolverReport>, Error> {
        self.local.solver_report()
    }

    fn profile(&mut self, repeats: u32) -> Result<Vec<(&'static str, f64)>, Error> {
        self.local.profile(repeats)
    }

    fn bytes_per_particle(&self) -> u64 {
        self.local.bytes_per_particle()
    }

    fn traffic_per_particle_step(&self) -> Option<u64> {
        self.local.traffic_per_particle_step()
    }
}
