//! One frame recorded: the frame uniform written, the surfaces' points placed (and their normals
//! for smooth shading) by the per-point compute passes, then one render pass drawing the
//! surfaces, the particles, the springs and the overlay, each pipeline of the table bound over
//! the buffers its bindings name.

use bytemuck::Zeroable;
use glam::{Vec2, Vec3};

use super::pipelines::{POINT_WORKGROUP, Pipeline, Resource};
use super::uploads::SurfaceBuffers;
use super::{BACKGROUND, Renderer, SELECTED_COLOUR, View, overlay};
use crate::error::Error;
use crate::simulation::Simulation;

/// Mirrors `struct Frame` in `shaders/common/frame.wgsl` (the uniform of
/// `shaders/render_particles.wgsl` and `shaders/render_lines.wgsl`).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(super) struct FrameUniform {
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

impl FrameUniform {
    /// The uniform of `sim` seen as `view` says.
    fn of(sim: &Simulation, view: &View) -> Self {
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
        FrameUniform {
            view: cam.view().to_cols_array_2d(),
            projection: cam.projection(viewport).to_cols_array_2d(),
            light: light.to_array(),
            selected_colour: [SELECTED_COLOUR[0], SELECTED_COLOUR[1], SELECTED_COLOUR[2], 1.0],
            strain: view.strain as u32,
            only_selected: !view.particles as u32,
            smooth_shading: view.smooth as u32,
            bodies,
            ..FrameUniform::zeroed()
        }
    }
}

/// The buffers one frame binds, by the table's [`Resource`]s.
struct Bound<'a> {
    frame: &'a wgpu::Buffer,
    /// The particle and force records.
    state: [&'a wgpu::Buffer; 2],
    /// The segment table and each particle's row in it.
    segments: &'a [wgpu::Buffer; 2],
    /// The surfaces' buffers, where the frame draws them.
    surfaces: Option<&'a SurfaceBuffers>,
}

impl<'a> Bound<'a> {
    /// The buffer bound as `resource`.
    fn buffer(&self, resource: Resource) -> &'a wgpu::Buffer {
        let surfaces = || self.surfaces.expect("surfaces uploaded before binding theirs");
        match resource {
            Resource::Frame => self.frame,
            Resource::Particles => self.state[0],
            Resource::Forces => self.state[1],
            Resource::Segments => &self.segments[0],
            Resource::SegmentOf => &self.segments[1],
            Resource::Points => &surfaces().points,
            Resource::Entries => &surfaces().entries,
            Resource::Positions => &surfaces().positions,
            Resource::Normals => &surfaces().normals,
            Resource::FanRows => &surfaces().rows,
            Resource::Fan => &surfaces().fan,
        }
    }
}

impl Renderer {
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
        queue.write_buffer(&self.frame, 0, bytemuck::bytes_of(&FrameUniform::of(sim, view)));
        let state = match own_buffers {
            Some(buffers) => buffers,
            None => {
                let h = self.host.as_ref().expect("uploaded above");
                [&h.particles, &h.forces]
            }
        };
        let bound = Bound {
            frame: &self.frame,
            state,
            segments: &self.segments.as_ref().expect("uploaded above").1,
            surfaces: view.surfaces.then(|| &self.surfaces.as_ref().expect("uploaded above").1),
        };
        let bind = |p: Pipeline| self.pipelines.bind(device, p, |r| bound.buffer(r));
        let (lines, triangles) = overlay::geometry(&sim.scene().room, view);
        let (line_buf, tri_buf) = (overlay::vertex_buffer(device, &lines), overlay::vertex_buffer(device, &triangles));
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame") });
        if let Some(buffers) = bound.surfaces {
            self.per_point(&mut encoder, Pipeline::SurfacePositions, &bind, buffers.point_count);
            if view.smooth {
                self.per_point(&mut encoder, Pipeline::SurfaceNormals, &bind, buffers.point_count);
            }
        }
        let surface = bound.surfaces.map(|buffers| (bind(Pipeline::Surface), buffers));
        let (particle_bind, line_bind) = (bind(Pipeline::Particles), bind(Pipeline::Lines));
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
            let pipelines = &self.pipelines;
            if let Some((surface_bind, buffers)) = &surface {
                let p = if buffers.closed { Pipeline::ClosedSurface } else { Pipeline::Surface };
                pass.set_pipeline(pipelines.render(p));
                pass.set_bind_group(0, surface_bind, &[]);
                pass.set_index_buffer(buffers.indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..buffers.index_count, 0, 0..1);
            }
            pass.set_pipeline(pipelines.render(Pipeline::Particles));
            pass.set_bind_group(0, &particle_bind, &[]);
            pass.draw(0..sim.particle_count() as u32 * 6, 0..1);
            if view.springs {
                pass.set_pipeline(pipelines.render(Pipeline::Springs));
                pass.draw(0..sim.particle_count() as u32 * 24, 0..1);
            }
            pass.set_bind_group(0, &line_bind, &[]);
            if !lines.is_empty() {
                pass.set_pipeline(pipelines.render(Pipeline::Lines));
                pass.set_vertex_buffer(0, line_buf.slice(..));
                pass.draw(0..lines.len() as u32, 0..1);
            }
            if !triangles.is_empty() {
                pass.set_pipeline(pipelines.render(Pipeline::Triangles));
                pass.set_vertex_buffer(0, tri_buf.slice(..));
                pass.draw(0..triangles.len() as u32, 0..1);
            }
        }
        queue.submit([encoder.finish()]);
        Ok(())
    }

    /// Records a compute pass of `p`, bound by `bind`, one invocation per surface point.
    fn per_point(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        p: Pipeline,
        bind: &impl Fn(Pipeline) -> wgpu::BindGroup,
        points: u32,
    ) {
        let bind_group = bind(p);
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: None, timestamp_writes: None });
        pass.set_pipeline(self.pipelines.compute(p));
        pass.set_bind_group(0, &bind_group, &[]);
        pass.dispatch_workgroups(points.div_ceil(POINT_WORKGROUP), 1, 1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_uniform_matches_wgsl() {
        use crate::shaders::tests::{rust_layout, wgsl_layout_in};
        let source = crate::shaders::RENDER_LINES.source;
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
