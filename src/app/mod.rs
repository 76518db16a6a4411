//! The desktop app (feature `app`): a winit window sharing one wgpu device between the
//! simulation and the renderer, egui panels, camera controls and the tools (select, drag,
//! blade, cut). Everything it does to the simulation goes through the library's interaction
//! API, so the window adds no physics of its own.

mod panels;
pub mod script;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use glam::Vec2;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

use crate::blade::{Blade, CutMode};
use crate::error::Error;
use crate::gpu::context::GpuContext;
use crate::interaction::{BladeEditor, BladePoint, Camera, Drag, click_point, click_select};
use crate::render::{Renderer, View, default_camera};
use crate::scene::Scene;
use crate::simulation::Simulation;
use script::{Action, Script};

/// How to run the app.
#[derive(Debug, Clone, Default)]
pub struct AppOptions {
    /// Scene file.
    pub scene: PathBuf,
    /// Quit after this many frames (window tests).
    pub frames: Option<u64>,
    /// Save the last frame here.
    pub screenshot: Option<PathBuf>,
    /// Scripted input.
    pub script: Option<Script>,
    /// Replaces the body by an N×N×N cube (as `springcut run --size`).
    pub size: Option<u32>,
    /// Write what the run ended with here (JSON: frames, time, selection, centroid at start and end, blade, every error shown, camera), for window tests.
    pub report: Option<PathBuf>,
}

/// The tool the left mouse button uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tool {
    /// Click toggles a particle's selection.
    Select,
    /// Press and move pulls a particle.
    Drag,
    /// Three clicks place A, B and D.
    Blade,
    /// Keys and buttons advance the blade.
    Cut,
}

