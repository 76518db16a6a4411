//! The scene file as written: TOML records (serde, `deny_unknown_fields`) and their conversion
//! into a [`Scene`], with errors that name the field (`body[0].mesh`, `sim.dt`). What the values
//! must be is checked afterwards by [`Scene::validate`].

use std::path::Path;
use std::sync::Arc;

use glam::Vec3;
use serde::Deserialize;

use super::{Collision, Forces, Room, Scene};
use crate::backend::Backend;
use crate::blade::Blade;
use crate::body::{BodyDesc, Face, Mass, MeshShape, Pin};
use crate::error::Error;
use crate::material::{Elastic, Material, Stiffness};
use crate::mesh::TriMesh;
use crate::params::{Integrator, SimParams};

/// Parses a scene file's text into a scene (not yet validated); mesh files are read from `dir`.
pub(super) fn parse(text: &str, dir: &Path) -> Result<Scene, Error> {
    let file: SceneFile = toml::from_str(text)?;
    file.into_scene(dir)
}

/// The lattice form's defaults, for a body that gives some of `stiffness`, `damping`, `mass`
/// and `total_mass` but not all: the spring constants of the old `soft` preset.
const LATTICE_STIFFNESS: Stiffness = Stiffness { structural: 2.0e4, shear: 2.0e4, bend: 1.0e4 };
/// The lattice form's default axial damping, N·s/m.
const LATTICE_DAMPING: f32 = 10.0;
/// The lattice form's default particle mass, kg.
const LATTICE_MASS: f32 = 1.0;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    #[serde(default)]
    room: RoomFile,
    #[serde(default)]
    forces: ForcesFile,
    #[serde(default)]
    collision: CollisionFile,
    #[serde(default)]
    sim: SimFile,
    #[serde(default)]
    body: Vec<BodyFile>,
    #[serde(default)]
    blade: Vec<BladeFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BladeFile {
    a: [f32; 3],
    b: [f32; 3],
    d: [f32; 3],
    width: f32,
    step: Option<f32>,
}

