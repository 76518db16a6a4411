//! The egui panels: tools, body, forces, simulation, blade, snapshot, stats, help. They read the
//! app's [`Ui`] and return what the user did as [`Action`]s, which the app applies (and records)
//! after the panel pass; only their own widgets' [`Fields`] (display switches, text being
//! typed) change in place.

use egui::{Color32, DragValue, Ui as EguiUi};
use glam::Vec3;

use super::actions::{
    Action, ELASTIC_PARTS, Key, MAX_STEPS_PER_FRAME, Rule, Setting, Tool, elastic_body, lattice_body,
};
use super::state::{Fields, Ui};
use springcut::CutMode;
use springcut::Integrator;
use springcut::Material;
use springcut::interaction::{BladeEditor, BladePoint};
use springcut::{BodyDesc, Mass};

/// Shows the panels; returns the actions their widgets made this pass, in order.
pub(crate) fn show(root: &mut EguiUi, ui: &Ui, fields: &mut Fields, editor: &BladeEditor) -> Vec<Action> {
    let mut out = Vec::new();
    egui::Panel::left("controls").default_size(300.0).show(root, |p| {
        egui::ScrollArea::vertical().show(p, |p| {
            if let Some(e) = &ui.error {
                p.colored_label(Color32::from_rgb(255, 110, 90), e);
            }
            if let Some(prompt) = &ui.recovery_prompt {
                p.colored_label(Color32::from_rgb(250, 200, 80), prompt);
                p.horizontal(|h| {
                    if h.button("Recover").clicked() {
                        out.push(Action::Recover(true));
                    }
                    if h.button("Discard").clicked() {
                        out.push(Action::Recover(false));
                    }
                });
            }
            if let Some(notice) = &ui.notice {
                p.colored_label(Color32::from_rgb(120, 200, 120), notice);
            }
            tools(p, ui, editor, &mut out);
            body(p, ui, fields, &mut out);
            forces(p, ui, &mut out);
            simulation(p, ui, &mut out);
            blade(p, ui, &mut out);
            snapshot(p, fields, &mut out);
            p.horizontal(|h| {
                h.checkbox(&mut fields.surfaces, "surfaces");
                h.checkbox(&mut fields.particles, "particles");
                h.checkbox(&mut fields.smooth, "smooth");
                h.checkbox(&mut fields.springs, "springs");
                h.checkbox(&mut fields.strain, "colour by strain");
            });
            stats(p, ui);
            p.checkbox(&mut fields.help, "Help (H)");
        });
    });
    if fields.help {
        egui::Window::new("Keys and mouse").show(root.ctx(), |w| {
            for line in HELP {
                w.label(*line);
            }
        });
    }
    out
}

const HELP: &[&str] = &[
    "Right drag: orbit · middle drag: pan · wheel: zoom · F: frame the body",
    "1 Select (click toggles a particle) · 2 Drag (hold and move)",
    "3 Blade (click A, B, then D) · 4 Cut (click or C/Enter to advance)",
    "C / Enter: advance the blade by Δs · B / Backspace: back it up without cutting",
    "+ / −: change Δs · V: continuous blade motion at the set speed",
    "X / Delete: remove the piece under the cursor",
    "Space: play/pause · N: single step · R: reset",
    "Ctrl+S: save a snapshot · Ctrl+O: open it (path in the Snapshot panel)",
    "E: export every piece as OBJ and GLB (directory in the Snapshot panel)",
];

/// Three drag fields; the vector when one changed.
fn vec3(p: &mut EguiUi, label: &str, v: Vec3, speed: f64) -> Option<Vec3> {
    let mut v = v;
    p.horizontal(|h| {
        h.label(label);
        let mut changed = false;
        for c in [&mut v.x, &mut v.y, &mut v.z] {
            changed |= h.add(DragValue::new(c).speed(speed)).changed();
        }
        changed.then_some(v)
    })
    .inner
}

