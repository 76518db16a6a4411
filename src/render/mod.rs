//! The renderer: particles as lit sphere impostors coloured by piece and selection, the room as
//! a wireframe, the blade as a translucent rectangle with its edge and direction arrow. It reads
//! the GPU engine's storage buffers directly (no per-frame readback); for the CPU engine it
//! uploads the host state. Offscreen rendering to an image is built in; the app draws into its
//! window's surface with the same code.

mod image;

pub use image::Image;

use bytemuck::Zeroable;
use glam::{Vec2, Vec3};
use wgpu::util::DeviceExt;

use crate::blade::Blade;
use crate::error::Error;
use crate::gpu::context::GpuContext;
use crate::interaction::Camera;
use crate::scene::Room;
use crate::shaders;
use crate::simulation::Simulation;
use crate::uniforms::{ForceRecord, ParticleRecord, topology_word};

/// Colour of selected particles (magenta: no piece colour comes near it).
pub const SELECTED_COLOUR: [f32; 3] = [1.0, 0.0, 1.0];
/// Background colour.
pub const BACKGROUND: [f64; 3] = [0.06, 0.07, 0.09];
const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Mirrors `struct Frame` in `shaders/common/frame.wgsl` (the uniform of
/// `shaders/render_particles.wgsl` and `shaders/render_lines.wgsl`).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct FrameUniform {
    view: [[f32; 4]; 4],
    projection: [[f32; 4]; 4],
    /// Light direction in view space.
    light: [f32; 3],
    _pad0: f32,
    /// RGBA.
    selected_colour: [f32; 4],
    /// Colour by strain (1) or by piece (0).
    strain: u32,
    /// Draw only the selected particles (1: the surfaces are drawn instead of the spheres).
    only_selected: u32,
    /// Shade the surfaces smoothly (1) or each triangle flat (0).
    smooth_shading: u32,
    _pad3: u32,
    bodies: [FrameBody; crate::params::MAX_BODIES],
}

/// Mirrors `struct FrameBody` in `shaders/common/frame.wgsl`: what drawing needs of one body.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct FrameBody {
    /// Particles along x, y and z.
    dims: [u32; 3],
    /// Index of the first particle.
    base: u32,
    /// Rest length per family.
    rest: [f32; 3],
    /// Radius of the spheres drawn.
    radius: f32,
    /// `BodyParams::first_segment`: `NOT_SPARSE` for a full box, else a mesh body (whose
    /// neighbours come from the segment table).
    first_segment: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct LineVertex {
    position: [f32; 3],
    colour: [f32; 4],
}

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

/// Pipelines and the per-frame uniform; owns buffers only for CPU-engine simulations.
pub struct Renderer {
    ctx: GpuContext,
    format: wgpu::TextureFormat,
    particles: wgpu::RenderPipeline,
    springs: wgpu::RenderPipeline,
    surface: wgpu::RenderPipeline,
    /// As `surface`, back faces culled: for surfaces that are all closed.
    closed_surface: wgpu::RenderPipeline,
    /// The surfaces' points, computed before they are drawn (`surface_positions.wgsl`).
    surface_positions: wgpu::ComputePipeline,
    /// Their normals, right after (`surface_normals.wgsl`).
    surface_normals: wgpu::ComputePipeline,
    particle_layout: wgpu::BindGroupLayout,
    surface_layout: wgpu::BindGroupLayout,
    lines: wgpu::RenderPipeline,
    triangles: wgpu::RenderPipeline,
    line_layout: wgpu::BindGroupLayout,
    frame: wgpu::Buffer,
    host: Option<HostState>,
    /// The segment table of the layout last drawn and each particle's row in it
    /// (`uniforms::segment_table`), with what identifies the layout.
    segments: Option<(LayoutKey, [wgpu::Buffer; 2])>,
    /// The surfaces of the simulation last drawn, by its surface revision.
    surfaces: Option<(u64, SurfaceBuffers)>,
}

