//! The serde form of a [`Snapshot`]: plain records mirroring the scene's types field for
//! field, so the file format does not change when a scene type's serde form (its TOML) does.
//! Each conversion destructures its type completely: a field added to a scene type fails to
//! compile here until the snapshot carries it (and [`super::file::FORMAT_VERSION`] is raised).

use serde::{Deserialize, Serialize};

use super::{EngineState, Snapshot, UserForceEntry};
use crate::backend::Backend;
use crate::blade::Blade;
use crate::body::{BodyDesc, Face, Mass, MeshShape, Pin};
use crate::error::{Error, SnapshotFault};
use crate::material::{Elastic, Material, Stiffness};
use crate::mesh::TriMesh;
use crate::params::SimParams;
use crate::scene::{Collision, Forces, Room, Scene};
use crate::surface::embed::Bindings;
use crate::surface::embedded::Surface;
use crate::surface::slit::{OpenSlit, Side, SlitOrigin, Window};
use glam::Vec3;
use std::sync::Arc;

/// The body of a snapshot file (format version 2: version 1 had no physical materials).
#[derive(Serialize, Deserialize)]
pub(super) struct SnapshotRecord {
    scene: SceneRecord,
    blades: Vec<BladeRecord>,
    steps: u64,
    diverged: Option<(u64, u32)>,
    pick_radius: f32,
    piece_count: u64,
    asleep: u32,
    user_forces: Vec<UserForceEntry>,
    engine: EngineState,
}

#[derive(Serialize, Deserialize)]
struct SceneRecord {
    room: [[f32; 3]; 2],
    room_restitution: f32,
    room_friction: f32,
    gravity: [f32; 3],
    wind: [f32; 3],
    drag: f32,
    collision_enabled: bool,
    collision_radius: Option<f32>,
    collision_restitution: f32,
    collision_friction: f32,
    sim: SimRecord,
    backend: String,
    bodies: Vec<BodyRecord>,
    blades: Vec<BladeRecord>,
}

#[derive(Serialize, Deserialize)]
struct SimRecord {
    dt: f32,
    substeps: u32,
    integrator: String,
    iterations: u32,
    tolerance: f32,
    sleep_speed: f32,
    sleep_after: f32,
    auto_accuracy: Option<f32>,
}

#[derive(Serialize, Deserialize)]
struct BodyRecord {
    name: String,
    size: [f32; 3],
    spacing: f32,
    origin: [f32; 3],
    mass: MassRecord,
    material: MaterialRecord,
    velocity: [f32; 3],
    pinned: Vec<PinRecord>,
    /// A mesh body's shape, the mesh itself (so restoring needs no file); absent for a cuboid.
    #[serde(default)]
    mesh: Option<MeshRecord>,
}

/// [`MeshShape`]: its name, scale and the scaled mesh's vertices and triangles.
#[derive(Serialize, Deserialize)]
struct MeshRecord {
    name: String,
    scale: f32,
    vertices: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
}

/// [`Mass`], variant for variant.
#[derive(Serialize, Deserialize)]
enum MassRecord {
    PerParticle(f32),
    Total(f32),
    FromDensity,
}

/// [`Material`] in its two forms.
#[derive(Serialize, Deserialize)]
enum MaterialRecord {
    /// Spring constants (structural, shear, bend) in N/m and the axial damping in N·s/m.
    Lattice { stiffness: [f32; 3], damping: f32 },
    /// E (Pa), ν, ρ (kg/m³), η (Pa·s).
    Elastic { youngs_modulus: f32, poisson_ratio: f32, density: f32, viscosity: f32 },
}

#[derive(Serialize, Deserialize)]
enum PinRecord {
    Particle([u32; 3]),
    /// The face by its name (`-x`, `+x`, … as in scene files).
    Face(String),
    /// A box in world coordinates.
    Region {
        min: [f32; 3],
        max: [f32; 3],
    },
}

/// A blade: A, B, D, width, step Δs, the last advance.
#[derive(Serialize, Deserialize)]
struct BladeRecord {
    a: [f32; 3],
    b: [f32; 3],
    d: [f32; 3],
    width: f32,
    step: f32,
    advanced: f32,
}

/// A body's [`Surface`]: written after the [`SnapshotRecord`] (format version 3), so a
/// version-2 body, which ends there, still reads.
#[derive(Serialize, Deserialize)]
pub(super) struct SurfaceRecord {
    body: u64,
    triangles: Vec<[u32; 3]>,
    cut: Vec<bool>,
    offsets: Vec<u32>,
    entries: Vec<(u32, f32)>,
}

