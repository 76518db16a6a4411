//! Snapshots of a running simulation and simulations resumed from them: the facade's part
//! (step count, verdict, user forces, pick radius, pieces, sleeping bins) and the engine's
//! ([`crate::engine::Engine::export_state`]), so a resumed run continues bit for bit.

use super::{Simulation, SimulationBuilder, Surfaces, UserForce};
use crate::backend::Backend;
use crate::error::Error;
use crate::report::EngineKind;
use crate::snapshot::Snapshot;
use crate::state::State;
use crate::uniforms::KernelParams;

impl Simulation {
    /// Everything needed to continue exactly from here (see [`Snapshot`]); on the GPU engine
    /// this reads the state back. Its [`Snapshot::blades`] start empty.
    pub fn snapshot(&self) -> Result<Snapshot, Error> {
        // Every field named, so that a field added to the facade is a decision about snapshots.
        let Simulation {
            scene,
            layout: _,
            params: _,
            engine,
            choice: _,
            // Work this process did (a measurement), not state the next step reads.
            computed: _,
            // Where this run steps, not what: a snapshot resumes at any rank count.
            cluster: _,
            steps,
            diverged,
            external,
            pick_radius,
            piece_count,
            asleep,
            surfaces:
                Surfaces {
                    per_body: surfaces,
                    slits,
                    // Found from the surfaces.
                    closed: _,
                    // Which uploaded copy a renderer has: per process, not state.
                    revision: _,
                    // A measurement.
                    last_update: _,
                },
        } = self;
        Ok(Snapshot {
            blades: Vec::new(),
            scene: scene.clone(),
            steps: *steps,
            diverged: *diverged,
            pick_radius: *pick_radius,
            piece_count: *piece_count,
            asleep: *asleep,
            user_forces: external.iter().map(|(&i, f)| f.to_entry(i)).collect(),
            engine: engine.export_state()?,
            surfaces: surfaces.clone(),
            slits: slits.clone(),
        })
    }

    /// A simulation that continues from `snapshot` on `backend` (as [`SimulationBuilder::resume`]).
    pub fn from_snapshot(snapshot: &Snapshot, backend: Backend) -> Result<Self, Error> {
        Self::builder().backend(backend).resume(snapshot)
    }

    /// Replaces the whole simulation — scene, particle count, state, clock, user forces — by
    /// the one `snapshot` holds, on the engine (and device) this one runs on. On failure this
    /// simulation stays as it was.
    pub fn restore(&mut self, snapshot: &Snapshot) -> Result<(), Error> {
        let options = match self.choice.engine {
            EngineKind::Cpu => Self::builder().backend(Backend::Cpu),
            EngineKind::Gpu => self.same_device(),
        }
        .cluster(self.cluster.clone());
        let mut restored = options.resume(snapshot)?;
        restored.choice = self.choice.clone();
        *self = restored;
        Ok(())
    }

    /// A builder for this simulation's GPU device.
    #[cfg(feature = "gpu")]
    fn same_device(&self) -> SimulationBuilder {
        match self.gpu_context() {
            Some(ctx) => Self::builder().context(ctx.clone()),
            None => Self::builder().backend(Backend::Gpu),
        }
    }

    #[cfg(not(feature = "gpu"))]
    fn same_device(&self) -> SimulationBuilder {
        Self::builder().backend(Backend::Gpu)
    }
}

impl SimulationBuilder {
    /// Opens the engine this builder asks for on the state `snapshot` holds: the next step is
    /// the one the snapshotted simulation would have taken. The scene comes from the snapshot
    /// as it was (its dt is not chosen again).
    pub fn resume(self, snapshot: &Snapshot) -> Result<Simulation, Error> {
        snapshot.check("<snapshot in memory>")?;
        let scene = snapshot.scene.clone();
        let layout = scene.layout()?;
        crate::memory::check_host_memory(layout.len() as u64)?;
        let params = KernelParams::new(&scene, &layout);
        let s = &snapshot.engine;
        let mut state = State::from_scene(&scene, &layout);
        // A file of format 2 carries no surfaces: they are made anew, uncut, from the rest positions.
        let surfaces = if snapshot.surfaces.is_empty() {
            super::surfaces::surfaces_of(&scene, &layout, &state.positions())?
        } else {
            snapshot.surfaces.clone()
        };
        state.pos.clone_from(&s.pos);
        state.vel.clone_from(&s.vel);
        state.masks.clone_from(&s.masks);
        state.flags.clone_from(&s.flags);
        let (engine, choice) = self.open(&scene, &layout, params, state)?;
        let mut sim = Simulation::from_parts(scene, layout, params, engine, choice, surfaces);
        sim.cluster = self.cluster_of();
        sim.steps = snapshot.steps;
        sim.diverged = snapshot.diverged;
        sim.pick_radius = snapshot.pick_radius;
        sim.piece_count = snapshot.piece_count;
        sim.asleep = snapshot.asleep;
        // A file of format 3 or older carries no slit in progress.
        if !snapshot.slits.is_empty() {
            sim.surfaces.slits.clone_from(&snapshot.slits);
        }
        sim.external = snapshot.user_forces.iter().map(UserForce::from_entry).collect();
        // The user forces first (the engines mark their forces stale on it), then the engine
        // state, whose staleness is the snapshot's.
        let list = sim.external_list();
        sim.engine.set_external_forces(&list);
        sim.engine.import_state(&snapshot.engine)?;
        Ok(sim)
    }
}