/// The bodies' surfaces as the surface shader reads them: per drawn vertex its row of
/// (particle, weight) entries and whether it is on a cut face; triangles as indices.
struct SurfaceBuffers {
    /// Whether the points are shaded vertices with fans (smooth shading), not only split at
    /// cut faces' rims.
    smooth: bool,
    points: wgpu::Buffer,
    point_count: u32,
    entries: wgpu::Buffer,
    /// Each point's position, piece and flags (`SurfacePoint` in `shaders/common/surface.wgsl`),
    /// written every frame.
    positions: wgpu::Buffer,
    /// Each point's unit normal, written every frame after the positions.
    normals: wgpu::Buffer,
    /// Per point its first entry in `fan`, one more for the end (`surface::shading::Fans`).
    rows: wgpu::Buffer,
    fan: wgpu::Buffer,
    /// Whether every surface is closed and consistently wound by index (then outward, as
    /// `Surface::of_body` and the cuts make them): back faces can be culled.
    closed: bool,
    indices: wgpu::Buffer,
    index_count: u32,
}

/// Per body, its particle count and segment count (`usize::MAX` for a full box): what tells a
/// layout's segment table from another's.
type LayoutKey = Vec<(usize, usize)>;

/// Copies of the host state in the GPU engine's layout, for simulations on the CPU engine.
struct HostState {
    particles: wgpu::Buffer,
    forces: wgpu::Buffer,
}