/// Opens the window and runs until it is closed (or the scripted frames are done). Fails with
/// [`Error::NoDisplay`] where no display is available.
pub fn run(options: AppOptions) -> Result<(), Error> {
    let event_loop = EventLoop::new().map_err(|e| Error::no_display("opening the event loop", e))?;
    let mut scene = Scene::from_file(&options.scene)?;
    if let Some(n) = options.size {
        scene = scene.with_cube_of(n)?;
    }
    let mut app = App::new(scene, options);
    let start = Instant::now();
    event_loop.run_app(&mut app).map_err(|e| Error::no_display("running the event loop", e))?;
    if let (Some(path), Some(report)) = (&app.options.report, app.report()) {
        std::fs::write(path, report.to_string())
            .map_err(|source| Error::io(crate::error::IoOperation::WriteReport, path, source))?;
    }
    if let Some(sim) = &app.sim {
        let seconds = start.elapsed().as_secs_f64();
        println!(
            "{} frames in {seconds:.2} s ({:.1} FPS incl. start-up; last {:.1} FPS), {} particles, {:.3} s simulated",
            app.frame,
            app.frame as f64 / seconds,
            app.ui.stats.fps,
            sim.particle_count(),
            sim.time()
        );
    }
    match app.failure.take() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

struct Gfx {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    depth: wgpu::TextureView,
    renderer: Renderer,
    egui: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
}

/// What the panels edit and show.
pub(crate) struct Ui {
    pub(crate) scene: Scene,
    pub(crate) playing: bool,
    pub(crate) single_step: bool,
    pub(crate) rebuild: bool,
    pub(crate) tool: Tool,
    pub(crate) blade: Option<Blade>,
    pub(crate) blade_width: f32,
    pub(crate) blade_step: f32,
    pub(crate) mode: CutMode,
    pub(crate) continuous: bool,
    /// Blade speed in continuous mode, metres per simulated second.
    pub(crate) blade_speed: f32,
    /// Distance the continuous blade still owes, metres.
    pub(crate) blade_travel: f32,
    pub(crate) drag_strength: f32,
    pub(crate) error: Option<String>,
    pub(crate) help: bool,
    pub(crate) springs: bool,
    pub(crate) strain: bool,
    pub(crate) stats: Stats,
    pub(crate) advance: i32,
    /// The body the Body panel (and a script's `size`, `spacing`) edits.
    pub(crate) body: usize,
    /// The engine asked for in the Simulation panel; `Auto` takes the CPU engine when the
    /// window's adapter is a software rasteriser.
    pub(crate) backend: crate::Backend,
    /// The panel changed `backend`: move the running simulation over.
    pub(crate) switch_engine: bool,
}

#[derive(Default, Clone)]
pub(crate) struct Stats {
    pub(crate) fps: f32,
    pub(crate) sim_ms: f32,
    pub(crate) particle_steps: f64,
    pub(crate) particles: usize,
    pub(crate) springs: usize,
    pub(crate) pieces: usize,
    pub(crate) adapter: String,
    /// The engine stepping the simulation, and why.
    pub(crate) engine: String,
    /// Implicit Euler's last solve: CG iterations and relative residual.
    pub(crate) solver: Option<crate::SolverReport>,
}

struct App {
    options: AppOptions,
    gfx: Option<Gfx>,
    sim: Option<Simulation>,
    ui: Ui,
    camera: Camera,
    editor: BladeEditor,
    drag: Option<Drag>,
    /// A blade point grabbed with the Blade tool.
    moving: Option<BladePoint>,
    /// What the last frame showed (for the screenshot): the 3D view and the UI's paint jobs.
    last_view: Option<View>,
    last_ui: Option<(Vec<egui::ClippedPrimitive>, egui_wgpu::ScreenDescriptor)>,
    cursor: Vec2,
    orbiting: Option<Vec2>,
    panning: Option<Vec2>,
    frame: u64,
    last_frame: Instant,
    scripted_drag: Option<(Vec2, Vec2, u64, u64)>,
    failure: Option<Error>,
    /// The body's centroid when the simulation was first built (for the report).
    start_centroid: Option<glam::Vec3>,
    /// Every distinct error the panel showed, in order (for the report).
    errors_seen: Vec<String>,
}

impl Ui {
    /// A blade from points typed into the panel; a bad one (A = B, …) is shown as the error and
    /// the current blade stays.
    pub(crate) fn edit_blade(&mut self, a: glam::Vec3, b: glam::Vec3, d: glam::Vec3) {
        self.accept_blade(Blade::new(a, b, d, self.blade_width));
    }

    /// Takes a new blade (with the current Δs) or shows why it cannot.
    pub(crate) fn accept_blade(&mut self, blade: Result<Blade, Error>) {
        match blade.and_then(|mut b| b.set_step(self.blade_step).map(|_| b)) {
            Ok(b) => {
                self.blade = Some(b);
                self.error = None;
            }
            Err(e) => self.error = Some(e.with_causes()),
        }
    }
}

impl App {
    fn new(scene: Scene, options: AppOptions) -> Self {
        let blade = scene.blades.first().copied();
        let ui = Ui {
            blade_width: blade.map_or(0.2, |b| b.width()),
            blade_step: blade.map_or(0.05, |b| b.step_length()),
            blade,
            scene,
            playing: true,
            single_step: false,
            rebuild: false,
            tool: Tool::Select,
            mode: CutMode::Swept,
            continuous: false,
            blade_speed: 0.5,
            blade_travel: 0.0,
            drag_strength: 200.0,
            error: None,
            help: false,
            springs: false,
            strain: false,
            stats: Stats::default(),
            advance: 0,
            body: 0,
            backend: crate::Backend::Auto,
            switch_engine: false,
        };
        Self {
            options,
            gfx: None,
            sim: None,
            ui,
            camera: Camera::default(),
            editor: BladeEditor::new(),
            drag: None,
            moving: None,
            last_view: None,
            last_ui: None,
            cursor: Vec2::ZERO,
            orbiting: None,
            panning: None,
            frame: 0,
            last_frame: Instant::now(),
            scripted_drag: None,
            failure: None,
            start_centroid: None,
            errors_seen: Vec::new(),
        }
    }

    fn viewport(&self) -> Vec2 {
        self.gfx.as_ref().map_or(Vec2::ONE, |g| Vec2::new(g.config.width as f32, g.config.height as f32))
    }

    fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<(), Error> {
        let attributes = Window::default_attributes()
            .with_title("springcut")
            .with_inner_size(winit::dpi::LogicalSize::new(1280, 800));
        let window =
            Arc::new(event_loop.create_window(attributes).map_err(|e| Error::no_display("creating the window", e))?);
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| Error::gpu_because("creating the window surface", e))?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            compatible_surface: Some(&surface),
            ..Default::default()
        }))
        .map_err(|e| Error::NoAdapter {
            reason: "no adapter can draw to this window".into(),
            source: Some(e.into()),
        })?;
        let ctx = GpuContext::open(&adapter)?;
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(&adapter, size.width.max(1), size.height.max(1))
            .ok_or_else(|| Error::gpu("configuring the window surface: the adapter does not support it"))?;
        config.format = config.format.add_srgb_suffix();
        surface.configure(&ctx.device, &config);
        let renderer = Renderer::new(ctx.clone(), config.format);
        let depth = depth_view(&ctx.device, config.width, config.height);
        let egui = egui::Context::default();
        install_system_font(&egui);
        let egui_state = egui_winit::State::new(egui.clone(), egui::ViewportId::ROOT, &window, None, None, None);
        let egui_renderer = egui_wgpu::Renderer::new(&ctx.device, config.format, egui_wgpu::RendererOptions::default());
        let sim = self.engine_options(&ctx).build(&self.ui.scene)?;
        self.camera = default_camera(&sim)?;
        self.start_centroid = Some(sim.centroid()?);
        self.ui.stats.adapter = ctx.info.name.clone();
        self.sim = Some(sim);
        self.gfx = Some(Gfx { window, surface, config, depth, renderer, egui, egui_state, egui_renderer });
        Ok(())
    }

    /// The engine the Simulation panel asks for, on the renderer's device where it is the GPU
    /// engine (so the renderer draws its buffers without a readback).
    fn engine_options(&self, ctx: &GpuContext) -> crate::SimulationBuilder {
        Simulation::builder().context(ctx.clone()).backend(self.ui.backend)
    }

    /// Moves the running simulation onto the engine the panel now asks for.
    fn switch_engine(&mut self) {
        let Some(gfx) = &self.gfx else { return };
        let options = self.engine_options(gfx.renderer.context());
        if let Some(Err(e)) = self.sim.as_mut().map(|sim| sim.switch_engine(options)) {
            self.ui.error = Some(e.with_causes());
        }
    }

    fn rebuild(&mut self) {
        let Some(gfx) = &self.gfx else { return };
        match self.engine_options(gfx.renderer.context()).build(&self.ui.scene) {
            Ok(sim) => {
                self.sim = Some(sim);
                self.ui.error = None;
            }
            // Bad input keeps the last good scene running.
            Err(e) => self.ui.error = Some(e.with_causes()),
        }
    }

    fn left_press(&mut self, pixel: Vec2) {
        let viewport = self.viewport();
        let (Some(sim), cam) = (self.sim.as_mut(), self.camera) else { return };
        let result = match self.ui.tool {
            Tool::Select => click_select(sim, &cam, pixel, viewport).map(|_| ()),
            Tool::Drag => Drag::begin(sim, &cam, pixel, viewport, self.ui.drag_strength).map(|d| self.drag = d),
            Tool::Blade => {
                // Near a point of the current blade: grab it instead of placing a new one.
                if let Some(blade) = &self.ui.blade {
                    let held = BladeEditor::from_blade(blade);
                    if let Some(which) = held.grab(&cam, pixel, viewport, 12.0) {
                        self.editor = held;
                        self.moving = Some(which);
                        return;
                    }
                }
                click_point(sim, &cam, pixel, viewport).map(|point| {
                    self.editor.click(point);
                    if let Some(blade) = self.editor.blade(self.ui.blade_width) {
                        self.ui.accept_blade(blade);
                    }
                })
            }
            Tool::Cut => {
                self.ui.advance += 1;
                Ok(())
            }
        };
        if let Err(e) = result {
            self.ui.error = Some(e.with_causes());
        }
    }

    fn mouse_moved(&mut self, pixel: Vec2) {
        let delta = pixel - self.cursor;
        self.cursor = pixel;
        let viewport = self.viewport();
        if self.orbiting.is_some() {
            self.camera.orbit(-delta.x * 0.01, delta.y * 0.01);
        }
        if self.panning.is_some() {
            self.camera.pan(-delta.x / viewport.y, delta.y / viewport.y);
        }
        if let (Some(drag), Some(sim)) = (self.drag, self.sim.as_mut())
            && let Err(e) = drag.update(sim, &self.camera, pixel, viewport)
        {
            self.ui.error = Some(e.with_causes());
        }
        if let Some(which) = self.moving
            && self.editor.drag_point(which, &self.camera, pixel, viewport).is_some()
            && let Some(blade) = self.editor.blade(self.ui.blade_width)
        {
            self.ui.accept_blade(blade);
        }
    }

    fn left_release(&mut self) {
        self.moving = None;
        if let (Some(drag), Some(sim)) = (self.drag.take(), self.sim.as_mut()) {
            let _ = drag.end(sim);
        }
    }

    fn key(&mut self, name: &str) {
        match name {
            "space" => self.ui.playing = !self.ui.playing,
            "n" => self.ui.single_step = true,
            "r" => self.rebuild(),
            "f" => {
                if let Some(sim) = &self.sim {
                    match default_camera(sim) {
                        Ok(camera) => self.camera = camera,
                        Err(e) => self.ui.error = Some(e.with_causes()),
                    }
                }
            }
            "c" | "enter" => self.ui.advance += 1,
            "b" | "backspace" => self.ui.advance -= 1,
            "+" | "=" => self.ui.blade_step *= 1.5,
            "-" => self.ui.blade_step /= 1.5,
            "1" => self.ui.tool = Tool::Select,
            "2" => self.ui.tool = Tool::Drag,
            "3" => self.ui.tool = Tool::Blade,
            "4" => self.ui.tool = Tool::Cut,
            "h" | "f1" => self.ui.help = !self.ui.help,
            "v" => self.ui.continuous = !self.ui.continuous,
            "x" | "delete" => self.remove_piece_under_cursor(),
            _ => {}
        }
    }

    /// Removes the piece whose particle is under the cursor (it stops costing anything).
    fn remove_piece_under_cursor(&mut self) {
        let viewport = self.viewport();
        let Some(sim) = self.sim.as_mut() else { return };
        let ray = self.camera.ray(self.cursor, viewport);
        let result = sim.pick(&ray).and_then(|hit| match hit {
            Some(hit) => sim.remove_piece(sim.piece_labels()?[hit.particle as usize]).map(|_| ()),
            None => Ok(()),
        });
        if let Err(e) = result {
            self.ui.error = Some(e.with_causes());
        }
    }

    /// What entering `values` into the panel field `name` does (names: [`script::SETTINGS`]).
    /// Body and simulation fields take effect on the next rebuild (R or the Rebuild button),
    /// as in the panel; forces rebuild at once, blade fields re-make the blade.
    fn set(&mut self, name: &str, values: &[f32]) {
        let v3 = || glam::Vec3::from_slice(values);
        let index = self.ui.body.min(self.ui.scene.bodies.len() - 1);
        let body = &mut self.ui.scene.bodies[index];
        match name {
            "size" => body.size = v3(),
            "spacing" => body.spacing = values[0],
            "dt" => {
                self.ui.scene.sim.dt = values[0];
                self.ui.scene.sim.auto_accuracy = None;
            }
            "substeps" => self.ui.scene.sim.substeps = values[0] as u32,
            "gravity" => {
                self.ui.scene.forces.gravity = v3();
                self.ui.rebuild = true;
            }
            "blade_a" | "blade_b" | "blade_d" => {
                let Some(b) = self.ui.blade else { return };
                let (mut a, mut bb, mut d) = (b.a(), b.b(), b.direction_point());
                *match name {
                    "blade_a" => &mut a,
                    "blade_b" => &mut bb,
                    _ => &mut d,
                } = v3();
                self.ui.edit_blade(a, bb, d);
            }
            "blade_width" => {
                self.ui.blade_width = values[0];
                if let Some(b) = self.ui.blade {
                    self.ui.edit_blade(b.a(), b.b(), b.direction_point());
                }
            }
            "blade_step" => self.ui.blade_step = values[0],
            "drag_strength" => self.ui.drag_strength = values[0],
            _ => {}
        }
    }

    /// The state a run ended in, as JSON: what window tests check.
    fn report(&self) -> Option<serde_json::Value> {
        let sim = self.sim.as_ref()?;
        let c = self.camera;
        let v = |p: glam::Vec3| [p.x, p.y, p.z];
        let x = sim.positions().ok()?;
        let bodies: Vec<[f32; 3]> = sim
            .layout()
            .spans()
            .iter()
            .map(|s| v(s.range().map(|i| x[i]).sum::<glam::Vec3>() / s.lattice.len() as f32))
            .collect();
        Some(serde_json::json!({
            "frames": self.frame,
            "engine": sim.engine_choice().engine.name(),
            "engine_reason": sim.engine_choice().reason,
            "time": sim.time(),
            "particles": sim.particle_count(),
            "pieces": sim.piece_count(),
            "selected": sim.selected(),
            "centroid_start": self.start_centroid.map(v),
            "centroid": sim.centroid().ok().map(v),
            "body_centroids": bodies,
            "blade": self.ui.blade.map(|b| serde_json::json!({
                "a": v(b.a()), "b": v(b.b()), "d": v(b.direction_point()),
                "width": b.width(), "step": b.step_length(),
            })),
            "blade_step": self.ui.blade_step,
            "error": self.ui.error,
            "errors_seen": self.errors_seen,
            "camera": {"target": v(c.target), "yaw": c.yaw, "pitch": c.pitch, "distance": c.distance,
                       "fov_y": c.fov_y, "near": c.near, "far": c.far},
            "viewport": v(self.viewport().extend(0.0))[..2],
        }))
    }

    fn replay_script(&mut self) {
        let frame = self.frame;
        let actions: Vec<Action> = self
            .options
            .script
            .as_ref()
            .map(|s| s.events.iter().filter(|(f, _)| *f == frame).map(|(_, a)| a.clone()).collect())
            .unwrap_or_default();
        for action in actions {
            match action {
                Action::Click(x, y) => {
                    self.cursor = Vec2::new(x, y);
                    self.left_press(self.cursor);
                    self.left_release();
                }
                Action::Drag(x0, y0, x1, y1, frames) => {
                    self.cursor = Vec2::new(x0, y0);
                    self.left_press(self.cursor);
                    self.scripted_drag = Some((Vec2::new(x0, y0), Vec2::new(x1, y1), frame, frames));
                }
                Action::Key(k) => self.key(&k),
                Action::Set(name, values) => self.set(&name, &values),
                Action::Engine(backend) => {
                    self.ui.switch_engine |= self.ui.backend != backend;
                    self.ui.backend = backend;
                }
                Action::Tool(t) => {
                    let n = match t.as_str() {
                        "drag" => "2",
                        "blade" => "3",
                        "cut" => "4",
                        _ => "1",
                    };
                    self.key(n);
                }
            }
        }
        if let Some((from, to, start, frames)) = self.scripted_drag {
            let s = ((frame - start) as f32 / frames as f32).min(1.0);
            self.mouse_moved(from.lerp(to, s));
            if s >= 1.0 {
                self.left_release();
                self.scripted_drag = None;
            }
        }
    }

    /// One frame: script, blade moves, physics, draw, UI.
    fn frame(&mut self) -> Result<(), Error> {
        self.replay_script();
        if self.ui.rebuild {
            self.ui.rebuild = false;
            self.rebuild();
        }
        if self.ui.switch_engine {
            self.ui.switch_engine = false;
            self.switch_engine();
        }
        let sim = self.sim.as_mut().expect("opened");
        if let Some(blade) = self.ui.blade.as_mut() {
            if (blade.step_length() - self.ui.blade_step).abs() > f32::EPSILON
                && let Err(e) = blade.set_step(self.ui.blade_step)
            {
                self.ui.error = Some(e.with_causes());
            }
            if self.ui.continuous && self.ui.playing {
                // Advance at the set speed in simulated time: whole steps of Δs as they come due.
                let frame_time = sim.sim_params().dt * sim.sim_params().substeps as f32;
                self.ui.blade_travel += self.ui.blade_speed * frame_time;
                let due = (self.ui.blade_travel / blade.step_length()).floor();
                self.ui.blade_travel -= due * blade.step_length();
                self.ui.advance += due as i32;
            }
            while self.ui.advance != 0 {
                if self.ui.advance > 0 {
                    if let Err(e) = sim.advance_blade(blade, self.ui.mode) {
                        self.ui.error = Some(e.with_causes());
                        self.ui.advance = 0;
                        break;
                    }
                    self.ui.advance -= 1;
                } else {
                    blade.back_up();
                    self.ui.advance += 1;
                }
            }
        }
        self.ui.advance = 0;
        let t = Instant::now();
        if self.ui.playing || self.ui.single_step {
            let steps = sim.sim_params().substeps as u64;
            if let Err(e) = sim.step(steps) {
                self.ui.error = Some(e.with_causes());
                self.ui.playing = false;
            }
            self.ui.single_step = false;
            self.ui.stats.particle_steps =
                sim.particle_count() as f64 * steps as f64 / t.elapsed().as_secs_f64().max(1e-9);
        }
        self.ui.stats.sim_ms = t.elapsed().as_secs_f32() * 1e3;
        self.ui.stats.particles = sim.particle_count();
        self.ui.stats.springs = sim.spring_count();
        self.ui.stats.pieces = sim.piece_count();
        self.ui.stats.solver = sim.solver_report().ok().flatten();
        let choice = sim.engine_choice();
        self.ui.stats.engine = format!("{} engine: {}", choice.engine, choice.reason);
        let dt = self.last_frame.elapsed().as_secs_f32();
        self.last_frame = Instant::now();
        self.ui.stats.fps = 0.9 * self.ui.stats.fps + 0.1 / dt.max(1e-6);
        if let Some(e) = &self.ui.error
            && self.errors_seen.last() != Some(e)
        {
            self.errors_seen.push(e.clone());
        }
        self.draw()
    }

    fn draw(&mut self) -> Result<(), Error> {
        let gfx = self.gfx.as_mut().expect("opened");
        let sim = self.sim.as_ref().expect("opened");
        let frame = match gfx.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f) | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                gfx.surface.configure(&gfx.renderer.context().device, &gfx.config);
                return Ok(());
            }
            _ => return Ok(()),
        };
        let target = frame.texture.create_view(&Default::default());
        // While a blade is being placed: the points so far and the cursor's point.
        let mut preview = Vec::new();
        if self.ui.tool == Tool::Blade && self.editor.next().is_some() && !self.editor.points().is_empty() {
            let viewport = Vec2::new(gfx.config.width as f32, gfx.config.height as f32);
            preview.extend_from_slice(self.editor.points());
            if let Ok(point) = click_point(sim, &self.camera, self.cursor, viewport) {
                preview.push(point);
            }
        }
        let blade = match self.ui.tool {
            Tool::Blade if self.ui.blade.is_none() => None,
            _ => self.ui.blade,
        };
        let view = View {
            camera: self.camera,
            size: [gfx.config.width, gfx.config.height],
            room: true,
            blade,
            preview,
            springs: self.ui.springs,
            strain: self.ui.strain,
        };
        gfx.renderer.draw(sim, &view, &target, &gfx.depth)?;
        self.last_view = Some(view);
        // The UI on top.
        let input = gfx.egui_state.take_egui_input(&gfx.window);
        let mut output = gfx.egui.run_ui(input, |ui| panels::show(ui, &mut self.ui, &self.editor));
        gfx.egui_state.handle_platform_output(&gfx.window, output.platform_output);
        let jobs = gfx.egui.tessellate(output.shapes, output.pixels_per_point);
        let device = gfx.renderer.context().device.clone();
        let queue = gfx.renderer.context().queue.clone();
        for (id, deltas) in &output.textures_delta.set {
            for delta in deltas.iter() {
                gfx.egui_renderer.update_texture(&device, &queue, *id, delta);
            }
        }
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [gfx.config.width, gfx.config.height],
            pixels_per_point: output.pixels_per_point,
        };
        paint_ui(&mut gfx.egui_renderer, gfx.renderer.context(), &target, &jobs, &screen);
        for id in &output.textures_delta.free {
            gfx.egui_renderer.free_texture(id);
        }
        output.textures_delta.clear(); // applied above
        queue.present(frame);
        self.last_ui = Some((jobs, screen));
        Ok(())
    }

    fn screenshot(&mut self) -> Result<(), Error> {
        let (Some(path), Some(gfx), Some(sim)) =
            (self.options.screenshot.clone(), self.gfx.as_mut(), self.sim.as_ref())
        else {
            return Ok(());
        };
        let Some(view) = self.last_view.clone() else { return Ok(()) };
        let ui = self.last_ui.take();
        let egui_renderer = &mut gfx.egui_renderer;
        let image = gfx.renderer.render_image_with(sim, &view, |ctx, target| {
            if let Some((jobs, screen)) = &ui {
                paint_ui(egui_renderer, ctx, target, jobs, screen);
            }
        })?;
        image.save_png(&path)?;
        println!("screenshot: {}", path.display());
        Ok(())
    }
}

