//! [`Snapshot`]: everything a simulation needs to continue exactly where it was — the scene,
//! the state both engines step, the facade's clock and user forces — and the caller's blades.
//! `record.rs` is its serde form, `file.rs` the file around it (magic, version, length,
//! checksum; written atomically). What it holds and the guarantees per engine:
//! `docs/snapshots.md`.

mod file;
mod record;

pub(crate) use record::{scene_bytes, scene_from_bytes};

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::blade::Blade;
use crate::error::{Error, SnapshotFault};
use crate::scene::Scene;

/// The state a simulation continues from, as taken by [`crate::Simulation::snapshot`] and
/// restored by [`crate::Simulation::restore`] or [`crate::SimulationBuilder::resume`]; written
/// to and read from files by [`Snapshot::write_to`] and [`Snapshot::read_from`].
///
/// ```
/// use springcut::{Backend, Scene, Simulation, Snapshot};
///
/// let scene = Scene::from_toml_str("[[body]]\nsize = [0.2, 0.2, 0.2]\nspacing = 0.1\norigin = [1, 1, 1]")?;
/// let mut sim = Simulation::new(&scene, Backend::Cpu)?;
/// sim.step(10)?;
/// let snapshot = sim.snapshot()?;
/// sim.step(10)?;
/// let mut again = Simulation::from_snapshot(&Snapshot::from_bytes(&snapshot.to_bytes()?)?, Backend::Cpu)?;
/// again.step(10)?;
/// assert_eq!(again.positions()?, sim.positions()?);
/// # Ok::<(), springcut::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct Snapshot {
    /// Blades with their current positions and steps. The simulation neither reads nor moves
    /// them: a caller that keeps blades (the app, the cut experiment) fills this before saving
    /// and takes them back after loading. Empty in a fresh snapshot.
    pub blades: Vec<Blade>,
    pub(crate) scene: Scene,
    pub(crate) steps: u64,
    pub(crate) diverged: Option<(u64, u32)>,
    pub(crate) pick_radius: f32,
    pub(crate) piece_count: usize,
    pub(crate) asleep: u32,
    pub(crate) user_forces: Vec<UserForceEntry>,
    pub(crate) engine: EngineState,
    /// Each body's surface as it was (cut faces and bindings); empty in a file of format
    /// version 2, whose surfaces are made anew, uncut, from the scene.
    pub(crate) surfaces: Vec<crate::surface::embedded::Surface>,
    /// Each body's slit in progress (a blade's cut it may continue), if any; empty in a file
    /// of format version 3 or older, whose blades start slits of their own.
    pub(crate) slits: Vec<Option<crate::surface::slit::OpenSlit>>,
}

/// The user forces on one particle (`Simulation`'s per-particle entry), as a snapshot keeps
/// them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(crate) struct UserForceEntry {
    pub(crate) particle: u32,
    pub(crate) force: [f32; 3],
    pub(crate) target: [f32; 3],
    pub(crate) stiffness: f32,
}

/// What an engine's next step reads, in the same form on both engines ([`crate::engine::Engine`]'s
/// `export_state` / `import_state`): the particle state, the accelerations and reach the last
/// step left (the next one integrates with them, and sleeping pieces keep theirs), the piece
/// labels (which are also the sleep bins) and the sleep clock. XPBD's and implicit Euler's
/// working vectors start from zero at every step, so nothing of theirs is kept.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct EngineState {
    pub(crate) pos: [Vec<f32>; 3],
    pub(crate) vel: [Vec<f32>; 3],
    pub(crate) masks: Vec<u32>,
    pub(crate) flags: Vec<u32>,
    pub(crate) labels: Vec<u32>,
    pub(crate) acc: [Vec<f32>; 3],
    pub(crate) reach: Vec<f32>,
    /// The accelerations no longer describe the state: the next step recomputes them first.
    pub(crate) stale: bool,
    /// The reach bounds the current links (the blade's culling may trust it).
    pub(crate) reach_valid: bool,
    /// The sleep clock: steps the engine counted, bins asleep in the last step, each bin's last
    /// step with motion.
    pub(crate) clock: u32,
    pub(crate) asleep: u32,
    pub(crate) last_moved: [u32; 32],
}

