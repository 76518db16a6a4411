//! A scene: the room, the forces, the time stepping and the bodies, loadable from TOML.
//!
//! The model is here; the scene file's records and their conversion are in `file.rs`, the
//! checks of every value in `validate.rs`, the stability bounds of the scene's bodies and the
//! time step chosen from them (`dt = "auto"`) in `dt.rs`.

mod dt;

pub use dt::{Candidate, IntegratorChoice};
mod file;
mod validate;

use std::path::Path;

use glam::Vec3;

use crate::backend::Backend;
use crate::blade::Blade;
use crate::body::BodyDesc;
use crate::error::{Argument, Error};
use crate::lattice::{Lattice, Layout};
use crate::params::SimParams;

/// The axis-aligned box the bodies live in. Its walls respond with impulses: restitution on
/// the normal velocity, Coulomb friction on the tangential.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Room {
    /// Minimum corner; y = min.y is the floor.
    pub min: Vec3,
    /// Maximum corner.
    pub max: Vec3,
    /// Fraction of the normal speed kept after a wall hit, in [0, 1].
    pub restitution: f32,
    /// Coulomb friction coefficient μ ≥ 0.
    pub friction: f32,
}

impl Default for Room {
    fn default() -> Self {
        Self { min: Vec3::ZERO, max: Vec3::splat(4.0), restitution: 0.5, friction: 0.0 }
    }
}

/// Body forces acting on every particle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Forces {
    /// Gravitational acceleration in m/s².
    pub gravity: Vec3,
    /// Velocity of the air in m/s; the drag pulls particles towards it, so wind acts only
    /// through `drag`.
    pub wind: Vec3,
    /// Linear air drag in 1/s: acceleration −drag·(v − wind).
    pub drag: f32,
}

impl Default for Forces {
    fn default() -> Self {
        Self { gravity: Vec3::new(0.0, -9.81, 0.0), wind: Vec3::ZERO, drag: 0.0 }
    }
}

/// Contacts between particles that no alive link joins: of different pieces, of different
/// bodies, and of one piece folding onto itself. Each particle is a sphere of its body's
/// collision radius; overlapping spheres get an impulse (restitution on the normal relative
/// velocity, Coulomb friction on the tangential) and are pushed apart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Collision {
    /// Particles collide at all.
    pub enabled: bool,
    /// Collision radius of every particle; `None`: half of each body's spacing, so that no
    /// particle slips through the gaps of another piece's face.
    pub radius: Option<f32>,
    /// Fraction of the normal relative speed kept after a contact, in [0, 1].
    pub restitution: f32,
    /// Coulomb friction coefficient μ ≥ 0 between particles.
    pub friction: f32,
}

impl Default for Collision {
    fn default() -> Self {
        Self { enabled: true, radius: None, restitution: 0.2, friction: 0.3 }
    }
}

impl Collision {
    /// The collision radius of `body`'s particles.
    pub fn radius_of(&self, body: &BodyDesc) -> f32 {
        self.radius.unwrap_or(0.5 * body.spacing)
    }
}

/// Everything a [`crate::Simulation`] is built from.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// The room.
    pub room: Room,
    /// Gravity, wind and drag.
    pub forces: Forces,
    /// Contacts between particles.
    pub collision: Collision,
    /// Time stepping.
    pub sim: SimParams,
    /// The engine the scene asks for (`[sim] backend`); `Simulation::new` takes its own.
    pub backend: Backend,
    /// The bodies, at most [`crate::params::MAX_BODIES`], each its own lattice, material and
    /// origin; particles are numbered body after body ([`Scene::layout`]).
    pub bodies: Vec<BodyDesc>,
    /// Predefined blades (`[[blade]]`), placed and ready to step.
    pub blades: Vec<Blade>,
}

impl Scene {
    /// A scene with one body and the default room, forces and time stepping.
    pub fn new(body: BodyDesc) -> Self {
        Self {
            room: Room::default(),
            forces: Forces::default(),
            collision: Collision::default(),
            sim: SimParams::default(),
            backend: Backend::Auto,
            bodies: vec![body],
            blades: Vec::new(),
        }
    }