/// egui 0.38's bundled fonts are not published for this version, so the UI uses a system font;
/// without one its text shows as boxes (say so once).
fn install_system_font(ctx: &egui::Context) {
    let Some(bytes) = crate::system_font::system_font() else {
        eprintln!("springcut: no system font found for the UI (install fonts-dejavu-core); text will show as boxes");
        return;
    };
    let families = [egui::FontFamily::Proportional, egui::FontFamily::Monospace]
        .into_iter()
        .map(|family| egui::epaint::text::InsertFontFamily {
            family,
            priority: egui::epaint::text::FontPriority::Highest,
        })
        .collect();
    ctx.add_font(egui::epaint::text::FontInsert::new("system", egui::FontData::from_static(bytes), families));
}

/// Draws egui's paint jobs over whatever `target` holds.
fn paint_ui(
    renderer: &mut egui_wgpu::Renderer,
    ctx: &GpuContext,
    target: &wgpu::TextureView,
    jobs: &[egui::ClippedPrimitive],
    screen: &egui_wgpu::ScreenDescriptor,
) {
    let mut encoder = ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("egui") });
    let extra = renderer.update_buffers(&ctx.device, &ctx.queue, &mut encoder, jobs, screen);
    {
        let pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("egui"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations { load: wgpu::LoadOp::Load, store: wgpu::StoreOp::Store },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        renderer.render(&mut pass.forget_lifetime(), jobs, screen);
    }
    ctx.queue.submit(extra.into_iter().chain([encoder.finish()]));
}