impl EngineState {
    /// The first non-finite number in the particle state, as `field: particle i's axis is NaN`
    /// (`None` where all are finite).
    pub(crate) fn non_finite(&self) -> Option<String> {
        let fields = [("positions", &self.pos), ("velocities", &self.vel), ("accelerations", &self.acc)];
        for (name, axes) in fields {
            for (axis, values) in ["x", "y", "z"].iter().zip(axes) {
                if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                    return Some(format!("its {name} are not finite: particle {i}'s {axis} is {}", values[i]));
                }
            }
        }
        let i = self.reach.iter().position(|v| !v.is_finite())?;
        Some(format!("its reach is not finite: particle {i}'s is {}", self.reach[i]))
    }

    /// Particles it holds (the length every array must have).
    pub(crate) fn len(&self) -> usize {
        self.masks.len()
    }

    /// Whether every per-particle array has `n` entries.
    pub(crate) fn has_len(&self, n: usize) -> bool {
        let per_axis = |a: &[Vec<f32>; 3]| a.iter().all(|v| v.len() == n);
        per_axis(&self.pos)
            && per_axis(&self.vel)
            && per_axis(&self.acc)
            && self.masks.len() == n
            && self.flags.len() == n
            && self.labels.len() == n
            && self.reach.len() == n
    }
}

impl Snapshot {
    /// The version of the file format this build writes; it reads this one (and will keep
    /// reading the older ones when a later version adds fields).
    pub const FORMAT_VERSION: u32 = file::FORMAT_VERSION;

    /// The scene (with `dt = "auto"` resolved to the dt in use).
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Steps taken when it was taken.
    pub fn steps_taken(&self) -> u64 {
        self.steps
    }