    /// Parses and validates a scene from TOML text; a body's `mesh` file is found from the
    /// current directory.
    pub fn from_toml_str(text: &str) -> Result<Self, Error> {
        Self::from_toml_str_in(text, Path::new(""))
    }

    /// Parses and validates a scene from TOML text whose mesh files (`[[body]] mesh = "…"`) are
    /// relative to `dir` (the scene file's directory).
    pub fn from_toml_str_in(text: &str, dir: &Path) -> Result<Self, Error> {
        let mut scene = file::parse(text, dir)?;
        scene.validate()?;
        scene.sim = scene.resolved_params()?;
        Ok(scene)
    }

    /// Reads, parses and validates a scene file; mesh files are relative to its directory.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, Error> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|source| Error::io(crate::error::IoOperation::ReadScene, path, source))?;
        Self::from_toml_str_in(&text, path.parent().unwrap_or(Path::new("")))
    }

    /// The first body (the only one of a single-body scene), after validation.
    pub fn body(&self) -> &BodyDesc {
        &self.bodies[0]
    }

    /// Where each body's particles sit in the simulation's arrays.
    pub fn layout(&self) -> Result<Layout, Error> {
        Ok(Layout::new(self.bodies.iter().map(BodyDesc::lattice).collect::<Result<Vec<_>, _>>()?))
    }

    /// The finest spacing of any body: the length scale of the scene's smallest detail.
    pub fn min_spacing(&self) -> f32 {
        self.bodies.iter().map(|b| b.spacing).fold(f32::INFINITY, f32::min)
    }

    /// Replaces the bodies with an n×n×n-particle cube of the first one's spacing and material, and
    /// grows the room where the cube would not fit, keeping the cube centred over the room at
    /// the same height above the floor. An `n` of 0 is an [`Error::InvalidField`] on `size`.
    pub fn with_cube_of(mut self, n: u32) -> Result<Self, Error> {
        if n == 0 {
            return Err(Error::on(Argument::CubeSize, "must be at least 1 particle per side"));
        }
        let old = self.bodies.first().cloned().ok_or_else(|| Error::field("body", "the scene has no body"))?;
        let lattice = old.lattice()?;
        let old_extent = lattice_extent(&old, &lattice);
        let side = (n - 1) as f32 * old.spacing;
        let extent = Vec3::splat(side);
        let room = &mut self.room;
        let height = old.origin.y - room.min.y;
        let head = (room.max.y - (old.origin.y + old_extent.y)).max(0.0);
        for a in [0, 2] {
            let margin = ((room.max[a] - room.min[a]) - old_extent[a]).max(0.0) / 2.0;
            let need = side + 2.0 * margin;
            let centre = (room.min[a] + room.max[a]) / 2.0;
            let half = ((room.max[a] - room.min[a]).max(need)) / 2.0;
            room.min[a] = centre - half;
            room.max[a] = centre + half;
        }
        room.max.y = room.max.y.max(room.min.y + height + side + head);
        let centre = (room.min + room.max) / 2.0;
        let origin = Vec3::new(centre.x - side / 2.0, room.min.y + height, centre.z - side / 2.0);
        // A cube, whatever the first body was (a mesh body's shape goes).
        let body = BodyDesc { size: extent, origin, mesh: None, ..old };
        self.bodies = vec![body];
        self.validate()?;
        Ok(self)
    }
}

/// How far the body's box reaches from its origin: a cuboid's last particle, a mesh body's scaled
/// mesh's bounding box (its particles lie inside it).
fn lattice_extent(body: &BodyDesc, lattice: &Lattice) -> Vec3 {
    if body.mesh.is_some() {
        return body.size;
    }
    Vec3::new((lattice.dims[0] - 1) as f32, (lattice.dims[1] - 1) as f32, (lattice.dims[2] - 1) as f32) * body.spacing
}
