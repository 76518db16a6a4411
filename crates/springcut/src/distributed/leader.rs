//! A program whose calls only rank 0 makes (the desktop app: its frames, clicks and panels
//! happen on rank 0 alone) leads the other ranks: [`LeaderEngine`] sends every engine call that
//! talks to the other ranks or changes the state to all of them first, and each of them,
//! waiting in [`serve`], makes the same call on its own [`DistributedEngine`]. The calls then
//! meet in the same collectives in the same order, as when every rank runs the same program.

use std::collections::BTreeMap;
use std::sync::Arc;

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::blade::Region;
use crate::engine::{Diagnostics, Engine, Stepped};
use crate::error::Error;
use crate::geometry::Ray;
use crate::lattice::Layout;
use crate::report::{ContactReport, DistributionReport, Hit, SolverReport};
use crate::scene::Scene;
use crate::snapshot::EngineState;
use crate::state::State;
use crate::uniforms::{CutStats, ExternalForce, KernelParams};

use super::comm::Communicator;
use super::engine::DistributedEngine;

/// One engine call, as the leader sends it. `id` names the engine: the app builds the next
/// simulation before it drops the last, so two may be open at once.
#[derive(Serialize, Deserialize)]
enum Call {
    Open {
        id: u64,
        scene: Vec<u8>,
        motion: Vec<[f32; 6]>,
        masks: Vec<u32>,
        flags: Vec<u32>,
        exchange: Option<u32>,
    },
    Close {
        id: u64,
    },
    Step {
        id: u64,
        n: u64,
    },
    Wake {
        id: u64,
        steps: u64,
    },
    Positions {
        id: u64,
    },
    Velocities {
        id: u64,
    },
    SetMotion {
        id: u64,
        motion: Vec<[f32; 6]>,
    },
    SetFlags {
        id: u64,
        particle: u64,
        flags: u32,
    },
    Deactivate {
        id: u64,
        particles: Vec<u64>,
    },
    ExportState {
        id: u64,
    },
    ImportState {
        id: u64,
        state: Box<EngineState>,
    },
    Cut {
        id: u64,
        region: [f32; 14],
        culling: bool,
    },
    LabelPieces {
        id: u64,
    },
    SetExternalForces {
        id: u64,
        forces: Vec<u32>,
    },
    Pick {
        id: u64,
        ray: [f32; 6],
        radius: f32,
    },
    /// The leader is done: every rank leaves [`serve`].
    Exit,
}

/// Sends `call` from rank 0 to every rank; on every other rank, returns the call rank 0 sent.
fn broadcast(comm: &dyn Communicator, call: Option<&Call>) -> Result<Option<Call>, Error> {
    let bad =
        |e: postcard::Error| Error::Distributed { rank: 0, message: format!("an engine call did not travel ({e})") };
    let bytes = match call {
        Some(c) => postcard::to_stdvec(c).map_err(bad)?,
        None => Vec::new(),
    };
    let inbox = comm.exchange(vec![bytes; comm.size()])?;
    if comm.rank() == 0 {
        return Ok(None);
    }
    postcard::from_bytes(&inbox[0]).map(Some).map_err(bad)
}

fn motion_of(positions: &[Vec3], velocities: &[Vec3]) -> Vec<[f32; 6]> {
    positions.iter().zip(velocities).map(|(x, v)| [x.x, x.y, x.z, v.x, v.y, v.z]).collect()
}

fn split_motion(motion: &[[f32; 6]]) -> (Vec<Vec3>, Vec<Vec3>) {
    motion.iter().map(|m| (Vec3::new(m[0], m[1], m[2]), Vec3::new(m[3], m[4], m[5]))).unzip()
}

fn region_words(r: &Region) -> [f32; 14] {
    let [o, e, a, n] = [r.origin, r.edge, r.along, r.normal].map(|v| v.to_array());
    [o[0], o[1], o[2], e[0], e[1], e[2], a[0], a[1], a[2], n[0], n[1], n[2], r.length, r.depth]
}

fn region_of(w: &[f32; 14]) -> Region {
    let v = |i: usize| Vec3::new(w[i], w[i + 1], w[i + 2]);
    Region { origin: v(0), edge: v(3), along: v(6), normal: v(9), length: w[12], depth: w[13] }
}

/// Rank 0's engine of a led run: the calls go to every rank, then to its own share.
pub(crate) struct LeaderEngine {
    comm: Arc<dyn Communicator>,
    id: u64,
    inner: DistributedEngine,
}

