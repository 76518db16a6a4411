//! The egui panels: tools, body, forces, simulation, blade, stats, help. They edit the app's
//! `Ui` state; the app applies it (rebuilding the simulation, moving the blade).

use egui::{Color32, DragValue, Ui as EguiUi};
use glam::Vec3;

use super::script::{self, MAX_STEPS_PER_FRAME, Rule};
use super::{Tool, Ui};
use crate::blade::CutMode;
use crate::interaction::BladeEditor;
use crate::material::Material;
use crate::params::Integrator;

pub(crate) fn show(root: &mut EguiUi, ui: &mut Ui, editor: &BladeEditor) {
    egui::Panel::left("controls").default_size(300.0).show(root, |p| {
        egui::ScrollArea::vertical().show(p, |p| {
            if let Some(e) = &ui.error {
                p.colored_label(Color32::from_rgb(255, 110, 90), e);
            }
            if let Some(prompt) = &ui.recovery_prompt {
                p.colored_label(Color32::from_rgb(250, 200, 80), prompt);
                p.horizontal(|h| {
                    if h.button("Recover").clicked() {
                        ui.recovery_answer = Some(true);
                    }
                    if h.button("Discard").clicked() {
                        ui.recovery_answer = Some(false);
                    }
                });
            }
            if let Some(notice) = &ui.notice {
                p.colored_label(Color32::from_rgb(120, 200, 120), notice);
            }
            tools(p, ui, editor);
            body(p, ui);
            forces(p, ui);
            simulation(p, ui);
            blade(p, ui);
            snapshot(p, ui);
            p.horizontal(|h| {
                h.checkbox(&mut ui.surfaces, "surfaces");
                h.checkbox(&mut ui.particles, "particles");
                h.checkbox(&mut ui.smooth, "smooth");
                h.checkbox(&mut ui.springs, "springs");
                h.checkbox(&mut ui.strain, "colour by strain");
            });
            stats(p, ui);
            p.checkbox(&mut ui.help, "Help (H)");
        });
    });
    if ui.help {
        egui::Window::new("Keys and mouse").show(root.ctx(), |w| {
            for line in HELP {
                w.label(*line);
            }
        });
    }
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

fn vec3(p: &mut EguiUi, label: &str, v: &mut Vec3, speed: f64) -> bool {
    p.horizontal(|h| {
        h.label(label);
        let mut changed = false;
        for c in [&mut v.x, &mut v.y, &mut v.z] {
            changed |= h.add(DragValue::new(c).speed(speed)).changed();
        }
        changed
    })
    .inner
}

fn tools(p: &mut EguiUi, ui: &mut Ui, editor: &BladeEditor) {
    p.heading("Tool");
    p.horizontal(|h| {
        h.radio_value(&mut ui.tool, Tool::Select, "Select");
        h.radio_value(&mut ui.tool, Tool::Drag, "Drag");
        h.radio_value(&mut ui.tool, Tool::Blade, "Blade");
        h.radio_value(&mut ui.tool, Tool::Cut, "Cut");
    });
    if ui.tool == Tool::Drag {
        p.add(DragValue::new(&mut ui.drag_strength).range(1.0..=1e5).prefix("strength ").suffix(" N/m"));
    }
    if ui.tool == Tool::Blade {
        let next = match editor.next() {
            Some(crate::interaction::BladePoint::A) | None => "click the edge start A",
            Some(crate::interaction::BladePoint::B) => "click the edge end B",
            Some(crate::interaction::BladePoint::D) => "click the direction point D",
        };
        p.label(next);
    }
}

fn body(p: &mut EguiUi, ui: &mut Ui) {
    p.collapsing("Body", |p| {
        let rate = ui.stats.particle_steps;
        let count = ui.scene.bodies.len();
        ui.body = ui.body.min(count - 1);
        if count > 1 {
            let name = |n: usize, scene: &crate::Scene| format!("{} ({})", n + 1, scene.bodies[n].name);
            egui::ComboBox::from_label(format!("of {count} bodies")).selected_text(name(ui.body, &ui.scene)).show_ui(
                p,
                |c| {
                    for n in 0..count {
                        let text = name(n, &ui.scene);
                        c.selectable_value(&mut ui.body, n, text);
                    }
                },
            );
        }
        let b = &mut ui.scene.bodies[ui.body];
        match &b.mesh {
            // A mesh body's size is its scaled mesh's bounding box: shown, changed by loading again.
            Some(shape) => {
                p.label(format!("mesh {} × {}", shape.name, shape.scale));
                p.label(format!("size {:.4} × {:.4} × {:.4} m", b.size.x, b.size.y, b.size.z));
            }
            None => {
                vec3(p, "size", &mut b.size, 0.01);
            }
        }
        p.add(DragValue::new(&mut b.spacing).speed(0.001).range(0.001..=10.0).prefix("spacing "));
        // Load a mesh file into this body (its place, material and pins kept); errors show above
        // and leave the running simulation alone.
        p.horizontal(|h| {
            h.label("mesh file");
            h.text_edit_singleline(&mut ui.mesh_path);
        });
        p.horizontal(|h| {
            h.add(DragValue::new(&mut ui.mesh_scale).speed(0.01).range(1e-6..=1e6).prefix("scale "));
            if h.button("Load").clicked() && !ui.mesh_path.trim().is_empty() {
                ui.load_mesh = true;
            }
        });
        if let Ok(Some(r)) = ui.scene.bodies[ui.body].mesh_report() {
            p.label(r.summary.to_string());
            p.label(format!("voxels N·p³ {:.4e} m³", r.voxel_volume));
        }
        let total: Result<u64, _> = ui.scene.bodies.iter().map(|b| b.particle_count()).sum();
        match total {
            Ok(n) => {
                p.label(format!("{n} particles"));
                // What a Rebuild would cost, at the speed the engine shows now.
                let substeps = ui.scene.resolved_params().map_or(ui.scene.sim.substeps, |s| s.substeps);
                if rate > 0.0 {
                    let ms = n as f64 * substeps as f64 / rate * 1e3;
                    p.label(format!("≈ {ms:.1} ms of simulation per frame ({substeps} steps) at the current speed"));
                }
            }
            Err(e) => {
                p.colored_label(Color32::from_rgb(255, 110, 90), e.to_string());
            }
        }
        material(p, &mut ui.scene.bodies[ui.body]);
        if p.button("Rebuild").clicked() {
            ui.rebuild = true;
        }
    });
}

/// The body's material: a preset (any of [`Material::PRESETS`]), the form (physical or lattice)
/// and its fields, each within the rule `set` applies to it ([`script::SETTINGS`]).
fn material(p: &mut EguiUi, b: &mut crate::BodyDesc) {
    p.horizontal_wrapped(|h| {
        h.label("preset");
        for &name in Material::PRESETS {
            if let Some(m) = Material::preset(name)
                && h.selectable_label(b.material == m, name).clicked()
            {
                *b = b.clone().with_material(m);
            }
        }
    });
    p.horizontal(|h| {
        let elastic = matches!(b.material, Material::Elastic(_));
        if h.radio(elastic, "physical (E, ν, ρ, η)").clicked() && !elastic {
            *b = super::material::elastic_form(b);
        }
        if h.radio(!elastic, "lattice (springs, mass)").clicked() && elastic {
            *b = super::material::lattice_form(b);
        }
    });
    let spacing = b.spacing;
    match &mut b.material {
        Material::Lattice { stiffness: s, damping } => {
            let rule = |name| script::find_setting(name).map_or(Rule::NonNegative, |s| s.rule);
            let (k, c) = (range(rule("stiffness")), range(rule("damping")));
            for (label, v) in [("structural ", &mut s.structural), ("shear ", &mut s.shear), ("bend ", &mut s.bend)] {
                p.add(DragValue::new(v).speed(100.0).range(k.clone()).prefix(label).suffix(" N/m"));
            }
            p.add(DragValue::new(damping).speed(0.1).range(c).prefix("damping ").suffix(" N·s/m"));
        }
        Material::Elastic(e) => {
            let fields = [
                ("E ", &mut e.youngs_modulus),
                ("ν ", &mut e.poisson_ratio),
                ("ρ ", &mut e.density),
                ("η ", &mut e.viscosity),
            ];
            for ((label, v), part) in fields.into_iter().zip(script::ELASTIC_PARTS) {
                // A step of 1 % of the value: E spans kPa to GPa.
                let speed = if part.name == "poisson_ratio" { 0.005 } else { (*v as f64 * 0.01).max(1e-3) };
                let unit = if part.unit.is_empty() { String::new() } else { format!(" {}", part.unit) };
                p.add(DragValue::new(v).speed(speed).range(range(part.rule)).prefix(label).suffix(unit))
                    .on_hover_text(part.name);
            }
        }
    }
    if let Material::Elastic(e) = &b.material {
        // A mesh body's volume is its voxels' (N·p³), a cuboid's its box.
        let volume = match b.voxelization() {
            Ok(Some(v)) => v.voxel_volume,
            _ => b.size.x as f64 * b.size.y as f64 * b.size.z as f64,
        };
        let k = b.material.constants(spacing, 0.0).stiffness;
        p.label(format!("mass {:.4} kg (ρ × volume)", e.density as f64 * volume));
        p.label(format!("springs at p = {spacing} m: {:.3e} / {:.3e} / {:.3e} N/m", k[0], k[1], k[2]));
    }
    if let crate::body::Mass::PerParticle(m) = &mut b.mass {
        let rule = script::find_setting("mass").map_or(Rule::Positive, |s| s.rule);
        p.add(DragValue::new(m).speed(0.01).range(range(rule)).prefix("mass/particle ").suffix(" kg"));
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

fn forces(p: &mut EguiUi, ui: &mut Ui) {
    p.collapsing("Forces", |p| {
        let f = &mut ui.scene.forces;
        let mut changed = vec3(p, "gravity", &mut f.gravity, 0.1);
        changed |= vec3(p, "wind", &mut f.wind, 0.1);
        changed |= p.add(DragValue::new(&mut f.drag).speed(0.01).range(0.0..=100.0).prefix("drag ")).changed();
        if changed {
            ui.rebuild = true;
        }
    });
}

fn simulation(p: &mut EguiUi, ui: &mut Ui) {
    p.collapsing("Simulation", |p| {
        let sim = &mut ui.scene.sim;
        egui::ComboBox::from_label("integrator").selected_text(sim.integrator.name()).show_ui(p, |c| {
            for i in Integrator::ALL {
                c.selectable_value(&mut sim.integrator, i, i.name());
            }
        });
        let mut auto = sim.auto_accuracy.is_some();
        if p.checkbox(&mut auto, "dt from the physics").changed() {
            sim.auto_accuracy = auto.then_some(crate::params::SimParams::AUTO_ACCURACY);
        }
        if let Some(accuracy) = sim.auto_accuracy.as_mut() {
            p.add(DragValue::new(accuracy).speed(1e-3).range(1e-4..=0.5).prefix("phase error per step (rad) "));
            p.label(format!("dt {:.2e} s × {} steps per frame", sim.dt, sim.substeps));
        } else {
            p.add(DragValue::new(&mut sim.dt).speed(1e-5).range(1e-6..=0.1).prefix("dt "));
            p.add(DragValue::new(&mut sim.substeps).range(1..=MAX_STEPS_PER_FRAME).prefix("substeps "));
        }
        match sim.integrator {
            Integrator::Xpbd => {
                p.add(DragValue::new(&mut sim.iterations).range(1..=200).prefix("sweeps per step "));
            }
            Integrator::ImplicitEuler => {
                p.add(DragValue::new(&mut sim.iterations).range(1..=MAX_STEPS_PER_FRAME).prefix("CG iterations ≤ "));
                p.add(DragValue::new(&mut sim.tolerance).speed(1e-5).range(1e-8..=0.5).prefix("tolerance "));
            }
            _ => {}
        }
        p.label("(integrator, dt, substeps and solver take effect on Reset)");
        let before = ui.backend;
        egui::ComboBox::from_label("engine").selected_text(backend_label(ui.backend)).show_ui(p, |c| {
            for b in [crate::Backend::Auto, crate::Backend::Gpu, crate::Backend::Cpu] {
                c.selectable_value(&mut ui.backend, b, backend_label(b));
            }
        });
        ui.switch_engine |= ui.backend != before;
        p.label(&ui.stats.engine);
        p.horizontal(|h| {
            if h.button(if ui.playing { "Pause" } else { "Play" }).clicked() {
                ui.playing = !ui.playing;
            }
            if h.button("Step").clicked() {
                ui.single_step = true;
            }
            if h.button("Reset").clicked() {
                ui.rebuild = true;
            }
        });
    });
}

fn blade(p: &mut EguiUi, ui: &mut Ui) {
    p.collapsing("Blade", |p| {
        if let Some(b) = ui.blade {
            let (mut a, mut bb, mut d) = (b.a(), b.b(), b.direction_point());
            let mut changed = vec3(p, "A", &mut a, 0.01);
            changed |= vec3(p, "B", &mut bb, 0.01);
            changed |= vec3(p, "D", &mut d, 0.01);
            changed |=
                p.add(DragValue::new(&mut ui.blade_width).speed(0.005).range(0.001..=10.0).prefix("width ")).changed();
            if changed {
                ui.edit_blade(a, bb, d);
            }
        } else {
            p.label("no blade: use the Blade tool (3) or a predefined one");
        }
        p.add(DragValue::new(&mut ui.blade_step).speed(0.001).range(0.0001..=10.0).prefix("Δs "));
        p.horizontal(|h| {
            h.radio_value(&mut ui.mode, CutMode::Swept, "swept");
            h.radio_value(&mut ui.mode, CutMode::Discrete, "discrete");
        });
        p.horizontal(|h| {
            if h.button("Advance (C)").clicked() {
                ui.advance += 1;
            }
            if h.button("Back up (B)").clicked() {
                ui.advance -= 1;
            }
            h.checkbox(&mut ui.continuous, "continuous at");
            h.add(DragValue::new(&mut ui.blade_speed).speed(0.01).range(0.001..=100.0).suffix(" m/s"));
        });
        for (n, b) in ui.scene.blades.clone().iter().enumerate() {
            if p.button(format!("predefined blade {n}")).clicked() {
                ui.blade = Some(*b);
                ui.blade_width = b.width();
                ui.blade_step = b.step_length();
            }
        }
    });
}

/// Save and open a snapshot (the whole simulation, the blade and its position) at a path.
fn snapshot(p: &mut EguiUi, ui: &mut Ui) {
    p.collapsing("Snapshot", |p| {
        p.horizontal(|h| {
            h.label("file");
            h.text_edit_singleline(&mut ui.snapshot_path);
        });
        p.horizontal(|h| {
            if h.button("Save (Ctrl+S)").clicked() {
                ui.save_snapshot = true;
            }
            if h.button("Open (Ctrl+O)").clicked() {
                ui.open_snapshot = true;
            }
        });
        p.horizontal(|h| {
            h.label("export to");
            h.text_edit_singleline(&mut ui.export_dir);
            if h.button("Export pieces (E)").clicked() {
                ui.export = true;
            }
        });
    });
}

/// The engine choices as the panel names them.
fn backend_label(backend: crate::Backend) -> &'static str {
    match backend {
        crate::Backend::Auto => "auto (the faster here)",
        crate::Backend::Gpu => "GPU (the window's device)",
        crate::Backend::Cpu => "CPU",
    }
}

fn stats(p: &mut EguiUi, ui: &Ui) {
    egui::CollapsingHeader::new("Stats").default_open(true).show(p, |p| {
        let s = &ui.stats;
        p.label(format!("{:.1} FPS, simulation {:.2} ms/frame", s.fps, s.sim_ms));
        p.label(format!("{:.2} M particle-steps/s", s.particle_steps / 1e6));
        p.label(format!("{} particles, {} springs, {} pieces", s.particles, s.springs, s.pieces));
        if let Some(r) = s.solver {
            p.label(format!("solver: {} CG iterations, residual {:.1e}", r.iterations, r.relative_residual));
        }
        p.label(format!("adapter: {}", s.adapter));
    });
}
