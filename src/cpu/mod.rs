//! The CPU engine: the reference the GPU is tested against and the engine for machines without
//! a fast adapter. One file per kernel, named and shaped like its WGSL twin.

mod collide_particles;
mod collide_walls;
mod cut_links;
mod external_forces;
mod grid;
mod implicit;
mod integrate;
mod kick;
mod label_pieces;
mod pick_nearest;
mod slots;
mod spring_forces;
mod volume_forces;
mod xpbd;

pub(crate) use label_pieces::NO_LABEL;

pub(crate) use collide_particles::ContactStats;
#[cfg(test)]
pub(crate) use collide_particles::{CONTACT_CORRECTION, CONTACT_PUSH_SPEED};
pub(crate) use collide_walls::{EXPLODED, NON_FINITE, Verdict};
#[cfg(test)]
pub(crate) use grid::AXIS_LINKS;
#[cfg(test)]
pub(crate) use grid::ROW_RUN;

use rayon::prelude::*;

use glam::Vec3;

use crate::blade::Region;
use crate::engine::{Engine, Stepped};
use crate::error::Error;
use crate::geometry::Ray;
use crate::lattice::Layout;
use crate::params::Integrator;
use crate::passes::{FORCES, Pass, Scheme, passes};
use crate::report::{ContactReport, Hit, SolverReport};
use crate::snapshot::EngineState;
use crate::state::{State, flags};
use crate::uniforms::{CutParams, CutStats, ExternalForce, KernelParams};

/// Particles per parallel task for the element-wise passes.
pub(crate) const CHUNK: usize = 4096;

/// Mutable positions and velocities of a run of particles, starting at particle `base`.
pub(crate) struct Chunk<'a> {
    pub(crate) base: usize,
    pub(crate) x: [&'a mut [f32]; 3],
    pub(crate) v: [&'a mut [f32]; 3],
}

/// Positions and velocities split into chunks for the element-wise kernels.
pub(crate) fn chunks<'a>(
    pos: &'a mut [Vec<f32>; 3],
    vel: &'a mut [Vec<f32>; 3],
) -> impl IndexedParallelIterator<Item = Chunk<'a>> {
    let [px, py, pz] = pos;
    let [vx, vy, vz] = vel;
    px.par_chunks_mut(CHUNK)
        .zip(py.par_chunks_mut(CHUNK))
        .zip(pz.par_chunks_mut(CHUNK))
        .zip(vx.par_chunks_mut(CHUNK))
        .zip(vy.par_chunks_mut(CHUNK))
        .zip(vz.par_chunks_mut(CHUNK))
        .enumerate()
        .map(|(c, (((((px, py), pz), vx), vy), vz))| Chunk { base: c * CHUNK, x: [px, py, pz], v: [vx, vy, vz] })
}

/// `sleep_bin` of `shaders/common/params.wgsl`: the bit of a piece label's sleep bin.
#[inline(always)]
pub(crate) fn sleep_bin(label: u32) -> u32 {
    1 << (label % 32)
}

/// What the kernels need to know about sleeping: the bins asleep this step, the sleep speed
/// (`params.sleep_speed`) and each particle's piece label.
#[derive(Clone, Copy)]
pub(crate) struct Sleep<'a> {
    pub(crate) asleep_bins: u32,
    pub(crate) speed: f32,
    pub(crate) labels: &'a [u32],
}

impl<'a> Sleep<'a> {
    pub(crate) fn new(p: &KernelParams, asleep_bins: u32, labels: &'a [u32]) -> Self {
        Self { asleep_bins, speed: p.sleep_speed, labels }
    }

    #[inline(always)]
    pub(crate) fn asleep(&self, i: usize) -> bool {
        self.asleep_bins != 0 && self.asleep_bins & sleep_bin(self.labels[i]) != 0
    }

    /// The bin bit to mark as moving for a particle of speed² `speed2` (`mark_moving` in
    /// `shaders/common/walls.wgsl`; 0 when slow enough).
    #[inline(always)]
    pub(crate) fn moving(&self, i: usize, speed2: f32) -> u32 {
        if self.speed > 0.0 && speed2 > self.speed * self.speed { sleep_bin(self.labels[i]) } else { 0 }
    }
}