/// A drag field over a copy of `value`; the value when it changed.
fn drag<T: egui::emath::Numeric>(
    p: &mut EguiUi,
    value: T,
    field: impl FnOnce(DragValue<'_>) -> DragValue<'_>,
) -> Option<T> {
    let mut v = value;
    p.add(field(DragValue::new(&mut v))).changed().then_some(v)
}

fn set(out: &mut Vec<Action>, setting: Setting, values: &[f32]) {
    out.push(Action::Set(setting, values.to_vec()));
}

fn tools(p: &mut EguiUi, ui: &Ui, editor: &BladeEditor, out: &mut Vec<Action>) {
    p.heading("Tool");
    p.horizontal(|h| {
        for (tool, label) in Tool::ALL.into_iter().zip(["Select", "Drag", "Blade", "Cut"]) {
            if h.radio(ui.tool == tool, label).clicked() && ui.tool != tool {
                out.push(Action::Tool(tool));
            }
        }
    });
    if ui.tool == Tool::Drag
        && let Some(k) = drag(p, ui.drag_strength, |d| d.range(1.0..=1e5).prefix("strength ").suffix(" N/m"))
    {
        set(out, Setting::DragStrength, &[k]);
    }
    if ui.tool == Tool::Blade {
        let next = match editor.next() {
            Some(BladePoint::A) | None => "click the edge start A",
            Some(BladePoint::B) => "click the edge end B",
            Some(BladePoint::D) => "click the direction point D",
        };
        p.label(next);
    }
}

fn body(p: &mut EguiUi, ui: &Ui, fields: &mut Fields, out: &mut Vec<Action>) {
    p.collapsing("Body", |p| {
        let rate = ui.stats.particle_steps;
        let count = ui.scene.bodies.len();
        let index = ui.body.min(count - 1);
        if count > 1 {
            let name = |n: usize| format!("{} ({})", n + 1, ui.scene.bodies[n].name);
            egui::ComboBox::from_label(format!("of {count} bodies")).selected_text(name(index)).show_ui(p, |c| {
                for n in 0..count {
                    if c.selectable_label(n == index, name(n)).clicked() && n != index {
                        set(out, Setting::Body, &[n as f32]);
                    }
                }
            });
        }
        let b = &ui.scene.bodies[index];
        match &b.mesh {
            // A mesh body's size is its scaled mesh's bounding box: shown, changed by loading again.
            Some(shape) => {
                p.label(format!("mesh {} × {}", shape.name, shape.scale));
                p.label(format!("size {:.4} × {:.4} × {:.4} m", b.size.x, b.size.y, b.size.z));
            }
            None => {
                if let Some(size) = vec3(p, "size", b.size, 0.01) {
                    set(out, Setting::Size, &size.to_array());
                }
            }
        }
        if let Some(s) = drag(p, b.spacing, |d| d.speed(0.001).range(0.001..=10.0).prefix("spacing ")) {
            set(out, Setting::Spacing, &[s]);
        }
        // Load a mesh file into this body (its place, material and pins kept); errors show above
        // and leave the running simulation alone.
        p.horizontal(|h| {
            h.label("mesh file");
            h.text_edit_singleline(&mut fields.mesh_path);
        });
        p.horizontal(|h| {
            h.add(DragValue::new(&mut fields.mesh_scale).speed(0.01).range(1e-6..=1e6).prefix("scale "));
            let path = fields.mesh_path.trim();
            if h.button("Load").clicked() && !path.is_empty() {
                out.push(Action::Mesh(fields.mesh_scale, path.to_string()));
            }
        });
        if let Ok(Some(r)) = b.mesh_report() {
            p.label(r.summary.describe("m³ (scaled)"));
            p.label(format!("voxels N·p³ {:.4e} m³", r.voxel_volume));
            if let Some(warning) = r.repeated_warning() {
                p.label(warning);
            }
        }
        let total: Result<u64, _> = ui.scene.bodies.iter().map(|b| b.particle_count()).sum();
        match total {
            Ok(n) => {
                p.label(format!("{n} particles"));
                // What a Rebuild would cost, at the speed the engine shows now.
                let substeps = ui.scene.resolved_params().map_or(ui.scene.sim.substeps, |s| s.substeps);
                if let Some(rate) = rate.filter(|r| *r > 0.0) {
                    let ms = n as f64 * substeps as f64 / rate * 1e3;
                    p.label(format!("≈ {ms:.1} ms of simulation per frame ({substeps} steps) at the current speed"));
                }
            }
            Err(e) => {
                p.colored_label(Color32::from_rgb(255, 110, 90), e.to_string());
            }
        }
        material(p, b, out);
        if p.button("Rebuild").clicked() {
            out.push(Action::Key(Key::R));
        }
    });
}

/// The lines that make the body's material `after`'s, as a replay applies them: a physical
/// material as `set elastic E ν ρ η`; the lattice form as `set stiffness`, `set damping` and,
/// with a mass per particle, `set mass`.
fn material_actions(after: &BodyDesc, out: &mut Vec<Action>) {
    match after.material {
        Material::Elastic(e) => {
            set(out, Setting::Elastic, &[e.youngs_modulus, e.poisson_ratio, e.density, e.viscosity]);
        }
        Material::Lattice { stiffness: s, damping } => {
            set(out, Setting::Stiffness, &[s.structural, s.shear, s.bend]);
            set(out, Setting::Damping, &[damping]);
            if let Mass::PerParticle(m) = after.mass {
                set(out, Setting::Mass, &[m]);
            }
        }
    }
}

/// The body's material: a preset (any of [`Material::PRESETS`]), the form (physical or lattice)
/// and its fields, each within the rule its setting has ([`Setting::spec`]).
fn material(p: &mut EguiUi, b: &BodyDesc, out: &mut Vec<Action>) {
    p.horizontal_wrapped(|h| {
        h.label("preset");
        for &name in Material::PRESETS {
            if let Some(m) = Material::preset(name)
                && h.selectable_label(b.material == m, name).clicked()
                && b.material != m
            {
                material_actions(&b.clone().with_material(m), out);
            }
        }
    });
    p.horizontal(|h| {
        let elastic = matches!(b.material, Material::Elastic(_));
        if h.radio(elastic, "physical (E, ν, ρ, η)").clicked() && !elastic {
            material_actions(&elastic_body(b), out);
        }
        if h.radio(!elastic, "lattice (springs, mass)").clicked() && elastic {
            material_actions(&lattice_body(b), out);
        }
    });
    let spacing = b.spacing;
    match b.material {
        Material::Lattice { stiffness: s, damping } => {
            let (k, c) = (range(Setting::Stiffness.spec().rule), range(Setting::Damping.spec().rule));
            let mut springs = [s.structural, s.shear, s.bend];
            let mut changed = false;
            for (label, v) in ["structural ", "shear ", "bend "].into_iter().zip(springs.iter_mut()) {
                changed |=
                    p.add(DragValue::new(v).speed(100.0).range(k.clone()).prefix(label).suffix(" N/m")).changed();
            }
            if changed {
                set(out, Setting::Stiffness, &springs);
            }
            if let Some(c) = drag(p, damping, |d| d.speed(0.1).range(c).prefix("damping ").suffix(" N·s/m")) {
                set(out, Setting::Damping, &[c]);
            }
        }
        Material::Elastic(e) => {
            let mut values = [e.youngs_modulus, e.poisson_ratio, e.density, e.viscosity];
            let mut changed = false;
            for ((label, v), part) in ["E ", "ν ", "ρ ", "η "].into_iter().zip(values.iter_mut()).zip(ELASTIC_PARTS)
            {
                // A step of 1 % of the value: E spans kPa to GPa.
                let speed = if part.name == "poisson_ratio" { 0.005 } else { (*v as f64 * 0.01).max(1e-3) };
                let unit = if part.unit.is_empty() { String::new() } else { format!(" {}", part.unit) };
                changed |= p
                    .add(DragValue::new(v).speed(speed).range(range(part.rule)).prefix(label).suffix(unit))
                    .on_hover_text(part.name)
                    .changed();
            }
            if changed {
                set(out, Setting::Elastic, &values);
            }
            // A mesh body's volume is its voxels' (N·p³), a cuboid's its box.
            let volume = match b.voxelization() {
                Ok(Some(v)) => v.voxel_volume,
                _ => b.size.x as f64 * b.size.y as f64 * b.size.z as f64,
            };
            let k = b.material.constants(spacing, 0.0).stiffness;
            p.label(format!("mass {:.4} kg (ρ × volume)", e.density as f64 * volume));
            p.label(format!("springs at p = {spacing} m: {:.3e} / {:.3e} / {:.3e} N/m", k[0], k[1], k[2]));
        }
    }
    if let Mass::PerParticle(m) = b.mass {
        let rule = range(Setting::Mass.spec().rule);
        if let Some(m) = drag(p, m, |d| d.speed(0.01).range(rule).prefix("mass/particle ").suffix(" kg")) {
            set(out, Setting::Mass, &[m]);
        }
    }
}

/// The values a drag field takes under `rule` (an open bound as the nearest representable one).
fn range(rule: Rule) -> std::ops::RangeInclusive<f32> {
    match rule {
        Rule::Positive => f32::MIN_POSITIVE..=f32::MAX,
        Rule::NonNegative | Rule::OffOrPositive => 0.0..=f32::MAX,
        Rule::Within(lo, hi) => lo..=hi,
        Rule::Between(lo, hi) => lo.next_up()..=hi.next_down(),
        Rule::Count(lo, hi) => lo as f32..=hi as f32,
        Rule::Finite => f32::MIN..=f32::MAX,
    }
}

fn forces(p: &mut EguiUi, ui: &Ui, out: &mut Vec<Action>) {
    p.collapsing("Forces", |p| {
        let f = &ui.scene.forces;
        if let Some(g) = vec3(p, "gravity", f.gravity, 0.1) {
            set(out, Setting::Gravity, &g.to_array());
        }
        if let Some(w) = vec3(p, "wind", f.wind, 0.1) {
            set(out, Setting::Wind, &w.to_array());
        }
        if let Some(d) = drag(p, f.drag, |d| d.speed(0.01).range(0.0..=100.0).prefix("drag ")) {
            set(out, Setting::Drag, &[d]);
        }
    });
}

fn simulation(p: &mut EguiUi, ui: &Ui, out: &mut Vec<Action>) {
    p.collapsing("Simulation", |p| {
        let sim = &ui.scene.sim;
        let shown = if sim.auto_integrator { "auto".to_string() } else { sim.integrator.name().to_string() };
        egui::ComboBox::from_label("integrator").selected_text(shown).show_ui(p, |c| {
            if c.selectable_label(sim.auto_integrator, "auto").clicked() && !sim.auto_integrator {
                out.push(Action::Integrator(None));
            }
            for i in Integrator::ALL {
                let chosen = !sim.auto_integrator && sim.integrator == i;
                if c.selectable_label(chosen, i.name()).clicked() && !chosen {
                    out.push(Action::Integrator(Some(i)));
                }
            }
        });
        if !ui.stats.integrator.is_empty() {
            p.label(&ui.stats.integrator);
        }
        let mut auto = sim.auto_accuracy.is_some();
        if p.checkbox(&mut auto, "dt from the physics").changed() {
            let accuracy = if auto { springcut::SimParams::AUTO_ACCURACY } else { 0.0 };
            set(out, Setting::Accuracy, &[accuracy]);
        }
        if let Some(accuracy) = sim.auto_accuracy {
            if let Some(a) =
                drag(p, accuracy, |d| d.speed(1e-3).range(1e-4..=0.5).prefix("phase error per step (rad) "))
            {
                set(out, Setting::Accuracy, &[a]);
            }
            p.label(format!("dt {:.2e} s × {} steps per frame", sim.dt, sim.substeps));
        } else {
            if let Some(dt) = drag(p, sim.dt, |d| d.speed(1e-5).range(1e-6..=0.1).prefix("dt ")) {
                set(out, Setting::Dt, &[dt]);
            }
            if let Some(n) = drag(p, sim.substeps, |d| d.range(1..=MAX_STEPS_PER_FRAME).prefix("substeps ")) {
                set(out, Setting::Substeps, &[n as f32]);
            }
        }
        let iterations = |p: &mut EguiUi, most: u32, prefix: &str, out: &mut Vec<Action>| {
            if let Some(n) = drag(p, sim.iterations, |d| d.range(1..=most).prefix(prefix)) {
                set(out, Setting::Iterations, &[n as f32]);
            }
        };
        match sim.integrator {
            Integrator::Xpbd => iterations(p, 200, "sweeps per step ", out),
            Integrator::ImplicitEuler => {
                iterations(p, MAX_STEPS_PER_FRAME, "CG iterations ≤ ", out);
                if let Some(t) = drag(p, sim.tolerance, |d| d.speed(1e-5).range(1e-8..=0.5).prefix("tolerance ")) {
                    set(out, Setting::Tolerance, &[t]);
                }
            }
            _ => {}
        }
        p.label("(integrator, dt, substeps and solver take effect on Reset)");
        egui::ComboBox::from_label("engine").selected_text(backend_label(ui.backend)).show_ui(p, |c| {
            for b in [springcut::Backend::Auto, springcut::Backend::Gpu, springcut::Backend::Cpu] {
                if c.selectable_label(ui.backend == b, backend_label(b)).clicked() && ui.backend != b {
                    out.push(Action::Engine(b));
                }
            }
        });
        p.label(&ui.stats.engine);
        p.horizontal(|h| {
            if h.button(if ui.playing { "Pause" } else { "Play" }).clicked() {
                out.push(Action::Key(Key::Space));
            }
            if h.button("Step").clicked() {
                out.push(Action::Key(Key::N));
            }
            if h.button("Reset").clicked() {
                out.push(Action::Key(Key::R));
            }
        });
    });
}

/// The whole blade as `set blade` takes it: A, B, D and the width.
fn blade_values(a: Vec3, b: Vec3, d: Vec3, width: f32) -> Vec<f32> {
    [a.to_array(), b.to_array(), d.to_array()].concat().into_iter().chain([width]).collect()
}

fn blade(p: &mut EguiUi, ui: &Ui, out: &mut Vec<Action>) {
    p.collapsing("Blade", |p| {
        if let Some(b) = ui.blade {
            let a = vec3(p, "A", b.a(), 0.01);
            let bb = vec3(p, "B", b.b(), 0.01);
            let d = vec3(p, "D", b.direction_point(), 0.01);
            let width = drag(p, ui.blade_width, |d| d.speed(0.005).range(0.001..=10.0).prefix("width "));
            if a.is_some() || bb.is_some() || d.is_some() || width.is_some() {
                let values = blade_values(
                    a.unwrap_or(b.a()),
                    bb.unwrap_or(b.b()),
                    d.unwrap_or(b.direction_point()),
                    width.unwrap_or(ui.blade_width),
                );
                set(out, Setting::Blade, &values);
            }
        } else {
            p.label("no blade: use the Blade tool (3) or a predefined one");
        }
        if let Some(s) = drag(p, ui.blade_step, |d| d.speed(0.001).range(0.0001..=10.0).prefix("Δs ")) {
            set(out, Setting::BladeStep, &[s]);
        }
        p.horizontal(|h| {
            for (mode, label) in [(CutMode::Swept, "swept"), (CutMode::Discrete, "discrete")] {
                if h.radio(ui.mode == mode, label).clicked() && ui.mode != mode {
                    out.push(Action::Mode(mode));
                }
            }
        });
        p.horizontal(|h| {
            if h.button("Advance (C)").clicked() {
                out.push(Action::Key(Key::C));
            }
            if h.button("Back up (B)").clicked() {
                out.push(Action::Key(Key::B));
            }
            let mut continuous = ui.continuous;
            if h.checkbox(&mut continuous, "continuous at").changed() {
                out.push(Action::Key(Key::V));
            }
            if let Some(v) = drag(h, ui.blade_speed, |d| d.speed(0.01).range(0.001..=100.0).suffix(" m/s")) {
                set(out, Setting::BladeSpeed, &[v]);
            }
        });
        for (n, b) in ui.scene.blades.iter().enumerate() {
            if p.button(format!("predefined blade {n}")).clicked() {
                // Δs first: the blade takes the step set when it is made.
                if b.step_length() != ui.blade_step {
                    set(out, Setting::BladeStep, &[b.step_length()]);
                }
                if ui.blade != Some(*b) {
                    set(out, Setting::Blade, &blade_values(b.a(), b.b(), b.direction_point(), b.width()));
                } else if b.width() != ui.blade_width {
                    set(out, Setting::BladeWidth, &[b.width()]);
                }
            }
        }
    });
}

/// Save and open a snapshot (the whole simulation, the blade and its position) at a path.
fn snapshot(p: &mut EguiUi, fields: &mut Fields, out: &mut Vec<Action>) {
    p.collapsing("Snapshot", |p| {
        p.horizontal(|h| {
            h.label("file");
            if h.text_edit_singleline(&mut fields.snapshot_path).changed() && !fields.snapshot_path.trim().is_empty() {
                out.push(Action::Path(fields.snapshot_path.trim().to_string()));
            }
        });
        p.horizontal(|h| {
            if h.button("Save (Ctrl+S)").clicked() {
                out.push(Action::Key(Key::CtrlS));
            }
            if h.button("Open (Ctrl+O)").clicked() {
                out.push(Action::Key(Key::CtrlO));
            }
        });
        p.horizontal(|h| {
            h.label("export to");
            if h.text_edit_singleline(&mut fields.export_dir).changed() && !fields.export_dir.trim().is_empty() {
                out.push(Action::ExportDir(fields.export_dir.trim().to_string()));
            }
            if h.button("Export pieces (E)").clicked() {
                out.push(Action::Key(Key::E));
            }
        });
    });
}

/// The engine choices as the panel names them.
fn backend_label(backend: springcut::Backend) -> &'static str {
    match backend {
        springcut::Backend::Auto => "auto (the faster here)",
        springcut::Backend::Gpu => "GPU (the window's device)",
        springcut::Backend::Cpu => "CPU",
    }
}

