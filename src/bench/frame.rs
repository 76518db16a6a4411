//! What the surfaces add to a frame: the app's frame (the scene's substeps on the GPU engine,
//! then the picture, drawn on the same device) offscreen, with a mesh body's surface of about
//! [`SURFACE_TRIANGLES`](super::SURFACE_TRIANGLES) triangles drawn (flat, and smooth), with no
//! body drawn, and with the particles as spheres.

use std::time::Instant;

use serde::Serialize;

use super::shapes::surface_sphere_scene;
use springcut::Error;
use springcut::Scene;
use springcut::render::{Renderer, View, default_camera};
use springcut::{Backend, Simulation};

/// The picture's size: the app's default window.
const SIZE: [u32; 2] = [1280, 800];

/// At least this many frames of each view (five rounds of four).
const ROUNDS: usize = 5;

/// `{"case": "frame", …}`: a frame's time with and without the surfaces drawn.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameCase {
    /// The GPU adapter.
    pub adapter: String,
    /// Particles of the body (a sphere `n` spacings across).
    pub particles: usize,
    /// Triangles of its surface.
    pub triangles: usize,
    /// Simulation steps per frame (the scene's substeps).
    pub substeps: u32,
    /// Milliseconds per frame drawing no body (the room only): the simulation's share.
    pub ms_without_bodies: f64,
    /// Milliseconds per frame drawing the surface (the app's default view: flat shading).
    pub ms_with_surface: f64,
    /// Milliseconds per frame drawing the surface shaded smoothly (`View::smooth`).
    pub ms_with_smooth: f64,
    /// Milliseconds per frame drawing each particle as a sphere instead.
    pub ms_with_particles: f64,
    /// What drawing the surface adds to a frame: `ms_with_surface / ms_without_bodies − 1`.
    pub surface_share: f64,
    /// The same shaded smoothly: `ms_with_smooth / ms_without_bodies − 1`.
    pub smooth_share: f64,
    /// Frames of each view, the four in turn; the times are medians.
    pub rounds: usize,
}

/// The frame case for [`surface_sphere_scene`]`(base, n)`; `seconds` in all.
pub fn frame_case(base: &Scene, n: u32, seconds: f64) -> Result<FrameCase, Error> {
    let scene = surface_sphere_scene(base, n)?;
    let mut sim = Simulation::new(&scene, Backend::Gpu)?;
    let mut renderer = Renderer::for_simulation(&sim, wgpu::TextureFormat::Rgba8UnormSrgb)?;
    let camera = default_camera(&sim)?;
    let surface = View::new(camera, SIZE);
    let views = [
        View { surfaces: false, ..surface.clone() },
        surface.clone(),
        View::particles(camera, SIZE),
        View { smooth: true, ..surface.clone() },
    ];
    let targets = renderer.offscreen(SIZE);
    let (colour, depth) =
        (targets.colour.create_view(&Default::default()), targets.depth.create_view(&Default::default()));
    let substeps = scene.sim.substeps.max(1);
    let frame = |sim: &mut Simulation, renderer: &mut Renderer, view: &View| -> Result<(), Error> {
        sim.step(substeps as u64)?;
        renderer.draw(sim, view, &colour, &depth)?;
        let device = &renderer.context().device;
        device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| Error::gpu_because("waiting for the frame", e))?;
        Ok(())
    };
    // Warm-up: pipelines, the surface's upload.
    for view in &views {
        frame(&mut sim, &mut renderer, view)?;
    }
    // The four views frame by frame in turn, each frame timed: lavapipe's speed drifts over
    // seconds (rounds of whole seconds per view read 4–31 % for the same build), one frame's
    // neighbours share its drift.
    let mut times = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
    let start = Instant::now();
    while times[0].len() < 3 * ROUNDS || start.elapsed().as_secs_f64() < seconds {
        for (view, t) in views.iter().zip(&mut times) {
            let begun = Instant::now();
            frame(&mut sim, &mut renderer, view)?;
            t.push(begun.elapsed().as_secs_f64() * 1e3);
        }
    }
    let rounds = times[0].len();
    let [bare, with_surface, with_particles, with_smooth] = times.map(|mut t| {
        t.sort_by(f64::total_cmp);
        t[t.len() / 2]
    });
    Ok(FrameCase {
        adapter: sim.adapter_info().map(|a| a.name.clone()).unwrap_or_default(),
        particles: sim.particle_count(),
        triangles: sim.surfaces().iter().map(|s| s.triangles.len()).sum(),
        substeps,
        ms_without_bodies: bare,
        ms_with_surface: with_surface,
        ms_with_particles: with_particles,
        ms_with_smooth: with_smooth,
        surface_share: with_surface / bare - 1.0,
        smooth_share: with_smooth / bare - 1.0,
        rounds,
    })
}
