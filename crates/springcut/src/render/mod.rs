//! The renderer: particles as lit sphere impostors coloured by piece and selection, the room as
//! a wireframe, the blade as a translucent rectangle with its edge and direction arrow. It reads
//! the GPU engine's storage buffers directly (no per-frame readback); for the CPU engine it
//! uploads the host state. Offscreen rendering to an image is built in; the app draws into its
//! window's surface with the same code.
//!
//! By job: `pipelines` declares every pipeline once (shader, entry points, bindings, fixed
//! state) and makes them, their layouts and bind groups; `uploads` owns the renderer's buffers
//! (segment table, host state, surfaces); `frame` records a frame; `overlay` makes the room's
//! and the blade's lines; `image` reads a picture back.

mod frame;
mod image;
mod overlay;
mod pipelines;
mod uploads;

pub use image::Image;

use glam::Vec3;

use crate::blade::Blade;
use crate::error::{Argument, Error};
use crate::gpu::context::GpuContext;
use crate::interaction::Camera;
use crate::simulation::Simulation;
use pipelines::{DEPTH, Pipelines};
use uploads::{HostState, LayoutKey, SurfaceBuffers};

/// Colour of selected particles (magenta: no piece colour comes near it).
pub const SELECTED_COLOUR: [f32; 3] = [1.0, 0.0, 1.0];
/// Background colour.
pub const BACKGROUND: [f64; 3] = [0.06, 0.07, 0.09];

/// What to draw besides the particles.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// The camera.
    pub camera: Camera,
    /// Target size in pixels.
    pub size: [u32; 2],
    /// Draw the room's wireframe.
    pub room: bool,
    /// The blade to draw, if any.
    pub blade: Option<Blade>,
    /// Points of a blade being placed (A, B, the cursor), drawn as a marked polyline.
    pub preview: Vec<Vec3>,
    /// Draw every alive spring as a line.
    pub springs: bool,
    /// Colour particles by the strain of their links instead of by piece.
    pub strain: bool,
    /// Draw the bodies' surfaces, lit (the default view).
    pub surfaces: bool,
    /// Draw every particle as a sphere (without it, only the selected ones are).
    pub particles: bool,
    /// Shade the surfaces smoothly, with creases (`surface::shading`), instead of each triangle
    /// by its own normal; costs a normals pass per frame (docs/performance.md#surfaces).
    pub smooth: bool,
}

/// Offscreen targets for [`Renderer::draw`] ([`Renderer::offscreen`]).
#[derive(Debug)]
pub struct Offscreen {
    /// The picture.
    pub colour: wgpu::Texture,
    /// Its depth buffer.
    pub depth: wgpu::Texture,
}

impl View {
    /// The bodies' surfaces through `camera` at `size`, with the room and nothing else.
    pub fn new(camera: Camera, size: [u32; 2]) -> Self {
        Self {
            camera,
            size,
            room: true,
            blade: None,
            preview: Vec::new(),
            springs: false,
            strain: false,
            surfaces: true,
            particles: false,
            smooth: false,
        }
    }

    /// As [`View::new`], the particles drawn as spheres instead of the surfaces.
    pub fn particles(camera: Camera, size: [u32; 2]) -> Self {
        Self { surfaces: false, particles: true, ..Self::new(camera, size) }
    }
}

/// The pipelines of the renderer's table (`src/render/pipelines.rs`) and the per-frame uniform;
/// owns buffers only for CPU-engine simulations, and the segment table and surfaces it draws.
pub struct Renderer {
    ctx: GpuContext,
    format: wgpu::TextureFormat,
    pipelines: Pipelines,
    frame: wgpu::Buffer,
    host: Option<HostState>,
    /// The segment table of the layout last drawn and each particle's row in it
    /// (`uniforms::segment_table`), with what identifies the layout.
    segments: Option<(LayoutKey, [wgpu::Buffer; 2])>,
    /// The surfaces of the simulation last drawn, by its surface revision.
    surfaces: Option<(u64, SurfaceBuffers)>,
}

