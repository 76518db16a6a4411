//! Every pipeline of the renderer declared once: [`Pipeline`]'s table gives each its shader,
//! entry points, bindings in binding order (by resource and access), vertex layout and blend,
//! depth and cull state. The bind group layouts, the pipeline layouts and the bind groups are
//! all made from that table, and a test checks it against the globals, entry points, overrides
//! and vertex inputs naga finds in each module, as `gpu::kernels` does for the compute kernels.

use crate::gpu::kernels::Access;
use crate::shaders::{self, KernelSource};

/// Depth format of every draw.
pub(super) const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Threads per workgroup of the per-point compute passes (`@workgroup_size` of
/// `surface_positions.wgsl` and `surface_normals.wgsl`).
pub(super) const POINT_WORKGROUP: u32 = 256;

/// What a render pipeline binds: the frame uniform or one of the buffers the renderer draws
/// from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Resource {
    /// The frame uniform (`Frame` in `shaders/common/frame.wgsl`).
    Frame,
    /// The particle records: the GPU engine's own, or the host state's copy.
    Particles,
    /// The force records, for their piece labels.
    Forces,
    /// The layout's segment table (`uniforms::segment_table`).
    Segments,
    /// Each particle's row in the segment table.
    SegmentOf,
    /// Per surface point its range of entries and whether it is on a cut face.
    Points,
    /// The surface points' (particle, weight) entries.
    Entries,
    /// Each surface point's position, piece and flags, written every frame.
    Positions,
    /// Each surface point's unit normal, written every frame after the positions.
    Normals,
    /// Per surface point its first entry in the fans.
    FanRows,
    /// The fans (`surface::shading::Fans`).
    Fan,
}

/// One pipeline's declaration: everything the renderer makes it and its bind groups from.
#[derive(Debug, Clone)]
pub(super) struct Declaration {
    /// Its label.
    pub(super) label: &'static str,
    /// Its WGSL module.
    pub(super) shader: KernelSource,
    /// The bindings of group 0, binding `n` at index `n`.
    pub(super) bindings: &'static [(Resource, Access)],
    /// A compute pass or a draw.
    pub(super) pass: Pass,
}

/// What kind of pass a pipeline runs in.
#[derive(Debug, Clone)]
pub(super) enum Pass {
    /// A compute pass, entry point named after the shader, one thread per surface point
    /// (workgroups of [`POINT_WORKGROUP`]); its bindings seen by the compute stage.
    Compute,
    /// A draw into the frame's colour and depth targets.
    Draw(Draw),
}

/// A draw's stages and fixed-function state. Its uniform is seen by both stages, its storage
/// buffers by the vertex stage only (the fragment stage gets what it needs through varyings).
#[derive(Debug, Clone)]
pub(super) struct Draw {
    /// Vertex entry point.
    pub(super) vertex: &'static str,
    /// Fragment entry point.
    pub(super) fragment: &'static str,
    /// The vertex buffer's layout; `None` where the vertex shader reads its storage by vertex
    /// index.
    pub(super) vertices: Option<wgpu::VertexBufferLayout<'static>>,
    /// Primitive topology.
    pub(super) topology: wgpu::PrimitiveTopology,
    /// Faces culled.
    pub(super) cull: Option<wgpu::Face>,
    /// Colour blending; `None` replaces.
    pub(super) blend: Option<wgpu::BlendState>,
    /// Whether it writes depth (it always tests it, less passes).
    pub(super) depth_write: bool,
    /// Values of the module's overrides.
    pub(super) constants: &'static [(&'static str, f64)],
}

/// An opaque triangle draw from storage, writing depth: what the table's draws start from.
const DRAW: Draw = Draw {
    vertex: "",
    fragment: "",
    vertices: None,
    topology: wgpu::PrimitiveTopology::TriangleList,
    cull: None,
    blend: None,
    depth_write: true,
    constants: &[],
};

/// The surface draw (`render_surface.wgsl`), before its culling and overrides.
const SURFACE: Draw = Draw { vertex: "vs_surface", fragment: "fs_surface", ..DRAW };