fn depth_view(device: &wgpu::Device, width: u32, height: u32) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some("depth"),
            size: wgpu::Extent3d { width: width.max(1), height: height.max(1), depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Depth32Float,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        })
        .create_view(&Default::default())
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gfx.is_none()
            && let Err(e) = self.open(event_loop)
        {
            self.failure = Some(e);
            event_loop.exit();
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(gfx) = self.gfx.as_mut() else { return };
        let consumed = gfx.egui_state.on_window_event(&gfx.window, &event).consumed;
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                gfx.config.width = size.width.max(1);
                gfx.config.height = size.height.max(1);
                gfx.surface.configure(&gfx.renderer.context().device, &gfx.config);
                gfx.depth = depth_view(&gfx.renderer.context().device, gfx.config.width, gfx.config.height);
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.frame() {
                    self.failure = Some(e);
                    event_loop.exit();
                    return;
                }
                self.frame += 1;
                if self.options.frames.is_some_and(|n| self.frame >= n) {
                    if let Err(e) = self.screenshot() {
                        self.failure = Some(e);
                    }
                    event_loop.exit();
                }
            }
            _ if consumed => {}
            WindowEvent::CursorMoved { position, .. } => {
                self.mouse_moved(Vec2::new(position.x as f32, position.y as f32))
            }
            WindowEvent::MouseInput { state, button, .. } => match (button, state) {
                (MouseButton::Left, ElementState::Pressed) => self.left_press(self.cursor),
                (MouseButton::Left, ElementState::Released) => self.left_release(),
                (MouseButton::Right, s) => self.orbiting = (s == ElementState::Pressed).then_some(self.cursor),
                (MouseButton::Middle, s) => self.panning = (s == ElementState::Pressed).then_some(self.cursor),
                _ => {}
            },
            WindowEvent::MouseWheel { delta, .. } => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                self.camera.zoom(0.9f32.powf(lines));
            }
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                let name = match &event.logical_key {
                    Key::Named(NamedKey::Space) => "space".to_string(),
                    Key::Named(NamedKey::Enter) => "enter".to_string(),
                    Key::Named(NamedKey::Backspace) => "backspace".to_string(),
                    Key::Named(NamedKey::Delete) => "delete".to_string(),
                    Key::Named(NamedKey::F1) => "f1".to_string(),
                    Key::Character(c) => c.to_lowercase(),
                    _ => String::new(),
                };
                self.key(&name);
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _event_loop: &ActiveEventLoop) {
        if let Some(gfx) = &self.gfx {
            gfx.window.request_redraw();
        }
    }
}
