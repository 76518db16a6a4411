//! The window and its GPU surface: opening them (one wgpu device shared by the simulation and
//! the renderer), resizing, egui's painter, and the event loop's handler, which hands input to
//! `input.rs` and each redraw to `frame.rs`.

use std::sync::Arc;

use winit::application::ApplicationHandler;
use winit::event::WindowEvent;
use winit::event_loop::ActiveEventLoop;
use winit::window::{Window, WindowId};

use super::App;
use super::actions::Action;
use springcut::Error;
use springcut::gpu::context::GpuContext;
use springcut::render::{Renderer, default_camera};

/// The window, its surface and what draws into it.
pub(crate) struct Gfx {
    pub(crate) window: Arc<Window>,
    pub(crate) surface: wgpu::Surface<'static>,
    pub(crate) config: wgpu::SurfaceConfiguration,
    pub(crate) depth: wgpu::TextureView,
    pub(crate) renderer: Renderer,
    pub(crate) egui: egui::Context,
    pub(crate) egui_state: egui_winit::State,
    pub(crate) egui_renderer: egui_wgpu::Renderer,
}

impl App {
    /// Opens the window, its surface and device, builds the simulation on that device and
    /// offers a crashed session's autosave.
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
        self.record(&Action::Window(width, height));
        self.running_scene = Some(self.ui.scene.clone());
        self.keep_last_good();
        self.start_recovery();
        Ok(())
    }

    /// The window has a new inner size: the surface and depth follow, and the recording notes it.
    fn resized(&mut self, width: u32, height: u32) {
        let Some(gfx) = self.gfx.as_mut() else { return };
        gfx.config.width = width.max(1);
        gfx.config.height = height.max(1);
        gfx.surface.configure(&gfx.renderer.context().device, &gfx.config);
        gfx.depth = depth_view(&gfx.renderer.context().device, gfx.config.width, gfx.config.height);
        let (w, h) = (gfx.config.width, gfx.config.height);
        self.record(&Action::Window(w, h));
    }
}

/// Draws egui's paint jobs over whatever `target` holds.
pub(crate) fn paint_ui(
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
            WindowEvent::Resized(size) => self.resized(size.width, size.height),
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.frame() {
                    self.failure = Some(e);
                    event_loop.exit();
                    return;
                }
                if self.options.frames.is_some_and(|n| self.frame >= n) {
                    if let Err(e) = self.screenshot() {
                        self.failure = Some(e);
                    }
                    event_loop.exit();
                }
            }
            _ if consumed => {}
            event => self.input(&event),
        }
    }

    fn about_to_wait(&mut self, _event_loop: &ActiveEventLoop) {
        if let Some(gfx) = &self.gfx {
            gfx.window.request_redraw();
        }
    }
}