impl LeaderEngine {
    /// Tells every rank to open its share of `scene` from `state`, then opens rank 0's.
    pub(crate) fn open(
        scene: &Scene,
        layout: &Layout,
        params: KernelParams,
        state: State,
        comm: Arc<dyn Communicator>,
        exchange: Option<u32>,
    ) -> Result<Self, Error> {
        static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let id = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let call = Call::Open {
            id,
            scene: crate::snapshot::scene_bytes(scene)?,
            motion: motion_of(&state.positions(), &state.velocities()),
            masks: state.masks.clone(),
            flags: state.flags.clone(),
            exchange,
        };
        broadcast(&*comm, Some(&call))?;
        let inner = DistributedEngine::new(scene, layout, params, state, comm.clone(), exchange)?;
        Ok(Self { comm, id, inner })
    }

    fn send(&self, call: Call) -> Result<(), Error> {
        broadcast(&*self.comm, Some(&call)).map(|_| ())
    }
}

impl Drop for LeaderEngine {
    fn drop(&mut self) {
        // A rank that is gone already has nothing to close.
        self.send(Call::Close { id: self.id }).ok();
    }
}

/// Ends [`serve`] on every other rank: the leader's program is done.
pub fn release(comm: &dyn Communicator) -> Result<(), Error> {
    broadcast(comm, Some(&Call::Exit)).map(|_| ())
}

/// A rank other than 0 of a led run: makes rank 0's engine calls on its own shares until rank 0
/// calls [`release`] (or a call fails: the error is returned, and the caller should end the run).
pub fn serve(comm: Arc<dyn Communicator>) -> Result<(), Error> {
    let mut engines: BTreeMap<u64, DistributedEngine> = BTreeMap::new();
    let unknown =
        |id: u64| Error::Distributed { rank: 0, message: format!("rank 0 called engine {id}, which is not open") };
    loop {
        let Some(call) = broadcast(&*comm, None)? else { return Ok(()) };
        let id = match &call {
            Call::Open { id, .. } | Call::Close { id } => *id,
            Call::Step { id, .. }
            | Call::Wake { id, .. }
            | Call::Positions { id }
            | Call::Velocities { id }
            | Call::SetMotion { id, .. }
            | Call::SetFlags { id, .. }
            | Call::Deactivate { id, .. }
            | Call::ExportState { id }
            | Call::ImportState { id, .. }
            | Call::Cut { id, .. }
            | Call::LabelPieces { id }
            | Call::SetExternalForces { id, .. }
            | Call::Pick { id, .. } => *id,
            Call::Exit => return Ok(()),
        };
        if let Call::Open { scene, motion, masks, flags, exchange, .. } = call {
            let scene = crate::snapshot::scene_from_bytes(&scene)?;
            let layout = scene.layout()?;
            let params = KernelParams::new(&scene, &layout);
            let mut state = State::from_scene(&scene, &layout);
            let (x, v) = split_motion(&motion);
            for (i, (x, v)) in x.iter().zip(&v).enumerate() {
                for a in 0..3 {
                    state.pos[a][i] = x[a];
                    state.vel[a][i] = v[a];
                }
            }
            (state.masks, state.flags) = (masks, flags);
            // A refusal (an integrator not distributed, too many ranks) is rank 0's too, which
            // reports it: this rank goes on serving.
            if let Ok(e) = DistributedEngine::new(&scene, &layout, params, state, comm.clone(), exchange) {
                engines.insert(id, e);
            }
            continue;
        }
        if let Call::Close { id } = call {
            engines.remove(&id);
            continue;
        }
        let e = engines.get_mut(&id).ok_or_else(|| unknown(id))?;
        // An engine call's error is rank 0's as well (every rank computes the same), which
        // reports it; a rank that stopped answering ends the run through MPI.
        let _ = serve_call(e, call);
    }
}

/// Makes one of rank 0's calls on this rank's engine.
fn serve_call(e: &mut DistributedEngine, call: Call) -> Result<(), Error> {
    {
        match call {
            Call::Step { n, .. } => {
                e.step(n)?;
            }
            Call::Wake { steps, .. } => e.wake(steps),
            Call::Positions { .. } => {
                e.positions()?;
            }
            Call::Velocities { .. } => {
                e.velocities()?;
            }
            Call::SetMotion { motion, .. } => {
                let (x, v) = split_motion(&motion);
                e.set_motion(&x, &v)?
            }
            Call::SetFlags { particle, flags, .. } => e.set_flags(particle as usize, flags),
            Call::Deactivate { particles, .. } => {
                e.deactivate(&particles.iter().map(|&i| i as usize).collect::<Vec<_>>())?
            }
            Call::ExportState { .. } => {
                e.export_state()?;
            }
            Call::ImportState { state, .. } => e.import_state(&state)?,
            Call::Cut { region, culling, .. } => {
                e.cut(&region_of(&region), culling)?;
            }
            Call::LabelPieces { .. } => e.label_pieces()?,
            Call::SetExternalForces { forces, .. } => e.set_external_forces(&bytemuck::pod_collect_to_vec(&forces)),
            Call::Pick { ray, radius, .. } => {
                // The leader's ray as it is: `Ray::new` would normalize its direction again.
                let ray =
                    Ray { origin: Vec3::new(ray[0], ray[1], ray[2]), direction: Vec3::new(ray[3], ray[4], ray[5]) };
                e.pick(&ray, radius)?;
            }
            Call::Open { .. } | Call::Close { .. } | Call::Exit => {}
        }
    }
    Ok(())
}

