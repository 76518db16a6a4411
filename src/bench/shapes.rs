//! Mesh bodies against cuboids: what a particle inside a sphere or a torus costs per step and in
//! memory, against a cube of about the same particle count, measured interleaved.

use serde::Serialize;

use super::step::bench_scene;
use super::timing::time_steps;
use springcut::BodyDesc;
use springcut::Error;
use springcut::Scene;
use springcut::mesh::TriMesh;
use springcut::{Backend, Simulation};

/// `{"case": "shape", …}`: one shape against its cube, on one engine.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShapeCase {
    /// `sphere` or `torus`.
    pub shape: String,
    /// The engine that ran it (`cpu`, `gpu`).
    pub engine: String,
    /// Particles inside the shape.
    pub particles: usize,
    /// Lattice points of the shape's bounding box (what a dense box would hold).
    pub box_points: usize,
    /// Particles of the cube it is compared with (the nearest cube to `particles`).
    pub cube_particles: usize,
    /// Nanoseconds per particle-step of the shape, median of the rounds.
    pub ns_per_particle_step: f64,
    /// The same for the cube, measured in the same rounds.
    pub cube_ns_per_particle_step: f64,
    /// `ns_per_particle_step / cube_ns_per_particle_step`.
    pub time_ratio: f64,
    /// Bytes of engine state per particle of the shape.
    pub bytes_per_particle: u64,
    /// The cube's.
    pub cube_bytes_per_particle: u64,
    /// `bytes_per_particle / cube_bytes_per_particle`.
    pub memory_ratio: f64,
    /// Rounds measured (shape and cube alternating).
    pub rounds: usize,
}

/// Rounds of shape and cube alternating: drift on a shared machine moves both alike.
const ROUNDS: usize = 5;

/// The sphere and the torus of `n` spacings across (the torus `n` × 0.3n × `n`), made of the
/// first body of `base`'s material and spacing, each against a cube of about as many
/// particles, on `backend`; `seconds` per shape in all.
pub fn shape_cases(base: &Scene, n: u32, backend: Backend, seconds: f64) -> Result<Vec<ShapeCase>, Error> {
    let p = base.body().spacing;
    let d = n as f32 * p;
    let shapes =
        [("sphere", TriMesh::uv_sphere(d / 2.0, 48, 96)), ("torus", TriMesh::torus(0.35 * d, 0.15 * d, 96, 48))];
    let mut cases = Vec::new();
    for (name, mesh) in shapes {
        let shape_scene = mesh_scene(base, &mesh, name, n)?;
        let particles = shape_scene.layout()?.len();
        let side = (particles as f64).cbrt().round().max(2.0) as u32;
        let cube_scene = bench_scene(&base.clone().with_cube_of(side)?);
        let mut sims = [Simulation::new(&shape_scene, backend)?, Simulation::new(&cube_scene, backend)?];
        for sim in &mut sims {
            sim.step(2)?;
        }
        let mut times = [Vec::new(), Vec::new()];
        for _ in 0..ROUNDS {
            for (sim, t) in sims.iter_mut().zip(&mut times) {
                let per_step = time_steps(sim, seconds / (2 * ROUNDS) as f64)?;
                t.push(per_step * 1e9 / sim.particle_count() as f64);
            }
        }
        let [shape_ns, cube_ns] = times.map(|mut t| {
            t.sort_by(f64::total_cmp);
            t[t.len() / 2]
        });
        let [shape_bytes, cube_bytes] = [sims[0].bytes_per_particle(), sims[1].bytes_per_particle()];
        let lattice = shape_scene.body().lattice()?;
        cases.push(ShapeCase {
            shape: name.into(),
            engine: super::engine_name(&sims[0]).into(),
            particles,
            box_points: lattice.dims.iter().map(|&d| d as usize).product(),
            cube_particles: sims[1].particle_count(),
            ns_per_particle_step: shape_ns,
            cube_ns_per_particle_step: cube_ns,
            time_ratio: shape_ns / cube_ns,
            bytes_per_particle: shape_bytes,
            cube_bytes_per_particle: cube_bytes,
            memory_ratio: shape_bytes as f64 / cube_bytes as f64,
            rounds: ROUNDS,
        });
    }
    Ok(cases)
}

/// `base` with its body replaced by `mesh` at the body's spacing and material, placed where a
/// cube of `n` would be.
/// The surface benchmarks' size: the 100 k triangles.
pub const SURFACE_TRIANGLES: u32 = 100_000;

/// A sphere `n` spacings across of `base`'s first body's material and spacing, its surface a UV
/// sphere of about [`SURFACE_TRIANGLES`] triangles: the body the surface benchmarks draw and cut.
pub fn surface_sphere_scene(base: &Scene, n: u32) -> Result<Scene, Error> {
    let p = base.body().spacing;
    // A UV sphere of r rings has 2r × 2r triangles (quads of two on 2r segments).
    let rings = ((SURFACE_TRIANGLES as f64 / 4.0).sqrt()).round() as u32;
    let mesh = TriMesh::uv_sphere(n as f32 * p / 2.0, rings, 2 * rings);
    mesh_scene(base, &mesh, "sphere", n)
}

pub(super) fn mesh_scene(base: &Scene, mesh: &TriMesh, name: &str, n: u32) -> Result<Scene, Error> {
    let mut scene = base.clone().with_cube_of(n + 1)?;
    let cube = scene.body().clone();
    let body = BodyDesc::from_mesh(mesh, name, 1.0, cube.spacing)?;
    scene.bodies[0] = BodyDesc { mesh: body.mesh, size: body.size, name: name.into(), ..cube };
    scene.validate()?;
    Ok(bench_scene(&scene))
}