#[cfg(test)]
mod tests {
    use crate::{Backend, BodyDesc, Scene, Simulation, Snapshot};

    /// `snapshot`'s file as a file of `version` written it: without the last bytes, `dropped`
    /// (the parts that version lacks: an empty `Vec` is one byte, 0; a `Vec` of one `None` two,
    /// 1 and 0).
    fn older(snapshot: &Snapshot, dropped: &[u8], version: u32) -> Vec<u8> {
        let bytes = snapshot.to_bytes().unwrap();
        // The header (docs/snapshots.md): 8 bytes of magic, the version (u32), the body's length
        // (u64) and its CRC-32.
        const HEADER: usize = 24;
        let body = &bytes[HEADER..bytes.len() - dropped.len()];
        assert_eq!(&bytes[bytes.len() - dropped.len()..], dropped, "the dropped parts");
        let mut old = bytes[..8].to_vec();
        old.extend_from_slice(&version.to_le_bytes());
        old.extend_from_slice(&(body.len() as u64).to_le_bytes());
        old.extend_from_slice(&crc32fast::hash(body).to_le_bytes());
        old.extend_from_slice(body);
        old
    }

    /// A version-2 file is a version-6 one without the surfaces, slits and their points after
    /// the record: it reads, with no surfaces, and the simulation makes them anew from the scene.
    #[test]
    fn a_version_2_file_reads_without_surfaces() {
        let scene = Scene::new(BodyDesc::cuboid([0.2; 3], 0.1).unwrap());
        let sim = Simulation::new(&scene, Backend::Cpu).unwrap();
        let mut snapshot = sim.snapshot().unwrap();
        assert_eq!((snapshot.surfaces.len(), snapshot.slits.len()), (1, 1));
        snapshot.surfaces.clear();
        snapshot.slits.clear();
        let read = Snapshot::from_bytes(&older(&snapshot, &[0, 0, 0, 0], 2)).unwrap();
        assert!(read.surfaces.is_empty());
        let resumed = Simulation::from_snapshot(&read, Backend::Cpu).unwrap();
        assert_eq!(resumed.surfaces(), sim.surfaces(), "made anew from the scene");
    }

    /// A version-3 file is a version-6 one without the slits in progress and their points: it
    /// reads, with its surfaces and no slit.
    #[test]
    fn a_version_3_file_reads_without_slits() {
        let scene = Scene::new(BodyDesc::cuboid([0.2; 3], 0.1).unwrap());
        let sim = Simulation::new(&scene, Backend::Cpu).unwrap();
        let mut snapshot = sim.snapshot().unwrap();
        snapshot.slits.clear();
        let read = Snapshot::from_bytes(&older(&snapshot, &[0, 0, 0], 3)).unwrap();
        assert!(read.slits.is_empty());
        assert_eq!(read.surfaces, snapshot.surfaces);
        let resumed = Simulation::from_snapshot(&read, Backend::Cpu).unwrap();
        assert_eq!(resumed.surfaces.slits, vec![None]);
    }