/// The overlay's draw (`render_lines.wgsl`) from its vertex buffer, before its topology and
/// blending.
const OVERLAY: Draw = Draw { vertex: "vs_line", fragment: "fs_line", vertices: Some(LINE_VERTICES), ..DRAW };

/// A vertex of the overlay's lines and triangles (`Vertex` in `shaders/render_lines.wgsl`).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(super) struct LineVertex {
    /// Position in the world.
    pub(super) position: [f32; 3],
    /// RGBA.
    pub(super) colour: [f32; 4],
}

const LINE_ATTRIBUTES: [wgpu::VertexAttribute; 2] = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4];

/// The overlay's vertex buffer layout.
const LINE_VERTICES: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    array_stride: std::mem::size_of::<LineVertex>() as u64,
    step_mode: wgpu::VertexStepMode::Vertex,
    attributes: &LINE_ATTRIBUTES,
};

use Access::{Read, ReadWrite, Uniform};
use Resource::*;

/// `render_particles.wgsl`'s bindings: the frame, the engine's state and the segment table.
const PARTICLE_BINDINGS: &[(Resource, Access)] =
    &[(Frame, Uniform), (Particles, Read), (Forces, Read), (Segments, Read), (SegmentOf, Read)];
/// `render_surface.wgsl`'s bindings: the frame and the placed surface points.
const SURFACE_BINDINGS: &[(Resource, Access)] = &[(Frame, Uniform), (Positions, Read), (Normals, Read)];
/// `render_lines.wgsl`'s binding: the frame.
const OVERLAY_BINDINGS: &[(Resource, Access)] = &[(Frame, Uniform)];

/// A pipeline of the renderer, in the order a frame records them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Pipeline {
    /// The surfaces' points placed on their particles (`surface_positions.wgsl`).
    SurfacePositions,
    /// Their normals over their fans, right after, for smooth shading (`surface_normals.wgsl`).
    SurfaceNormals,
    /// The surfaces, both sides drawn: for surfaces not all closed.
    Surface,
    /// As `Surface`, back faces culled: for surfaces that are all closed. They are wound
    /// outward, so their back faces are never seen; an open one's winding is not relied on.
    ClosedSurface,
    /// The particles as lit sphere impostors (only the selected ones where surfaces are drawn).
    Particles,
    /// Every alive spring as a line.
    Springs,
    /// The overlay's lines: the room's wireframe, the blade's outline, edge and arrow.
    Lines,
    /// The overlay's translucent triangles: the blade's body.
    Triangles,
}

impl Pipeline {
    /// Every pipeline, in the order of the table.
    pub(super) const ALL: [Pipeline; 8] = [
        Pipeline::SurfacePositions,
        Pipeline::SurfaceNormals,
        Pipeline::Surface,
        Pipeline::ClosedSurface,
        Pipeline::Particles,
        Pipeline::Springs,
        Pipeline::Lines,
        Pipeline::Triangles,
    ];

