//! The desktop app (feature `app`): a winit window sharing one wgpu device between the
//! simulation and the renderer, egui panels, camera controls and the tools (select, drag,
//! blade, cut). Everything it does to the simulation goes through the library's interaction
//! API, so the window adds no physics of its own.

mod material;
mod panels;
mod record;
mod recovery;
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
use crate::body::BodyDesc;
use crate::error::Error;
use crate::gpu::context::GpuContext;
use crate::interaction::{BladeEditor, BladePoint, Camera, Drag, click_point, click_select};
use crate::render::{Renderer, View, default_camera};
use crate::scene::Scene;
use crate::simulation::Simulation;
use crate::snapshot::Snapshot;
use record::Recorder;
use recovery::Recovery;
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
    /// Write what the run ended with here (JSON: frames, time, selection, centroid at start and end, blade, every error shown, camera, a hash of the state), for window tests.
    pub report: Option<PathBuf>,
    /// Record the input (mouse, keys, panels, camera, window size) here as a script stamped with
    /// simulation steps; `script` replays it.
    pub record: Option<PathBuf>,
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
    let recorder = options.record.as_deref().map(Recorder::create).transpose()?;
    let mut app = App::new(scene, options);
    app.recorder = recorder;
    let start = Instant::now();
    event_loop.run_app(&mut app).map_err(|e| Error::no_display("running the event loop", e))?;
    app.close();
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
    /// Draw the surfaces (the default) and the particles as spheres.
    pub(crate) surfaces: bool,
    pub(crate) particles: bool,
    /// Shade the surfaces smoothly instead of triangle by triangle.
    pub(crate) smooth: bool,
    pub(crate) stats: Stats,
    pub(crate) advance: i32,
    /// The body the Body panel (and a script's `size`, `spacing`) edits.
    pub(crate) body: usize,
    /// The engine asked for in the Simulation panel; `Auto` takes the CPU engine when the
    /// window's adapter is a software rasteriser.
    pub(crate) backend: crate::Backend,
    /// The panel changed `backend`: move the running simulation over.
    pub(crate) switch_engine: bool,
    /// The Snapshot panel's path: where Save writes and Open reads.
    pub(crate) snapshot_path: String,
    /// The panel asked to save / open the snapshot at `snapshot_path`.
    pub(crate) save_snapshot: bool,
    pub(crate) open_snapshot: bool,
    /// The Snapshot panel's export directory, and its Export button (E).
    pub(crate) export_dir: String,
    pub(crate) export: bool,
    /// After a crash: the prompt offering the autosaved state, until answered.
    pub(crate) recovery_prompt: Option<String>,
    /// The prompt's answer (true: recover).
    pub(crate) recovery_answer: Option<bool>,
    /// What the last save, open or recovery did (shown under the error).
    pub(crate) notice: Option<String>,
    /// The Body panel's mesh file field and scale: what Load makes the edited body from.
    pub(crate) mesh_path: String,
    pub(crate) mesh_scale: f32,
    /// The panel asked to load the mesh at `mesh_path`.
    pub(crate) load_mesh: bool,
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
    /// `--record`: where the input goes as it happens.
    recorder: Option<Recorder>,
    /// The camera the recording last wrote (a camera line is written when it changes).
    recorded_camera: Option<Camera>,
    /// Where autosaves go; `None` where there is no state directory.
    recovery: Option<Recovery>,
    /// The recovery file the last (crashed) session left, while the prompt is open: no
    /// autosave overwrites it until it is answered.
    recovery_offer: Option<PathBuf>,
    last_autosave: Instant,
    /// The scene the running simulation was built from (the panel's `ui.scene` may hold edits
    /// not applied yet).
    running_scene: Option<Scene>,
    /// The last state that stepped without diverging, with the scene it ran with: what a
    /// divergence goes back to.
    last_good: Option<(Snapshot, Scene)>,
    /// The step `last_good` was restored at last (a second divergence from it pauses).
    restored_at: Option<u64>,
    /// Ctrl (or Cmd) is held: S and O save and open.
    ctrl: bool,
}

/// Frames between the in-memory snapshots a divergence goes back to.
const LAST_GOOD_EVERY: u64 = 30;

/// Seconds between autosaves (`SPRINGCUT_AUTOSAVE_SECONDS` overrides; tests set a small one).
fn autosave_interval() -> std::time::Duration {
    let seconds = std::env::var("SPRINGCUT_AUTOSAVE_SECONDS")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
        .filter(|v| v.is_finite() && *v >= 0.0)
        .unwrap_or(30.0);
    std::time::Duration::from_secs_f64(seconds)
}