    /// A version-4 file is a version-6 one without the slits' new points and decisions: it reads with its
    /// slit in progress, which the blade continues, binding the slit's points anew, to the same
    /// closed surface (by position) as an uninterrupted blade.
    #[test]
    fn a_version_4_file_reads_and_its_blade_continues_the_slit() {
        use crate::blade::{Blade, CutMode};
        use glam::Vec3;
        let body = BodyDesc::cuboid([0.5; 3], 0.1).unwrap().with_origin(Vec3::ONE);
        let mut scene = Scene::new(body);
        scene.forces.gravity = Vec3::ZERO;
        let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
        let mut blade =
            Blade::new(Vec3::new(0.1, 1.27, 0.9), Vec3::new(3.9, 1.27, 0.9), Vec3::new(0.1, 1.27, 0.5), 0.4).unwrap();
        blade.set_step(0.05).unwrap();
        for _ in 0..4 {
            sim.advance_blade(&mut blade, CutMode::Swept).unwrap();
        }
        let mut snapshot = sim.snapshot().unwrap();
        assert!(snapshot.slits[0].as_ref().is_some_and(|s| s.points.is_some()), "a slit in progress");
        // Each written as one `None`: two bytes.
        let slit = snapshot.slits[0].as_mut().unwrap();
        (slit.points, slit.decided) = (None, None);
        let read = Snapshot::from_bytes(&older(&snapshot, &[1, 0, 1, 0], 4)).unwrap();
        assert_eq!(read.slits, snapshot.slits);
        // A version-5 file has the points but not the decisions.
        let mut v5 = sim.snapshot().unwrap();
        v5.slits[0].as_mut().unwrap().decided = None;
        assert_eq!(Snapshot::from_bytes(&older(&v5, &[1, 0], 5)).unwrap().slits, v5.slits);
        let mut back = Simulation::from_snapshot(&read, Backend::Cpu).unwrap();
        let mut again = blade;
        for _ in 0..3 {
            sim.advance_blade(&mut blade, CutMode::Swept).unwrap();
            back.advance_blade(&mut again, CutMode::Swept).unwrap();
        }
        let (x, y) = (sim.positions().unwrap(), back.positions().unwrap());
        let (a, b) = (sim.surfaces()[0].mesh(&x), back.surfaces()[0].mesh(&y));
        assert_eq!(a.triangles, b.triangles);
        let far = a.vertices.iter().zip(&b.vertices).map(|(p, q)| p.distance(*q)).fold(0.0f32, f32::max);
        assert!(far < 1e-5, "a vertex is {far} m from where the uninterrupted blade put it");
        crate::surface::check_closed(&b, "restored surface").unwrap();
    }

    /// What a blade's step keeps from the one before (bindings of vertices and of new points,
    /// found by where they come from) puts every vertex where binding it afresh would: a blade
    /// narrower than a mesh sphere stabbed in step by step (window corners and the slit's tip
    /// inside the body, moving with the blade), each step against a copy that forgot the
    /// slit's points (a version-4 restore) and so binds them anew.
    #[test]
    fn a_blades_kept_bindings_put_the_surface_where_fresh_ones_do() {
        use crate::blade::{Blade, CutMode};
        use crate::mesh::TriMesh;
        use glam::Vec3;
        let p = 0.05;
        let sphere = TriMesh::uv_sphere(0.4, 24, 48);
        let body = BodyDesc::from_mesh(&sphere, "sphere", 1.0, p).unwrap().with_origin(Vec3::splat(1.0));
        let mut scene = Scene::new(body);
        scene.forces.gravity = Vec3::ZERO;
        let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
        let (min, max) = sim.surfaces()[0].mesh(&sim.positions().unwrap()).bounds();
        let centre = (min + max) / 2.0;
        // Edge along x, 0.2 m wide, entering from +z and moving towards −z, off the centre.
        let (a, b) = (centre + Vec3::new(-0.1, 0.013, 0.45), centre + Vec3::new(0.1, 0.013, 0.45));
        let mut blade = Blade::new(a, b, a + Vec3::Z, 0.3).unwrap();
        blade.set_step(0.07).unwrap();
        for step in 1..=8 {
            let mut snapshot = sim.snapshot().unwrap();
            snapshot.slits.iter_mut().flatten().for_each(|s| s.points = None);
            let mut fresh = Simulation::from_snapshot(&snapshot, Backend::Cpu).unwrap();
            let mut again = blade;
            let cut = sim.advance_blade(&mut blade, CutMode::Swept).unwrap();
            fresh.advance_blade(&mut again, CutMode::Swept).unwrap();
            assert!(step < 3 || cut.links_cut > 0, "step {step} is inside the sphere");
            let x = sim.positions().unwrap();
            let (kept, anew) = (sim.surfaces()[0].mesh(&x), fresh.surfaces()[0].mesh(&x));
            assert_eq!(kept.triangles, anew.triangles, "step {step}");
            let far = kept.vertices.iter().zip(&anew.vertices).map(|(p, q)| p.distance(*q)).fold(0.0f32, f32::max);
            assert!(far < 1e-4 * p, "step {step}: a vertex is {far} m from where a fresh binding puts it");
            crate::surface::check_closed(&kept, "kept").unwrap();
        }
        assert!(sim.surfaces()[0].cut.contains(&true), "the slit has faces");
    }
}
