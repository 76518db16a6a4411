//! `App::apply`: the one path by which an [`Action`] changes the app, whoever made it (the
//! mouse, a key, a panel, a script). An action that is taken goes to the recorder as its script
//! line; one that is refused (a value the scene cannot take) is shown as the error, changes
//! nothing and is not recorded.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{Vec2, Vec3};

use super::{Action, Key, Setting, Tool};
use crate::app::App;
use crate::app::state::Ui;
use springcut::Blade;
use springcut::Error;
use springcut::Simulation;
use springcut::Snapshot;
use springcut::gpu::context::GpuContext;
use springcut::interaction::{BladeEditor, Camera, Drag, click_point, click_select};
use springcut::render::default_camera;
use springcut::{BodyDesc, Mass, MeshShape};
use springcut::{LatticeForm, Material};

/// `body` in the lattice form ([`Elastic::lattice_form`](springcut::Elastic::lattice_form) at its
/// spacing, with that mass per particle); a lattice body as it is.
pub(in crate::app) fn lattice_body(body: &BodyDesc) -> BodyDesc {
    let Material::Elastic(e) = body.material else { return body.clone() };
    let form = e.lattice_form(body.spacing);
    let mass = form.particle_mass.map_or(body.mass, Mass::PerParticle);
    body.clone().with_material(form.material()).with_mass(mass)
}

/// `body` in the physical form ([`LatticeForm::elastic_form`] at its spacing, reading the
/// density from a mass per particle); an elastic body as it is.
pub(in crate::app) fn elastic_body(body: &BodyDesc) -> BodyDesc {
    let Material::Lattice { stiffness, damping } = body.material else { return body.clone() };
    let particle_mass = match body.mass {
        Mass::PerParticle(m) => Some(m),
        Mass::Total(_) | Mass::FromDensity => None,
    };
    let e = LatticeForm { stiffness, damping, particle_mass }.elastic_form(body.spacing);
    body.clone().with_material(Material::Elastic(e))
}

impl App {
    /// Applies `action`: the one way the input, the panels and a script change the app.
    pub(crate) fn apply(&mut self, action: Action) {
        match action {
            Action::Click(x, y) => {
                self.apply(Action::Press(x, y));
                self.apply(Action::Release);
            }
            Action::Drag(x0, y0, x1, y1, frames) => {
                self.apply(Action::Press(x0, y0));
                self.scripted_drag = Some((Vec2::new(x0, y0), Vec2::new(x1, y1), self.frame, frames));
            }
            Action::Press(x, y) => {
                self.record(&action);
                self.cursor = Vec2::new(x, y);
                self.left_press();
            }
            Action::Move(x, y) => {
                self.record(&action);
                self.mouse_moved(Vec2::new(x, y));
            }
            Action::Release => {
                self.record(&action);
                self.moving = None;
                if let (Some(drag), Some(sim)) = (self.drag.take(), self.sim.as_mut()) {
                    let _ = drag.end(sim);
                }
            }
            Action::Key(key) => {
                self.record(&action);
                self.press(key);
            }
            Action::Tool(tool) => {
                self.record(&action);
                self.ui.tool = tool;
            }
            Action::Set(setting, values) => self.set(setting, values),
            Action::Engine(backend) => {
                self.record(&action);
                if self.ui.backend != backend {
                    self.ui.backend = backend;
                    self.switch_engine();
                }
            }
            Action::Integrator(integrator) => {
                self.record(&action);
                let sim = &mut self.ui.scene.sim;
                match integrator {
                    Some(i) => (sim.integrator, sim.auto_integrator) = (i, false),
                    // `auto` chooses dt too: from the accuracy shown, or the default one.
                    None => {
                        sim.auto_integrator = true;
                        sim.auto_accuracy = sim.auto_accuracy.or(Some(springcut::SimParams::AUTO_ACCURACY));
                    }
                }
            }
            Action::Mode(mode) => {
                self.record(&action);
                self.ui.mode = mode;
            }
            // Written by the recorder when the camera has moved (`note_camera`), however it moved.
            Action::Camera([x, y, z, yaw, pitch, distance]) => {
                self.camera = Camera { target: Vec3::new(x, y, z), yaw, pitch, distance, ..self.camera };
            }
            // Written by the window when its size changes (what a replay asks for here).
            Action::Window(w, h) => {
                if let Some(gfx) = &self.gfx
                    && (gfx.config.width, gfx.config.height) != (w, h)
                {
                    let _ = gfx.window.request_inner_size(winit::dpi::PhysicalSize::new(w, h));
                }
            }
            Action::Path(ref path) => {
                self.record(&action);
                // The field keeps what is being typed where it reads as this path.
                if self.fields.snapshot_path.trim() != path {
                    self.fields.snapshot_path = path.clone();
                }
            }
            Action::ExportDir(ref dir) => {
                self.record(&action);
                if self.fields.export_dir.trim() != dir {
                    self.fields.export_dir = dir.clone();
                }
            }
            Action::Mesh(scale, ref path) => {
                self.record(&action);
                (self.fields.mesh_scale, self.fields.mesh_path) = (scale, path.clone());
                self.load_mesh();
            }
            Action::Recover(yes) => {
                self.record(&action);
                self.answer_recovery(yes);
            }
        }
    }