    /// The table.
    pub(super) fn declaration(self) -> Declaration {
        let (label, shader, bindings, pass) = match self {
            Pipeline::SurfacePositions => (
                "surface positions",
                shaders::SURFACE_POSITIONS,
                &[(Particles, Read), (Points, Read), (Entries, Read), (Positions, ReadWrite), (Forces, Read)][..],
                Pass::Compute,
            ),
            Pipeline::SurfaceNormals => (
                "surface normals",
                shaders::SURFACE_NORMALS,
                &[(Positions, Read), (FanRows, Read), (Fan, Read), (Normals, ReadWrite)][..],
                Pass::Compute,
            ),
            Pipeline::Surface => (
                "surfaces",
                shaders::RENDER_SURFACE,
                SURFACE_BINDINGS,
                Pass::Draw(Draw { constants: &[("TWO_SIDED", 1.0)], ..SURFACE }),
            ),
            Pipeline::ClosedSurface => (
                "closed surfaces",
                shaders::RENDER_SURFACE,
                SURFACE_BINDINGS,
                Pass::Draw(Draw { cull: Some(wgpu::Face::Back), constants: &[("TWO_SIDED", 0.0)], ..SURFACE }),
            ),
            Pipeline::Particles => (
                "particles",
                shaders::RENDER_PARTICLES,
                PARTICLE_BINDINGS,
                Pass::Draw(Draw { vertex: "vs_particle", fragment: "fs_particle", ..DRAW }),
            ),
            Pipeline::Springs => (
                "springs",
                shaders::RENDER_PARTICLES,
                PARTICLE_BINDINGS,
                Pass::Draw(Draw {
                    vertex: "vs_spring",
                    fragment: "fs_spring",
                    topology: wgpu::PrimitiveTopology::LineList,
                    blend: Some(wgpu::BlendState::ALPHA_BLENDING),
                    depth_write: false,
                    ..DRAW
                }),
            ),
            Pipeline::Lines => (
                "overlay lines",
                shaders::RENDER_LINES,
                OVERLAY_BINDINGS,
                Pass::Draw(Draw { topology: wgpu::PrimitiveTopology::LineList, ..OVERLAY }),
            ),
            Pipeline::Triangles => (
                "overlay triangles",
                shaders::RENDER_LINES,
                OVERLAY_BINDINGS,
                Pass::Draw(Draw { blend: Some(wgpu::BlendState::ALPHA_BLENDING), depth_write: false, ..OVERLAY }),
            ),
        };
        Declaration { label, shader, bindings, pass }
    }

    /// The stages that see binding `access` of this pipeline.
    fn visibility(self, access: Access) -> wgpu::ShaderStages {
        match (self.declaration().pass, access) {
            (Pass::Compute, _) => wgpu::ShaderStages::COMPUTE,
            (Pass::Draw(_), Access::Uniform) => wgpu::ShaderStages::VERTEX_FRAGMENT,
            (Pass::Draw(_), _) => wgpu::ShaderStages::VERTEX,
        }
    }

    /// The bind group layout entries of the table's bindings.
    fn layout_entries(self) -> Vec<wgpu::BindGroupLayoutEntry> {
        (0u32..)
            .zip(self.declaration().bindings)
            .map(|(binding, &(_, access))| access.layout_entry(binding, self.visibility(access)))
            .collect()
    }
}

/// A pipeline made.
enum Made {
    Compute(wgpu::ComputePipeline),
    Render(wgpu::RenderPipeline),
}

/// Every pipeline of the table made for one target format, with the bind group layouts: one per
/// distinct list of layout entries, so pipelines with the same bindings (the particles and the
/// springs, the two surface draws, the two overlays) share their bind groups.
pub(super) struct Pipelines {
    /// Per pipeline in the order of [`Pipeline::ALL`], the pipeline and its layout's index.
    made: Vec<(Made, usize)>,
    layouts: Vec<wgpu::BindGroupLayout>,
}

