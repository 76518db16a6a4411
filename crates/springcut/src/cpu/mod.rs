//! The CPU engine: the reference the GPU is tested against and the engine for machines without
//! a fast adapter. One file per kernel, named and shaped like its WGSL twin.

mod collide_particles;
mod collide_walls;
mod cut_links;
mod diagnostics;
mod external_forces;
pub(crate) mod grid;
mod implicit;
mod integrate;
mod kick;
mod label_pieces;
mod pick_nearest;
mod slots;
mod spring_forces;
mod volume_forces;
mod xpbd;

pub(crate) use label_pieces::{NO_LABEL, label_pieces};
pub(crate) use pick_nearest::pick_nearest;

#[cfg(test)]
pub(crate) use collide_particles::{CONTACT_CORRECTION, CONTACT_PUSH_SPEED};
pub(crate) use collide_particles::{
    ContactStats, Contacts, Found, Response, apply_contacts, finish_contacts, search_chunks, search_contacts,
};
pub(crate) use collide_walls::{EXPLODED, NON_FINITE, Verdict};
#[cfg(test)]
pub(crate) use grid::AXIS_LINKS;
pub(crate) use grid::Grid;
#[cfg(test)]
pub(crate) use grid::ROW_RUN;
#[cfg(test)]
pub(crate) use xpbd::{
    CELL_COLOURS as XPBD_CELL_COLOURS, COLOURS as XPBD_COLOURS, LINKS as XPBD_LINKS, MULTIPLIERS as XPBD_MULTIPLIERS,
};

use rayon::prelude::*;

use glam::Vec3;

use crate::blade::Region;
use crate::engine::{Engine, Freshness, SleepClock, Stepped, recorded};
use crate::error::Error;
use crate::geometry::Ray;
use crate::lattice::Layout;
use crate::params::Integrator;
use crate::passes::{Pass, Scheme, forces, passes};
use crate::report::Hit;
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
    /// Per particle, whether it is another rank's (a distributed subdomain's halo): its motion
    /// and its watchdog are its owner's to judge. Empty: every particle is this engine's.
    pub(crate) halo: &'a [bool],
}

impl<'a> Sleep<'a> {
    pub(crate) fn new(p: &KernelParams, asleep_bins: u32, labels: &'a [u32]) -> Self {
        Self { asleep_bins, speed: p.sleep_speed, labels, halo: &[] }
    }

    /// Whether this engine judges particle `i`'s motion and numbers (not a halo particle).
    #[inline(always)]
    pub(crate) fn judges(&self, i: usize) -> bool {
        self.halo.is_empty() || !self.halo[i]
    }

    #[inline(always)]
    pub(crate) fn asleep(&self, i: usize) -> bool {
        self.asleep_bins != 0 && self.asleep_bins & sleep_bin(self.labels[i]) != 0
    }

    /// The bin bit to mark as moving for a particle of speed² `speed2` (`mark_moving` in
    /// `shaders/common/walls.wgsl`; 0 when slow enough).
    #[inline(always)]
    pub(crate) fn moving(&self, i: usize, speed2: f32) -> u32 {
        if self.speed > 0.0 && speed2 > self.speed * self.speed && self.judges(i) {
            sleep_bin(self.labels[i])
        } else {
            0
        }
    }
}