impl Renderer {
    /// A renderer drawing into `format` targets on `ctx`'s device.
    pub fn new(ctx: GpuContext, format: wgpu::TextureFormat) -> Self {
        let pipelines = Pipelines::new(&ctx.device, format);
        let frame = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame"),
            size: std::mem::size_of::<frame::FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self { ctx, format, pipelines, frame, host: None, segments: None, surfaces: None }
    }

    /// A renderer on the simulation's own device when it runs on the GPU, otherwise on the
    /// preferred adapter.
    pub fn for_simulation(sim: &Simulation, format: wgpu::TextureFormat) -> Result<Self, Error> {
        let ctx = match sim.gpu_context() {
            Some(ctx) => ctx.clone(),
            None => GpuContext::new()?,
        };
        Ok(Self::new(ctx, format))
    }

    /// The device it draws with.
    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    /// The surface points the last frame with surfaces drew, read back: each point's position
    /// and unit normal (zero where it has none), surface after surface, each in the order of
    /// its [`crate::surface::shading::Shading`]. Empty before such a frame. For checking the
    /// GPU's surface against its CPU twin.
    pub fn drawn_surface_points(&self) -> Result<Vec<[Vec3; 2]>, Error> {
        let Some((_, buffers)) = &self.surfaces else { return Ok(Vec::new()) };
        let (device, queue) = (&self.ctx.device, &self.ctx.queue);
        let n = buffers.point_count as usize;
        let read = |b| crate::gpu::buffers::read_back::<[f32; 4]>(device, queue, b);
        let (x, normals) = (read(&buffers.positions)?, read(&buffers.normals)?);
        Ok((x.iter().zip(&normals).take(n)).map(|(p, q)| [p, q].map(|v| Vec3::from_slice(&v[..3]))).collect())
    }

    /// Renders one frame offscreen and reads it back.
    pub fn render_image(&mut self, sim: &Simulation, view: &View) -> Result<Image, Error> {
        self.render_image_with(sim, view, |_, _| {})
    }

    /// As [`Renderer::render_image`], letting `overlay` draw on top (the app's UI) before the
    /// readback; it gets the renderer's context and the target view.
    pub fn render_image_with(
        &mut self,
        sim: &Simulation,
        view: &View,
        overlay: impl FnOnce(&GpuContext, &wgpu::TextureView),
    ) -> Result<Image, Error> {
        let [w, h] = view.size;
        if w == 0 || h == 0 || w > 8192 || h > 8192 {
            return Err(Error::on(Argument::ViewSize, format!("must be 1..=8192 pixels, got {w}×{h}")));
        }
        let targets = self.offscreen([w, h]);
        let (target, depth) =
            (targets.colour.create_view(&Default::default()), targets.depth.create_view(&Default::default()));
        self.draw(sim, view, &target, &depth)?;
        overlay(&self.ctx, &target);
        let mut img = image::read_texture(&self.ctx, &targets.colour, w, h)?;
        if matches!(self.format, wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb) {
            // Window surfaces are often BGRA; images are RGBA.
            img.rgba.chunks_exact_mut(4).for_each(|p| p.swap(0, 2));
        }
        Ok(img)
    }

    /// A colour texture (the renderer's format, readable back) and a depth texture of `size`
    /// to [`Renderer::draw`] into offscreen; `size` must be 1..=8192 each way.
    pub fn offscreen(&self, [w, h]: [u32; 2]) -> Offscreen {
        let texture = |format, usage| {
            self.ctx.device.create_texture(&wgpu::TextureDescriptor {
                label: None,
                size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        Offscreen {
            colour: texture(self.format, wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC),
            depth: texture(DEPTH, wgpu::TextureUsages::RENDER_ATTACHMENT),
        }
    }
}

/// A camera that frames the scene's body from above and in front.
pub fn default_camera(sim: &Simulation) -> Result<Camera, Error> {
    let p = sim.positions()?;
    let lo = p.iter().fold(Vec3::INFINITY, |m, q| m.min(*q));
    let hi = p.iter().fold(Vec3::NEG_INFINITY, |m, q| m.max(*q));
    let mut cam = Camera { yaw: 0.5, pitch: 0.55, ..Camera::default() };
    cam.frame(lo, hi);
    cam.distance *= 1.4;
    Ok(cam)
}