impl BladeFile {
    fn into_blade(self, n: usize) -> Result<Blade, Error> {
        let path = format!("blade[{n}]");
        let mut blade = Blade::new_in(&path, self.a.into(), self.b.into(), self.d.into(), self.width)?;
        if let Some(step) = self.step {
            blade.set_step(step).map_err(|e| match e {
                Error::InvalidField { message, .. } => Error::field(format!("{path}.step"), message),
                other => other,
            })?;
        }
        Ok(blade)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RoomFile {
    min: [f32; 3],
    max: [f32; 3],
    restitution: f32,
    friction: f32,
}

impl Default for RoomFile {
    fn default() -> Self {
        let r = Room::default();
        Self { min: r.min.into(), max: r.max.into(), restitution: r.restitution, friction: r.friction }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
struct CollisionFile {
    enabled: bool,
    radius: Option<f32>,
    restitution: f32,
    friction: f32,
}

impl Default for CollisionFile {
    fn default() -> Self {
        let c = Collision::default();
        Self { enabled: c.enabled, radius: c.radius, restitution: c.restitution, friction: c.friction }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
struct ForcesFile {
    gravity: [f32; 3],
    wind: [f32; 3],
    drag: f32,
}

impl Default for ForcesFile {
    fn default() -> Self {
        let f = Forces::default();
        Self { gravity: f.gravity.into(), wind: f.wind.into(), drag: f.drag }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
struct SimFile {
    dt: DtFile,
    /// Phase error per step for `dt = "auto"`.
    accuracy: Option<f32>,
    substeps: Option<u32>,
    integrator: IntegratorFile,
    iterations: Option<u32>,
    tolerance: f32,
    sleep_speed: f32,
    sleep_after: f32,
    backend: Backend,
}

/// `integrator = "symplectic-euler"` (any of [`Integrator::NAMES`]) or `integrator = "auto"`;
/// another word is a TOML error at its line, naming the choices.
enum IntegratorFile {
    Named(Integrator),
    Auto,
}

impl<'de> Deserialize<'de> for IntegratorFile {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let word = String::deserialize(d)?;
        match word.as_str() {
            "auto" => Ok(IntegratorFile::Auto),
            name => name.parse().map(IntegratorFile::Named).map_err(|_| {
                serde::de::Error::custom(format!(
                    "unknown integrator \"{name}\": expected \"auto\" or one of {}",
                    Integrator::NAMES.join(", ")
                ))
            }),
        }
    }
}

/// `dt = 5e-4` or `dt = "auto"`.
#[derive(Deserialize)]
#[serde(untagged)]
enum DtFile {
    Seconds(f64),
    Word(String),
}

impl Default for SimFile {
    fn default() -> Self {
        let s = SimParams::default();
        Self {
            dt: DtFile::Seconds(s.dt as f64),
            accuracy: None,
            substeps: None,
            integrator: IntegratorFile::Named(s.integrator),
            iterations: None,
            tolerance: s.tolerance,
            sleep_speed: s.sleep_speed,
            sleep_after: s.sleep_after,
            backend: Backend::Auto,
        }
    }
}

impl SimFile {
    fn params(&self) -> Result<SimParams, Error> {
        let defaults = SimParams::default();
        let (dt, auto_accuracy) = match (&self.dt, self.accuracy) {
            (DtFile::Seconds(dt), None) => (SimParams::dt_from_seconds("sim.dt", *dt)?, None),
            (DtFile::Seconds(_), Some(_)) => {
                return Err(Error::field(
                    "sim.accuracy",
                    "applies only to dt = \"auto\"; remove it or set dt = \"auto\"",
                ));
            }
            (DtFile::Word(w), accuracy) if w == "auto" => {
                if self.substeps.is_some() {
                    return Err(Error::field(
                        "sim.substeps",
                        "is chosen with dt = \"auto\" (whole steps per 1/60 s frame); remove it or give dt in seconds",
                    ));
                }
                (defaults.dt, Some(accuracy.unwrap_or(SimParams::AUTO_ACCURACY)))
            }
            (DtFile::Word(w), _) => {
                return Err(Error::field("sim.dt", format!("must be seconds or \"auto\", got \"{w}\"")));
            }
        };
        let (integrator, auto_integrator) = match &self.integrator {
            IntegratorFile::Named(i) => (*i, false),
            IntegratorFile::Auto => {
                if auto_accuracy.is_none() {
                    return Err(Error::field(
                        "sim.integrator",
                        "\"auto\" chooses dt too, from the scene's accuracy: set dt = \"auto\" or name an integrator",
                    ));
                }
                if self.iterations.is_some() {
                    return Err(Error::field(
                        "sim.iterations",
                        "is chosen with integrator = \"auto\"; remove it or name an integrator",
                    ));
                }
                (defaults.integrator, true)
            }
        };
        Ok(SimParams {
            dt,
            substeps: self.substeps.unwrap_or(defaults.substeps),
            integrator,
            iterations: self.iterations.unwrap_or(defaults.iterations),
            tolerance: self.tolerance,
            sleep_speed: self.sleep_speed,
            sleep_after: self.sleep_after,
            auto_accuracy,
            auto_integrator,
        })
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BodyFile {
    name: Option<String>,
    size: Option<[f32; 3]>,
    /// A triangle mesh file, relative to the scene file's directory.
    mesh: Option<String>,
    /// The mesh's scale (default 1).
    scale: Option<f32>,
    spacing: f32,
    #[serde(default)]
    origin: [f32; 3],
    mass: Option<f32>,
    total_mass: Option<f32>,
    material: Option<String>,
    youngs_modulus: Option<f32>,
    poisson_ratio: Option<f32>,
    density: Option<f32>,
    viscosity: Option<f32>,
    stiffness: Option<Stiffness>,
    damping: Option<f32>,
    #[serde(default)]
    velocity: [f32; 3],
    #[serde(default)]
    pinned: Vec<PinFile>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum PinFile {
    Particle([u32; 3]),
    Face(String),
    Region(RegionFile),
}

/// `{ min = [x, y, z], max = [x, y, z] }`: the particles whose rest positions lie in the box.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RegionFile {
    min: [f32; 3],
    max: [f32; 3],
}

impl SceneFile {
    fn into_scene(self, dir: &Path) -> Result<Scene, Error> {
        let bodies =
            self.body.into_iter().enumerate().map(|(n, b)| b.into_body(n, dir)).collect::<Result<Vec<_>, _>>()?;
        Ok(Scene {
            room: Room {
                min: self.room.min.into(),
                max: self.room.max.into(),
                restitution: self.room.restitution,
                friction: self.room.friction,
            },
            forces: Forces {
                gravity: self.forces.gravity.into(),
                wind: self.forces.wind.into(),
                drag: self.forces.drag,
            },
            collision: Collision {
                enabled: self.collision.enabled,
                radius: self.collision.radius,
                restitution: self.collision.restitution,
                friction: self.collision.friction,
            },
            sim: self.sim.params()?,
            backend: self.sim.backend,
            bodies,
            blades: self.blade.into_iter().enumerate().map(|(n, b)| b.into_blade(n)).collect::<Result<_, _>>()?,
        })
    }
}

impl BodyFile {
    /// The body's material and mass from whichever form it gives. The physical form is a
    /// `material` preset and/or `youngs_modulus`, `poisson_ratio`, `density`, `viscosity` (each
    /// overriding the preset's value; without a preset the first three are required); the lattice
    /// form is `stiffness`, `damping`, `mass` or `total_mass` (each defaulting to the old `soft`
    /// springs: 2e4/2e4/1e4 N/m, 10 N·s/m, 1 kg per particle). Neither: the `soft` preset. Both:
    /// an error naming a field of each. The values themselves are checked by
    /// [`BodyDesc::validate`] (with the scene).
    fn material_and_mass(&self, path: &str) -> Result<(Material, Mass), Error> {
        let physical = [
            ("density", self.density.is_some()),
            ("viscosity", self.viscosity.is_some()),
            ("youngs_modulus", self.youngs_modulus.is_some()),
            ("poisson_ratio", self.poisson_ratio.is_some()),
            ("material", self.material.is_some()),
        ];
        let lattice_mass = "`mass`/`total_mass`";
        let lattice = [
            (lattice_mass, self.mass.is_some() || self.total_mass.is_some()),
            ("`damping`", self.damping.is_some()),
            ("`stiffness`", self.stiffness.is_some()),
        ];
        let given = |fields: &[(&'static str, bool)]| fields.iter().filter(|f| f.1).map(|f| f.0).collect::<Vec<_>>();
        let (physical, lattice) = (given(&physical), given(&lattice));
        if let (Some(&phys), Some(_)) = (physical.first(), lattice.first()) {
            // The natural counterpart when it is there (density ↔ mass, viscosity ↔ damping),
            // else the first lattice field given.
            let counterpart = match phys {
                "density" => lattice[0],
                "viscosity" if lattice.contains(&"`damping`") => "`damping`",
                _ => *lattice.iter().find(|l| **l == "`stiffness`").unwrap_or(&lattice[0]),
            };
            return Err(Error::field(
                format!("{path}.{phys}"),
                format!(
                    "give `{phys}` (the physical form: material, youngs_modulus, poisson_ratio, density, viscosity) \
                     or {counterpart} (the lattice form: stiffness, damping, mass, total_mass), not both{}",
                    if counterpart == lattice_mass {
                        " (a physical material's masses come from its density)"
                    } else {
                        ""
                    }
                ),
            ));
        }
        if !lattice.is_empty() {
            let mass = match (self.mass, self.total_mass) {
                (Some(_), Some(_)) => {
                    return Err(Error::field(
                        format!("{path}.total_mass"),
                        "give either `mass` (per particle) or `total_mass`, not both",
                    ));
                }
                (_, Some(t)) => Mass::Total(t),
                (Some(m), None) => Mass::PerParticle(m),
                (None, None) => Mass::PerParticle(LATTICE_MASS),
            };
            let material =
                Material::custom(self.stiffness.unwrap_or(LATTICE_STIFFNESS), self.damping.unwrap_or(LATTICE_DAMPING));
            return Ok((material, mass));
        }
        let base = match self.material.as_deref() {
            None => None,
            Some(name) => Some(name.parse::<Material>().map_err(|_| {
                Error::field(
                    format!("{path}.material"),
                    format!(
                        "unknown material \"{name}\"; use one of {}, or give youngs_modulus, poisson_ratio and \
                         density",
                        Material::PRESETS.iter().map(|p| format!("\"{p}\"")).collect::<Vec<_>>().join(", ")
                    ),
                )
            })?),
        };
        let base = match base.as_ref().and_then(Material::as_elastic) {
            Some(e) => *e,
            None if physical.is_empty() => return Ok((Material::default(), Mass::FromDensity)),
            None => {
                // No preset: E, ν and ρ are all needed (η defaults to 0).
                for (field, value, what) in [
                    ("youngs_modulus", self.youngs_modulus, "Young's modulus in Pa (> 0)"),
                    ("poisson_ratio", self.poisson_ratio, "Poisson's ratio in 0.25 ..= 0.45"),
                    ("density", self.density, "density in kg/m³ (> 0)"),
                ] {
                    if value.is_none() {
                        return Err(Error::field(
                            format!("{path}.{field}"),
                            format!(
                                "is missing: a physical material needs youngs_modulus, poisson_ratio and density \
                                 (viscosity is optional), or a `material` preset to start from; give the {what}"
                            ),
                        ));
                    }
                }
                Elastic { youngs_modulus: 0.0, poisson_ratio: 0.0, density: 0.0, viscosity: 0.0 }
            }
        };
        let elastic = Elastic {
            youngs_modulus: self.youngs_modulus.unwrap_or(base.youngs_modulus),
            poisson_ratio: self.poisson_ratio.unwrap_or(base.poisson_ratio),
            density: self.density.unwrap_or(base.density),
            viscosity: self.viscosity.unwrap_or(base.viscosity),
        };
        Ok((Material::Elastic(elastic), Mass::FromDensity))
    }

    /// The body's shape: `size` (a cuboid) or `mesh` and `scale` (the file read from `dir`), its
    /// size then the scaled mesh's bounding box. The voxelization waits for validation.
    fn shape(&self, path: &str, dir: &Path) -> Result<(Vec3, Option<Arc<MeshShape>>), Error> {
        match (&self.mesh, self.size) {
            (Some(_), Some(_)) => Err(Error::field(
                format!("{path}.mesh"),
                "give `mesh` (a triangle mesh file, sized by `scale`) or `size` (a cuboid), not both",
            )),
            (None, None) => Err(Error::field(
                format!("{path}.size"),
                "is missing: give `size = [x, y, z]` (a cuboid, in metres) or `mesh = \"file.obj\"` (a triangle mesh)",
            )),
            (None, Some(size)) => match self.scale {
                Some(_) => Err(Error::field(
                    format!("{path}.scale"),
                    "applies only to a mesh body (`mesh = \"file.obj\"`); remove it or give `mesh` instead of `size`",
                )),
                None => Ok((size.into(), None)),
            },
            (Some(file), None) => {
                let scale = self.scale.unwrap_or(1.0);
                if !(scale.is_finite() && scale > 0.0) {
                    return Err(Error::field(
                        format!("{path}.scale"),
                        format!("must be a finite factor > 0 (1 keeps the file's units as metres), got {scale}"),
                    ));
                }
                let given = Path::new(file);
                let file = dir.join(file);
                let mesh = TriMesh::read(&file).map_err(|e| match e {
                    // The generic advice names the working directory; a relative `mesh` starts at
                    // the scene file's.
                    Error::Io { operation, path: shown, source, .. }
                        if source.kind() == std::io::ErrorKind::NotFound && given.is_relative() =>
                    {
                        let from = if dir.as_os_str().is_empty() {
                            "the scene file's directory (here the working directory)".to_string()
                        } else {
                            format!("the scene file's directory `{}`", dir.display())
                        };
                        let fix = format!(
                            "`{path}.mesh = \"{}\"` is read relative to {from}; check the name, or give a path \
                             from there or an absolute one",
                            given.display()
                        );
                        Error::Io { operation, path: shown, fix, source }
                    }
                    other => other,
                })?;
                let shape = MeshShape::new(file.display().to_string(), &mesh, scale).map_err(|e| match e {
                    Error::Mesh { mesh, message } => {
                        Error::field(format!("{path}.scale"), format!("mesh `{mesh}` {message}"))
                    }
                    other => other,
                })?;
                Ok((shape.size(), Some(Arc::new(shape))))
            }
        }
    }

    fn into_body(self, n: usize, dir: &Path) -> Result<BodyDesc, Error> {
        let path = format!("body[{n}]");
        let (size, mesh) = self.shape(&path, dir)?;
        let (material, mass) = self.material_and_mass(&path)?;
        let pinned = self
            .pinned
            .into_iter()
            .enumerate()
            .map(|(k, p)| match p {
                PinFile::Particle(c) => Ok(Pin::Particle(c)),
                PinFile::Region(r) => Ok(Pin::Region { min: r.min.into(), max: r.max.into() }),
                PinFile::Face(name) => name.parse::<Face>().map(Pin::Face).map_err(|_| {
                    Error::field(
                        format!("{path}.pinned[{k}]"),
                        format!(
                            "unknown face \"{name}\"; use [x, y, z] lattice coordinates, a region \
                             {{ min = [x, y, z], max = [x, y, z] }} in metres, or one of \
                             \"top\", \"bottom\", \"-x\", \"+x\", \"-y\", \"+y\", \"-z\", \"+z\""
                        ),
                    )
                }),
            })
            .collect::<Result<Vec<_>, _>>()?;
        let name = match (&self.name, &mesh) {
            (Some(name), _) => name.clone(),
            (None, Some(shape)) => Path::new(&shape.name)
                .file_stem()
                .map_or_else(|| format!("body {n}"), |s| s.to_string_lossy().into_owned()),
            (None, None) => format!("body {n}"),
        };
        Ok(BodyDesc {
            name,
            size,
            spacing: self.spacing,
            origin: self.origin.into(),
            mesh,
            mass,
            material,
            velocity: self.velocity.into(),
            pinned,
        })
    }
}