    /// Simulated time in seconds.
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.scene.sim.dt as f64
    }

    /// Number of particles.
    pub fn particle_count(&self) -> usize {
        self.engine.len()
    }

    /// Positions of every particle.
    pub fn positions(&self) -> Vec<Vec3> {
        let [x, y, z] = &self.engine.pos;
        (0..self.particle_count()).map(|i| Vec3::new(x[i], y[i], z[i])).collect()
    }

    /// Velocities of every particle.
    pub fn velocities(&self) -> Vec<Vec3> {
        let [x, y, z] = &self.engine.vel;
        (0..self.particle_count()).map(|i| Vec3::new(x[i], y[i], z[i])).collect()
    }

    /// The alive mask of every particle.
    pub fn alive_masks(&self) -> &[u32] {
        &self.engine.masks
    }

    /// The piece label of every particle.
    pub fn labels(&self) -> &[u32] {
        &self.engine.labels
    }

    /// Whether the simulation had diverged (it then refuses to step after a restore too).
    pub fn diverged(&self) -> bool {
        self.diverged.is_some()
    }

    /// Whether every position, velocity, acceleration, reach and user force is finite (a
    /// state to continue from; the app keeps and autosaves no other).
    pub fn is_finite(&self) -> bool {
        self.engine.non_finite().is_none() && self.non_finite_force().is_none()
    }

    /// The first user force with a non-finite number, said as a snapshot error says it.
    fn non_finite_force(&self) -> Option<String> {
        self.user_forces
            .iter()
            .find(|f| !(f.force.iter().chain(&f.target).all(|v| v.is_finite()) && f.stiffness.is_finite()))
            .map(|f| format!("the user force on particle {} holds a non-finite number", f.particle))
    }

    /// The snapshot as the bytes of a snapshot file.
    pub fn to_bytes(&self) -> Result<Vec<u8>, Error> {
        file::encode(self)
    }

    /// A snapshot from the bytes of a snapshot file; errors name the source `<bytes>`.
    pub fn from_bytes(bytes: &[u8]) -> Result<Snapshot, Error> {
        file::decode(bytes, "<bytes>")
    }

    /// Writes the snapshot to `path` atomically: into a temporary file beside it, flushed,
    /// then renamed over `path`, so a crash leaves either the old file or the new one.
    pub fn write_to(&self, path: impl AsRef<std::path::Path>) -> Result<(), Error> {
        file::write(self, path.as_ref())
    }

    /// Checks that [`Snapshot::write_to`] could write `path` (its directory exists, it is not
    /// a directory), for callers that save after long work.
    pub fn check_destination(path: impl AsRef<std::path::Path>) -> Result<(), Error> {
        file::check_destination(path.as_ref())
    }

    /// Reads a snapshot file; a missing, empty, foreign, truncated, corrupted or
    /// other-version file is an [`Error::Snapshot`] naming the path, the fault and the fix.
    pub fn read_from(path: impl AsRef<std::path::Path>) -> Result<Snapshot, Error> {
        file::read(path.as_ref())
    }

    /// Checks that the parts agree with each other and with the scene: the per-particle arrays
    /// have the scene's particle count, indices are in range.
    pub(crate) fn check(&self, origin: &str) -> Result<(), Error> {
        let bad = |what: String| {
            Error::snapshot(
                origin,
                SnapshotFault::Inconsistent,
                format!(
                    "{what}; the file was not written by springcut's snapshot writer or was edited; use another snapshot"
                ),
            )
        };
        self.scene.validate().map_err(|e| bad(format!("its scene is not valid ({e})")))?;
        let layout = self.scene.layout().map_err(|e| bad(format!("its scene has no layout ({e})")))?;
        let n = layout.len();
        if !self.engine.has_len(n) {
            return Err(bad(format!("its state does not hold {n} particles, as its scene does")));
        }
        // The kernels run without bounds checks and find a neighbour by the body index in the
        // flags and the mask bits: both must be those of the particle's own lattice.
        if let Some(i) = (0..n).find(|&i| crate::state::flags::body_of(self.engine.flags[i]) != layout.body_of(i)) {
            return Err(bad(format!("particle {i}'s flags name another body than the one it belongs to")));
        }
        let full = layout.full_masks();
        if let Some(i) = (0..n).find(|&i| self.engine.masks[i] & !full[i] != 0) {
            return Err(bad(format!("particle {i}'s alive mask has links to neighbours outside its lattice")));
        }
        if self.piece_count > n {
            return Err(bad(format!("it counts {} pieces among {n} particles", self.piece_count)));
        }
        if let Some(i) = self.engine.labels.iter().position(|&l| l as usize >= n && l != u32::MAX) {
            return Err(bad(format!("particle {i}'s piece label is not a particle index")));
        }
        if let Some(f) = self.user_forces.iter().find(|f| f.particle as usize >= n) {
            return Err(bad(format!("a user force acts on particle {}, beyond the {n} particles", f.particle)));
        }
        // A simulation that diverged keeps the state it diverged in (and refuses to step on);
        // any other must be finite, or it would only diverge again at its first step.
        if self.diverged.is_none()
            && let Some(what) = self.engine.non_finite().or_else(|| self.non_finite_force())
        {
            return Err(Error::snapshot(
                origin,
                SnapshotFault::Inconsistent,
                format!(
                    "{what}, though the snapshot is not marked as diverged; a simulation cannot continue from a \
                     non-finite state: use an earlier snapshot, or start again from the scene"
                ),
            ));
        }
        if !(self.pick_radius.is_finite() && self.pick_radius > 0.0) {
            return Err(bad(format!("its pick radius {} is not a positive length", self.pick_radius)));
        }
        if !self.surfaces.is_empty() && self.surfaces.len() != self.scene.bodies.len() {
            return Err(bad(format!("it has {} surfaces for {} bodies", self.surfaces.len(), self.scene.bodies.len())));
        }
        for (b, s) in self.surfaces.iter().enumerate() {
            s.check(n).map_err(|what| bad(format!("body {b}'s surface: {what}")))?;
        }
        if !self.slits.is_empty() && self.slits.len() != self.scene.bodies.len() {
            return Err(bad(format!("it has {} slits for {} bodies", self.slits.len(), self.scene.bodies.len())));
        }
        for (b, slit) in self.slits.iter().enumerate() {
            if let Some(slit) = slit {
                slit.base.check(n).map_err(|what| bad(format!("body {b}'s slit in progress: {what}")))?;
                if let Some(points) = &slit.points {
                    check_points(points, slit.base.vertex_count(), self.surfaces.get(b).map(|s| s.vertex_count()))
                        .map_err(|what| bad(format!("body {b}'s slit in progress: {what}")))?;
                }
                if let Some(decided) = &slit.decided {
                    if decided.len() != slit.base.vertex_count() {
                        let what =
                            format!("{} decided vertices for a base of {}", decided.len(), slit.base.vertex_count());
                        return Err(bad(format!("body {b}'s slit in progress: {what}")));
                    }
                    if decided.iter().flatten().any(|p| !p.is_finite()) {
                        return Err(bad(format!("body {b}'s slit in progress: a decided vertex is not finite")));
                    }
                }
            }
        }
        Ok(())
    }
}

/// Whether a slit's new points fit its base of `base` vertices and the surface of `surface`
/// vertices after them (that many more): the message says what does not.
fn check_points(
    points: &[(crate::surface::slit::SlitOrigin, crate::surface::slit::Side)],
    base: usize,
    surface: Option<usize>,
) -> Result<(), String> {
    use crate::surface::slit::SlitOrigin;
    let Some(surface) = surface else { return Err("its new points have no surface".into()) };
    if surface != base + points.len() {
        return Err(format!("{} new points after {base} vertices, but its surface has {surface}", points.len()));
    }
    let vertices = |o: SlitOrigin| match o {
        SlitOrigin::Source(i) => vec![i],
        SlitOrigin::Near(pair) | SlitOrigin::Corner(pair) => pair.to_vec(),
        SlitOrigin::OnSection(edges) => edges.concat(),
    };
    match points.iter().flat_map(|p| vertices(p.0)).find(|&v| v as usize >= base) {
        Some(v) => Err(format!("a new point comes from vertex {v}, beyond the {base} before the slit")),
        None => Ok(()),
    }
}
