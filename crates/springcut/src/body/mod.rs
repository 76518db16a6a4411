//! A deformable body: its lattice (Eq. 1: (x/p+1)(y/p+1)(z/p+1) particles), its material, mass
//! and pins.
//!
//! The description is here; the lattice it makes and the checks of its values are in
//! `validate.rs`, the spacing chosen for the features a scene must resolve in `resolution.rs`,
//! and a mesh body's voxelizations, made once per shape and spacing, in `voxels.rs`.

mod resolution;
mod validate;
mod voxels;

pub use resolution::Resolution;

use crate::error::Error;
use crate::lattice::Lattice;
use crate::material::{LatticeConstants, Material};
use crate::mesh::{MeshSummary, RepeatedFaces, TriMesh, Voxelization};
use glam::{IVec3, Vec3};
use std::sync::Arc;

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
/// origin and scaled, and its name (the file it came from, for messages). Plain data: its
/// voxelizations are cached apart from it, by shape and spacing ([`BodyDesc::voxelization`]).
#[derive(Debug, Clone, PartialEq)]
pub struct MeshShape {
    /// The file the mesh was read from, or what the caller called it.
    pub name: String,
    /// The scale applied to the source mesh.
    pub scale: f32,
    /// The scaled mesh, its bounding box's minimum corner at the origin, without the source's
    /// repeated triangles.
    pub mesh: TriMesh,
    /// The source's repeated triangles, dropped ([`TriMesh::without_repeated_faces`]).
    pub repeated: RepeatedFaces,
}

impl MeshShape {
    /// The shape of `mesh` scaled by `scale` (finite, > 0), named `name` in messages.
    pub fn new(name: impl Into<String>, mesh: &TriMesh, scale: f32) -> Result<Self, Error> {
        let name = name.into();
        if !(scale.is_finite() && scale > 0.0) {
            return Err(Error::Mesh { mesh: name, message: format!("scale must be a finite number > 0, got {scale}") });
        }
        let (mesh, repeated) = mesh.without_repeated_faces();
        let placed = mesh.placed(scale, Vec3::ZERO);
        if !placed.vertices.iter().all(|v| v.is_finite()) {
            return Err(Error::Mesh {
                mesh: name,
                message: format!("scaled by {scale} its coordinates overflow; use a smaller scale"),
            });
        }
        Ok(Self { name, scale, mesh: placed, repeated })
    }

    /// A shape whose mesh is already placed and scaled (a snapshot's).
    pub(crate) fn restore(name: String, scale: f32, placed: TriMesh) -> Self {
        Self { name, scale, mesh: placed, repeated: RepeatedFaces::default() }
    }

    /// The scaled mesh's extents, m.
    pub fn size(&self) -> Vec3 {
        let (lo, hi) = self.mesh.bounds();
        hi - lo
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
    /// The file's repeated triangles, dropped before the summary and the voxels.
    pub repeated: RepeatedFaces,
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

    /// What `springcut` prints of body `body`: what was read (file, scale, the mesh's summary)
    /// and what was made (particles, springs, N·p³ against the mesh's volume), one line each.
    pub fn lines(&self, body: usize) -> [String; 2] {
        [
            format!(
                "mesh       body[{body}] `{}` × {}: {}",
                self.name,
                self.scale,
                self.summary.describe("m³ (scaled)")
            ),
            format!(
                "voxels     body[{body}] {} particles, {} springs at p = {} m: N·p³ = {:.6} m³, {:+.2} % of the mesh's",
                self.particles,
                self.springs,
                self.spacing,
                self.voxel_volume,
                100.0 * (self.voxel_volume / self.summary.volume - 1.0)
            ),
        ]
    }

    /// How many repeated triangles were dropped, and what to do about them.
    pub fn repeated_warning(&self) -> Option<String> {
        let RepeatedFaces { same, opposite } = self.repeated;
        (self.repeated.total() > 0).then(|| {
            format!(
                "mesh `{}` repeats triangles on the same corners ({same} exact duplicates, {opposite} with the \
                 opposite winding); they were dropped, one of each kept; remove the duplicate faces in a modelling \
                 tool (merge by distance, delete duplicate faces)",
                self.name
            )
        })
    }

    /// Where the mesh is open, why its voxels are a guess near the holes and what to do.
    pub fn open_warning(&self) -> Option<String> {
        (!self.is_closed()).then(|| {
            format!(
                "mesh `{}` is not closed ({} of {} edges open, {} non-manifold): each point's inside is a vote of \
                 three rays, so near the holes it is a guess; close the mesh in a modelling tool",
                self.name, self.summary.open_edges, self.summary.edges, self.summary.non_manifold_edges
            )
        })
    }
}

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
            repeated: shape.repeated,
            particles: v.lattice.len(),
            springs: v.lattice.spring_count(&v.lattice.full_masks()),
            spacing: self.spacing,
            voxel_volume: v.voxel_volume,
        }))
    }

    /// What voxelizing a mesh body at its spacing made; `None` for a cuboid. Made once per
    /// shape and spacing and shared: bodies cloned from one another share their shape and
    /// with it the voxelization.
    pub fn voxelization(&self) -> Result<Option<Arc<Voxelization>>, Error> {
        self.mesh.as_ref().map(|m| voxels::voxelized(m, self.spacing)).transpose()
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

    /// The lattice (Eq. 1; a mesh body's, its voxelization's), or an error naming the field.
    pub fn lattice(&self) -> Result<Lattice, Error> {
        self.lattice_in("body")
    }

    /// Number of particles, (x/p+1)(y/p+1)(z/p+1); a mesh body's, the points inside.
    pub fn particle_count(&self) -> Result<u64, Error> {
        match &self.mesh {
            Some(shape) => Ok(self.voxels_in(shape, "body")?.lattice.len() as u64),
            None => Ok(self.lattice()?.len() as u64),
        }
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