/// The CPU engine's state and scratch.
pub(crate) struct CpuEngine {
    layout: Layout,
    params: KernelParams,
    integrator: Integrator,
    state: State,
    acc: spring_forces::Accelerations,
    /// How the spring pass walks the mesh bodies, planned from the layout.
    springs: spring_forces::Plan,
    /// Longest alive link per particle, for the blade's culling.
    reach: Vec<f32>,
    /// The accelerations no longer describe the state (it was set or cut).
    stale: bool,
    /// The reach bounds the current links (false once positions were set from outside; a cut
    /// only removes links, so the reach stays a valid bound).
    reach_valid: bool,
    external: Vec<ExternalForce>,
    /// XPBD's working state, when the integrator is XPBD.
    xpbd: Option<xpbd::Xpbd>,
    /// Implicit Euler's solver, when the integrator is implicit Euler.
    implicit: Option<implicit::Implicit>,
    /// Piece labels as of the last labelling (zeros before any: one piece), for the sleep bins.
    sleep_labels: Vec<u32>,
    /// The sleep clock, `shaders/advance_clock.wgsl`'s twin: steps counted, bins asleep this
    /// step, and each bin's last step with motion.
    clock: u32,
    asleep: u32,
    last_moved: [u32; 32],
    /// The contact grid and responses, when particles collide.
    grid: grid::Grid,
    contacts: collide_particles::Contacts,
    /// Start-of-step positions of the surface particles (`integrate.wgsl` leaves them in the
    /// acceleration records), for judging their motion over the whole step.
    start: Vec<[f32; 3]>,
    /// Contacts of the last step.
    contact_stats: ContactStats,
    /// The volume term's cell terms, when a body has one (scratch of `volume_forces`).
    cells: Vec<volume_forces::CellTerm>,
}

impl CpuEngine {
    pub(crate) fn new(layout: Layout, params: KernelParams, integrator: Integrator, state: State) -> Self {
        let n = state.len();
        let sleep_labels = state.initial_labels(&params);
        let springs = spring_forces::Plan::new(&layout);
        Self {
            layout,
            params,
            integrator,
            state,
            acc: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            springs,
            reach: vec![0.0; n],
            stale: true,
            reach_valid: false,
            external: Vec::new(),
            xpbd: (integrator == Integrator::Xpbd).then(|| xpbd::Xpbd::new(n)),
            implicit: (integrator == Integrator::ImplicitEuler).then(|| implicit::Implicit::new(n)),
            sleep_labels,
            clock: 0,
            asleep: 0,
            last_moved: [0; 32],
            grid: grid::Grid::default(),
            start: Vec::new(),
            contacts: collide_particles::Contacts::default(),
            contact_stats: ContactStats::default(),
            cells: Vec::new(),
        }
    }

    /// Accelerations (springs, body forces, then user forces) and reach of the current state:
    /// the end-of-step passes.
    fn refresh(&mut self) {
        let scheme = Scheme::of(&self.params);
        for pass in FORCES {
            self.run(scheme, pass);
        }
        self.stale = false;
        self.reach_valid = true;
    }

    /// Runs up to `n` steps; returns the steps computed and the index (0-based, within this
    /// call) of the first step whose state the watchdog rejected, with its verdict.
    ///
    /// The accelerations a step integrates with were computed at the end of the previous step
    /// (or by a refresh after the state was changed), so they and the reach always describe the
    /// current state: the passes of `crate::passes`, as on the GPU.
    ///
    /// A step in which every bin slept changed nothing but the clock and the contact report, and
    /// so would every step after it until the host wakes a bin: the call ends there, as the
    /// facade skips the calls after it (and the GPU engine records no step past it), so `n`
    /// single steps and one `step(n)` leave the same state, clock included.
    pub(crate) fn step(&mut self, n: u64) -> (u64, Option<(u64, Verdict)>) {
        if self.stale && n > 0 {
            self.refresh();
        }
        let scheme = Scheme::of(&self.params);
        let step = passes(scheme, self.params.contacts());
        for s in 0..n {
            let (mut verdict, mut moving) = (0, 0);
            for pass in step.clone() {
                let (v, m) = self.run(scheme, pass);
                verdict = verdict.max(v);
                moving |= m;
            }
            // The bins that moved (or whose sleepers were hit) stay awake for the next steps.
            for b in 0..32 {
                if moving & (1 << b) != 0 {
                    self.last_moved[b] = self.clock;
                }
            }
            self.stale = false;
            self.reach_valid = true;
            if verdict != 0 {
                return (s + 1, Some((s, verdict)));
            }
            if self.asleep == u32::MAX {
                return (s + 1, None);
            }
        }
        (n, None)
    }