impl Renderer {
    /// A renderer drawing into `format` targets on `ctx`'s device.
    pub fn new(ctx: GpuContext, format: wgpu::TextureFormat) -> Self {
        let device = &ctx.device;
        let storage = |binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::VERTEX,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: true },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let uniform = wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let particle_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("render particles"),
            entries: &[uniform, storage(1), storage(2), storage(3), storage(4)],
        });
        let surface_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("render surfaces"),
            entries: &[uniform, storage(1), storage(2)],
        });
        let line_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("render lines"),
            entries: &[uniform],
        });
        let module = |k: shaders::KernelSource| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(k.name),
                source: wgpu::ShaderSource::Wgsl(k.source.into()),
            })
        };
        let (pm, lm) = (module(shaders::RENDER_PARTICLES), module(shaders::RENDER_LINES));
        let sm = module(shaders::RENDER_SURFACE);
        let layout = |l: &wgpu::BindGroupLayout| {
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: None,
                bind_group_layouts: &[Some(l)],
                immediate_size: 0,
            })
        };
        let depth = |write: bool| wgpu::DepthStencilState {
            format: DEPTH,
            depth_write_enabled: Some(write),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        };
        let target = |blend| Some(wgpu::ColorTargetState { format, blend, write_mask: wgpu::ColorWrites::ALL });
        let particles = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("particles"),
            layout: Some(&layout(&particle_layout)),
            vertex: wgpu::VertexState {
                module: &pm,
                entry_point: Some("vs_particle"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            fragment: Some(wgpu::FragmentState {
                module: &pm,
                entry_point: Some("fs_particle"),
                compilation_options: Default::default(),
                targets: &[target(None)],
            }),
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: Some(depth(true)),
            multisample: Default::default(),
            multiview_mask: None,
            cache: None,
        });
        let springs = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("springs"),
            layout: Some(&layout(&particle_layout)),
            vertex: wgpu::VertexState {
                module: &pm,
                entry_point: Some("vs_spring"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            fragment: Some(wgpu::FragmentState {
                module: &pm,
                entry_point: Some("fs_spring"),
                compilation_options: Default::default(),
                targets: &[target(Some(wgpu::BlendState::ALPHA_BLENDING))],
            }),
            primitive: wgpu::PrimitiveState { topology: wgpu::PrimitiveTopology::LineList, ..Default::default() },
            depth_stencil: Some(depth(false)),
            multisample: Default::default(),
            multiview_mask: None,
            cache: None,
        });
        let surface_pipeline = |cull_mode: Option<wgpu::Face>| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("surfaces"),
                layout: Some(&layout(&surface_layout)),
                vertex: wgpu::VertexState {
                    module: &sm,
                    entry_point: Some("vs_surface"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                fragment: Some(wgpu::FragmentState {
                    module: &sm,
                    entry_point: Some("fs_surface"),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &[("TWO_SIDED", cull_mode.is_none() as u32 as f64)],
                        ..Default::default()
                    },
                    targets: &[target(None)],
                }),
                primitive: wgpu::PrimitiveState { cull_mode, ..Default::default() },
                depth_stencil: Some(depth(true)),
                multisample: Default::default(),
                multiview_mask: None,
                cache: None,
            })
        };
        // Closed surfaces are wound outward, so their back faces are never seen; an open one's
        // winding is not relied on, both sides drawn.
        let (surface, closed_surface) = (surface_pipeline(None), surface_pipeline(Some(wgpu::Face::Back)));
        let compute = |k: shaders::KernelSource| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(k.name),
                layout: None,
                module: &module(k),
                entry_point: Some(k.name),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let (surface_positions, surface_normals) =
            (compute(shaders::SURFACE_POSITIONS), compute(shaders::SURFACE_NORMALS));
        let vertex_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<LineVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4],
        };
        let overlay = |topology, blend, write| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("overlay"),
                layout: Some(&layout(&line_layout)),
                vertex: wgpu::VertexState {
                    module: &lm,
                    entry_point: Some("vs_line"),
                    compilation_options: Default::default(),
                    buffers: &[Some(vertex_layout.clone())],
                },
                fragment: Some(wgpu::FragmentState {
                    module: &lm,
                    entry_point: Some("fs_line"),
                    compilation_options: Default::default(),
                    targets: &[target(blend)],
                }),
                primitive: wgpu::PrimitiveState { topology, ..Default::default() },
                depth_stencil: Some(depth(write)),
                multisample: Default::default(),
                multiview_mask: None,
                cache: None,
            })
        };
        let lines = overlay(wgpu::PrimitiveTopology::LineList, None, true);
        let triangles = overlay(wgpu::PrimitiveTopology::TriangleList, Some(wgpu::BlendState::ALPHA_BLENDING), false);
        let frame = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame"),
            size: std::mem::size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self {
            ctx,
            format,
            particles,
            springs,
            surface,
            closed_surface,
            surface_positions,
            surface_normals,
            particle_layout,
            surface_layout,
            lines,
            triangles,
            line_layout,
            frame,
            host: None,
            segments: None,
            surfaces: None,
        }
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

    /// Records and submits one frame into `target` (with a matching `depth` view).
    pub fn draw(
        &mut self,
        sim: &Simulation,
        view: &View,
        target: &wgpu::TextureView,
        depth: &wgpu::TextureView,
    ) -> Result<(), Error> {
        let own_buffers = sim.gpu_buffers().filter(|_| sim.gpu_context().is_some_and(|c| c.device == self.ctx.device));
        if own_buffers.is_none() {
            self.upload_host(sim)?;
        }
        self.upload_segments(sim);
        if view.surfaces {
            self.upload_surfaces(sim, view.smooth)?;
        }
        let (device, queue) = (&self.ctx.device, &self.ctx.queue);
        let viewport = Vec2::new(view.size[0] as f32, view.size[1] as f32);
        let cam = &view.camera;
        let light = (cam.view() * Vec3::new(0.4, 1.0, 0.6).normalize().extend(0.0)).truncate();
        let mut bodies = [FrameBody::zeroed(); crate::params::MAX_BODIES];
        let mut segments = 0u32;
        for ((slot, span), body) in bodies.iter_mut().zip(sim.layout().spans()).zip(&sim.scene().bodies) {
            let first_segment = match span.lattice.as_sparse() {
                Some(sparse) => {
                    segments += sparse.segments().len() as u32;
                    segments - sparse.segments().len() as u32
                }
                None => crate::uniforms::NOT_SPARSE,
            };
            *slot = FrameBody {
                first_segment,
                dims: span.lattice.dims,
                base: span.base as u32,
                rest: crate::lattice::Family::ALL.map(|f| f.rest_length(body.spacing)),
                // Drawn as the spheres that collide.
                radius: sim.scene().collision.radius_of(body),
                ..FrameBody::zeroed()
            };
        }
        let frame = FrameUniform {
            view: cam.view().to_cols_array_2d(),
            projection: cam.projection(viewport).to_cols_array_2d(),
            light: light.to_array(),
            selected_colour: [SELECTED_COLOUR[0], SELECTED_COLOUR[1], SELECTED_COLOUR[2], 1.0],
            strain: view.strain as u32,
            only_selected: !view.particles as u32,
            smooth_shading: view.smooth as u32,
            bodies,
            ..FrameUniform::zeroed()
        };
        queue.write_buffer(&self.frame, 0, bytemuck::bytes_of(&frame));
        let state = match own_buffers {
            Some(buffers) => buffers,
            None => {
                let h = self.host.as_ref().expect("uploaded above");
                [&h.particles, &h.forces]
            }
        };
        let bind = self.particle_bind(state);
        let surface = view.surfaces.then(|| self.surface_bind());
        let (lines, triangles) = overlay_geometry(&sim.scene().room, view);
        let line_buf = vertex_buffer(device, &lines);
        let tri_buf = vertex_buffer(device, &triangles);
        let line_bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &self.line_layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: self.frame.as_entire_binding() }],
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame") });
        if let Some((_, buffers)) = &surface {
            let positions = [state[0], &buffers.points, &buffers.entries, &buffers.positions, state[1]];
            per_point(device, &mut encoder, &self.surface_positions, &positions, buffers.point_count);
            if view.smooth {
                let normals = [&buffers.positions, &buffers.rows, &buffers.fan, &buffers.normals];
                per_point(device, &mut encoder, &self.surface_normals, &normals, buffers.point_count);
            }
        }
        {
            let [r, g, b] = BACKGROUND;
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("frame"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: target,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: depth,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            if let Some((surface_bind, buffers)) = &surface {
                pass.set_pipeline(if buffers.closed { &self.closed_surface } else { &self.surface });
                pass.set_bind_group(0, surface_bind, &[]);
                pass.set_index_buffer(buffers.indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..buffers.index_count, 0, 0..1);
            }
            pass.set_pipeline(&self.particles);
            pass.set_bind_group(0, &bind, &[]);
            pass.draw(0..sim.particle_count() as u32 * 6, 0..1);
            if view.springs {
                pass.set_pipeline(&self.springs);
                pass.draw(0..sim.particle_count() as u32 * 24, 0..1);
            }
            pass.set_bind_group(0, &line_bind, &[]);
            if !lines.is_empty() {
                pass.set_pipeline(&self.lines);
                pass.set_vertex_buffer(0, line_buf.slice(..));
                pass.draw(0..lines.len() as u32, 0..1);
            }
            if !triangles.is_empty() {
                pass.set_pipeline(&self.triangles);
                pass.set_vertex_buffer(0, tri_buf.slice(..));
                pass.draw(0..triangles.len() as u32, 0..1);
            }
        }
        queue.submit([encoder.finish()]);
        Ok(())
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
            return Err(Error::field("view.size", format!("must be 1..=8192 pixels, got {w}×{h}")));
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

    /// Over the particle records (position, mask and flags) and the acceleration records
    /// (for the piece labels).
    fn particle_bind(&self, [p, f]: [&wgpu::Buffer; 2]) -> wgpu::BindGroup {
        let [s, r] = &self.segments.as_ref().expect("uploaded before binding").1;
        let entries = [&self.frame, p, f, s, r]
            .iter()
            .enumerate()
            .map(|(n, b)| wgpu::BindGroupEntry { binding: n as u32, resource: b.as_entire_binding() })
            .collect::<Vec<_>>();
        self.ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &self.particle_layout,
            entries: &entries,
        })
    }

    /// The surfaces' buffers, made anew when the surfaces changed (a cut, a restore) or the
    /// view turned smooth: per drawn point its binding row, and for the smooth view its fan,
    /// the shading groups decided at the surfaces' shape now (one readback on the GPU engine).
    fn upload_surfaces(&mut self, sim: &Simulation, smooth: bool) -> Result<(), Error> {
        let stale =
            |(revision, b): &(u64, SurfaceBuffers)| *revision != sim.surface_revision() || (smooth && !b.smooth);
        if self.surfaces.as_ref().is_none_or(stale) {
            let x = if smooth { Some(sim.positions()?) } else { None };
            let buffers = surface_buffers(&self.ctx.device, sim.surfaces(), sim.surfaces_closed(), x.as_deref());
            self.surfaces = Some((sim.surface_revision(), buffers));
        }
        Ok(())
    }

    /// The bind group of the surface shader over the uploaded surfaces' points.
    fn surface_bind(&self) -> (wgpu::BindGroup, &SurfaceBuffers) {
        let buffers = &self.surfaces.as_ref().expect("uploaded before binding").1;
        let entries = [&self.frame, &buffers.positions, &buffers.normals]
            .iter()
            .enumerate()
            .map(|(n, b)| wgpu::BindGroupEntry { binding: n as u32, resource: b.as_entire_binding() })
            .collect::<Vec<_>>();
        let bind = self.ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("surfaces"),
            layout: &self.surface_layout,
            entries: &entries,
        });
        (bind, buffers)
    }

    /// The segment table of `sim`'s layout, uploaded when the layout is not the one last drawn.
    fn upload_segments(&mut self, sim: &Simulation) {
        let key: LayoutKey = sim
            .layout()
            .spans()
            .iter()
            .map(|s| (s.lattice.len(), s.lattice.as_sparse().map_or(usize::MAX, |l| l.segments().len())))
            .collect();
        if self.segments.as_ref().is_some_and(|(k, _)| *k == key) {
            return;
        }
        let (table, rows) = crate::uniforms::segment_table(sim.layout());
        let device = &self.ctx.device;
        let make = |label, bytes: &[u8]| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage: wgpu::BufferUsages::STORAGE,
            })
        };
        let zero = crate::uniforms::SegmentRecord::zeroed();
        let table = if table.is_empty() {
            make("segments", bytemuck::bytes_of(&zero))
        } else {
            make("segments", bytemuck::cast_slice(&table))
        };
        let rows = make("segment of", bytemuck::cast_slice(if rows.is_empty() { &[0u32] } else { &rows }));
        self.segments = Some((key, [table, rows]));
    }

    fn upload_host(&mut self, sim: &Simulation) -> Result<(), Error> {
        let (masks, flags) = (sim.alive_masks(), sim.particle_flags());
        let particles: Vec<ParticleRecord> = sim
            .positions()?
            .iter()
            .enumerate()
            .map(|(i, p)| ParticleRecord { x: p.to_array(), bits: topology_word(masks[i], flags[i], false) })
            .collect();
        let forces: Vec<ForceRecord> =
            sim.piece_labels()?.into_iter().map(|label| ForceRecord { a: [0.0; 3], label }).collect();
        let device = &self.ctx.device;
        let make = |label, bytes: &[u8]| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            })
        };
        self.host = Some(HostState {
            particles: make("host particles", bytemuck::cast_slice(&particles)),
            forces: make("host labels", bytemuck::cast_slice(&forces)),
        });
        Ok(())
    }
}

