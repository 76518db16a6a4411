//! A deformable body: its lattice (Eq. 1: (x/p+1)(y/p+1)(z/p+1) particles), its material, mass
//! and pins.

use crate::error::Error;
use crate::lattice::Lattice;
use crate::material::{LatticeConstants, Material};
use crate::mesh::{MeshSummary, TriMesh, Voxelization, voxelize};
use glam::{IVec3, Vec3};
use std::sync::{Arc, Mutex};

/// How the mass of a body is given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mass {
    /// Every particle has this mass, in kg.
    PerParticle(f32),
    /// The body's mass in kg, spread evenly over its particles.
    Total(f32),
    /// From an elastic material's density: ρ·p³ per particle, weighed by the share of its 8
    /// cells inside the body (1/2 on a face, 1/4 on an edge, 1/8 at a corner), so the body
    /// weighs ρ times its volume. [`BodyDesc::with_material`] sets it for elastic materials.
    FromDensity,
}

/// A face of the lattice, for pinning a whole layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Face {
    /// Lowest x layer.
    MinX,
    /// Highest x layer.
    MaxX,
    /// Lowest y layer (the bottom).
    MinY,
    /// Highest y layer (the top).
    MaxY,
    /// Lowest z layer.
    MinZ,
    /// Highest z layer.
    MaxZ,
}

impl Face {
    /// The scene-file names [`Face::from_str`](std::str::FromStr) accepts.
    pub const NAMES: &'static [&'static str] = &["top", "bottom", "-x", "+x", "-y", "+y", "-z", "+z"];
}

impl std::str::FromStr for Face {
    type Err = crate::error::ParseNameError;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        Ok(match name {
            "-x" => Face::MinX,
            "+x" => Face::MaxX,
            "-y" | "bottom" => Face::MinY,
            "+y" | "top" => Face::MaxY,
            "-z" => Face::MinZ,
            "+z" => Face::MaxZ,
            _ => return Err(crate::error::ParseNameError::new("face", name, Self::NAMES)),
        })
    }
}

/// Particles held in place (inverse mass 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pin {
    /// One particle, by lattice coordinates.
    Particle([u32; 3]),
    /// A whole face layer (of a mesh body's bounding box of lattice points).
    Face(Face),
    /// Every particle whose rest position lies in the box `min ..= max`, world coordinates.
    Region {
        /// Minimum corner, m.
        min: Vec3,
        /// Maximum corner, m.
        max: Vec3,
    },
}

/// The shape of a mesh body: the mesh placed with its bounding box's minimum corner at the
/// origin and scaled, its name (the file it came from, for messages), and the voxelization at
/// the last spacing asked for (voxelizing is the expensive part of building a mesh body).
#[derive(Debug)]
pub struct MeshShape {
    /// The file the mesh was read from, or what the caller called it.
    pub name: String,
    /// The scale applied to the source mesh.
    pub scale: f32,
    /// The scaled mesh, its bounding box's minimum corner at the origin.
    pub mesh: TriMesh,
    voxels: Mutex<Option<(u32, Voxelization)>>,
}

impl MeshShape {
    /// The shape of `mesh` scaled by `scale` (finite, > 0), named `name` in messages.
    pub fn new(name: impl Into<String>, mesh: &TriMesh, scale: f32) -> Result<Self, Error> {
        let name = name.into();
        if !(scale.is_finite() && scale > 0.0) {
            return Err(Error::Mesh { mesh: name, message: format!("scale must be a finite number > 0, got {scale}") });
        }
        let placed = mesh.placed(scale, Vec3::ZERO);
        if !placed.vertices.iter().all(|v| v.is_finite()) {
            return Err(Error::Mesh {
                mesh: name,
                message: format!("scaled by {scale} its coordinates overflow; use a smaller scale"),
            });
        }
        Ok(Self { name, scale, mesh: placed, voxels: Mutex::new(None) })
    }

    /// A shape whose mesh is already placed and scaled (a snapshot's).
    pub(crate) fn restore(name: String, scale: f32, placed: TriMesh) -> Self {
        Self { name, scale, mesh: placed, voxels: Mutex::new(None) }
    }

    /// The scaled mesh's extents, m.
    pub fn size(&self) -> Vec3 {
        let (lo, hi) = self.mesh.bounds();
        hi - lo
    }