    /// What a key does.
    fn press(&mut self, key: Key) {
        match key {
            Key::Space => self.ui.playing = !self.ui.playing,
            Key::N => self.ui.single_step = true,
            Key::R => self.rebuild(),
            Key::F => {
                if let Some(sim) = &self.sim {
                    match default_camera(sim) {
                        Ok(camera) => self.camera = camera,
                        Err(e) => self.ui.error = Some(e.with_causes()),
                    }
                }
            }
            Key::C | Key::Enter => self.ui.advance += 1,
            Key::B | Key::Backspace => self.ui.advance -= 1,
            Key::Plus | Key::Equals => self.change_blade_step(self.ui.blade_step * 1.5),
            Key::Minus => self.change_blade_step(self.ui.blade_step / 1.5),
            Key::One => self.ui.tool = Tool::Select,
            Key::Two => self.ui.tool = Tool::Drag,
            Key::Three => self.ui.tool = Tool::Blade,
            Key::Four => self.ui.tool = Tool::Cut,
            Key::H | Key::F1 => self.fields.help = !self.fields.help,
            Key::V => self.ui.continuous = !self.ui.continuous,
            Key::X | Key::Delete => self.remove_piece_under_cursor(),
            Key::CtrlS => self.save_snapshot(),
            Key::E => self.export_pieces(),
            Key::CtrlO => self.open_snapshot(),
        }
    }

