//! What the app holds: the window's graphics, the simulation, the state the actions change
//! ([`Ui`]), what the panels' own widgets hold ([`Fields`]), and the input and bookkeeping
//! between frames.

use std::path::PathBuf;
use std::time::Instant;

use glam::Vec2;

use super::AppOptions;
use super::actions::Tool;
use super::record::Recorder;
use super::recovery::Recovery;
use super::window::Gfx;
use springcut::Error;
use springcut::Scene;
use springcut::Simulation;
use springcut::Snapshot;
use springcut::interaction::{BladeEditor, BladePoint, Camera, Drag};
use springcut::render::View;
use springcut::{Blade, CutMode};

/// What the panels show and only [`App::apply`](super::App) changes (and the frame, which
/// moves the blade and steps).
pub(crate) struct Ui {
    /// The scene the next Reset builds (the panels' edits, not yet applied to the simulation).
    pub(crate) scene: Scene,
    pub(crate) playing: bool,
    pub(crate) single_step: bool,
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
    pub(crate) stats: Stats,
    /// Blade steps asked for since the last frame (negative: back up).
    pub(crate) advance: i32,
    /// The body the Body panel (and a script's `size`, `spacing`) edits.
    pub(crate) body: usize,
    /// The engine asked for in the Simulation panel; `Auto` takes the CPU engine when the
    /// window's adapter is a software rasteriser.
    pub(crate) backend: springcut::Backend,
    /// After a crash: the prompt offering the autosaved state, until answered.
    pub(crate) recovery_prompt: Option<String>,
    /// What the last save, open or recovery did (shown under the error).
    pub(crate) notice: Option<String>,
}

/// What the panels' widgets hold themselves: the display switches (not recorded: they change
/// what is drawn, not what is simulated) and the text of the path fields while it is typed. An
/// action reads them when it runs: Save and Open the snapshot path, Export the directory, Load
/// the mesh path and scale.
pub(crate) struct Fields {
    pub(crate) help: bool,
    pub(crate) springs: bool,
    pub(crate) strain: bool,
    /// Draw the surfaces (the default) and the particles as spheres.
    pub(crate) surfaces: bool,
    pub(crate) particles: bool,
    /// Shade the surfaces smoothly instead of triangle by triangle.
    pub(crate) smooth: bool,
    /// The Snapshot panel's path (trimmed, where Save writes and Open reads).
    pub(crate) snapshot_path: String,
    /// The Snapshot panel's export directory (trimmed, where Export writes).
    pub(crate) export_dir: String,
    /// The Body panel's mesh file field and scale: what Load makes the edited body from.
    pub(crate) mesh_path: String,
    pub(crate) mesh_scale: f32,
}

#[derive(Default, Clone)]
pub(crate) struct Stats {
    pub(crate) fps: f32,
    pub(crate) sim_ms: f32,
    /// Particle-steps per second of the last frame's computed steps; `None` where it computed
    /// none (every piece asleep).
    pub(crate) particle_steps: Option<f64>,
    pub(crate) particles: usize,
    pub(crate) springs: usize,
    pub(crate) pieces: usize,
    pub(crate) adapter: String,
    /// The engine stepping the simulation, and why.
    pub(crate) engine: String,
    /// What `integrator = "auto"` chose for the running simulation, and why (empty when the
    /// scene names its integrator), with the time stepping it was worked out for.
    pub(crate) integrator: String,
    pub(crate) integrator_of: Option<springcut::SimParams>,
    /// Implicit Euler's last solve: CG iterations and relative residual.
    pub(crate) solver: Option<springcut::SolverReport>,
}