    /// The voxelization at spacing `p` (computed once per spacing).
    pub fn voxelize(&self, p: f32) -> Result<Voxelization, Error> {
        let mut cache = self.voxels.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((bits, v)) = cache.as_ref()
            && *bits == p.to_bits()
        {
            return Ok(v.clone());
        }
        let v = voxelize(&self.mesh, p, &self.name)?;
        *cache = Some((p.to_bits(), v.clone()));
        Ok(v)
    }
}

impl PartialEq for MeshShape {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name && self.scale == other.scale && self.mesh == other.mesh
    }
}

/// Description of one body: a cuboid ([`BodyDesc::cuboid`]) or a triangle mesh voxelized into
/// the lattice ([`BodyDesc::from_mesh`]), with the `with_*` methods.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyDesc {
    /// Name shown in the UI and in messages.
    pub name: String,
    /// Extents in metres (x, y, z); y is up. A mesh body's is its scaled mesh's bounding box.
    pub size: Vec3,
    /// Lattice spacing p in metres.
    pub spacing: f32,
    /// A cuboid's minimum corner (its first particle); a mesh body's bounding-box minimum
    /// (its particles sit at the voxel centres, half a spacing in).
    pub origin: Vec3,
    /// The mesh of a mesh body; `None` for a cuboid.
    pub mesh: Option<Arc<MeshShape>>,
    /// Particle masses.
    pub mass: Mass,
    /// Stiffness and damping.
    pub material: Material,
    /// Initial velocity of every particle.
    pub velocity: Vec3,
    /// Pinned particles.
    pub pinned: Vec<Pin>,
}

/// What a mesh body was read and made into ([`BodyDesc::mesh_report`]), for the command line
/// and the app to show.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MeshReport {
    /// The file (or the name given in code).
    pub name: String,
    /// The scale applied to it.
    pub scale: f32,
    /// The scaled mesh: counts, how open, how wound, its volume ([`TriMesh::summary`]). An open
    /// mesh still voxelizes (three rays vote on each point) but near the holes inside is a guess.
    pub summary: MeshSummary,
    /// Particles inside.
    pub particles: usize,
    /// Intact springs between them.
    pub springs: usize,
    /// The lattice spacing p, m.
    pub spacing: f32,
    /// N·p³, the voxels' volume, m³.
    pub voxel_volume: f64,
}

impl MeshReport {
    /// Whether every edge borders exactly two triangles.
    pub fn is_closed(&self) -> bool {
        self.summary.is_closed()
    }
}

/// The smallest features a scene must resolve, for [`BodyDesc::spacing_for`]. Each is
/// optional; the budget is not.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Resolution {
    /// Depth of the narrowest blade (its width w): a spacing above it lets a slit fall
    /// between two lattice layers and cut nothing.
    pub blade_width: Option<f32>,
    /// Radius of the picking sphere: particles farther apart than twice it leave gaps where a
    /// click on the body picks nothing.
    pub pick_radius: Option<f32>,
    /// Smallest piece a cut must be able to leave, as a length: it needs at least two
    /// spacings across to be a lattice of its own (three layers of particles).
    pub min_piece: Option<f32>,
    /// Most particles the body may have.
    pub max_particles: u64,
}

impl Resolution {
    /// No feature, a budget of `max_particles`.
    pub fn within(max_particles: u64) -> Self {
        Self { blade_width: None, pick_radius: None, min_piece: None, max_particles }
    }

    /// The largest spacing every feature allows, with the feature that sets it.
    fn finest(&self) -> Result<(f32, &'static str), Error> {
        let mut best = (f32::INFINITY, "no feature");
        for (value, name, per) in [
            (self.blade_width, "blade_width", 1.0),
            (self.pick_radius, "pick_radius", 2.0),
            (self.min_piece, "min_piece", 0.5),
        ] {
            let Some(v) = value else { continue };
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::field(format!("resolution.{name}"), format!("must be a positive length, got {v}")));
            }
            if v * per < best.0 {
                best = (v * per, name);
            }
        }
        Ok(best)
    }
}

/// Relative tolerance for a size to count as a whole multiple of the spacing.
const MULTIPLE_TOLERANCE: f32 = 1e-6;