impl Engine for LeaderEngine {
    fn step(&mut self, n: u64) -> Result<Stepped, Error> {
        self.send(Call::Step { id: self.id, n })?;
        self.inner.step(n)
    }

    fn wake(&mut self, steps: u64) {
        // A failed send fails the next call that talks to the ranks.
        self.send(Call::Wake { id: self.id, steps }).ok();
        self.inner.wake(steps);
    }

    fn positions(&self) -> Result<Vec<Vec3>, Error> {
        self.send(Call::Positions { id: self.id })?;
        self.inner.positions()
    }

    fn velocities(&self) -> Result<Vec<Vec3>, Error> {
        self.send(Call::Velocities { id: self.id })?;
        self.inner.velocities()
    }

    fn set_motion(&mut self, positions: &[Vec3], velocities: &[Vec3]) -> Result<(), Error> {
        self.send(Call::SetMotion { id: self.id, motion: motion_of(positions, velocities) })?;
        self.inner.set_motion(positions, velocities)
    }

    fn masks(&self) -> &[u32] {
        self.inner.masks()
    }

    fn flags(&self) -> &[u32] {
        self.inner.flags()
    }

    fn set_flags(&mut self, particle: usize, flags: u32) {
        self.send(Call::SetFlags { id: self.id, particle: particle as u64, flags }).ok();
        self.inner.set_flags(particle, flags);
    }

    fn deactivate(&mut self, particles: &[usize]) -> Result<(), Error> {
        self.send(Call::Deactivate { id: self.id, particles: particles.iter().map(|&i| i as u64).collect() })?;
        self.inner.deactivate(particles)
    }

    fn export_state(&self) -> Result<EngineState, Error> {
        self.send(Call::ExportState { id: self.id })?;
        self.inner.export_state()
    }

    fn import_state(&mut self, state: &EngineState) -> Result<(), Error> {
        self.send(Call::ImportState { id: self.id, state: Box::new(state.clone()) })?;
        self.inner.import_state(state)
    }

    fn cut(&mut self, region: &Region, culling: bool) -> Result<CutStats, Error> {
        self.send(Call::Cut { id: self.id, region: region_words(region), culling })?;
        self.inner.cut(region, culling)
    }

    fn label_pieces(&mut self) -> Result<(), Error> {
        self.send(Call::LabelPieces { id: self.id })?;
        self.inner.label_pieces()
    }

    fn labels(&self) -> &[u32] {
        self.inner.labels()
    }

    fn set_external_forces(&mut self, forces: &[ExternalForce]) {
        self.send(Call::SetExternalForces { id: self.id, forces: bytemuck::cast_slice(forces).to_vec() }).ok();
        self.inner.set_external_forces(forces);
    }

    fn pick(&self, ray: &Ray, radius: f32) -> Result<Option<Hit>, Error> {
        let words = [ray.origin, ray.direction].map(|v| v.to_array()).concat();
        self.send(Call::Pick { id: self.id, ray: words.try_into().expect("6 numbers"), radius })?;
        self.inner.pick(ray, radius)
    }

    fn distribution(&self) -> Option<DistributionReport> {
        self.inner.distribution()
    }
}

impl Diagnostics for LeaderEngine {
    fn contacts(&self) -> Result<ContactReport, Error> {
        self.inner.contacts()
    }

    fn contact_counts(&self) -> Result<Vec<u32>, Error> {
        self.inner.contact_counts()
    }

    fn solver_report(&self) -> Result<Option<SolverReport>, Error> {
        self.inner.solver_report()
    }

    fn profile(&mut self, repeats: u32) -> Result<Vec<(&'static str, f64)>, Error> {
        self.inner.profile(repeats)
    }

    fn bytes_per_particle(&self) -> u64 {
        self.inner.bytes_per_particle()
    }

    fn traffic_per_particle_step(&self) -> Option<u64> {
        self.inner.traffic_per_particle_step()
    }
}