    /// One pass of a step of `scheme`, by the twins of its kernels; returns the watchdog's
    /// verdict and the sleep bins that moved (or, for the contacts, of the sleepers that were
    /// hit).
    fn run(&mut self, scheme: Scheme, pass: Pass) -> (Verdict, u32) {
        let (p, layout) = (&self.params, &self.layout);
        let sleep = Sleep::new(p, self.asleep, &self.sleep_labels);
        const XPBD: &str = "XPBD passes run with the XPBD integrator";
        const IMPLICIT: &str = "implicit Euler's passes run with implicit Euler";
        match pass {
            Pass::AdvanceClock => self.advance_clock(),
            Pass::Integrate => {
                Self::remember_surface(p, &self.state, &mut self.start);
                // Walls and watchdog included.
                return integrate::integrate(p, sleep, self.integrator, &mut self.state, &self.acc);
            }
            Pass::XpbdPredict => xpbd::predict(p, &mut self.state, &self.acc, self.xpbd.as_mut().expect(XPBD)),
            Pass::XpbdProject => {
                let x = self.xpbd.as_mut().expect(XPBD);
                for _ in 0..scheme.iterations() {
                    for colour in 0..xpbd::COLOURS {
                        xpbd::project(p, layout, &mut self.state, x, colour);
                    }
                }
            }
            Pass::XpbdFinish => xpbd::finish(p, &mut self.state, self.xpbd.as_ref().expect(XPBD)),
            Pass::ImplicitRhs => {
                implicit::implicit_rhs(p, layout, &self.state, &self.acc, self.implicit.as_mut().expect(IMPLICIT))
            }
            Pass::ConjugateGradient => {
                let x = self.implicit.as_mut().expect(IMPLICIT);
                implicit::conjugate_gradient(p, layout, &self.state, x, scheme.iterations());
            }
            Pass::ImplicitFinish => {
                implicit::implicit_finish(p, &mut self.state, self.implicit.as_ref().expect(IMPLICIT))
            }
            Pass::CollideWalls => return collide_walls::collide_walls(p, sleep, &mut self.state),
            Pass::BuildGrid => self.grid.build(p, &self.state),
            Pass::CollideParticles => {
                let explicit = matches!(scheme, Scheme::Explicit { .. });
                let start = (explicit && self.start.len() == self.state.len()).then_some(&self.start[..]);
                let (stats, hit) = collide_particles::collide_particles(
                    p,
                    layout,
                    sleep,
                    &self.state,
                    &self.grid,
                    start,
                    &mut self.contacts,
                );
                self.contact_stats = stats;
                return (0, hit);
            }
            Pass::ApplyContacts => collide_particles::apply_contacts(p, &mut self.state, &self.contacts),
            Pass::SpringForces => {
                spring_forces::spring_forces(
                    p,
                    sleep,
                    layout,
                    &self.springs,
                    &self.state,
                    &mut self.acc,
                    &mut self.reach,
                );
            }
            Pass::VolumeForces => {
                if p.volume() {
                    volume_forces::volume_forces(p, layout, sleep, &self.state, &mut self.cells, &mut self.acc);
                }
            }
            Pass::ExternalForces => external_forces::external_forces(&self.external, &self.state, &mut self.acc),
            Pass::Kick => kick::kick(p, sleep, &mut self.state, &self.acc),
        }
        (0, 0)
    }