impl BodyDesc {
    /// A cuboid of `size` metres with lattice spacing `spacing`, at the origin, soft material
    /// (its density: 1 kg per particle at p = 0.1 m). Each extent must be a whole multiple of the spacing.
    pub fn cuboid(size: [f32; 3], spacing: f32) -> Result<Self, Error> {
        Self::checked("body".into(), Vec3::from_array(size), spacing, None)
    }

    /// A body at the origin of soft material, unpinned, at rest, whose lattice is checked.
    fn checked(name: String, size: Vec3, spacing: f32, mesh: Option<Arc<MeshShape>>) -> Result<Self, Error> {
        let body = Self {
            name,
            size,
            spacing,
            origin: Vec3::ZERO,
            mesh,
            mass: Mass::FromDensity,
            material: Material::default(),
            velocity: Vec3::ZERO,
            pinned: Vec::new(),
        };
        body.lattice_in("body")?;
        Ok(body)
    }

    /// A body of the shape of `mesh` (scaled by `scale`) voxelized at `spacing`, with its
    /// bounding box's minimum corner at the origin, soft material. `name` names the mesh in
    /// messages (its file, or anything the caller likes).
    pub fn from_mesh(mesh: &TriMesh, name: &str, scale: f32, spacing: f32) -> Result<Self, Error> {
        let shape = MeshShape::new(name, mesh, scale)?;
        let stem = std::path::Path::new(name).file_stem().map_or("mesh".into(), |s| s.to_string_lossy().into_owned());
        Self::checked(stem, shape.size(), spacing, Some(Arc::new(shape)))
    }

    /// A mesh body from a mesh file (OBJ, STL, PLY, glTF / GLB), as [`BodyDesc::from_mesh`].
    pub fn from_mesh_file(path: impl AsRef<std::path::Path>, scale: f32, spacing: f32) -> Result<Self, Error> {
        let path = path.as_ref();
        let mesh = TriMesh::read(path)?;
        Self::from_mesh(&mesh, &path.display().to_string(), scale, spacing)
    }

    /// What a mesh body was read and made into: the mesh's counts, how open it is, its volume
    /// against the voxels'; `None` for a cuboid.
    pub fn mesh_report(&self) -> Result<Option<MeshReport>, Error> {
        let (Some(shape), Some(v)) = (&self.mesh, self.voxelization()?) else { return Ok(None) };
        Ok(Some(MeshReport {
            name: shape.name.clone(),
            scale: shape.scale,
            summary: shape.mesh.summary(),
            particles: v.lattice.len(),
            springs: v.lattice.spring_count(&v.lattice.full_masks()),
            spacing: self.spacing,
            voxel_volume: v.voxel_volume,
        }))
    }

    /// What voxelizing a mesh body at its spacing made; `None` for a cuboid.
    pub fn voxelization(&self) -> Result<Option<Voxelization>, Error> {
        self.mesh.as_ref().map(|m| m.voxelize(self.spacing)).transpose()
    }

    /// Where lattice coordinate (0, 0, 0) sits: a cuboid's origin, half a spacing inside a mesh
    /// body's.
    pub fn lattice_origin(&self) -> Vec3 {
        if self.mesh.is_some() { self.origin + Vec3::splat(0.5 * self.spacing) } else { self.origin }
    }

    /// Sets the position of the minimum corner.
    pub fn with_origin(mut self, origin: Vec3) -> Self {
        self.origin = origin;
        self
    }

    /// Sets the material. An elastic material brings its density, so the mass becomes
    /// [`Mass::FromDensity`]; a lattice material after one gets 1 kg per particle back.
    pub fn with_material(mut self, material: Material) -> Self {
        self.material = material;
        self.mass = match (material, self.mass) {
            (Material::Elastic(_), _) => Mass::FromDensity,
            (Material::Lattice { .. }, Mass::FromDensity) => Mass::PerParticle(1.0),
            (_, mass) => mass,
        };
        self
    }

    /// Sets the mass.
    pub fn with_mass(mut self, mass: Mass) -> Self {
        self.mass = mass;
        self
    }

    /// Sets the initial velocity.
    pub fn with_velocity(mut self, velocity: Vec3) -> Self {
        self.velocity = velocity;
        self
    }

    /// Adds a pin.
    pub fn with_pin(mut self, pin: Pin) -> Self {
        self.pinned.push(pin);
        self
    }

    /// Sets the name.
    pub fn with_name(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }

    /// The coarsest spacing that resolves every feature of `needs` and keeps each extent a whole
    /// multiple of it (the longest extent divided into k cells, k growing from the fewest the
    /// features allow, until every other extent divides too), within the particle budget.
    /// Without features, the coarsest spacing whose lattice has at least two cells on the longest
    /// extent. Fails, naming the feature, when the budget cannot resolve it.
    ///
    /// For a physical material ([`Material::Elastic`]) the spacing changes only the resolution:
    /// the springs, volume term and masses are derived at it, so the body keeps its mass (ρ × its
    /// volume) and, to the discretisation error, its stiffness (`tests/spacing.rs`: a hanging
    /// bar at p and p/2 sags the same within 5 %). In the lattice form the spring constants and
    /// particle mass stay as given, so a finer spacing is a different body: stiffer, and heavier
    /// unless its mass is a total.
    pub fn spacing_for(&self, needs: &Resolution) -> Result<f32, Error> {
        let (limit, feature) = needs.finest()?;
        let size = self.size;
        if !size.is_finite() || size.min_element() < 0.0 || size.max_element() <= 0.0 {
            return Err(Error::field("body.size", format!("must be finite, >= 0 and not all zero, got {size}")));
        }
        let longest = size.max_element() as f64;
        let first = ((longest / limit as f64).ceil() as u64).max(2);
        if let Some(shape) = &self.mesh {
            // A mesh body's size is its bounding box and no extent need be a whole multiple: the
            // finest spacing the features ask for, its particles counted by voxelizing.
            let p = (longest / first as f64) as f32;
            let particles = shape
                .voxelize(p)
                .map_err(|e| match e {
                    Error::Mesh { mesh, message } => {
                        Error::field(format!("resolution.{feature}"), format!("mesh `{mesh}` {message}"))
                    }
                    other => other,
                })?
                .lattice
                .len() as u64;
            if particles > needs.max_particles {
                return Err(Error::field(
                    format!("resolution.{feature}"),
                    format!(
                        "needs a spacing of at most {p:.4e} m, which puts {particles} particles inside mesh `{}`, \
                         over the budget of {}; raise max_particles, coarsen the feature or scale the mesh down",
                        shape.name, needs.max_particles
                    ),
                ));
            }
            return Ok(p);
        }
        // In f64: a product of three u64 counts could overflow.
        let count = |p: f64| size.to_array().iter().map(|&e| (e as f64 / p).round() + 1.0).product::<f64>();
        let mut k = first;
        loop {
            let p = longest / k as f64;
            if count(p) > needs.max_particles as f64 {
                let p_needed = longest / first as f64;
                return Err(Error::field(
                    format!("resolution.{feature}"),
                    format!(
                        "needs a spacing of at most {p_needed:.4e} m ({:.0} particles), over the budget of {}; \
                         raise max_particles, coarsen the feature or shrink the body",
                        count(p_needed),
                        needs.max_particles
                    ),
                ));
            }
            let whole = size.to_array().iter().all(|&e| {
                let cells = e as f64 / p;
                (cells - cells.round()).abs() * p <= MULTIPLE_TOLERANCE as f64 * (e as f64).max(p)
            });
            if whole {
                return Ok(p as f32);
            }
            k += 1;
        }
    }

    /// The lattice (Eq. 1), or an error naming the field under `path` (e.g. `body[0]`).
    pub fn lattice(&self) -> Result<Lattice, Error> {
        self.lattice_in("body")
    }

    /// Number of particles, (x/p+1)(y/p+1)(z/p+1).
    pub fn particle_count(&self) -> Result<u64, Error> {
        Ok(self.lattice()?.len() as u64)
    }

