//! The cut-resolution sweep's point: cut-demo's block cut at one spacing against the exact
//! halves.

use std::time::Instant;

use super::CutResolutionPoint;
use springcut::Error;
use springcut::Scene;
use springcut::{Backend, Simulation};

/// Cuts cut-demo's block (its blade, swept down through it) at `spacing` and compares the
/// pieces with the exact prisms. Geometry only: no gravity, no steps between blade steps.
pub fn cut_resolution_point(spacing: f32) -> Result<CutResolutionPoint, Error> {
    use glam::{DVec3, Vec3};
    let origin = Vec3::new(1.5, 0.0, 1.5);
    let body = springcut::BodyDesc::cuboid([1.0; 3], spacing)?.with_origin(origin);
    let mut scene = Scene::new(body);
    scene.forces.gravity = Vec3::ZERO;
    let mut sim = Simulation::new(&scene, Backend::Cpu)?;
    let mut blade =
        springcut::Blade::new(Vec3::new(1.4, 1.2, 1.4), Vec3::new(2.6, 1.2, 2.6), Vec3::new(2.0, 2.0, 2.0), 0.2)?;
    blade.set_step(0.05)?;
    let whole: f64 = sim.piece_meshes()?.iter().map(|p| p.mesh.signed_volume()).sum();
    let start = Instant::now();
    let (report, _) = springcut::experiment::sweep_blade(&mut sim, &mut blade, springcut::CutMode::Swept, None)?;
    let seconds = start.elapsed().as_secs_f64();
    // The plane through the block's centre halves its surface's volume exactly.
    let surface_volume_error =
        (sim.piece_meshes()?.iter()).map(|p| (p.mesh.signed_volume() / (whole / 2.0) - 1.0).abs()).fold(0.0, f64::max);
    let pieces = sim.pieces()?;
    let n = sim.particle_count() as f64;
    let o = origin.as_dvec3();
    let prisms = [o + DVec3::new(2.0 / 3.0, 0.5, 1.0 / 3.0), o + DVec3::new(1.0 / 3.0, 0.5, 2.0 / 3.0)];
    let (mut mass_error, mut centroid_error) = (0.0f64, 0.0f64);
    for piece in &pieces {
        mass_error = mass_error.max((piece.particles.len() as f64 / n - 0.5).abs());
        let c = piece.centroid.as_dvec3();
        let nearest = prisms.iter().map(|p| (c - *p).length()).fold(f64::INFINITY, f64::min);
        centroid_error = centroid_error.max(nearest);
    }
    Ok(CutResolutionPoint {
        spacing: spacing as f64,
        particles: sim.particle_count(),
        pieces: report.pieces.max(pieces.len()),
        mass_error,
        centroid_error,
        surface_volume_error,
        seconds,
    })
}