impl Pipelines {
    /// The table's pipelines drawing into `format` targets (with [`DEPTH`] depth).
    pub(super) fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let mut modules: Vec<(&str, wgpu::ShaderModule)> = Vec::new();
        let mut layouts: Vec<(Vec<wgpu::BindGroupLayoutEntry>, wgpu::BindGroupLayout)> = Vec::new();
        let made = Pipeline::ALL
            .iter()
            .map(|&p| {
                let declaration = p.declaration();
                let shader = declaration.shader;
                if !modules.iter().any(|(name, _)| *name == shader.name) {
                    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                        label: Some(shader.name),
                        source: wgpu::ShaderSource::Wgsl(shader.source.into()),
                    });
                    modules.push((shader.name, module));
                }
                let module = &modules.iter().find(|(name, _)| *name == shader.name).expect("made above").1;
                let entries = p.layout_entries();
                let layout = match layouts.iter().position(|(e, _)| *e == entries) {
                    Some(index) => index,
                    None => {
                        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                            label: Some(declaration.label),
                            entries: &entries,
                        });
                        layouts.push((entries, layout));
                        layouts.len() - 1
                    }
                };
                let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some(declaration.label),
                    bind_group_layouts: &[Some(&layouts[layout].1)],
                    immediate_size: 0,
                });
                (pipeline_of(device, &declaration, module, &pipeline_layout, format), layout)
            })
            .collect();
        Self { made, layouts: layouts.into_iter().map(|(_, layout)| layout).collect() }
    }

    /// Pipeline `p`, a draw.
    pub(super) fn render(&self, p: Pipeline) -> &wgpu::RenderPipeline {
        match &self.made[p as usize].0 {
            Made::Render(pipeline) => pipeline,
            Made::Compute(_) => unreachable!("{p:?} is declared a compute pass"),
        }
    }

    /// Pipeline `p`, a compute pass.
    pub(super) fn compute(&self, p: Pipeline) -> &wgpu::ComputePipeline {
        match &self.made[p as usize].0 {
            Made::Compute(pipeline) => pipeline,
            Made::Render(_) => unreachable!("{p:?} is declared a draw"),
        }
    }

    /// A bind group of `p`'s table, each resource's binding over `buffer(resource)`; it serves
    /// every pipeline with the same bindings.
    pub(super) fn bind<'b>(
        &self,
        device: &wgpu::Device,
        p: Pipeline,
        buffer: impl Fn(Resource) -> &'b wgpu::Buffer,
    ) -> wgpu::BindGroup {
        let declaration = p.declaration();
        let entries: Vec<wgpu::BindGroupEntry> = (0u32..)
            .zip(declaration.bindings)
            .map(|(binding, &(resource, _))| wgpu::BindGroupEntry {
                binding,
                resource: buffer(resource).as_entire_binding(),
            })
            .collect();
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(declaration.label),
            layout: &self.layouts[self.made[p as usize].1],
            entries: &entries,
        })
    }
}