    pub(crate) fn lattice_in(&self, path: &str) -> Result<Lattice, Error> {
        let p = self.spacing;
        if !(p.is_finite() && p > 0.0) {
            return Err(Error::field(
                format!("{path}.spacing"),
                format!("must be a positive finite length in metres, got {p}"),
            ));
        }
        if let Some(shape) = &self.mesh {
            let box_points = (0..3).map(|a| (self.size[a] as f64 / p as f64).ceil().max(1.0)).product::<f64>();
            if box_points > (u32::MAX / 2) as f64 {
                return Err(Error::TooLarge {
                    particles: box_points as u64,
                    message: format!(
                        "mesh `{}` at spacing {p} m spans {box_points:.3e} lattice points, past 32-bit indices; \
                         increase `{path}.spacing` or lower `{path}.scale`",
                        shape.name
                    ),
                });
            }
            // The voxelizer's refusals (no point inside, a box too fine to voxelize) are the
            // spacing's to fix.
            return shape.voxelize(p).map(|v| v.lattice).map_err(|e| match e {
                Error::Mesh { mesh, message } => {
                    Error::field(format!("{path}.spacing"), format!("mesh `{mesh}` {message}"))
                }
                other => other,
            });
        }
        let mut dims = [0u32; 3];
        let mut per_axis = [0.0f64; 3];
        for (axis, name) in ["x", "y", "z"].iter().enumerate() {
            let s = self.size[axis];
            let field = format!("{path}.size.{name}");
            if !(s.is_finite() && s >= 0.0) {
                return Err(Error::field(field, format!("must be a finite extent >= 0 in metres, got {s}")));
            }
            let cells = s as f64 / p as f64;
            let whole = cells.round();
            if (cells - whole).abs() * p as f64 > MULTIPLE_TOLERANCE as f64 * (s as f64).max(p as f64) {
                let (lo, hi) = (cells.floor() * p as f64, cells.ceil() * p as f64);
                return Err(Error::field(
                    field,
                    format!(
                        "= {s} is not a whole multiple of the spacing {p}; the nearest valid \
                         sizes are {lo:.6} and {hi:.6}"
                    ),
                ));
            }
            per_axis[axis] = whole + 1.0;
        }
        // Counted in f64: a count past 2^64 is said as such, never saturated.
        let total: f64 = per_axis.iter().product();
        let particles = if total < u64::MAX as f64 { total as u64 } else { u64::MAX };
        if let Some(axis) = per_axis.iter().position(|&n| n > u32::MAX as f64) {
            return Err(Error::TooLarge {
                particles,
                message: format!(
                    "`{path}.size.{}` gives {:.3e} particles along one axis, more than 2^32; increase `{path}.spacing` \
                     or reduce `{path}.size`",
                    ["x", "y", "z"][axis],
                    per_axis[axis]
                ),
            });
        }
        for (d, n) in dims.iter_mut().zip(per_axis) {
            *d = n as u32;
        }
        if total > (u32::MAX / 2) as f64 {
            return Err(Error::TooLarge {
                particles,
                message: format!("particle indices are 32-bit; increase `{path}.spacing` or reduce `{path}.size`"),
            });
        }
        Ok(Lattice::cuboid(dims))
    }