/// The CPU engine's state and scratch.
pub(crate) struct CpuEngine {
    layout: Layout,
    params: KernelParams,
    integrator: Integrator,
    /// The passes `integrator` steps by.
    scheme: Scheme,
    state: State,
    acc: spring_forces::Accelerations,
    /// How the spring pass walks the mesh bodies, planned from the layout.
    springs: spring_forces::Plan,
    /// Longest alive link per particle, for the blade's culling.
    reach: Vec<f32>,
    /// Whether the accelerations and the reach describe the state.
    fresh: Freshness,
    external: Vec<ExternalForce>,
    /// XPBD's working state, when the integrator is XPBD.
    xpbd: Option<xpbd::Xpbd>,
    /// Implicit Euler's solver, when the integrator is implicit Euler.
    implicit: Option<implicit::Implicit>,
    /// Piece labels as of the last labelling (zeros before any: one piece), for the sleep bins.
    sleep_labels: Vec<u32>,
    /// The sleep clock, `shaders/advance_clock.wgsl`'s twin.
    sleep_clock: SleepClock,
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
    /// Per particle, whether it belongs to another rank's subdomain ([`Sleep::halo`]); empty
    /// for one process.
    halo: Vec<bool>,
    /// A distributed subdomain's halo made exact after every XPBD colour (`crate::distributed`),
    /// and the first error it met (returned when the pass ends).
    colour_sync: Option<ColourSync>,
    sync_failed: Option<Error>,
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
            scheme: Scheme::of(integrator, params.iterations),
            state,
            acc: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            springs,
            reach: vec![0.0; n],
            fresh: Freshness::NEW,
            external: Vec::new(),
            xpbd: (integrator == Integrator::Xpbd).then(|| xpbd::Xpbd::new(n)),
            implicit: (integrator == Integrator::ImplicitEuler).then(|| implicit::Implicit::new(n)),
            sleep_labels,
            sleep_clock: SleepClock::NEW,
            grid: grid::Grid::default(),
            start: Vec::new(),
            contacts: collide_particles::Contacts::default(),
            contact_stats: ContactStats::default(),
            cells: Vec::new(),
            halo: Vec::new(),
            colour_sync: None,
            sync_failed: None,
        }
    }

    /// Accelerations (springs, body forces, then user forces) and reach of the current state:
    /// the end-of-step passes.
    fn refresh(&mut self) {
        for &pass in forces(self.scheme) {
            self.run(self.scheme, pass);
        }
        self.fresh.refreshed();
    }

    /// One pass of a step of `scheme`, by the twins of its kernels; returns the watchdog's
    /// verdict and the sleep bins that moved (or, for the contacts, of the sleepers that were
    /// hit).
    fn run(&mut self, scheme: Scheme, pass: Pass) -> (Verdict, u32) {
        let (p, layout) = (&self.params, &self.layout);
        let sleep = Sleep { halo: &self.halo, ..Sleep::new(p, self.sleep_clock.asleep, &self.sleep_labels) };
        const XPBD: &str = "XPBD passes run with the XPBD integrator";
        const IMPLICIT: &str = "implicit Euler's passes run with implicit Euler";
        match pass {
            Pass::AdvanceClock => {
                self.sleep_clock.advance(p.sleep_speed, p.sleep_steps, self.scheme.couples_everything())
            }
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
                        sync_colour(&mut self.colour_sync, &mut self.sync_failed, &mut self.state);
                    }
                    // The cells' volume constraints after the links, in every sweep.
                    if p.volume() {
                        for colour in 0..xpbd::CELL_COLOURS {
                            xpbd::project_cells(p, layout, &mut self.state, x, colour);
                            sync_colour(&mut self.colour_sync, &mut self.sync_failed, &mut self.state);
                        }
                    }
                    // The walls as constraints, in every sweep.
                    xpbd::walls(p, &mut self.state);
                }
            }
            Pass::XpbdFinish => xpbd::finish(p, &mut self.state, self.xpbd.as_ref().expect(XPBD)),
            Pass::ImplicitRhs => {
                let cells = if p.volume() { &self.cells[..] } else { &[] };
                implicit::implicit_rhs(
                    p,
                    layout,
                    &self.state,
                    &self.acc,
                    cells,
                    self.implicit.as_mut().expect(IMPLICIT),
                )
            }
            Pass::ConjugateGradient => {
                let x = self.implicit.as_mut().expect(IMPLICIT);
                let cells = if p.volume() { &self.cells[..] } else { &[] };
                implicit::conjugate_gradient(p, layout, &self.state, cells, x, scheme.iterations());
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
                    scheme,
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

    /// [`Engine::step`] with `hook` called in every step after the motion, before the contacts
    /// and the forces read the new positions, with the watchdog's verdict and the moving sleep
    /// bins so far; what it returns are the verdict and bins the step goes on with. With
    /// `hook_contacts` the hook resolves the contacts itself (the contact passes are skipped).
    /// A distributed subdomain exchanges its halo there (`crate::distributed`).
    pub(crate) fn step_hooked(
        &mut self,
        n: u64,
        hook_contacts: bool,
        hook: &mut StepHook<'_>,
    ) -> Result<Stepped, Error> {
        if self.fresh.stale() && n > 0 {
            self.refresh();
        }
        let before = self.sleep_clock.clock as u64;
        let contacts = self.params.contacts();
        let step = passes(self.scheme, contacts);
        let at = if contacts && hook_contacts { Pass::BuildGrid } else { forces(self.scheme)[0] };
        let skipped = |pass: Pass| {
            hook_contacts && matches!(pass, Pass::BuildGrid | Pass::CollideParticles | Pass::ApplyContacts)
        };
        for s in 0..n {
            let (mut verdict, mut moving) = (0, 0);
            for pass in step.clone() {
                if pass == at {
                    (verdict, moving) = hook(self, verdict, moving)?;
                }
                if skipped(pass) {
                    continue;
                }
                let (v, m) = self.run(self.scheme, pass);
                if let Some(e) = self.sync_failed.take() {
                    return Err(e);
                }
                verdict = verdict.max(v);
                moving |= m;
            }
            // The bins that moved (or whose sleepers were hit) stay awake for the next steps.
            self.sleep_clock.moved(moving);
            self.fresh.refreshed();
            let diverged = (verdict != 0).then_some((before + s + 1, verdict));
            if diverged.is_some() || self.sleep_clock.all_asleep() {
                return Ok(Stepped { diverged, asleep: self.sleep_clock.asleep, ran: s + 1 });
            }
        }
        Ok(Stepped { diverged: None, asleep: self.sleep_clock.asleep, ran: n })
    }

    /// The state the engine steps in place (a subdomain's halo is written into it).
    pub(crate) fn state_mut(&mut self) -> &mut State {
        &mut self.state
    }

    /// The state the engine steps.
    pub(crate) fn state(&self) -> &State {
        &self.state
    }

    /// Steps counted by the sleep clock (every step, asleep or not).
    pub(crate) fn clock(&self) -> u64 {
        self.sleep_clock.clock as u64
    }

    /// Makes a subdomain's halo exact after every XPBD colour (its corrections reach a link
    /// further each colour).
    pub(crate) fn set_colour_sync(&mut self, sync: ColourSync) {
        self.colour_sync = Some(sync);
    }

    /// Marks the particles another rank owns ([`Sleep::halo`]).
    pub(crate) fn set_halo(&mut self, halo: Vec<bool>) {
        self.halo = halo;
    }

    /// The kernels' parameters.
    pub(crate) fn params(&self) -> KernelParams {
        self.params
    }

    /// Bins asleep in the last step.
    pub(crate) fn asleep_bins(&self) -> u32 {
        self.sleep_clock.asleep
    }

    /// Start-of-step positions of the surface particles (empty unless contacts judge motion).
    pub(crate) fn start(&self) -> &[[f32; 3]] {
        &self.start
    }

    /// Replaces the piece labels (a subdomain takes the whole body's).
    pub(crate) fn set_labels(&mut self, labels: Vec<u32>) {
        self.sleep_labels = labels;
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
}

/// What a distributed subdomain runs after every XPBD colour: its halo's positions made the
/// owners'.
pub(crate) type ColourSync = Box<dyn FnMut(&mut State) -> Result<(), Error> + Send + Sync>;

/// Runs the colour sync, if any, keeping its first error.
fn sync_colour(sync: &mut Option<ColourSync>, failed: &mut Option<Error>, state: &mut State) {
    if let (Some(f), None) = (sync.as_mut(), failed.as_ref())
        && let Err(e) = f(state)
    {
        *failed = Some(e);
    }
}

/// What [`CpuEngine::step_hooked`] calls in every step: the engine, the watchdog's verdict
/// and the moving sleep bins so far; it returns the verdict and bins the step goes on with.
pub(crate) type StepHook<'a> = dyn FnMut(&mut CpuEngine, Verdict, u32) -> Result<(Verdict, u32), Error> + 'a;

impl Engine for CpuEngine {
    /// Runs up to `n` steps, stopping at the first whose state the watchdog rejected.
    ///
    /// The accelerations a step integrates with were computed at the end of the previous step
    /// (or by a refresh after the state was changed), so they and the reach always describe the
    /// current state: the passes of `crate::passes`, as on the GPU.
    ///
    /// A step in which every bin slept changed nothing but the clock and the contact report, and
    /// so would every step after it until the host wakes a bin: the call ends there, as the
    /// facade skips the calls after it (and the GPU engine records no step past it), so `n`
    /// single steps and one `step(n)` leave the same state, clock included.
    fn step(&mut self, n: u64) -> Result<Stepped, Error> {
        self.step_hooked(n, false, &mut |_, verdict, moving| Ok((verdict, moving)))
    }

    fn wake(&mut self, steps: u64) {
        self.sleep_clock = SleepClock::woken(steps);
        self.fresh.forces_changed();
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
        self.fresh.state_replaced();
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
        self.fresh.state_replaced();
        Ok(())
    }

    /// What the next step reads (see [`EngineState`]). The contact grid, the responses, the
    /// start positions and the solvers' vectors are rebuilt by every step before use.
    fn export_state(&self) -> Result<EngineState, Error> {
        let State { pos, vel, inv_mass: _, masks, flags } = &self.state;
        Ok(EngineState {
            pos: pos.clone(),
            vel: vel.clone(),
            masks: masks.clone(),
            flags: flags.clone(),
            labels: self.sleep_labels.clone(),
            acc: self.acc.clone(),
            reach: self.reach.clone(),
            ..recorded(self.fresh, self.sleep_clock)
        })
    }

    /// Replaces what [`Engine::export_state`] gives; the inverse masses stay (they follow from
    /// the scene).
    fn import_state(&mut self, s: &EngineState) -> Result<(), Error> {
        self.state.pos.clone_from(&s.pos);
        self.state.vel.clone_from(&s.vel);
        self.state.masks.clone_from(&s.masks);
        self.state.flags.clone_from(&s.flags);
        self.sleep_labels.clone_from(&s.labels);
        self.acc.clone_from(&s.acc);
        self.reach.clone_from(&s.reach);
        self.fresh = Freshness::of(s);
        self.sleep_clock = SleepClock::of(s);
        Ok(())
    }

    /// Breaks the links crossing `region`; marks the forces stale when any broke.
    fn cut(&mut self, region: &Region, culling: bool) -> Result<CutStats, Error> {
        if !self.fresh.reach_valid() {
            // The reach must bound the current links for the culling to be exact.
            self.refresh();
        }
        let params = CutParams::new(region, culling);
        let stats = cut_links::cut_links(&self.layout, region, &params, &mut self.state, &self.reach);
        if stats.links_cut > 0 {
            self.fresh.forces_changed();
        }
        Ok(stats)
    }

    fn label_pieces(&mut self) -> Result<(), Error> {
        self.sleep_labels = label_pieces::label_pieces(&self.layout, &self.state.masks, &self.state.flags);
        Ok(())
    }

    fn labels(&self) -> &[u32] {
        &self.sleep_labels
    }

    fn set_external_forces(&mut self, forces: &[ExternalForce]) {
        self.external = forces.to_vec();
        self.fresh.forces_changed(); // the next step's accelerations include the user forces
    }

    fn pick(&self, ray: &Ray, radius: f32) -> Result<Option<Hit>, Error> {
        let found = pick_nearest::pick_nearest(&self.state, ray, radius);
        Ok(found.map(|(particle, distance)| Hit { particle, distance }))
    }
}