impl SurfaceRecord {
    pub(super) fn of(s: &Surface) -> Self {
        let Surface { body, triangles, cut, bindings } = s;
        let Bindings { offsets, entries } = bindings;
        Self {
            body: *body as u64,
            triangles: triangles.clone(),
            cut: cut.clone(),
            offsets: offsets.clone(),
            entries: entries.clone(),
        }
    }

    pub(super) fn into_surface(self) -> Surface {
        let Self { body, triangles, cut, offsets, entries } = self;
        Surface { body: body as usize, triangles, cut, bindings: Bindings { offsets, entries } }
    }
}

/// A body's slit in progress ([`OpenSlit`]): written after the surfaces (format version 4).
#[derive(Serialize, Deserialize)]
pub(super) struct SlitRecord {
    base: SurfaceRecord,
    origin: [f64; 3],
    edge: [f64; 3],
    along: [f64; 3],
    length: f64,
    v: (f64, f64),
    closed: bool,
}

impl SlitRecord {
    pub(super) fn of(s: &OpenSlit) -> Self {
        let OpenSlit { base, window, closed, points: _, decided: _ } = s;
        let Window { origin, edge, along, length, v } = *window;
        Self {
            base: SurfaceRecord::of(base),
            origin: origin.to_array(),
            edge: edge.to_array(),
            along: along.to_array(),
            length,
            v,
            closed: *closed,
        }
    }

    /// The slit, with `points` (format version 5; `None` before) and `decided` (6).
    pub(super) fn into_slit(
        self,
        points: Option<Vec<PointRecord>>,
        decided: Option<Vec<Option<glam::Vec3>>>,
    ) -> OpenSlit {
        let Self { base, origin, edge, along, length, v, closed } = self;
        let [origin, edge, along] = [origin, edge, along].map(glam::DVec3::from_array);
        let window = Window { origin, edge, along, length, v };
        let points = points.map(|p| p.into_iter().map(PointRecord::into_point).collect());
        OpenSlit { base: base.into_surface(), window, closed, points, decided }
    }
}

/// A new point of a slit surface ([`OpenSlit::points`]): written after the slits (format
/// version 5) as its origin's kind (0 an input vertex, 1 near an edge, 2 on the section, 3 a
/// window corner), its vertices, and its side (0 below, 1 above, 2 both).
#[derive(Serialize, Deserialize)]
pub(super) struct PointRecord {
    kind: u8,
    vertices: [u32; 4],
    side: u8,
}

impl PointRecord {
    pub(super) fn of(&(origin, side): &(SlitOrigin, Side)) -> Self {
        let (kind, vertices) = match origin {
            SlitOrigin::Source(i) => (0, [i, 0, 0, 0]),
            SlitOrigin::Near([a, b]) => (1, [a, b, 0, 0]),
            SlitOrigin::OnSection([[a, b], [c, d]]) => (2, [a, b, c, d]),
            SlitOrigin::Corner([a, b]) => (3, [a, b, 0, 0]),
        };
        let side = match side {
            Side::Below => 0,
            Side::Above => 1,
            Side::Both => 2,
        };
        Self { kind, vertices, side }
    }

    /// The point; an unknown kind or side reads as the last one (the snapshot's check then
    /// finds the vertices out of range or the binding kept only where it is valid).
    fn into_point(self) -> (SlitOrigin, Side) {
        let Self { kind, vertices: [a, b, c, d], side } = self;
        let origin = match kind {
            0 => SlitOrigin::Source(a),
            1 => SlitOrigin::Near([a, b]),
            2 => SlitOrigin::OnSection([[a, b], [c, d]]),
            _ => SlitOrigin::Corner([a, b]),
        };
        let side = match side {
            0 => Side::Below,
            1 => Side::Above,
            _ => Side::Both,
        };
        (origin, side)
    }
}

impl SnapshotRecord {
    /// The record of `s`, all but its surfaces ([`SurfaceRecord`]).
    pub(super) fn of(s: &Snapshot) -> Self {
        let Snapshot {
            blades,
            scene,
            steps,
            diverged,
            pick_radius,
            piece_count,
            asleep,
            user_forces,
            engine,
            surfaces: _,
            slits: _,
        } = s;
        Self {
            scene: SceneRecord::of(scene),
            blades: blades.iter().map(BladeRecord::of).collect(),
            steps: *steps,
            diverged: *diverged,
            pick_radius: *pick_radius,
            piece_count: *piece_count as u64,
            asleep: *asleep,
            user_forces: user_forces.clone(),
            engine: engine.clone(),
        }
    }