    /// The left button goes down at the cursor: what the tool does there.
    fn left_press(&mut self) {
        let (pixel, viewport) = (self.cursor, self.viewport());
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

    /// The cursor moves: orbit or pan while their button is held, pull the dragged particle,
    /// move the grabbed blade point.
    fn mouse_moved(&mut self, pixel: Vec2) {
        let delta = pixel - self.cursor;
        self.cursor = pixel;
        let viewport = self.viewport();
        if self.orbiting {
            self.camera.orbit(-delta.x * 0.01, delta.y * 0.01);
        }
        if self.panning {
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

    /// Why the scene cannot take `values` for `setting` now, beyond the setting's own rule
    /// (which the script reader checks too).
    fn refusal(&self, setting: Setting, values: &[f32]) -> Option<String> {
        if let Err(e) = setting.check(values) {
            return Some(e.with_causes());
        }
        let bodies = &self.ui.scene.bodies;
        let body = &bodies[self.ui.body.min(bodies.len() - 1)];
        match setting {
            Setting::Body if values[0] as usize >= bodies.len() => {
                Some(format!("`set body` takes a body index from 0 to {}, got {}", bodies.len() - 1, values[0]))
            }
            Setting::Mass => {
                let why = match body.mass {
                    Mass::PerParticle(_) => return None,
                    Mass::Total(_) => "this body's mass is given in total in its scene",
                    Mass::FromDensity => {
                        "this body's mass is its material's density × its volume; set the density with `set \
                         elastic`, or switch to the lattice form first (`set stiffness`)"
                    }
                };
                Some(format!("`set mass` sets a mass per particle; {why}"))
            }
            Setting::Size if body.mesh.is_some() => Some(
                "`set size` sizes a cuboid; a mesh body's size is its mesh's: load it again with another scale \
                 (`mesh SCALE PATH`)"
                    .into(),
            ),
            _ => None,
        }
    }

    /// What entering `values` into the panel field `setting` does. A refused value is shown as
    /// the error and changes nothing. Body and simulation fields take effect on the next
    /// rebuild (R or the Rebuild button), as in the panel; forces rebuild at once, blade fields
    /// re-make the blade (a bad blade keeps the current one).
    fn set(&mut self, setting: Setting, values: Vec<f32>) {
        if let Some(why) = self.refusal(setting, &values) {
            self.ui.error = Some(why);
            return;
        }
        self.record(&Action::Set(setting, values.clone()));
        let v3 = |at: usize| Vec3::from_slice(&values[at..at + 3]);
        let index = self.ui.body.min(self.ui.scene.bodies.len() - 1);
        let body = &mut self.ui.scene.bodies[index];
        let sim = &mut self.ui.scene.sim;
        match setting {
            Setting::Body => self.ui.body = values[0] as usize,
            Setting::Size => body.size = v3(0),
            Setting::Spacing => body.spacing = values[0],
            Setting::Stiffness | Setting::Damping => {
                // An elastic body switches to the lattice form with its own springs at this spacing.
                *body = lattice_body(body);
                if let Material::Lattice { stiffness: s, damping: c } = &mut body.material {
                    if setting == Setting::Stiffness {
                        (s.structural, s.shear, s.bend) = (values[0], values[1], values[2]);
                    } else {
                        *c = values[0];
                    }
                }
            }
            Setting::Elastic => {
                let m = Material::elastic(values[0], values[1], values[2]).with_viscosity(values[3]);
                *body = body.clone().with_material(m);
            }
            Setting::Mass => body.mass = Mass::PerParticle(values[0]),
            // A dt by hand ends `integrator = "auto"` too (it chooses dt), keeping its choice.
            Setting::Dt => (sim.dt, sim.auto_accuracy, sim.auto_integrator) = (values[0], None, false),
            Setting::Substeps => sim.substeps = values[0] as u32,
            Setting::Accuracy => {
                sim.auto_accuracy = (values[0] > 0.0).then_some(values[0]);
                sim.auto_integrator &= sim.auto_accuracy.is_some();
            }
            Setting::Iterations => sim.iterations = values[0] as u32,
            Setting::Tolerance => sim.tolerance = values[0],
            Setting::Gravity | Setting::Wind | Setting::Drag => {
                let f = &mut self.ui.scene.forces;
                match setting {
                    Setting::Gravity => f.gravity = v3(0),
                    Setting::Wind => f.wind = v3(0),
                    _ => f.drag = values[0],
                }
                self.rebuild();
            }
            Setting::Blade => {
                self.ui.blade_width = values[9];
                self.ui.edit_blade(v3(0), v3(3), v3(6));
            }
            Setting::BladeA | Setting::BladeB | Setting::BladeD => {
                let Some(b) = self.ui.blade else { return };
                let mut points = [b.a(), b.b(), b.direction_point()];
                let at = [Setting::BladeA, Setting::BladeB, Setting::BladeD].iter().position(|s| *s == setting);
                points[at.unwrap_or(0)] = v3(0);
                self.ui.edit_blade(points[0], points[1], points[2]);
            }
            Setting::BladeWidth => {
                self.ui.blade_width = values[0];
                if let Some(b) = self.ui.blade {
                    self.ui.edit_blade(b.a(), b.b(), b.direction_point());
                }
            }
            Setting::BladeStep => self.ui.blade_step = values[0],
            Setting::BladeSpeed => self.ui.blade_speed = values[0],
            Setting::DragStrength => self.ui.drag_strength = values[0],
        }
    }

    /// Δs from the + and − keys, kept while it stays a valid step.
    fn change_blade_step(&mut self, step: f32) {
        match Setting::BladeStep.check(&[step]) {
            Ok(()) => self.ui.blade_step = step,
            Err(e) => self.ui.error = Some(e.with_causes()),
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

    /// The engine the Simulation panel asks for, on the renderer's device where it is the GPU
    /// engine (so the renderer draws its buffers without a readback).
    pub(crate) fn engine_options(&self, ctx: &GpuContext) -> springcut::SimulationBuilder {
        // Under mpirun, rank 0's app leads the other ranks' shares of the body.
        crate::cluster::lead(Simulation::builder().context(ctx.clone()).backend(self.ui.backend))
    }

    /// Moves the running simulation onto the engine the panel now asks for.
    fn switch_engine(&mut self) {
        let Some(gfx) = &self.gfx else { return };
        let options = self.engine_options(gfx.renderer.context());
        if let Some(Err(e)) = self.sim.as_mut().map(|sim| sim.switch_engine(options)) {
            self.ui.error = Some(e.with_causes());
        }
    }

    /// Builds the panel's scene anew (Reset); bad input keeps the last good scene running.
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
            Err(e) => self.ui.error = Some(e.with_causes()),
        }
    }

    /// The running simulation as a snapshot with the blade the app holds (its position too).
    pub(crate) fn snapshot(&self) -> Result<Snapshot, Error> {
        let sim = self.sim.as_ref().ok_or_else(|| Error::field("snapshot", "no simulation is running"))?;
        let mut snapshot = sim.snapshot()?;
        snapshot.blades = self.ui.blade.into_iter().collect();
        Ok(snapshot)
    }

    /// Saves the snapshot to the panel's path (Ctrl+S).
    fn save_snapshot(&mut self) {
        let path = PathBuf::from(self.fields.snapshot_path.trim());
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
        let dir = PathBuf::from(self.fields.export_dir.trim());
        match sim.export_pieces(&dir) {
            Ok(files) => {
                self.ui.notice = Some(format!("exported {} pieces to {} (OBJ and GLB)", files.len() / 2, dir.display()))
            }
            Err(e) => self.ui.error = Some(e.with_causes()),
        }
    }

    /// Opens the snapshot at the panel's path (Ctrl+O); a bad file changes nothing.
    fn open_snapshot(&mut self) {
        let path = PathBuf::from(self.fields.snapshot_path.trim());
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
    pub(crate) fn continue_from(&mut self, snapshot: &Snapshot) -> Result<(), Error> {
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
        let path = self.fields.mesh_path.trim().to_string();
        let index = self.ui.body.min(self.ui.scene.bodies.len() - 1);
        let old = &self.ui.scene.bodies[index];
        let loaded = springcut::mesh::TriMesh::read(Path::new(&path)).and_then(|mesh| {
            let shape = MeshShape::new(path.clone(), &mesh, self.fields.mesh_scale)?;
            let name =
                Path::new(&path).file_stem().map_or_else(|| old.name.clone(), |s| s.to_string_lossy().into_owned());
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
}

impl Ui {
    /// A blade from points typed into the panel; a bad one (A = B, …) is shown as the error and
    /// the current blade stays.
    fn edit_blade(&mut self, a: Vec3, b: Vec3, d: Vec3) {
        self.accept_blade(Blade::new(a, b, d, self.blade_width));
    }

    /// Takes a new blade (with the current Δs) or shows why it cannot.
    fn accept_blade(&mut self, blade: Result<Blade, Error>) {
        match blade.and_then(|mut b| b.set_step(self.blade_step).map(|_| b)) {
            Ok(b) => {
                self.blade = Some(b);
                self.error = None;
            }
            Err(e) => self.error = Some(e.with_causes()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use springcut::Stiffness;

    #[test]
    fn the_lattice_form_has_the_elastic_bodys_interior_springs_and_masses() {
        let e = Material::elastic(2.5e6, 0.25, 1000.0).with_viscosity(1e3);
        let body = BodyDesc::cuboid([0.4, 0.2, 0.2], 0.05).unwrap().with_material(e);
        let lattice = lattice_body(&body);
        // E = 2.5 MPa, ν = 1/4: μ = 1 MPa; at p = 0.05 m k_shear = μp = 5e4 N/m.
        let Material::Lattice { stiffness, damping } = lattice.material else { panic!("{:?}", lattice.material) };
        assert_eq!((stiffness.structural, stiffness.shear, stiffness.bend), (2.5e4, 5.0e4, 6.25e3));
        // η / E = 1e3 / 2.5e6 = 4e-4 s.
        assert!((damping - 5.0e4 * 4.0e-4).abs() < 1e-3, "{damping}");
        assert_eq!(lattice.mass, Mass::PerParticle(1000.0 * 0.05f32.powi(3)));
        assert!(lattice.validate("body").is_ok());
    }

    #[test]
    fn the_elastic_form_reads_the_lattice_back() {
        let e = Material::elastic(2.5e6, 0.25, 1000.0).with_viscosity(1e3);
        let body = BodyDesc::cuboid([0.4, 0.2, 0.2], 0.05).unwrap().with_material(e);
        let back = elastic_body(&lattice_body(&body));
        let (a, b) = (body.material.as_elastic().unwrap(), back.material.as_elastic().unwrap());
        let close = |x: f32, y: f32| (x - y).abs() <= 1e-5 * y.abs();
        assert!(close(b.youngs_modulus, a.youngs_modulus) && close(b.density, a.density), "{b:?}");
        assert!(close(b.viscosity, a.viscosity) && b.poisson_ratio == 0.25, "{b:?}");
        assert_eq!(back.mass, Mass::FromDensity);
        assert!(back.validate("body").is_ok());
        // Springs without shear and a total mass: the soft preset's values, still a valid body.
        let odd = BodyDesc::cuboid([0.4, 0.2, 0.2], 0.05)
            .unwrap()
            .with_material(Material::custom(Stiffness { structural: 1e4, shear: 0.0, bend: 0.0 }, 5.0))
            .with_mass(Mass::Total(3.0));
        let soft = elastic_body(&odd);
        assert_eq!(soft.material, Material::soft());
        assert!(soft.validate("body").is_ok());
    }
}