    /// The start positions of the surface particles, when contacts judge their motion.
    fn remember_surface(p: &KernelParams, s: &State, start: &mut Vec<[f32; 3]>) {
        if !p.contacts() || p.sleep_speed <= 0.0 {
            return;
        }
        start.resize(s.len(), [0.0; 3]);
        for (i, x) in start.iter_mut().enumerate() {
            if grid::on_surface(s, i) {
                *x = [s.pos[0][i], s.pos[1][i], s.pos[2][i]];
            }
        }
    }

    /// Contacts per particle in the last step.
    pub(crate) fn contact_counts(&self) -> Vec<u32> {
        let mut counts = vec![0; self.state.len()];
        for r in &self.contacts.responses {
            counts[r.particle as usize] = r.count;
        }
        counts
    }

    /// Bytes of memory per particle: positions, velocities, accelerations (3 × 12), inverse
    /// mass, mask, flags, reach and sleep label (5 × 4); with contacts at most 76 more (grid,
    /// sorted points, responses, start positions); XPBD adds start positions and 12 multipliers (60), implicit
    /// Euler four vectors and a dot-product term (52); a volume term its cell terms (44).
    pub(crate) fn bytes_per_particle(&self) -> u64 {
        // At most: the grid (16), the sorted points (16), the responses (32, if every surface
        // particle touched something; pairs found once add one side per pair until they are
        // summed, a step's scratch that this leaves out) and the start positions (12).
        let contacts = if self.params.contacts() { grid::Grid::BYTES_PER_PARTICLE + 16 + 32 + 12 } else { 0 };
        let volume = if self.params.volume() { volume_forces::BYTES_PER_PARTICLE } else { 0 };
        // Mesh bodies: the lattice's segment and row tables, each particle's segment number and
        // the spring pass's plan, spread over every particle (rounded up).
        let n = self.state.len().max(1) as u64;
        let segments: u64 = self
            .layout
            .spans()
            .iter()
            .filter_map(|s| s.lattice.as_sparse())
            .map(|s| {
                (std::mem::size_of_val(s.segments()) + std::mem::size_of_val(s.segment_of()) + s.rows_bytes()) as u64
            })
            .sum::<u64>()
            + self.springs.bytes() as u64;
        36 + 20
            + segments.div_ceil(n)
            + contacts
            + volume
            + match self.integrator {
                Integrator::Xpbd => 12 + 48,
                Integrator::ImplicitEuler => 4 * 12 + 4,
                _ => 0,
            }
    }

    /// Bytes a step must move per particle at the least (see `GpuEngine::traffic_per_particle`):
    /// `integrate` reads x, v, a, inverse mass and flags (44) and writes x, v (24);
    /// `spring_forces` reads x, v, mask, inverse mass and flags (36) and writes a and reach (16);
    /// velocity Verlet's kick reads v, a, inverse mass, flags (32) and writes v (12);
    /// `volume_forces`, when a body has a volume term, reads x, v, a, mask, inverse mass and
    /// flags (48) and writes a (12).
    pub(crate) fn traffic_per_particle(&self) -> Option<u64> {
        let volume = if self.params.volume() { 48 + 12 } else { 0 };
        match self.integrator {
            Integrator::Xpbd | Integrator::ImplicitEuler => None,
            Integrator::VelocityVerlet => Some(44 + 24 + 36 + 16 + 32 + 12 + volume),
            _ => Some(44 + 24 + 36 + 16 + volume),
        }
    }

    /// `shaders/advance_clock.wgsl`: counts the step and decides which bins sleep during it.
    fn advance_clock(&mut self) {
        self.clock += 1;
        let (speed, quiet) = (self.params.sleep_speed, self.params.sleep_steps);
        let mut asleep = 0u32;
        if speed > 0.0 {
            for b in 0..32 {
                if self.clock - self.last_moved[b] > quiet {
                    asleep |= 1 << b;
                }
            }
            let whole = matches!(self.integrator, Integrator::Xpbd | Integrator::ImplicitEuler);
            if whole && asleep != u32::MAX {
                asleep = 0;
            }
        }
        self.asleep = asleep;
    }