/// Every surface as drawn vertices and their triangles: with particle positions `x`, for smooth
/// shading, its shaded vertices (a vertex drawn once per shading group it is in, so creases and
/// cut faces' rims stay sharp) and their fans; without, for flat shading, a vertex drawn once
/// for its cut faces and once for the others. Either way cut faces get their own colour.
/// `closed`: whether every surface is closed by index (back faces can be culled).
fn surface_buffers(
    device: &wgpu::Device,
    surfaces: &[crate::surface::embedded::Surface],
    closed: bool,
    x: Option<&[Vec3]>,
) -> SurfaceBuffers {
    use crate::surface::shading::{ARC_START, Fans, Shading, split_at_cut_rims};
    const CUT_FACE: u32 = 0x8000_0000;
    let (mut points, mut entries, mut indices) = (Vec::<[u32; 2]>::new(), Vec::<[u32; 2]>::new(), Vec::<u32>::new());
    let (mut rows, mut fan) = (Vec::<u32>::new(), Vec::<u32>::new());
    for surface in surfaces {
        let (corners, vertex, fans) = match x {
            Some(x) => {
                let Shading { corners, vertex, fans } = Shading::of(&surface.mesh(x), &surface.cut);
                (corners, vertex, fans)
            }
            None => {
                let (corners, vertex) = split_at_cut_rims(&surface.triangles, &surface.cut, surface.vertex_count());
                (corners, vertex, Fans::default())
            }
        };
        let first = points.len() as u32;
        // A drawn vertex is in cut faces only or in uncut ones only.
        let mut cut = vec![false; vertex.len()];
        for (corners, &c) in corners.iter().zip(&surface.cut) {
            corners.iter().for_each(|&s| cut[s as usize] = c);
        }
        for (&v, &c) in vertex.iter().zip(&cut) {
            let start = entries.len() as u32;
            entries.extend(surface.bindings.of(v as usize).iter().map(|&(i, w)| [i, w.to_bits()]));
            points.push([start, entries.len() as u32 | if c { CUT_FACE } else { 0 }]);
        }
        if x.is_some() {
            let base = fan.len() as u32;
            rows.extend(fans.rows[..fans.rows.len() - 1].iter().map(|r| r + base));
            fan.extend(fans.entries.iter().map(|e| (e & ARC_START) | ((e & !ARC_START) + first)));
        }
        indices.extend(corners.iter().flatten().map(|s| s + first));
    }
    rows.push(fan.len() as u32);
    let make = |label, bytes: &[u8], usage| {
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents: bytes, usage })
    };
    let storage = wgpu::BufferUsages::STORAGE;
    let or_one =
        |v: &[[u32; 2]]| -> Vec<u8> { if v.is_empty() { vec![0; 8] } else { bytemuck::cast_slice(v).to_vec() } };
    let per_point = |label| {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: 16 * points.len().max(1) as u64,
            // Read back only by `Renderer::drawn_surface_points`.
            usage: storage | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        })
    };
    SurfaceBuffers {
        smooth: x.is_some(),
        points: make("surface points", &or_one(&points), storage),
        point_count: points.len() as u32,
        closed,
        entries: make("surface entries", &or_one(&entries), storage),
        positions: per_point("surface positions"),
        normals: per_point("surface normals"),
        rows: make("surface fan rows", bytemuck::cast_slice(&rows), storage),
        fan: make("surface fans", bytemuck::cast_slice(if fan.is_empty() { &[0u32] } else { &fan }), storage),
        index_count: indices.len() as u32,
        indices: make(
            "surface indices",
            bytemuck::cast_slice(if indices.is_empty() { &[0u32; 3] } else { &indices }),
            wgpu::BufferUsages::INDEX,
        ),
    }
}