    /// Checks mass, material and velocity; `path` prefixes field names in errors.
    pub(crate) fn validate(&self, path: &str) -> Result<Lattice, Error> {
        let lattice = self.lattice_in(path)?;
        let positive = |v: f32, field: &str, what: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::field(format!("{path}.{field}"), format!("must be {what}, got {v}")))
            }
        };
        match (&self.material, self.mass) {
            (Material::Elastic(e), mass) => {
                e.validate(path)?;
                if let Some(field) = match mass {
                    Mass::PerParticle(_) => Some("mass"),
                    Mass::Total(_) => Some("total_mass"),
                    Mass::FromDensity => None,
                } {
                    return Err(Error::field(
                        format!("{path}.{field}"),
                        "an elastic material's mass is its density times the body's volume; give `density` or \
                         `mass`/`total_mass` with spring constants (the lattice form), not both",
                    ));
                }
                if let Some(axis) = (0..3).find(|&a| lattice.dims[a] < 2).filter(|_| self.mesh.is_none()) {
                    return Err(Error::field(
                        format!("{path}.size.{}", ["x", "y", "z"][axis]),
                        format!(
                            "is 0: an elastic material needs a volume, at least one spacing ({}) on every axis; \
                             give the body a thickness or use spring constants (the lattice form)",
                            self.spacing
                        ),
                    ));
                }
            }
            (Material::Lattice { stiffness: s, damping: c }, mass) => {
                match mass {
                    Mass::PerParticle(m) => positive(m, "mass", "a positive mass in kg")?,
                    Mass::Total(m) => positive(m, "total_mass", "a positive mass in kg")?,
                    Mass::FromDensity => {
                        return Err(Error::field(
                            format!("{path}.mass"),
                            "spring constants (the lattice form) have no density; give `mass` or `total_mass`",
                        ));
                    }
                }
                for (v, name) in [(s.structural, "structural"), (s.shear, "shear"), (s.bend, "bend")] {
                    if !(v.is_finite() && v >= 0.0) {
                        return Err(Error::field(
                            format!("{path}.stiffness.{name}"),
                            format!("must be a finite stiffness >= 0 in N/m, got {v}"),
                        ));
                    }
                }
                if !(c.is_finite() && *c >= 0.0) {
                    return Err(Error::field(
                        format!("{path}.damping"),
                        format!("must be a finite damping >= 0 in N·s/m, got {c}"),
                    ));
                }
            }
        }
        let field = match self.mass {
            Mass::PerParticle(_) => "mass",
            Mass::Total(_) => "total_mass",
            Mass::FromDensity => "density",
        };
        // The kernels multiply by the inverse mass: it must be a normal f32, neither zero,
        // infinite nor subnormal (whose sums and quotients lose all precision), for the lightest
        // (a corner's) and the heaviest particle alike.
        let m = self.particle_mass(&lattice);
        let lightest = if self.constants(&lattice).weighted { m / 8.0 } else { m };
        if !(m.is_normal() && lightest.is_normal() && (1.0 / lightest).is_normal()) {
            return Err(Error::field(
                format!("{path}.{field}"),
                format!(
                    "gives {m:e} kg per particle, outside {:e} .. {:e} kg, where its inverse (what the kernels \
                     multiply by) is a normal float; use a mass in that range",
                    8.0 * f32::MIN_POSITIVE,
                    1.0 / f32::MIN_POSITIVE
                ),
            ));
        }
        for (v, field) in [(self.origin, "origin"), (self.velocity, "velocity")] {
            if !v.is_finite() {
                return Err(Error::field(format!("{path}.{field}"), format!("must be finite, got {v}")));
            }
        }
        for (n, pin) in self.pinned.iter().enumerate() {
            match *pin {
                Pin::Particle(c) if (0..3).any(|a| c[a] >= lattice.dims[a]) => {
                    return Err(Error::field(
                        format!("{path}.pinned[{n}]"),
                        format!(
                            "{c:?} is outside the lattice, whose coordinates run to {:?}",
                            lattice.dims.map(|d| d - 1)
                        ),
                    ));
                }
                Pin::Particle(c) if !lattice.contains(IVec3::from_array(c.map(|v| v as i32))) => {
                    return Err(Error::field(
                        format!("{path}.pinned[{n}]"),
                        format!("{c:?} is outside the mesh: no particle there; pin a region instead"),
                    ));
                }
                Pin::Region { min, max } if !(min.is_finite() && max.is_finite() && min.cmple(max).all()) => {
                    return Err(Error::field(
                        format!("{path}.pinned[{n}]"),
                        format!("region min {min} .. max {max} must be finite with min <= max on every axis"),
                    ));
                }
                Pin::Region { min, max } if !(0..lattice.len()).any(|i| self.pins_region(&lattice, i, min, max)) => {
                    return Err(Error::field(
                        format!("{path}.pinned[{n}]"),
                        format!(
                            "region {min} .. {max} holds no particle of the body (its particles lie in {} .. {}); \
                             move or grow the region",
                            self.lattice_origin(),
                            self.lattice_origin()
                                + (IVec3::from_array(lattice.dims.map(|d| d as i32)) - 1).as_vec3() * self.spacing
                        ),
                    ));
                }
                _ => {}
            }
        }
        Ok(lattice)
    }

    /// Mass in kg of a particle with all 8 of its cells (every particle, in the lattice form).
    pub fn particle_mass(&self, lattice: &Lattice) -> f32 {
        match self.mass {
            Mass::PerParticle(m) => m,
            Mass::Total(m) => m / lattice.len() as f32,
            Mass::FromDensity => self.material.constants(self.spacing, 0.0).particle_mass as f32,
        }
    }

    /// Mass in kg of particle `i`: [`BodyDesc::particle_mass`], weighed by its share of cells
    /// ([`Lattice::mass_weight`]) when the material is elastic.
    pub fn particle_mass_at(&self, lattice: &Lattice, i: usize) -> f32 {
        let m = self.particle_mass(lattice);
        if self.constants(lattice).weighted { m * lattice.mass_weight(lattice.coord(i)) } else { m }
    }

    /// The spring constants, volume term and masses the kernels use for this body.
    pub fn constants(&self, lattice: &Lattice) -> LatticeConstants {
        let lattice_mass = match self.mass {
            Mass::PerParticle(m) => m as f64,
            Mass::Total(m) => m as f64 / lattice.len() as f64,
            Mass::FromDensity => 0.0,
        };
        let mut constants = self.material.constants(self.spacing, lattice_mass);
        // A mesh body's particles stand for whole voxels (N·p³ is its volume): nothing is weighed.
        constants.weighted &= self.mesh.is_none();
        constants
    }

    /// Initial position of particle `i`.
    pub fn rest_position(&self, lattice: &Lattice, i: usize) -> Vec3 {
        self.lattice_origin() + lattice.coord(i).as_vec3() * self.spacing
    }

    fn pins_region(&self, lattice: &Lattice, i: usize, min: Vec3, max: Vec3) -> bool {
        let x = self.rest_position(lattice, i);
        x.cmpge(min).all() && x.cmple(max).all()
    }

    /// Whether particle `i` is pinned.
    pub fn is_pinned(&self, lattice: &Lattice, i: usize) -> bool {
        let c = lattice.coord(i);
        let top = IVec3::new(lattice.dims[0] as i32, lattice.dims[1] as i32, lattice.dims[2] as i32) - 1;
        self.pinned.iter().any(|pin| match *pin {
            Pin::Particle(p) => c == IVec3::new(p[0] as i32, p[1] as i32, p[2] as i32),
            Pin::Face(Face::MinX) => c.x == 0,
            Pin::Face(Face::MaxX) => c.x == top.x,
            Pin::Face(Face::MinY) => c.y == 0,
            Pin::Face(Face::MaxY) => c.y == top.y,
            Pin::Face(Face::MinZ) => c.z == 0,
            Pin::Face(Face::MaxZ) => c.z == top.z,
            Pin::Region { min, max } => self.pins_region(lattice, i, min, max),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq1_particle_counts() {
        for (size, p, n) in [
            ([0.9, 0.9, 0.9], 0.1, 1000u64),
            ([1.0, 0.5, 0.25], 0.25, 5 * 3 * 2),
            ([0.0, 0.0, 0.0], 0.1, 1),
            ([3.1, 0.0, 0.0], 0.1, 32),
            ([6.3, 6.3, 6.3], 0.1, 64 * 64 * 64),
        ] {
            assert_eq!(BodyDesc::cuboid(size, p).unwrap().particle_count().unwrap(), n, "{size:?} / {p}");
        }
    }

    #[test]
    fn size_off_the_lattice_names_the_two_nearest_sizes() {
        let err = BodyDesc::cuboid([0.95, 0.9, 0.9], 0.1).unwrap_err().to_string();
        assert!(err.contains("body.size.x"), "{err}");
        assert!(err.contains("0.900000") && err.contains("1.000000"), "{err}");
    }

    #[test]
    fn bad_spacing_is_rejected() {
        for p in [0.0, -0.1, f32::NAN, f32::INFINITY] {
            let err = BodyDesc::cuboid([1.0; 3], p).unwrap_err();
            assert!(matches!(&err, Error::InvalidField { field, .. } if field == "body.spacing"), "{err}");
        }
    }

    #[test]
    fn a_lattice_beyond_32_bit_indices_is_too_large() {
        let err = BodyDesc::cuboid([2000.0; 3], 1.0).unwrap_err();
        assert!(matches!(err, Error::TooLarge { .. }), "{err}");
    }

    #[test]
    fn total_mass_spreads_over_particles() {
        let b = BodyDesc::cuboid([1.0, 0.0, 0.0], 0.5).unwrap().with_mass(Mass::Total(6.0));
        assert_eq!(b.particle_mass(&b.lattice().unwrap()), 2.0);
    }

    #[test]
    fn faces_pin_whole_layers() {
        let b = BodyDesc::cuboid([0.2, 0.3, 0.1], 0.1).unwrap().with_pin(Pin::Face(Face::MaxY));
        let l = b.lattice().unwrap();
        let pinned = (0..l.len()).filter(|&i| b.is_pinned(&l, i)).count();
        assert_eq!(pinned, 3 * 2);
    }
}
