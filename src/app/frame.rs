//! One frame: the script's actions for it, the blade's moves, the physics (with divergence
//! recovery and autosave), the stats, the drawing, and the panels, whose actions run at once
//! and count for the next frame.

use std::time::Instant;

use glam::Vec2;

use super::actions::{Action, Tool};
use super::recovery::{LAST_GOOD_EVERY, autosave_interval};
use super::window::paint_ui;
use super::{App, panels};
use springcut::Error;
use springcut::interaction::click_point;
use springcut::render::View;

impl App {
    /// One frame: script, blade moves, physics, draw, UI.
    pub(crate) fn frame(&mut self) -> Result<(), Error> {
        self.note_camera();
        self.replay_script();
        self.move_blade();
        let sim = self.sim.as_mut().expect("opened");
        let t = Instant::now();
        let mut failed = None;
        if self.ui.playing || self.ui.single_step {
            let steps = sim.sim_params().substeps as u64;
            let computed_before = sim.steps_computed();
            if let Err(e) = sim.step(steps) {
                failed = Some(e);
            }
            self.ui.single_step = false;
            // Only the steps the engine computed: those passed asleep cost nothing and claim
            // no throughput (`None`: everything slept the whole frame).
            let computed = sim.steps_computed() - computed_before;
            self.ui.stats.particle_steps = (computed > 0)
                .then(|| sim.particle_count() as f64 * computed as f64 / t.elapsed().as_secs_f64().max(1e-9));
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
        self.update_stats(t);
        let actions = self.draw()?;
        // The panels' actions run now and count for the coming frame (a replay applies them at
        // its start, before its step, which is where they take effect here too).
        self.frame += 1;
        for action in actions {
            self.apply(action);
        }
        Ok(())
    }

    /// The blade's Δs as the panel has it, the continuous blade's due steps, then the steps and
    /// back-ups asked for since the last frame.
    fn move_blade(&mut self) {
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
    }

    /// What the Stats panel shows, after the step that started at `t`; every new error is kept
    /// for the report.
    fn update_stats(&mut self, t: Instant) {
        let sim = self.sim.as_mut().expect("opened");
        let stats = &mut self.ui.stats;
        stats.sim_ms = t.elapsed().as_secs_f32() * 1e3;
        stats.particles = sim.particle_count();
        stats.springs = sim.spring_count();
        stats.pieces = sim.piece_count();
        stats.solver = sim.solver_report().ok().flatten();
        let choice = sim.engine_choice();
        stats.engine = format!("{} engine: {}", choice.engine, choice.reason);
        // Worked out again only when the running simulation's time stepping changes (a Reset).
        let params = sim.sim_params();
        if stats.integrator_of != Some(params) {
            stats.integrator = match (params.auto_integrator, params.auto_accuracy) {
                (true, Some(accuracy)) => match sim.scene().choose_integrator(accuracy) {
                    Ok(c) => format!("auto: {} ({})", c.params.integrator, c.reason),
                    Err(e) => format!("auto: {e}"),
                },
                _ => String::new(),
            };
            stats.integrator_of = Some(params);
        }
        let dt = self.last_frame.elapsed().as_secs_f32();
        self.last_frame = Instant::now();
        stats.fps = 0.9 * stats.fps + 0.1 / dt.max(1e-6);
        if let Some(e) = &self.ui.error
            && self.errors_seen.last() != Some(e)
        {
            self.errors_seen.push(e.clone());
        }
    }

    /// Applies the script's events for this frame (checking each `@STEP` stamp) and moves a
    /// scripted drag on.
    fn replay_script(&mut self) {
        let frame = self.frame;
        let events: Vec<_> = self.options.script.as_ref().map(|s| s.at(frame).cloned().collect()).unwrap_or_default();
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
                // A script's `tool` presses the tool's key (and is recorded so).
                Action::Tool(tool) => self.apply(Action::Key(tool.key())),
                action => self.apply(action),
            }
        }
        if let Some((from, to, start, frames)) = self.scripted_drag {
            let s = ((frame - start) as f32 / frames as f32).min(1.0);
            let p = from.lerp(to, s);
            self.apply(Action::Move(p.x, p.y));
            if s >= 1.0 {
                self.apply(Action::Release);
                self.scripted_drag = None;
            }
        }
    }

    /// Draws the bodies, then the panels on top; returns the actions the panels made.
    fn draw(&mut self) -> Result<Vec<Action>, Error> {
        let gfx = self.gfx.as_mut().expect("opened");
        let sim = self.sim.as_ref().expect("opened");
        let frame = match gfx.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f) | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                gfx.surface.configure(&gfx.renderer.context().device, &gfx.config);
                return Ok(Vec::new());
            }
            _ => return Ok(Vec::new()),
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
        let f = &self.fields;
        let view = View {
            camera: self.camera,
            size: [gfx.config.width, gfx.config.height],
            room: true,
            blade,
            preview,
            springs: f.springs,
            strain: f.strain,
            surfaces: f.surfaces,
            particles: f.particles,
            smooth: f.smooth,
        };
        gfx.renderer.draw(sim, &view, &target, &gfx.depth)?;
        self.last_view = Some(view);
        // The UI on top.
        let input = gfx.egui_state.take_egui_input(&gfx.window);
        let mut actions = Vec::new();
        let (ui, fields, editor) = (&self.ui, &mut self.fields, &self.editor);
        // Input reaches only egui's first pass of a frame (a second one, where egui asks for it,
        // redraws without events), so each action is made once.
        let mut output = gfx.egui.run_ui(input, |root| actions.extend(panels::show(root, ui, fields, editor)));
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
        Ok(actions)
    }

    /// Saves the last frame, UI included, where `--screenshot` asks.
    pub(crate) fn screenshot(&mut self) -> Result<(), Error> {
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
        crate::stdout::write(format_args!("screenshot: {}\n", path.display()));
        Ok(())
    }
}