    /// The snapshot with `surfaces` and `slits`, or an [`SnapshotFault::Inconsistent`] error
    /// naming `origin`.
    pub(super) fn into_snapshot(
        self,
        surfaces: Vec<Surface>,
        slits: Vec<Option<OpenSlit>>,
        origin: &str,
    ) -> Result<Snapshot, Error> {
        let bad = |what: String| {
            Error::snapshot(
                origin,
                SnapshotFault::Inconsistent,
                format!("{what}; the file is damaged or was edited; use another snapshot"),
            )
        };
        let Self { scene, blades, steps, diverged, pick_radius, piece_count, asleep, user_forces, engine } = self;
        let scene = scene.into_scene().map_err(|e| bad(format!("its scene is not valid ({e})")))?;
        let blades = blades
            .into_iter()
            .enumerate()
            .map(|(i, b)| b.into_blade(&format!("blade[{i}]")))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| bad(format!("a blade is not valid ({e})")))?;
        let snapshot = Snapshot {
            blades,
            scene,
            steps,
            diverged,
            pick_radius,
            piece_count: usize::try_from(piece_count).map_err(|_| bad(format!("{piece_count} pieces")))?,
            asleep,
            user_forces,
            engine,
            surfaces,
            slits,
        };
        snapshot.check(origin)?;
        Ok(snapshot)
    }
}

/// A scene as bytes, the record a snapshot keeps (a distributed run sends it to its ranks).
pub(crate) fn scene_bytes(scene: &Scene) -> Result<Vec<u8>, Error> {
    postcard::to_stdvec(&SceneRecord::of(scene))
        .map_err(|e| Error::Distributed { rank: 0, message: format!("the scene could not be encoded ({e})") })
}

/// The scene [`scene_bytes`] made.
pub(crate) fn scene_from_bytes(bytes: &[u8]) -> Result<Scene, Error> {
    let record: SceneRecord = postcard::from_bytes(bytes).map_err(|e| Error::Distributed {
        rank: 0,
        message: format!("the scene rank 0 sent could not be read ({e})"),
    })?;
    record.into_scene()
}

impl SceneRecord {
    fn of(s: &Scene) -> Self {
        let Scene { room, forces, collision, sim, backend, bodies, blades } = s;
        let Room { min, max, restitution: room_restitution, friction: room_friction } = *room;
        let Forces { gravity, wind, drag } = *forces;
        let Collision { enabled, radius, restitution, friction } = *collision;
        let SimParams {
            dt,
            substeps,
            integrator,
            iterations,
            tolerance,
            sleep_speed,
            sleep_after,
            auto_accuracy,
            auto_integrator: _,
        } = *sim;
        Self {
            room: [min.to_array(), max.to_array()],
            room_restitution,
            room_friction,
            gravity: gravity.to_array(),
            wind: wind.to_array(),
            drag,
            collision_enabled: enabled,
            collision_radius: radius,
            collision_restitution: restitution,
            collision_friction: friction,
            sim: SimRecord {
                dt,
                substeps,
                integrator: integrator.name().to_string(),
                iterations,
                tolerance,
                sleep_speed,
                sleep_after,
                auto_accuracy,
            },
            backend: backend_name(*backend).to_string(),
            bodies: bodies.iter().map(BodyRecord::of).collect(),
            blades: blades.iter().map(BladeRecord::of).collect(),
        }
    }

    fn into_scene(self) -> Result<Scene, Error> {
        let Self {
            room,
            room_restitution,
            room_friction,
            gravity,
            wind,
            drag,
            collision_enabled,
            collision_radius,
            collision_restitution,
            collision_friction,
            sim,
            backend,
            bodies,
            blades,
        } = self;
        let SimRecord { dt, substeps, integrator, iterations, tolerance, sleep_speed, sleep_after, auto_accuracy } =
            sim;
        let scene = Scene {
            room: Room {
                min: room[0].into(),
                max: room[1].into(),
                restitution: room_restitution,
                friction: room_friction,
            },
            forces: Forces { gravity: gravity.into(), wind: wind.into(), drag },
            collision: Collision {
                enabled: collision_enabled,
                radius: collision_radius,
                restitution: collision_restitution,
                friction: collision_friction,
            },
            sim: SimParams {
                dt,
                substeps,
                integrator: integrator.parse()?,
                iterations,
                tolerance,
                sleep_speed,
                sleep_after,
                auto_accuracy,
                // The integrator this run was given or chose: a resumed run keeps it.
                auto_integrator: false,
            },
            backend: backend.parse()?,
            bodies: bodies.into_iter().map(BodyRecord::into_body).collect::<Result<_, _>>()?,
            blades: blades
                .into_iter()
                .enumerate()
                .map(|(i, b)| b.into_blade(&format!("blade[{i}]")))
                .collect::<Result<_, _>>()?,
        };
        scene.validate()?;
        Ok(scene)
    }
}