    /// Wakes every bin as of step `steps` (see `GpuEngine::wake`).
    pub(crate) fn wake(&mut self, steps: u64) {
        self.clock = steps as u32;
        self.asleep = 0;
        self.last_moved = [self.clock; 32];
        self.stale = true;
    }

    /// Breaks the links crossing `region`; marks the forces stale when any broke.
    pub(crate) fn cut(&mut self, region: &Region, culling: bool) -> CutStats {
        if !self.reach_valid {
            // The reach must bound the current links for the culling to be exact.
            self.refresh();
        }
        let params = CutParams::new(region, culling);
        let stats = cut_links::cut_links(&self.layout, region, &params, &mut self.state, &self.reach);
        if stats.links_cut > 0 {
            self.stale = true;
        }
        stats
    }
}

impl CpuEngine {
    /// What the next step reads (see [`EngineState`]). The contact grid, the responses, the
    /// start positions and the solvers' vectors are rebuilt by every step before use.
    pub(crate) fn export_state(&self) -> EngineState {
        let State { pos, vel, inv_mass: _, masks, flags } = &self.state;
        EngineState {
            pos: pos.clone(),
            vel: vel.clone(),
            masks: masks.clone(),
            flags: flags.clone(),
            labels: self.sleep_labels.clone(),
            acc: self.acc.clone(),
            reach: self.reach.clone(),
            stale: self.stale,
            reach_valid: self.reach_valid,
            clock: self.clock,
            asleep: self.asleep,
            last_moved: self.last_moved,
        }
    }

    /// Replaces what [`CpuEngine::export_state`] gives; the inverse masses stay (they follow
    /// from the scene).
    pub(crate) fn import_state(&mut self, s: &EngineState) {
        let EngineState { pos, vel, masks, flags, labels, acc, reach, stale, reach_valid, clock, asleep, last_moved } =
            s;
        self.state.pos.clone_from(pos);
        self.state.vel.clone_from(vel);
        self.state.masks.clone_from(masks);
        self.state.flags.clone_from(flags);
        self.sleep_labels.clone_from(labels);
        self.acc.clone_from(acc);
        self.reach.clone_from(reach);
        self.stale = *stale;
        self.reach_valid = *reach_valid;
        self.clock = *clock;
        self.asleep = *asleep;
        self.last_moved = *last_moved;
    }