/// The running app.
pub(crate) struct App {
    pub(crate) options: AppOptions,
    pub(crate) gfx: Option<Gfx>,
    pub(crate) sim: Option<Simulation>,
    pub(crate) ui: Ui,
    pub(crate) fields: Fields,
    pub(crate) camera: Camera,
    pub(crate) editor: BladeEditor,
    pub(crate) drag: Option<Drag>,
    /// A blade point grabbed with the Blade tool.
    pub(crate) moving: Option<BladePoint>,
    /// What the last frame showed (for the screenshot): the 3D view and the UI's paint jobs.
    pub(crate) last_view: Option<View>,
    pub(crate) last_ui: Option<(Vec<egui::ClippedPrimitive>, egui_wgpu::ScreenDescriptor)>,
    pub(crate) cursor: Vec2,
    /// The right (orbit) and middle (pan) buttons are held.
    pub(crate) orbiting: bool,
    pub(crate) panning: bool,
    /// Ctrl (or Cmd) is held: S and O save and open.
    pub(crate) ctrl: bool,
    /// Frames drawn; what an action applied now is stamped with (it runs at the start of that
    /// frame, counted from 0).
    pub(crate) frame: u64,
    pub(crate) last_frame: Instant,
    /// A script's `drag` in progress: from, to, the frame it started, its length in frames.
    pub(crate) scripted_drag: Option<(Vec2, Vec2, u64, u64)>,
    pub(crate) failure: Option<Error>,
    /// The body's centroid when the simulation was first built (for the report).
    pub(crate) start_centroid: Option<glam::Vec3>,
    /// Every distinct error the panel showed, in order (for the report).
    pub(crate) errors_seen: Vec<String>,
    /// `--record`: where the actions go as they are applied.
    pub(crate) recorder: Option<Recorder>,
    /// The camera the recording last wrote (a camera line is written when it changes).
    pub(crate) recorded_camera: Option<Camera>,
    /// Where autosaves go; `None` where there is no state directory.
    pub(crate) recovery: Option<Recovery>,
    /// The recovery file the last (crashed) session left, while the prompt is open: no
    /// autosave overwrites it until it is answered.
    pub(crate) recovery_offer: Option<PathBuf>,
    pub(crate) last_autosave: Instant,
    /// The scene the running simulation was built from (the panel's `ui.scene` may hold edits
    /// not applied yet).
    pub(crate) running_scene: Option<Scene>,
    /// The last state that stepped without diverging, with the scene it ran with: what a
    /// divergence goes back to.
    pub(crate) last_good: Option<(Snapshot, Scene)>,
    /// The step `last_good` was restored at last (a second divergence from it pauses).
    pub(crate) restored_at: Option<u64>,
}

impl App {
    pub(crate) fn new(scene: Scene, options: AppOptions) -> Self {
        let blade = scene.blades.first().copied();
        let ui = Ui {
            blade_width: blade.map_or(0.2, |b| b.width()),
            blade_step: blade.map_or(0.05, |b| b.step_length()),
            blade,
            scene,
            playing: true,
            single_step: false,
            tool: Tool::Select,
            mode: CutMode::Swept,
            continuous: false,
            blade_speed: 0.5,
            blade_travel: 0.0,
            drag_strength: 200.0,
            error: None,
            stats: Stats::default(),
            advance: 0,
            body: 0,
            backend: springcut::Backend::Auto,
            recovery_prompt: None,
            notice: None,
        };
        let fields = Fields {
            help: false,
            springs: false,
            strain: false,
            surfaces: true,
            particles: false,
            smooth: false,
            snapshot_path: "springcut.snapshot".into(),
            export_dir: "springcut-export".into(),
            mesh_path: String::new(),
            mesh_scale: 1.0,
        };
        Self {
            options,
            gfx: None,
            sim: None,
            ui,
            fields,
            camera: Camera::default(),
            editor: BladeEditor::new(),
            drag: None,
            moving: None,
            last_view: None,
            last_ui: None,
            cursor: Vec2::ZERO,
            orbiting: false,
            panning: false,
            ctrl: false,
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
        }
    }

    /// The window's size in pixels (1 × 1 before it opens).
    pub(crate) fn viewport(&self) -> Vec2 {
        self.gfx.as_ref().map_or(Vec2::ONE, |g| Vec2::new(g.config.width as f32, g.config.height as f32))
    }
}