fn backend_name(b: Backend) -> &'static str {
    match b {
        Backend::Gpu => "gpu",
        Backend::Cpu => "cpu",
        Backend::Auto => "auto",
    }
}

fn face_name(f: Face) -> &'static str {
    match f {
        Face::MinX => "-x",
        Face::MaxX => "+x",
        Face::MinY => "-y",
        Face::MaxY => "+y",
        Face::MinZ => "-z",
        Face::MaxZ => "+z",
    }
}

impl BodyRecord {
    fn of(b: &BodyDesc) -> Self {
        let BodyDesc { name, size, spacing, origin, mesh, mass, material, velocity, pinned } = b;
        let mass = match *mass {
            Mass::PerParticle(m) => MassRecord::PerParticle(m),
            Mass::Total(m) => MassRecord::Total(m),
            Mass::FromDensity => MassRecord::FromDensity,
        };
        let material = match *material {
            Material::Lattice { stiffness: Stiffness { structural, shear, bend }, damping } => {
                MaterialRecord::Lattice { stiffness: [structural, shear, bend], damping }
            }
            Material::Elastic(Elastic { youngs_modulus, poisson_ratio, density, viscosity }) => {
                MaterialRecord::Elastic { youngs_modulus, poisson_ratio, density, viscosity }
            }
        };
        Self {
            name: name.clone(),
            size: size.to_array(),
            spacing: *spacing,
            origin: origin.to_array(),
            mass,
            material,
            velocity: velocity.to_array(),
            pinned: pinned
                .iter()
                .map(|p| match *p {
                    Pin::Particle(c) => PinRecord::Particle(c),
                    Pin::Face(f) => PinRecord::Face(face_name(f).to_string()),
                    Pin::Region { min, max } => PinRecord::Region { min: min.to_array(), max: max.to_array() },
                })
                .collect(),
            mesh: mesh.as_ref().map(|m| MeshRecord {
                name: m.name.clone(),
                scale: m.scale,
                vertices: m.mesh.vertices.iter().map(|v| v.to_array()).collect(),
                triangles: m.mesh.triangles.clone(),
            }),
        }
    }

    fn into_body(self) -> Result<BodyDesc, Error> {
        let Self { name, size, spacing, origin, mass, material, velocity, pinned, mesh } = self;
        let mesh = match mesh {
            Some(m) => {
                let vertices = m.vertices.into_iter().map(Vec3::from).collect();
                let placed = TriMesh::new(vertices, m.triangles, &m.name)?;
                Some(Arc::new(MeshShape::restore(m.name, m.scale, placed)))
            }
            None => None,
        };
        Ok(BodyDesc {
            name,
            size: size.into(),
            spacing,
            origin: origin.into(),
            mesh,
            mass: match mass {
                MassRecord::PerParticle(m) => Mass::PerParticle(m),
                MassRecord::Total(m) => Mass::Total(m),
                MassRecord::FromDensity => Mass::FromDensity,
            },
            material: match material {
                MaterialRecord::Lattice { stiffness: [structural, shear, bend], damping } => {
                    Material::custom(Stiffness { structural, shear, bend }, damping)
                }
                MaterialRecord::Elastic { youngs_modulus, poisson_ratio, density, viscosity } => {
                    Material::Elastic(Elastic { youngs_modulus, poisson_ratio, density, viscosity })
                }
            },
            velocity: velocity.into(),
            pinned: pinned
                .into_iter()
                .map(|p| match p {
                    PinRecord::Particle(c) => Ok(Pin::Particle(c)),
                    PinRecord::Face(f) => Ok(Pin::Face(f.parse()?)),
                    PinRecord::Region { min, max } => Ok(Pin::Region { min: min.into(), max: max.into() }),
                })
                .collect::<Result<_, Error>>()?,
        })
    }
}

impl BladeRecord {
    fn of(b: &Blade) -> Self {
        let (a, bb, d, width, step, advanced) = b.parts();
        Self { a: a.to_array(), b: bb.to_array(), d: d.to_array(), width, step, advanced }
    }

    fn into_blade(self, path: &str) -> Result<Blade, Error> {
        let Self { a, b, d, width, step, advanced } = self;
        Blade::from_parts(path, (a.into(), b.into(), d.into(), width, step, advanced))
    }
}