/// Records a compute pass of `pipeline` over `buffers` (bound in order), one invocation per
/// surface point (workgroups of 256, as `surface_positions.wgsl` and `surface_normals.wgsl`).
fn per_point(
    device: &wgpu::Device,
    encoder: &mut wgpu::CommandEncoder,
    pipeline: &wgpu::ComputePipeline,
    buffers: &[&wgpu::Buffer],
    points: u32,
) {
    let entries: Vec<_> = (buffers.iter().enumerate())
        .map(|(n, b)| wgpu::BindGroupEntry { binding: n as u32, resource: b.as_entire_binding() })
        .collect();
    let layout = pipeline.get_bind_group_layout(0);
    let bind = device.create_bind_group(&wgpu::BindGroupDescriptor { label: None, layout: &layout, entries: &entries });
    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: None, timestamp_writes: None });
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, &bind, &[]);
    pass.dispatch_workgroups(points.div_ceil(256), 1, 1);
}

fn vertex_buffer(device: &wgpu::Device, v: &[LineVertex]) -> wgpu::Buffer {
    let bytes: &[u8] = if v.is_empty() { &[0u8; 28] } else { bytemuck::cast_slice(v) };
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("overlay"),
        contents: bytes,
        usage: wgpu::BufferUsages::VERTEX,
    })
}