/// The Stats panel's throughput line: the rate of the steps the engine computed in the last
/// frame, or that it computed none (everything asleep).
pub(crate) fn rate_text(particle_steps: Option<f64>) -> String {
    match particle_steps {
        Some(rate) => format!("{:.2} M particle-steps/s", rate / 1e6),
        None => "asleep: no step computed (0 particle-steps/s)".into(),
    }
}

fn stats(p: &mut EguiUi, ui: &Ui) {
    egui::CollapsingHeader::new("Stats").default_open(true).show(p, |p| {
        let s = &ui.stats;
        p.label(format!("{:.1} FPS, simulation {:.2} ms/frame", s.fps, s.sim_ms));
        p.label(rate_text(s.particle_steps));
        p.label(format!("{} particles, {} springs, {} pieces", s.particles, s.springs, s.pieces));
        if let Some(r) = s.solver {
            p.label(format!("solver: {} CG iterations, residual {:.1e}", r.iterations, r.relative_residual));
        }
        p.label(format!("adapter: {}", s.adapter));
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::{App, AppOptions};

    /// The panels make actions only from input: frames without any make none, so a recording
    /// holds what the user did and nothing every frame.
    #[test]
    fn the_panels_make_no_action_without_input() {
        let scene = springcut::Scene::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cut-demo.toml")).unwrap();
        let mut app = App::new(scene, AppOptions::default());
        app.fields.help = true;
        let ctx = egui::Context::default();
        for _ in 0..3 {
            let mut actions = Vec::new();
            let (ui, fields, editor) = (&app.ui, &mut app.fields, &app.editor);
            let output = ctx.run_ui(egui::RawInput::default(), |root| actions.extend(show(root, ui, fields, editor)));
            output.drop_without_applying_deltas();
            assert!(actions.is_empty(), "{actions:?}");
        }
    }

    /// Where the text `label` is drawn, from one pass's shapes.
    fn text_at(shapes: &[egui::epaint::ClippedShape], label: &str) -> Option<egui::Pos2> {
        fn find(shape: &egui::Shape, label: &str) -> Option<egui::Pos2> {
            match shape {
                egui::Shape::Text(t) if t.galley.text() == label => Some(t.pos + t.galley.rect.center().to_vec2()),
                egui::Shape::Vec(v) => v.iter().find_map(|s| find(s, label)),
                _ => None,
            }
        }
        shapes.iter().find_map(|c| find(&c.shape, label))
    }

    /// A click on a panel's widget is its one action (the Cut tool's radio button `tool cut`,
    /// Pause `key space`, Reset `key r`); a click on a display switch or a panel's header
    /// changes what is shown and makes none.
    #[test]
    fn a_click_on_a_panel_widget_makes_its_action() {
        let scene = springcut::Scene::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cut-demo.toml")).unwrap();
        let mut app = App::new(scene, AppOptions::default());
        let ctx = egui::Context::default();
        let pass = |app: &mut App, events: Vec<egui::Event>| {
            let mut actions = Vec::new();
            let (ui, fields, editor) = (&app.ui, &mut app.fields, &app.editor);
            let input = egui::RawInput { events, ..Default::default() };
            let output = ctx.run_ui(input, |root| actions.extend(show(root, ui, fields, editor)));
            let shapes = output.shapes.clone();
            output.drop_without_applying_deltas();
            (actions, shapes)
        };
        let click = |at: egui::Pos2, pressed: bool| {
            let button = egui::PointerButton::Primary;
            vec![
                egui::Event::PointerMoved(at),
                egui::Event::PointerButton { pos: at, button, pressed, modifiers: Default::default() },
            ]
        };
        let steps = [
            ("Cut", vec![Action::Tool(Tool::Cut)]),
            ("springs", vec![]),
            // Opens the Simulation panel: its buttons are keys.
            ("Simulation", vec![]),
            ("Pause", vec![Action::Key(Key::Space)]),
            ("Reset", vec![Action::Key(Key::R)]),
        ];
        for (label, expected) in steps {
            // A few passes first: an opening panel animates.
            let shapes = (0..10).map(|_| pass(&mut app, Vec::new()).1).last().unwrap();
            let at = text_at(&shapes, label).unwrap_or_else(|| panic!("no `{label}` drawn"));
            let mut actions = pass(&mut app, click(at, true)).0;
            actions.extend(pass(&mut app, click(at, false)).0);
            assert_eq!(actions, expected, "{label}");
        }
        assert!(app.fields.springs, "the springs switch is on");
    }
}
