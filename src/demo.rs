//! What the command line shows without a window: the app's demo run headless ([`HeadlessDemo`]:
//! cut with the scene's first blade, simulate on, write only the files asked for), and pictures
//! drawn as the app draws them ([`Picture`]), pieces pulled apart first ([`explode_pieces`]).

#[cfg(feature = "gpu")]
use std::path::Path;
use std::path::PathBuf;

use glam::Vec3;
use serde::Serialize;

use springcut::experiment::sweep_blade;
use springcut::{Backend, Blade, CutMode, CutReport, Piece, Scene, Simulation};
use springcut::{Error, IoOperation};

/// The app's demo without a window: what it is asked for.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct HeadlessDemo {
    /// Simulate what this many frames would (each the scene's substeps) instead of 2 s.
    pub frames: Option<u64>,
    /// Draw the end state here (PNG, 1280×800): the only picture written.
    pub screenshot: Option<PathBuf>,
    /// Write the [`DemoReport`] here (JSON).
    pub report: Option<PathBuf>,
}

/// What a [`HeadlessDemo`] did.
#[derive(Debug, Clone)]
pub struct DemoRun {
    /// What the report file holds (written where one was asked for).
    pub report: DemoReport,
    /// The cut, where the scene has a blade.
    pub cut: Option<CutReport>,
    /// The pieces at the end.
    pub pieces: Vec<Piece>,
}

/// The report file of a [`HeadlessDemo`]: one JSON object, its fields in this order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DemoReport {
    /// Blade steps of the cut; `null` where the scene has no blade.
    pub blade_steps: Option<u32>,
    /// Mean particle position at the end, m.
    pub centroid: [f32; 3],
    /// Mean particle position at the start, m.
    pub centroid_start: [f32; 3],
    /// The engine that ran it: `cpu` or `gpu`.
    pub engine: &'static str,
    /// The frames asked for; `null` for the 2 s default.
    pub frames: Option<u64>,
    /// Always true: the demo ran without a window.
    pub headless: bool,
    /// Links the cut broke; `null` where the scene has no blade.
    pub links_cut: Option<u32>,
    /// Particles simulated.
    pub particles: usize,
    /// Pieces at the end.
    pub pieces: usize,
    /// Integration steps after the cut.
    pub steps: u64,
    /// Simulated time at the end, s.
    pub time: f64,
}

impl HeadlessDemo {
    /// Runs the demo on `scene` with [`Backend::Auto`]: the scene's first blade swept through
    /// the body, then 2 s (or `frames` frames) simulated; the picture and the report are written
    /// only where they were asked for, so no file appears that the caller did not name.
    pub fn run(&self, scene: &Scene) -> Result<DemoRun, Error> {
        #[cfg(not(feature = "gpu"))]
        if self.screenshot.is_some() {
            return Err(Error::on(
                springcut::Argument::DemoScreenshot,
                "is drawn by the GPU renderer, and this springcut was built without the `gpu` feature",
            ));
        }
        let mut sim = crate::cluster::lead(Simulation::builder().backend(Backend::Auto)).build(scene)?;
        let start = sim.centroid()?;
        let mut blade = scene.blades.first().copied();
        let cut = match blade.as_mut() {
            Some(b) => Some(sweep_blade(&mut sim, b, CutMode::Swept, None)?),
            None => None,
        };
        let params = sim.sim_params();
        let steps = match self.frames {
            Some(frames) => frames.saturating_mul(u64::from(params.substeps.max(1))),
            None => (2.0 / params.dt as f64) as u64,
        };
        sim.step(steps)?;
        #[cfg(feature = "gpu")]
        if let Some(out) = &self.screenshot {
            Picture { size: [1280, 800], blade, particles: false, smooth: false }.save(&sim, out)?;
        }
        let report = DemoReport {
            blade_steps: cut.as_ref().map(|c| c.1),
            centroid: sim.centroid()?.to_array(),
            centroid_start: start.to_array(),
            engine: sim.engine_choice().engine.name(),
            frames: self.frames,
            headless: true,
            links_cut: cut.as_ref().map(|c| c.0.links_cut),
            particles: sim.particle_count(),
            pieces: sim.piece_count(),
            steps,
            time: sim.time(),
        };
        if let Some(path) = &self.report {
            let text = serde_json::to_string(&report).expect("a demo report serialises");
            std::fs::write(path, text).map_err(|source| Error::io(IoOperation::WriteReport, path, source))?;
        }
        Ok(DemoRun { report, cut: cut.map(|c| c.0), pieces: sim.pieces()? })
    }
}

/// A picture of a simulation as the app shows it (room on, no springs or strain).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Picture {
    /// Width and height in pixels.
    pub size: [u32; 2],
    /// A blade to draw.
    pub blade: Option<Blade>,
    /// Every particle as a sphere instead of the surfaces.
    pub particles: bool,
    /// The surfaces shaded smoothly (with creases) instead of each triangle flat.
    pub smooth: bool,
}

#[cfg(feature = "gpu")]
impl Picture {
    /// Draws `sim` to the PNG `out` with a renderer on the simulation's device (or a new one
    /// for the CPU engine), and returns that renderer.
    pub fn save(&self, sim: &Simulation, out: &Path) -> Result<springcut::render::Renderer, Error> {
        use springcut::render::{Renderer, View, default_camera};
        let mut renderer = Renderer::for_simulation(sim, wgpu::TextureFormat::Rgba8UnormSrgb)?;
        let camera = default_camera(sim)?;
        let base = if self.particles { View::particles(camera, self.size) } else { View::new(camera, self.size) };
        let view = View { blade: self.blade, smooth: self.smooth, ..base };
        renderer.render_image(sim, &view)?.save_png(out)?;
        Ok(renderer)
    }
}

/// Moves each piece `distance` (m) away from the pieces' common centre, horizontally: an
/// exploded view that shows the cut faces.
pub fn explode_pieces(sim: &mut Simulation, distance: f32) -> Result<(), Error> {
    let pieces = sim.pieces()?;
    let centre = pieces.iter().map(|p| p.centroid).sum::<Vec3>() / pieces.len().max(1) as f32;
    let mut x = sim.positions()?;
    for piece in &pieces {
        let away = (piece.centroid - centre) * Vec3::new(1.0, 0.0, 1.0);
        let shift = away.normalize_or_zero() * distance;
        piece.particles.iter().for_each(|&i| x[i as usize] += shift);
    }
    sim.set_positions(&x)
}