/// Room edges and the blade outline, edge and arrow as lines; the blade body as triangles.
fn overlay_geometry(room: &Room, view: &View) -> (Vec<LineVertex>, Vec<LineVertex>) {
    let mut lines = Vec::new();
    let mut push = |a: Vec3, b: Vec3, colour: [f32; 4]| {
        lines.push(LineVertex { position: a.to_array(), colour });
        lines.push(LineVertex { position: b.to_array(), colour });
    };
    if view.room {
        let (lo, hi) = (room.min, room.max);
        let corner = |i: u32| {
            Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        };
        for i in 0..8u32 {
            for bit in [1, 2, 4] {
                if i & bit == 0 {
                    push(corner(i), corner(i | bit), [0.45, 0.5, 0.55, 1.0]);
                }
            }
        }
    }
    let preview = [1.0, 1.0, 0.4, 1.0];
    let mark = 0.03;
    for (n, p) in view.preview.iter().enumerate() {
        for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
            push(*p - axis * mark, *p + axis * mark, preview);
        }
        if let Some(next) = view.preview.get(n + 1) {
            push(*p, *next, preview);
        }
    }
    let mut triangles = Vec::new();
    if let Some(blade) = view.blade {
        let [a, b, b2, a2] = blade.corners();
        let edge = [1.0, 0.35, 0.1, 1.0];
        let body = [1.0, 0.75, 0.3, 1.0];
        push(a, b, edge);
        push(b, b2, body);
        push(b2, a2, body);
        push(a2, a, body);
        // The arrow shows the cutting motion: from the edge's middle along −d.
        let mid = (a + b) / 2.0;
        let tip = mid - blade.direction() * blade.width() * 0.6;
        push(mid, tip, edge);
        let side = (b - a).normalize() * blade.width() * 0.15;
        let back = blade.direction() * blade.width() * 0.2;
        push(tip, tip + back + side, edge);
        push(tip, tip + back - side, edge);
        let fill = [1.0, 0.7, 0.2, 0.25];
        for p in [a, b, b2, a, b2, a2] {
            triangles.push(LineVertex { position: p.to_array(), colour: fill });
        }
    }
    (lines, triangles)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_uniform_matches_wgsl() {
        use crate::shaders::tests::{rust_layout, wgsl_layout_in};
        let source = shaders::RENDER_LINES.source;
        let rust = rust_layout!(FrameUniform {
            view,
            projection,
            light,
            _pad0,
            selected_colour,
            strain,
            only_selected,
            smooth_shading,
            _pad3,
            bodies,
        });
        assert_eq!(rust, wgsl_layout_in(source, "Frame"));
        assert_eq!(
            rust_layout!(FrameBody { dims, base, rest, radius, first_segment, _pad0, _pad1, _pad2 }),
            wgsl_layout_in(source, "FrameBody")
        );
    }
}