/// What the panels can change, compared before and after each frame's panel pass so that a
/// recording gets the panel's edits as script lines.
#[derive(Clone)]
struct PanelState {
    tool: Tool,
    body: usize,
    scene: Scene,
    blade: Option<Blade>,
    blade_width: f32,
    blade_step: f32,
    mode: CutMode,
    continuous: bool,
    blade_speed: f32,
    drag_strength: f32,
    backend: crate::Backend,
    playing: bool,
    single_step: bool,
    rebuild: bool,
    advance: i32,
    snapshot_path: String,
    save_snapshot: bool,
    open_snapshot: bool,
    export: bool,
    export_dir: String,
    recovery_answer: Option<bool>,
    mesh_path: String,
    mesh_scale: f32,
    load_mesh: bool,
}

impl PanelState {
    fn of(ui: &Ui) -> Self {
        Self {
            tool: ui.tool,
            body: ui.body,
            scene: ui.scene.clone(),
            blade: ui.blade,
            blade_width: ui.blade_width,
            blade_step: ui.blade_step,
            mode: ui.mode,
            continuous: ui.continuous,
            blade_speed: ui.blade_speed,
            drag_strength: ui.drag_strength,
            backend: ui.backend,
            playing: ui.playing,
            single_step: ui.single_step,
            rebuild: ui.rebuild,
            advance: ui.advance,
            snapshot_path: ui.snapshot_path.clone(),
            save_snapshot: ui.save_snapshot,
            export: ui.export,
            export_dir: ui.export_dir.clone(),
            open_snapshot: ui.open_snapshot,
            recovery_answer: ui.recovery_answer,
            mesh_path: ui.mesh_path.clone(),
            mesh_scale: ui.mesh_scale,
            load_mesh: ui.load_mesh,
        }
    }

