//! The cost of one blade step, with and without culling.

use std::time::Instant;

use serde::Serialize;

use super::BenchLine;
use super::report::engine_name;
use super::shapes::surface_sphere_scene;
use springcut::CutMode;
use springcut::Error;
use springcut::Scene;
use springcut::experiment::benchmark_blade;
use springcut::{Backend, Simulation};

/// `{"case": "cut", …}`: one blade position cut again and again.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CutCase {
    /// Particles in the scene.
    pub particles: usize,
    /// [`engine_name`].
    pub backend: &'static str,
    /// The GPU adapter in use, or the one `auto` passed over.
    pub adapter: Option<String>,
    /// Whether the cut culled particles far from the blade (or tested every link).
    pub culling: bool,
    /// Mean seconds per cut.
    pub seconds_per_blade_step: f64,
    /// Particles whose links the last cut examined.
    pub particles_tested: u32,
    /// Link tests of the last cut.
    pub links_tested: u32,
    /// Cuts timed.
    pub repeats: u32,
}

/// `{"case": "cut_advancing", …}`: blade steps that break links, relabel the pieces and slit
/// the surfaces (means over `ADVANCING_STEPS`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CutAdvancingCase {
    /// Particles in the scene.
    pub particles: usize,
    /// [`engine_name`].
    pub backend: &'static str,
    /// Seconds of a step, the surface update included.
    pub seconds_per_blade_step: f64,
    /// Of which the surfaces' update (the slit along the blade's plane, the new bindings).
    pub surface_seconds_per_blade_step: f64,
    /// The surface update's time over the rest of the step's (the cut itself).
    pub surface_to_cut: f64,
    /// Links they broke.
    pub links_cut: u32,
    /// Pieces after them.
    pub pieces: usize,
    /// Seconds per brute-force cut over seconds per culled cut.
    pub culling_speedup: f64,
}

/// `{"case": "cut_surface", …}`: the benchmark blade stepped into a mesh sphere with a
/// [`SURFACE_TRIANGLES`](super::SURFACE_TRIANGLES)-triangle surface ([`cut_surface_case`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CutSurfaceCase {
    /// Particles in the scene.
    pub particles: usize,
    /// Triangles of the sphere's surface before the cut.
    pub triangles: usize,
    /// [`engine_name`].
    pub backend: &'static str,
    /// Blade steps timed.
    pub steps: u32,
    /// Mean seconds of a step, the surface update included.
    pub seconds_per_blade_step: f64,
    /// Of which the surface's update.
    pub surface_seconds_per_blade_step: f64,
    /// The surface update's time over the rest of the steps' (the cut itself).
    pub surface_to_cut: f64,
    /// Triangles of the surface after the last step.
    pub triangles_after: usize,
}

/// Blade steps the advancing case measures.
pub(super) const ADVANCING_STEPS: u32 = 5;

/// Blade steps the surface case measures: half a spacing each, so 16 spacings into the sphere,
/// about half way through one 32 spacings across.
const SURFACE_STEPS: u32 = 32;

/// Time per blade step with and without culling, for the [`benchmark_blade`]: after a first step
/// into the body, the same position is cut again and again for about `seconds / 2` each (no
/// links left to break there, so no relabelling), which times exactly the link tests that
/// culling saves; then `ADVANCING_STEPS` advancing steps that break links, relabel and slit the
/// surfaces. Each of the three
/// lines goes to `emit` as soon as it is measured.
pub fn cut_cases(scene: &Scene, backend: Backend, seconds: f64, emit: &mut dyn FnMut(BenchLine)) -> Result<(), Error> {
    let mut sim = Simulation::new(scene, backend)?;
    sim.step(2)?;
    let mut blade = benchmark_blade(scene)?;
    sim.advance_blade(&mut blade, CutMode::Swept)?;
    sim.advance_blade(&mut blade, CutMode::Swept)?;
    let mut per_step = Vec::new();
    for culling in [true, false] {
        let mut n = 0u32;
        let mut report = None;
        let start = Instant::now();
        while start.elapsed().as_secs_f64() < seconds / 2.0 || n < 3 {
            report = Some(if culling {
                sim.cut(&blade, CutMode::Swept)?
            } else {
                sim.cut_brute_force(&blade, CutMode::Swept)?
            });
            n += 1;
        }
        let t = start.elapsed().as_secs_f64() / n as f64;
        per_step.push(t);
        let r = report.expect("at least one cut");
        emit(BenchLine::Cut(CutCase {
            particles: sim.particle_count(),
            backend: engine_name(&sim),
            adapter: sim.adapter_info().map(|a| a.name.clone()),
            culling,
            seconds_per_blade_step: t,
            particles_tested: r.particles_tested,
            links_tested: r.links_tested,
            repeats: n,
        }));
    }
    let (mut total, mut surface, mut links_cut, mut pieces) = (0.0, 0.0, 0, 0);
    for _ in 0..ADVANCING_STEPS {
        let start = Instant::now();
        let r = sim.advance_blade(&mut blade, CutMode::Swept)?;
        total += start.elapsed().as_secs_f64();
        surface += sim.last_surface_update().as_secs_f64();
        (links_cut, pieces) = (links_cut + r.links_cut, r.pieces);
    }
    let steps = ADVANCING_STEPS as f64;
    emit(BenchLine::CutAdvancing(CutAdvancingCase {
        particles: sim.particle_count(),
        backend: engine_name(&sim),
        seconds_per_blade_step: total / steps,
        surface_seconds_per_blade_step: surface / steps,
        surface_to_cut: surface / (total - surface),
        links_cut,
        pieces,
        culling_speedup: per_step[1] / per_step[0],
    }));
    Ok(())
}

/// The cost of a cut's surface update on a big surface: the [`benchmark_blade`] stepped
/// `SURFACE_STEPS` times into [`surface_sphere_scene`]`(base, n)`, each step's surface update
/// ([`Simulation::last_surface_update`]) against the rest of it.
pub fn cut_surface_case(base: &Scene, n: u32, backend: Backend) -> Result<CutSurfaceCase, Error> {
    let scene = surface_sphere_scene(base, n)?;
    let mut sim = Simulation::new(&scene, backend)?;
    sim.step(2)?;
    let triangles = sim.surfaces().iter().map(|s| s.triangles.len()).sum();
    let mut blade = benchmark_blade(&scene)?;
    let (mut total, mut surface) = (0.0, 0.0);
    for _ in 0..SURFACE_STEPS {
        let start = Instant::now();
        sim.advance_blade(&mut blade, CutMode::Swept)?;
        total += start.elapsed().as_secs_f64();
        surface += sim.last_surface_update().as_secs_f64();
    }
    let steps = SURFACE_STEPS as f64;
    Ok(CutSurfaceCase {
        particles: sim.particle_count(),
        triangles,
        backend: engine_name(&sim),
        steps: SURFACE_STEPS,
        seconds_per_blade_step: total / steps,
        surface_seconds_per_blade_step: surface / steps,
        surface_to_cut: surface / (total - surface),
        triangles_after: sim.surfaces().iter().map(|s| s.triangles.len()).sum(),
    })
}