/// The pipeline `declaration` says, in `module` with `layout`.
fn pipeline_of(
    device: &wgpu::Device,
    declaration: &Declaration,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    format: wgpu::TextureFormat,
) -> Made {
    let draw = match &declaration.pass {
        Pass::Compute => {
            return Made::Compute(device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(declaration.label),
                layout: Some(layout),
                module,
                entry_point: Some(declaration.shader.name),
                compilation_options: Default::default(),
                cache: None,
            }));
        }
        Pass::Draw(draw) => draw,
    };
    let vertices = [draw.vertices.clone()];
    Made::Render(device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(declaration.label),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some(draw.vertex),
            compilation_options: Default::default(),
            buffers: if draw.vertices.is_some() { &vertices } else { &[] },
        },
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(draw.fragment),
            compilation_options: wgpu::PipelineCompilationOptions { constants: draw.constants, ..Default::default() },
            targets: &[Some(wgpu::ColorTargetState { format, blend: draw.blend, write_mask: wgpu::ColorWrites::ALL })],
        }),
        primitive: wgpu::PrimitiveState { topology: draw.topology, cull_mode: draw.cull, ..Default::default() },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH,
            depth_write_enabled: Some(draw.depth_write),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        multiview_mask: None,
        cache: None,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shaders::tests::{bound_globals, validated};

    /// The name of a resource's variable in the WGSL.
    fn wgsl_name(resource: Resource) -> &'static str {
        match resource {
            Frame => "frame",
            Particles => "particles",
            Forces => "forces",
            Segments => "segments",
            SegmentOf => "segment_of",
            Points => "points",
            Entries => "entries",
            Positions => "positions",
            Normals => "normals",
            FanRows => "rows",
            Fan => "fan",
        }
    }

    /// Every table entry against its module's globals: the same bindings (group 0, no index
    /// missing or extra), uniform vs storage, read vs read_write, and the variable the resource
    /// names; and every global an entry point uses is visible to its stage.
    #[test]
    fn pipeline_bindings_match_the_wgsl() {
        for p in Pipeline::ALL {
            let Declaration { shader, bindings, .. } = p.declaration();
            let (module, info) = validated(shader);
            let globals = bound_globals(&module, &format!("{p:?}"));
            let wgsl: Vec<u32> = globals.iter().map(|g| g.0).collect();
            assert_eq!(wgsl, (0..bindings.len() as u32).collect::<Vec<_>>(), "{p:?}: bindings in WGSL vs the table");
            for (&(binding, name, access), &(resource, declared)) in globals.iter().zip(bindings) {
                assert_eq!(access, declared, "{p:?} binding {binding} ({name}): WGSL vs the table");
                assert_eq!(wgsl_name(resource), name, "{p:?} binding {binding}: the table binds {resource:?}");
            }
            for (index, entry) in module.entry_points.iter().enumerate() {
                let stage = match entry.stage {
                    naga::ShaderStage::Vertex => wgpu::ShaderStages::VERTEX,
                    naga::ShaderStage::Fragment => wgpu::ShaderStages::FRAGMENT,
                    naga::ShaderStage::Compute => wgpu::ShaderStages::COMPUTE,
                    other => panic!("{p:?}: a {other:?} entry point"),
                };
                let uses = info.get_entry_point(index);
                for (handle, g) in module.global_variables.iter() {
                    let Some(binding) = &g.binding else { continue };
                    if uses[handle].is_empty() {
                        continue;
                    }
                    let (_, access) = bindings[binding.binding as usize];
                    assert!(
                        p.visibility(access).contains(stage),
                        "{p:?}: {} uses {:?}, which its stage does not see",
                        entry.name,
                        g.name
                    );
                }
            }
        }
    }

    /// Each pipeline's entry points exist in their stages, a compute pass's workgroup is
    /// [`POINT_WORKGROUP`], a draw's overrides exist and its vertex buffer feeds exactly the
    /// vertex shader's locations.
    #[test]
    fn pipeline_stages_match_the_wgsl() {
        for p in Pipeline::ALL {
            let Declaration { shader, pass, .. } = p.declaration();
            let (module, _) = validated(shader);
            let entry = |name: &str, stage| {
                module.entry_points.iter().find(|e| e.name == name && e.stage == stage).unwrap_or_else(|| {
                    panic!("{p:?}: {} has no {stage:?} entry point {name}", shader.name);
                })
            };
            let draw = match pass {
                Pass::Compute => {
                    let e = entry(shader.name, naga::ShaderStage::Compute);
                    assert_eq!(e.workgroup_size, [POINT_WORKGROUP, 1, 1], "{p:?}");
                    continue;
                }
                Pass::Draw(draw) => draw,
            };
            entry(draw.fragment, naga::ShaderStage::Fragment);
            for (name, _) in draw.constants {
                assert!(module.overrides.iter().any(|(_, o)| o.name.as_deref() == Some(name)), "{p:?}: no {name}");
            }
            let binding_location = |b: &Option<naga::Binding>| match b {
                Some(naga::Binding::Location { location, .. }) => Some(*location),
                _ => None,
            };
            let vertex = entry(draw.vertex, naga::ShaderStage::Vertex);
            let mut locations: Vec<u32> = Vec::new();
            for argument in &vertex.function.arguments {
                locations.extend(binding_location(&argument.binding));
                if let naga::TypeInner::Struct { members, .. } = &module.types[argument.ty].inner {
                    locations.extend(members.iter().filter_map(|m| binding_location(&m.binding)));
                }
            }
            locations.sort_unstable();
            let mut fed: Vec<u32> =
                draw.vertices.iter().flat_map(|v| v.attributes.iter().map(|a| a.shader_location)).collect();
            fed.sort_unstable();
            assert_eq!(locations, fed, "{p:?}: vertex inputs vs the vertex buffer layout");
        }
    }

    #[test]
    fn line_vertex_matches_its_layout() {
        assert_eq!(LINE_ATTRIBUTES[1].offset, std::mem::offset_of!(LineVertex, colour) as u64);
        assert_eq!(LINE_VERTICES.array_stride, 28);
    }

    #[test]
    fn pipelines_are_in_table_order() {
        for (n, p) in Pipeline::ALL.iter().enumerate() {
            assert_eq!(*p as usize, n, "ALL is in declaration order");
        }
    }
}