    /// The script lines that make `before` into `self`, in the order the app applies them:
    /// body and simulation fields, engine, forces (each rebuilds), blade, then the buttons.
    fn actions_since(&self, before: &PanelState) -> Vec<Action> {
        let mut out = Vec::new();
        let set =
            |out: &mut Vec<Action>, name: &str, values: &[f32]| out.push(Action::Set(name.into(), values.to_vec()));
        let v3 = |v: glam::Vec3| [v.x, v.y, v.z];
        if self.tool != before.tool {
            out.push(Action::Tool(self.tool));
        }
        if self.body != before.body {
            set(&mut out, "body", &[self.body as f32]);
        }
        // Load comes before the body's fields: the spacing typed with it applies to the mesh.
        if self.load_mesh && !before.load_mesh {
            out.push(Action::Mesh(self.mesh_scale, self.mesh_path.trim().to_string()));
        }
        if let (Some(b), Some(a)) = (self.scene.bodies.get(self.body), before.scene.bodies.get(self.body)) {
            if b.size != a.size && b.mesh.is_none() {
                set(&mut out, "size", &v3(b.size));
            }
            if b.spacing != a.spacing {
                set(&mut out, "spacing", &[b.spacing]);
            }
            use crate::material::Material;
            match (b.material, a.material) {
                (Material::Lattice { stiffness: s, damping: c }, Material::Lattice { stiffness: t, damping: d }) => {
                    if (s.structural, s.shear, s.bend) != (t.structural, t.shear, t.bend) {
                        set(&mut out, "stiffness", &[s.structural, s.shear, s.bend]);
                    }
                    if c != d {
                        set(&mut out, "damping", &[c]);
                    }
                }
                (Material::Elastic(e), Material::Elastic(f)) if e == f => {}
                (Material::Elastic(e), _) => {
                    set(&mut out, "elastic", &[e.youngs_modulus, e.poisson_ratio, e.density, e.viscosity]);
                }
                (Material::Lattice { stiffness: s, damping: c }, Material::Elastic(_)) => {
                    set(&mut out, "stiffness", &[s.structural, s.shear, s.bend]);
                    set(&mut out, "damping", &[c]);
                }
            }
            // After the material: a switch to the lattice form brings a mass per particle.
            if let crate::body::Mass::PerParticle(m) = b.mass
                && a.mass != b.mass
            {
                set(&mut out, "mass", &[m]);
            }
        }
        let (s, t) = (&self.scene.sim, &before.scene.sim);
        if s.auto_accuracy != t.auto_accuracy {
            set(&mut out, "accuracy", &[s.auto_accuracy.unwrap_or(0.0)]);
        }
        if s.dt != t.dt && s.auto_accuracy.is_none() {
            set(&mut out, "dt", &[s.dt]);
        }
        if s.substeps != t.substeps {
            set(&mut out, "substeps", &[s.substeps as f32]);
        }
        if s.iterations != t.iterations {
            set(&mut out, "iterations", &[s.iterations as f32]);
        }
        if s.tolerance != t.tolerance {
            set(&mut out, "tolerance", &[s.tolerance]);
        }
        if s.integrator != t.integrator {
            out.push(Action::Integrator(s.integrator));
        }
        if self.backend != before.backend {
            out.push(Action::Engine(self.backend));
        }
        let (f, g) = (&self.scene.forces, &before.scene.forces);
        let forces = f.gravity != g.gravity || f.wind != g.wind || f.drag != g.drag;
        if f.gravity != g.gravity {
            set(&mut out, "gravity", &v3(f.gravity));
        }
        if f.wind != g.wind {
            set(&mut out, "wind", &v3(f.wind));
        }
        if f.drag != g.drag {
            set(&mut out, "drag", &[f.drag]);
        }
        if self.blade_step != before.blade_step {
            set(&mut out, "blade_step", &[self.blade_step]);
        }
        match self.blade {
            Some(b) if self.blade != before.blade => {
                let mut values = Vec::with_capacity(10);
                values.extend(v3(b.a()));
                values.extend(v3(b.b()));
                values.extend(v3(b.direction_point()));
                values.push(b.width());
                set(&mut out, "blade", &values);
            }
            _ if self.blade_width != before.blade_width => set(&mut out, "blade_width", &[self.blade_width]),
            _ => {}
        }
        if self.mode != before.mode {
            out.push(Action::Mode(self.mode));
        }
        if self.blade_speed != before.blade_speed {
            set(&mut out, "blade_speed", &[self.blade_speed]);
        }
        if self.drag_strength != before.drag_strength {
            set(&mut out, "drag_strength", &[self.drag_strength]);
        }
        let key = |out: &mut Vec<Action>, k: &str| out.push(Action::Key(k.into()));
        if self.continuous != before.continuous {
            key(&mut out, "v");
        }
        if self.playing != before.playing {
            key(&mut out, "space");
        }
        if self.single_step && !before.single_step {
            key(&mut out, "n");
        }
        for _ in before.advance..self.advance {
            key(&mut out, "c");
        }
        for _ in self.advance..before.advance {
            key(&mut out, "b");
        }
        if self.rebuild && !before.rebuild && !forces {
            key(&mut out, "r");
        }
        if self.snapshot_path != before.snapshot_path && !self.snapshot_path.trim().is_empty() {
            out.push(Action::Path(self.snapshot_path.trim().to_string()));
        }
        if self.save_snapshot && !before.save_snapshot {
            key(&mut out, "ctrl+s");
        }
        if self.open_snapshot && !before.open_snapshot {
            key(&mut out, "ctrl+o");
        }
        if self.export_dir != before.export_dir && !self.export_dir.trim().is_empty() {
            out.push(Action::ExportDir(self.export_dir.trim().to_string()));
        }
        if self.export && !before.export {
            key(&mut out, "e");
        }
        if let (Some(yes), None) = (self.recovery_answer, before.recovery_answer) {
            out.push(Action::Recover(yes));
        }
        out
    }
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
            surfaces: true,
            particles: false,
            smooth: false,
            stats: Stats::default(),
            advance: 0,
            body: 0,
            backend: crate::Backend::Auto,
            switch_engine: false,
            snapshot_path: "springcut.snapshot".into(),
            save_snapshot: false,
            open_snapshot: false,
            export_dir: "springcut-export".into(),
            export: false,
            recovery_prompt: None,
            recovery_answer: None,
            notice: None,
            mesh_path: String::new(),
            mesh_scale: 1.0,
            load_mesh: false,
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
            recorder: None,
            recorded_camera: None,
            recovery: None,
            recovery_offer: None,
            last_autosave: Instant::now(),
            running_scene: None,
            last_good: None,
            restored_at: None,
            ctrl: false,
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
        // egui's own fonts (Ubuntu Light, Hack, emoji; the `default_fonts` feature) are compiled
        // in: the UI looks up no system font.
        let egui = egui::Context::default();
        let egui_state = egui_winit::State::new(egui.clone(), egui::ViewportId::ROOT, &window, None, None, None);
        let egui_renderer = egui_wgpu::Renderer::new(&ctx.device, config.format, egui_wgpu::RendererOptions::default());
        let sim = self.engine_options(&ctx).build(&self.ui.scene)?;
        self.camera = default_camera(&sim)?;
        self.start_centroid = Some(sim.centroid()?);
        self.ui.stats.adapter = ctx.info.name.clone();
        self.sim = Some(sim);
        let (width, height) = (config.width, config.height);
        self.gfx = Some(Gfx { window, surface, config, depth, renderer, egui, egui_state, egui_renderer });
        self.recorded_camera = Some(self.camera);
        self.record(Action::Window(width, height));
        self.running_scene = Some(self.ui.scene.clone());
        self.keep_last_good();
        if let Some(recovery) = Recovery::locate() {
            if let Some(file) = recovery.after_crash() {
                self.ui.recovery_prompt = Some(format!(
                    "The last session ended without closing (a crash?). Recover the state it autosaved \
                     to {}?",
                    file.display()
                ));
                self.recovery_offer = Some(file);
            }
            match recovery.start() {
                Ok(()) => self.recovery = Some(recovery),
                Err(e) => self.ui.error = Some(e.with_causes()),
            }
        }
        self.last_autosave = Instant::now();
        Ok(())
    }

    /// The running simulation as a snapshot with the blade the app holds (its position too).
    fn snapshot(&self) -> Result<Snapshot, Error> {
        let sim = self.sim.as_ref().ok_or_else(|| Error::field("snapshot", "no simulation is running"))?;
        let mut snapshot = sim.snapshot()?;
        snapshot.blades = self.ui.blade.into_iter().collect();
        Ok(snapshot)
    }

    /// Saves the snapshot to the panel's path (Ctrl+S).
    fn save_snapshot(&mut self) {
        let path = PathBuf::from(self.ui.snapshot_path.trim());
        match self.snapshot().and_then(|s| s.write_to(&path).map(|()| s)) {
            Ok(s) => {
                self.ui.notice =
                    Some(format!("saved {} (step {}, t = {:.3} s)", path.display(), s.steps_taken(), s.time()));
            }
            Err(e) => self.ui.error = Some(e.with_causes()),
        }
    }

    /// Writes every piece's surface into the panel's export directory (E): `piece-<n>.obj` and
    /// `piece-<n>.glb`.
    fn export_pieces(&mut self) {
        let Some(sim) = self.sim.as_ref() else { return };
        let dir = PathBuf::from(self.ui.export_dir.trim());
        match sim.export_pieces(&dir) {
            Ok(files) => {
                self.ui.notice = Some(format!("exported {} pieces to {} (OBJ and GLB)", files.len() / 2, dir.display()))
            }
            Err(e) => self.ui.error = Some(e.with_causes()),
        }
    }

    /// Opens the snapshot at the panel's path (Ctrl+O); a bad file changes nothing.
    fn open_snapshot(&mut self) {
        let path = PathBuf::from(self.ui.snapshot_path.trim());
        match Snapshot::read_from(&path).and_then(|s| self.continue_from(&s).map(|()| s)) {
            Ok(s) => {
                self.ui.notice =
                    Some(format!("opened {} (step {}, t = {:.3} s)", path.display(), s.steps_taken(), s.time()));
                self.ui.error = None;
            }
            Err(e) => self.ui.error = Some(e.with_causes()),
        }
    }

    /// Replaces the running simulation, the panel's scene and the blade by the snapshot's, on
    /// the engine the app runs now. On failure nothing changes.
    fn continue_from(&mut self, snapshot: &Snapshot) -> Result<(), Error> {
        let sim = self.sim.as_mut().ok_or_else(|| Error::field("snapshot", "no simulation is running"))?;
        sim.restore(snapshot)?;
        self.ui.scene = snapshot.scene().clone();
        self.ui.body = self.ui.body.min(self.ui.scene.bodies.len() - 1);
        self.running_scene = Some(self.ui.scene.clone());
        self.ui.blade = snapshot.blades.first().copied();
        if let Some(b) = self.ui.blade {
            self.ui.blade_width = b.width();
            self.ui.blade_step = b.step_length();
        }
        self.drag = None;
        self.moving = None;
        self.editor = BladeEditor::new();
        self.keep_last_good();
        Ok(())
    }

    /// Makes the edited body the mesh at the panel's path, scaled by the panel's scale, at the
    /// body's spacing, keeping its place, material, mass, velocity and pins, and rebuilds. An
    /// unreadable file or a body the scene refuses (out of the room, no particle inside) is shown
    /// as the error and changes nothing: the simulation runs on.
    fn load_mesh(&mut self) {
        let path = self.ui.mesh_path.trim().to_string();
        let index = self.ui.body.min(self.ui.scene.bodies.len() - 1);
        let old = &self.ui.scene.bodies[index];
        let loaded = crate::mesh::TriMesh::read(std::path::Path::new(&path)).and_then(|mesh| {
            let shape = crate::body::MeshShape::new(path.clone(), &mesh, self.ui.mesh_scale)?;
            let name = std::path::Path::new(&path)
                .file_stem()
                .map_or_else(|| old.name.clone(), |s| s.to_string_lossy().into_owned());
            let body = BodyDesc { name, size: shape.size(), mesh: Some(Arc::new(shape)), ..old.clone() };
            let mut scene = self.ui.scene.clone();
            scene.bodies[index] = body;
            scene.validate()?;
            Ok(scene)
        });
        match loaded {
            Ok(scene) => {
                self.ui.scene = scene;
                self.ui.notice = Some(format!("loaded mesh {path} into body {}", index + 1));
                self.rebuild();
            }
            Err(e) => self.ui.error = Some(e.with_causes()),
        }
    }

    /// Answers the recovery prompt: `true` continues from the autosaved state.
    fn answer_recovery(&mut self, recover: bool) {
        self.ui.recovery_prompt = None;
        self.ui.recovery_answer = None;
        let Some(file) = self.recovery_offer.take() else { return };
        if recover {
            match Snapshot::read_from(&file).and_then(|s| self.continue_from(&s).map(|()| s)) {
                Ok(s) => {
                    self.ui.notice = Some(format!(
                        "recovered step {} (t = {:.3} s) from {}",
                        s.steps_taken(),
                        s.time(),
                        file.display()
                    ))
                }
                Err(e) => self.ui.error = Some(e.with_causes()),
            }
        }
        self.last_autosave = Instant::now();
    }

    /// Autosaves to the recovery file (not while the recovery prompt waits for its answer).
    fn autosave(&mut self) {
        if self.recovery_offer.is_some() {
            return;
        }
        let Some(recovery) = &self.recovery else { return };
        if let Err(e) = self.snapshot().and_then(|s| recovery.save(&s)) {
            self.ui.error = Some(format!("autosave: {}", e.with_causes()));
        }
        self.last_autosave = Instant::now();
    }

    /// A clean exit: the last autosave, and the marker goes. With the recovery prompt still
    /// unanswered neither happens, so the next start offers the crashed session's state again.
    fn close(&mut self) {
        if self.recovery_offer.is_some() {
            return;
        }
        self.autosave();
        if let Some(recovery) = &self.recovery {
            recovery.finish();
        }
    }

    /// Keeps the current state as the one a divergence goes back to.
    fn keep_last_good(&mut self) {
        let Some(scene) = self.running_scene.clone() else { return };
        if let Ok(snapshot) = self.snapshot()
            && !snapshot.diverged()
        {
            self.last_good = Some((snapshot, scene));
        }
    }

    /// The step diverged (`error`): back to the last good state with the settings it ran with,
    /// still playing, the error shown. A second divergence from the same state pauses.
    fn recover_from_divergence(&mut self, error: Error) {
        let Some((snapshot, scene)) = self.last_good.clone() else {
            self.ui.error = Some(error.with_causes());
            self.ui.playing = false;
            return;
        };
        let again = self.restored_at == Some(snapshot.steps_taken());
        match self.continue_from(&snapshot) {
            Ok(()) => {
                self.ui.scene = scene.clone();
                self.running_scene = Some(scene.clone());
                self.last_good = Some((snapshot.clone(), scene));
                self.restored_at = Some(snapshot.steps_taken());
                let what = format!(
                    "{}; went back to the last good state (step {}, t = {:.3} s) with the settings it ran with",
                    error.with_causes(),
                    snapshot.steps_taken(),
                    snapshot.time()
                );
                self.ui.error = Some(if again {
                    self.ui.playing = false;
                    format!("{what}, and paused: it diverged again from there (lower dt or the drag strength)")
                } else {
                    what
                });
            }
            Err(e) => {
                self.ui.error = Some(format!(
                    "{}; going back to the last good state failed: {}",
                    error.with_causes(),
                    e.with_causes()
                ));
                self.ui.playing = false;
            }
        }
    }

    /// The step the simulation is at (what a recorded line is stamped with).
    fn step_stamp(&self) -> u64 {
        self.sim.as_ref().map_or(0, Simulation::steps_taken)
    }

    /// Writes an action that runs at the start of the coming frame into the recording, after
    /// the camera where it moved.
    fn record(&mut self, action: Action) {
        self.record_at(self.frame, action);
    }

    fn record_at(&mut self, frame: u64, action: Action) {
        if self.recorder.is_none() {
            return;
        }
        self.note_camera(frame);
        let step = self.step_stamp();
        if let Some(Err(e)) = self.recorder.as_mut().map(|r| r.write(frame, step, &action)) {
            self.ui.error = Some(e.with_causes());
            self.recorder = None;
        }
    }

    /// Records the camera where it changed since the last camera line (orbit, pan, zoom, F).
    fn note_camera(&mut self, frame: u64) {
        if self.recorder.is_none() || self.recorded_camera == Some(self.camera) {
            return;
        }
        self.recorded_camera = Some(self.camera);
        let c = self.camera;
        let action = Action::Camera([c.target.x, c.target.y, c.target.z, c.yaw, c.pitch, c.distance]);
        let step = self.step_stamp();
        if let Some(Err(e)) = self.recorder.as_mut().map(|r| r.write(frame, step, &action)) {
            self.ui.error = Some(e.with_causes());
            self.recorder = None;
        }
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
                // The state before the edit is what a divergence of the new settings goes back to.
                self.keep_last_good();
                self.sim = Some(sim);
                self.running_scene = Some(self.ui.scene.clone());
                self.ui.error = None;
            }
            // Bad input keeps the last good scene running.
            Err(e) => self.ui.error = Some(e.with_causes()),
        }
    }

    fn left_press(&mut self, pixel: Vec2) {
        self.record(Action::Press(pixel.x, pixel.y));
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
        self.record(Action::Move(pixel.x, pixel.y));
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
        self.record(Action::Release);
        self.moving = None;
        if let (Some(drag), Some(sim)) = (self.drag.take(), self.sim.as_mut()) {
            let _ = drag.end(sim);
        }
    }

    fn key(&mut self, name: &str) {
        if script::KEYS.contains(&name) {
            self.record(Action::Key(name.to_string()));
        }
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
            "+" | "=" => self.change_blade_step(self.ui.blade_step * 1.5),
            "-" => self.change_blade_step(self.ui.blade_step / 1.5),
            "1" => self.ui.tool = Tool::Select,
            "2" => self.ui.tool = Tool::Drag,
            "3" => self.ui.tool = Tool::Blade,
            "4" => self.ui.tool = Tool::Cut,
            "h" | "f1" => self.ui.help = !self.ui.help,
            "v" => self.ui.continuous = !self.ui.continuous,
            "x" | "delete" => self.remove_piece_under_cursor(),
            "ctrl+s" => self.save_snapshot(),
            "e" => self.export_pieces(),
            "ctrl+o" => self.open_snapshot(),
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
    /// The values are checked first ([`script::check_setting`]): a rejected one is shown as the
    /// error and changes nothing. Body and simulation fields take effect on the next rebuild
    /// (R or the Rebuild button), as in the panel; forces rebuild at once, blade fields re-make
    /// the blade (a bad blade keeps the current one).
    fn set(&mut self, name: &str, values: &[f32]) {
        if let Err(e) = script::check_setting(name, values) {
            self.ui.error = Some(e.with_causes());
            return;
        }
        if name == "body" && values[0] as usize >= self.ui.scene.bodies.len() {
            let n = self.ui.scene.bodies.len();
            self.ui.error = Some(format!("`set body` takes a body index from 0 to {}, got {}", n - 1, values[0]));
            return;
        }
        if name == "mass" {
            let why = match self.ui.scene.bodies[self.ui.body].mass {
                crate::body::Mass::PerParticle(_) => None,
                crate::body::Mass::Total(_) => Some("this body's mass is given in total in its scene"),
                crate::body::Mass::FromDensity => Some(
                    "this body's mass is its material's density × its volume; set the density with `set elastic`, \
                     or switch to the lattice form first (`set stiffness`)",
                ),
            };
            if let Some(why) = why {
                self.ui.error = Some(format!("`set mass` sets a mass per particle; {why}"));
                return;
            }
        }
        if name == "size" && self.ui.scene.bodies[self.ui.body].mesh.is_some() {
            self.ui.error = Some(
                "`set size` sizes a cuboid; a mesh body's size is its mesh's: load it again with another scale \
                 (`mesh SCALE PATH`)"
                    .into(),
            );
            return;
        }
        self.record(Action::Set(name.to_string(), values.to_vec()));
        let v3 = || glam::Vec3::from_slice(values);
        let index = self.ui.body.min(self.ui.scene.bodies.len() - 1);
        let body = &mut self.ui.scene.bodies[index];
        match name {
            "body" => self.ui.body = values[0] as usize,
            "size" => body.size = v3(),
            "spacing" => body.spacing = values[0],
            "stiffness" | "damping" => {
                use crate::material::Material;
                // An elastic body switches to the lattice form with its own springs at this spacing.
                *body = material::lattice_form(body);
                if let Material::Lattice { stiffness: s, damping: c } = &mut body.material {
                    if name == "stiffness" {
                        (s.structural, s.shear, s.bend) = (values[0], values[1], values[2]);
                    } else {
                        *c = values[0];
                    }
                }
            }
            "elastic" => {
                let m = crate::material::Material::elastic(values[0], values[1], values[2]).with_viscosity(values[3]);
                *body = body.clone().with_material(m);
            }
            "mass" => body.mass = crate::body::Mass::PerParticle(values[0]),
            "dt" => {
                self.ui.scene.sim.dt = values[0];
                self.ui.scene.sim.auto_accuracy = None;
            }
            "substeps" => self.ui.scene.sim.substeps = values[0] as u32,
            "accuracy" => self.ui.scene.sim.auto_accuracy = (values[0] > 0.0).then_some(values[0]),
            "iterations" => self.ui.scene.sim.iterations = values[0] as u32,
            "tolerance" => self.ui.scene.sim.tolerance = values[0],
            "gravity" | "wind" | "drag" => {
                let f = &mut self.ui.scene.forces;
                match name {
                    "gravity" => f.gravity = v3(),
                    "wind" => f.wind = v3(),
                    _ => f.drag = values[0],
                }
                self.rebuild();
            }
            "blade" => {
                self.ui.blade_width = values[9];
                let p = |i: usize| glam::Vec3::from_slice(&values[i..i + 3]);
                self.ui.edit_blade(p(0), p(3), p(6));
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
            "blade_speed" => self.ui.blade_speed = values[0],
            "drag_strength" => self.ui.drag_strength = values[0],
            _ => {}
        }
    }

    /// Δs from the + and − keys, kept while it stays a valid step.
    fn change_blade_step(&mut self, step: f32) {
        match script::check_setting("blade_step", &[step]) {
            Ok(()) => self.ui.blade_step = step,
            Err(e) => self.ui.error = Some(e.with_causes()),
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
            "steps": sim.steps_taken(),
            "dt": sim.sim_params().dt,
            "notice": self.ui.notice,
            "recovery_prompt": self.ui.recovery_prompt,
            "springs": sim.spring_count(),
            // The Body panel's scene (what the next Reset builds): each body's material and mass.
            "materials": self.ui.scene.bodies.iter().map(|b| format!("{:?} {:?}", b.material, b.mass)).collect::<Vec<_>>(),
            "particle_mass_total": sim.scene().bodies.iter().zip(sim.layout().spans()).map(|(b, s)| {
                (0..s.lattice.len()).map(|i| b.particle_mass_at(&s.lattice, i) as f64).sum::<f64>()
            }).sum::<f64>(),
            "state_hash": sim.velocities().ok().map(|u| state_hash(&x, &u)),
        }))
    }

    fn replay_script(&mut self) {
        let frame = self.frame;
        let events: Vec<script::Event> =
            self.options.script.as_ref().map(|s| s.at(frame).cloned().collect()).unwrap_or_default();
        for event in events {
            let now = self.step_stamp();
            if let Some(step) = event.step
                && step != now
            {
                self.ui.error = Some(format!(
                    "script line {}: recorded before step {step} but replayed before step {now}: the replay has \
                     drifted from the recording (another scene, engine, window size or build?)",
                    event.line
                ));
            }
            match event.action {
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
                Action::Press(x, y) => {
                    self.cursor = Vec2::new(x, y);
                    self.left_press(self.cursor);
                }
                Action::Move(x, y) => self.mouse_moved(Vec2::new(x, y)),
                Action::Release => self.left_release(),
                Action::Key(k) => self.key(&k),
                Action::Set(name, values) => self.set(&name, &values),
                Action::Engine(backend) => {
                    self.record(Action::Engine(backend));
                    if self.ui.backend != backend {
                        self.ui.backend = backend;
                        self.switch_engine();
                    }
                }
                Action::Tool(t) => self.key(t.key()),
                Action::Integrator(i) => {
                    self.record(Action::Integrator(i));
                    self.ui.scene.sim.integrator = i;
                }
                Action::Mode(m) => {
                    self.record(Action::Mode(m));
                    self.ui.mode = m;
                }
                Action::Camera([x, y, z, yaw, pitch, distance]) => {
                    self.camera = Camera { target: glam::Vec3::new(x, y, z), yaw, pitch, distance, ..self.camera };
                }
                Action::ExportDir(dir) => {
                    self.record(Action::ExportDir(dir.clone()));
                    self.ui.export_dir = dir;
                }
                Action::Path(path) => {
                    self.record(Action::Path(path.clone()));
                    self.ui.snapshot_path = path;
                }
                Action::Mesh(scale, path) => {
                    self.record(Action::Mesh(scale, path.clone()));
                    (self.ui.mesh_scale, self.ui.mesh_path) = (scale, path);
                    self.load_mesh();
                }
                Action::Recover(yes) => {
                    self.record(Action::Recover(yes));
                    self.answer_recovery(yes);
                }
                Action::Window(w, h) => {
                    if let Some(gfx) = &self.gfx
                        && (gfx.config.width, gfx.config.height) != (w, h)
                    {
                        let _ = gfx.window.request_inner_size(winit::dpi::PhysicalSize::new(w, h));
                    }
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

    /// Applies what the panel asked for that changes the running simulation (Reset or a
    /// rebuild, an engine switch) right after the panel pass, so that it comes before any
    /// input that arrives before the next frame, as a replay of the recording applies it.
    fn apply_panel_requests(&mut self) {
        if self.ui.rebuild {
            self.ui.rebuild = false;
            self.rebuild();
        }
        if self.ui.switch_engine {
            self.ui.switch_engine = false;
            self.switch_engine();
        }
        if std::mem::take(&mut self.ui.save_snapshot) {
            self.save_snapshot();
        }
        if std::mem::take(&mut self.ui.open_snapshot) {
            self.open_snapshot();
        }
        if std::mem::take(&mut self.ui.export) {
            self.export_pieces();
        }
        if let Some(yes) = self.ui.recovery_answer {
            self.answer_recovery(yes);
        }
        if std::mem::take(&mut self.ui.load_mesh) {
            self.load_mesh();
        }
    }

    /// One frame: script, blade moves, physics, draw, UI.
    fn frame(&mut self) -> Result<(), Error> {
        self.note_camera(self.frame);
        self.replay_script();
        self.apply_panel_requests();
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
        let mut failed = None;
        if self.ui.playing || self.ui.single_step {
            let steps = sim.sim_params().substeps as u64;
            if let Err(e) = sim.step(steps) {
                failed = Some(e);
            }
            self.ui.single_step = false;
            self.ui.stats.particle_steps =
                sim.particle_count() as f64 * steps as f64 / t.elapsed().as_secs_f64().max(1e-9);
        }
        match failed {
            Some(e @ Error::Diverged { .. }) => self.recover_from_divergence(e),
            Some(e) => {
                self.ui.error = Some(e.with_causes());
                self.ui.playing = false;
            }
            None if self.frame % LAST_GOOD_EVERY == LAST_GOOD_EVERY - 1 => self.keep_last_good(),
            None => {}
        }
        if self.last_autosave.elapsed() >= autosave_interval() {
            self.autosave();
        }
        let sim = self.sim.as_mut().expect("opened");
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
        let before = PanelState::of(&self.ui);
        let drawn = self.draw();
        let edits = PanelState::of(&self.ui).actions_since(&before);
        for action in edits {
            self.record_at(self.frame + 1, action);
        }
        self.apply_panel_requests();
        drawn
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
            surfaces: self.ui.surfaces,
            particles: self.ui.particles,
            smooth: self.ui.smooth,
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

/// FNV-1a over the bits of every position and velocity, as hex: two runs that end in the same
/// state bit for bit have the same hash (what the replay test compares).
fn state_hash(positions: &[glam::Vec3], velocities: &[glam::Vec3]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in positions.iter().chain(velocities) {
        for c in [v.x, v.y, v.z] {
            for byte in c.to_bits().to_le_bytes() {
                h = (h ^ byte as u64).wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
    }
    format!("{h:016x}")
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
                let (w, h) = (gfx.config.width, gfx.config.height);
                self.record(Action::Window(w, h));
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
            // While a script replays it is the input: the window's own pointer and keys would
            // make the replay differ from what was recorded.
            WindowEvent::CursorMoved { .. }
            | WindowEvent::MouseInput { .. }
            | WindowEvent::MouseWheel { .. }
            | WindowEvent::KeyboardInput { .. }
                if self.options.script.is_some() => {}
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
            WindowEvent::ModifiersChanged(m) => {
                self.ctrl = m.state().control_key() || m.state().super_key();
            }
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                let name = match &event.logical_key {
                    Key::Character(c) if self.ctrl => format!("ctrl+{}", c.to_lowercase()),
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

#[cfg(test)]
mod tests {
    /// Defect 13: the UI's text came from a system font (DejaVu) and showed as boxes on a
    /// machine without one. egui's own fonts are compiled in (`default_fonts`), and no source
    /// file looks for a font on the system any more.
    #[test]
    fn the_ui_text_needs_no_system_font() {
        let fonts = egui::FontDefinitions::default();
        for name in ["Ubuntu-Light", "Hack"] {
            assert!(fonts.font_data.contains_key(name), "egui's {name} is not compiled in");
        }
        let first = |family| fonts.families.get(&family).and_then(|f| f.first()).cloned();
        assert_eq!(first(egui::FontFamily::Proportional).as_deref(), Some("Ubuntu-Light"));
        assert_eq!(first(egui::FontFamily::Monospace).as_deref(), Some("Hack"));
        let mut dirs = vec![std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/src"))];
        while let Some(dir) = dirs.pop() {
            for entry in std::fs::read_dir(&dir).unwrap() {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    dirs.push(path);
                } else if path.extension().is_some_and(|e| e == "rs") {
                    let text = std::fs::read_to_string(&path).unwrap();
                    // Split so that this file does not name them itself.
                    for system in [["/usr/share/", "fonts"], ["Library/", "Fonts"], ["Windows", "\\Fonts"]] {
                        let system = system.concat();
                        assert!(!text.contains(&system), "{} looks for system fonts ({system})", path.display());
                    }
                }
            }
        }
    }
}