    /// Seconds per call of each pass of an explicit step, averaged over `repeats` real steps
    /// (the passes of `crate::passes` in their order, each timed on its own, under the names
    /// of [`profile_name`]).
    pub(crate) fn profile(&mut self, repeats: u32) -> Vec<(&'static str, f64)> {
        self.refresh();
        let scheme = Scheme::of(&self.params).profiled();
        let timed: Vec<(Pass, &'static str)> = passes(scheme, self.params.contacts())
            .filter(|&pass| pass != Pass::VolumeForces || self.params.volume())
            .filter_map(|pass| Some((pass, profile_name(pass)?)))
            .collect();
        let mut out: Vec<(&'static str, f64)> = Vec::new();
        for &(_, name) in &timed {
            if !out.iter().any(|&(n, _)| n == name) {
                out.push((name, 0.0));
            }
        }
        for _ in 0..repeats {
            for &(pass, name) in &timed {
                let t = std::time::Instant::now();
                self.run(scheme, pass);
                let elapsed = t.elapsed().as_secs_f64();
                out.iter_mut().find(|(n, _)| *n == name).expect("listed above").1 += elapsed;
            }
        }
        for (_, t) in &mut out {
            *t /= repeats as f64;
        }
        out
    }
}

impl Engine for CpuEngine {
    fn step(&mut self, n: u64) -> Result<Stepped, Error> {
        let before = self.clock as u64;
        let (ran, diverged) = CpuEngine::step(self, n);
        let diverged = diverged.map(|(s, kind)| (before + s + 1, kind));
        Ok(Stepped { diverged, asleep: self.asleep, ran })
    }

    fn wake(&mut self, steps: u64) {
        CpuEngine::wake(self, steps);
    }

    fn positions(&self) -> Result<Vec<Vec3>, Error> {
        Ok(self.state.positions())
    }

    fn velocities(&self) -> Result<Vec<Vec3>, Error> {
        Ok(self.state.velocities())
    }

    fn set_motion(&mut self, positions: &[Vec3], velocities: &[Vec3]) -> Result<(), Error> {
        self.state.set_positions(positions);
        self.state.set_velocities(velocities);
        self.stale = true;
        self.reach_valid = false;
        Ok(())
    }

    fn masks(&self) -> &[u32] {
        &self.state.masks
    }

    fn flags(&self) -> &[u32] {
        &self.state.flags
    }

    fn set_flags(&mut self, particle: usize, flags: u32) {
        self.state.flags[particle] = flags;
    }

    fn deactivate(&mut self, particles: &[usize]) -> Result<(), Error> {
        for &i in particles {
            self.state.flags[i] &= !flags::ACTIVE;
            self.state.masks[i] = 0;
        }
        self.stale = true;
        self.reach_valid = false;
        Ok(())
    }

    fn cut(&mut self, region: &Region, culling: bool) -> Result<CutStats, Error> {
        Ok(CpuEngine::cut(self, region, culling))
    }

    fn label_pieces(&mut self) -> Result<(), Error> {
        self.sleep_labels = label_pieces::label_pieces(&self.layout, &self.state);
        Ok(())
    }

    fn labels(&self) -> &[u32] {
        &self.sleep_labels
    }

    fn set_external_forces(&mut self, forces: &[ExternalForce]) {
        self.external = forces.to_vec();
        self.stale = true; // the next step's accelerations include the user forces
    }

    fn pick(&self, ray: &Ray, radius: f32) -> Result<Option<Hit>, Error> {
        let found = pick_nearest::pick_nearest(&self.state, ray, radius);
        Ok(found.map(|(particle, distance)| Hit { particle, distance }))
    }

    fn contacts(&self) -> Result<ContactReport, Error> {
        let s = self.contact_stats;
        Ok(ContactReport { pairs: s.pairs, max_penetration: s.max_penetration })
    }

    fn contact_counts(&self) -> Result<Vec<u32>, Error> {
        Ok(CpuEngine::contact_counts(self))
    }

    fn solver_report(&self) -> Result<Option<SolverReport>, Error> {
        Ok(self.implicit.as_ref().map(|x| SolverReport::from_cg(x.cg.iterations, x.cg.rr, x.cg.rr0)))
    }

    fn profile(&mut self, repeats: u32) -> Result<Vec<(&'static str, f64)>, Error> {
        Ok(CpuEngine::profile(self, repeats))
    }

    fn export_state(&self) -> Result<EngineState, Error> {
        Ok(CpuEngine::export_state(self))
    }

    fn import_state(&mut self, state: &EngineState) -> Result<(), Error> {
        CpuEngine::import_state(self, state);
        Ok(())
    }

    fn bytes_per_particle(&self) -> u64 {
        CpuEngine::bytes_per_particle(self)
    }

    fn traffic_per_particle_step(&self) -> Option<u64> {
        self.traffic_per_particle()
    }
}

/// The name the CPU profile times a pass under: its kernel's, except that the grid's build is
/// "grid", the contacts applied count with "collide_particles" and the user forces with
/// "spring_forces" (one group each, as the CPU profile always reported them); `None` for the
/// sleep clock, which is bookkeeping of 32 bins and not timed.
fn profile_name(pass: Pass) -> Option<&'static str> {
    Some(match pass {
        Pass::AdvanceClock => return None,
        Pass::Integrate => "integrate",
        Pass::XpbdPredict => "xpbd_predict",
        Pass::XpbdProject => "xpbd_project",
        Pass::XpbdFinish => "xpbd_finish",
        Pass::ImplicitRhs => "implicit_rhs",
        Pass::ConjugateGradient => "conjugate_gradient",
        Pass::ImplicitFinish => "implicit_finish",
        Pass::CollideWalls => "collide_walls",
        Pass::BuildGrid => "grid",
        Pass::CollideParticles | Pass::ApplyContacts => "collide_particles",
        Pass::SpringForces | Pass::ExternalForces => "spring_forces",
        Pass::VolumeForces => "volume_forces",
        Pass::Kick => "kick",
    })
}
