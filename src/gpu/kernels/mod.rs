//! One struct per kernel: its pipeline and bind group layout. Buffers live in
//! [`super::buffers`], the order of passes in [`super::step`].

use crate::gpu::step::Dispatch;
use crate::shaders::{self, KernelSource};

/// Threads per workgroup (`WORKGROUP` in `shaders/common/params.wgsl`). 64 beat 256 on
/// lavapipe for the spring kernel.
pub(crate) const WORKGROUP: u32 = 64;

/// Largest workgroup count per dimension that every device accepts.
pub(crate) const MAX_GROUPS_PER_DIM: u32 = 65535;

/// How a binding is used by a kernel.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Binding {
    Uniform,
    Read,
    ReadWrite,
}

/// A compute pipeline with its bind group layout.
#[derive(Debug)]
pub(crate) struct ComputeKernel {
    pub(crate) name: &'static str,
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
}

impl ComputeKernel {
    /// Builds the kernel. With `checked == false` the module is built without wgpu's injected
    /// bounds checks; every kernel file states why its indices are in range by construction.
    pub(crate) fn new(device: &wgpu::Device, kernel: KernelSource, bindings: &[Binding], checked: bool) -> Self {
        let desc = wgpu::ShaderModuleDescriptor {
            label: Some(kernel.name),
            source: wgpu::ShaderSource::Wgsl(kernel.source.into()),
        };
        let module = if checked {
            device.create_shader_module(desc)
        } else {
            // SAFETY: each kernel guards its thread index against the particle count (the
            // length of every per-particle buffer, which `StateBuffers::new` guarantees),
            // forms neighbour indices only from coordinates inside the lattice, and bounds its
            // loops by constants; the index-safety note at the top of each WGSL file spells
            // this out. The checked build runs the same tests.
            unsafe { device.create_shader_module_trusted(desc, wgpu::ShaderRuntimeChecks::unchecked()) }
        };
        let entries: Vec<wgpu::BindGroupLayoutEntry> = bindings
            .iter()
            .enumerate()
            .map(|(n, b)| wgpu::BindGroupLayoutEntry {
                binding: n as u32,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: match b {
                        Binding::Uniform => wgpu::BufferBindingType::Uniform,
                        Binding::Read => wgpu::BufferBindingType::Storage { read_only: true },
                        Binding::ReadWrite => wgpu::BufferBindingType::Storage { read_only: false },
                    },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            })
            .collect();
        let layout = device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some(kernel.name), entries: &entries });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(kernel.name),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(kernel.name),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some(kernel.name),
            compilation_options: Default::default(),
            cache: None,
        });
        Self { name: kernel.name, pipeline, layout }
    }

    /// A bind group over `buffers`, in binding order.
    pub(crate) fn bind(&self, device: &wgpu::Device, buffers: &[&wgpu::Buffer]) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = buffers
            .iter()
            .enumerate()
            .map(|(n, b)| wgpu::BindGroupEntry { binding: n as u32, resource: b.as_entire_binding() })
            .collect();
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(self.name),
            layout: &self.layout,
            entries: &entries,
        })
    }

    /// Records a dispatch of at least `threads` threads.
    pub(crate) fn record(&self, pass: &mut wgpu::ComputePass<'_>, bind_group: &wgpu::BindGroup, threads: u32) {
        let groups = threads.div_ceil(WORKGROUP).max(1);
        let (x, y) = if groups <= MAX_GROUPS_PER_DIM {
            (groups, 1)
        } else {
            (MAX_GROUPS_PER_DIM, groups.div_ceil(MAX_GROUPS_PER_DIM))
        };
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, bind_group, &[]);
        pass.dispatch_workgroups(x, y, 1);
    }

    /// Records one dispatch of either kind.
    pub(crate) fn record_dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        bind_group: &wgpu::BindGroup,
        dispatch: Dispatch<'_>,
    ) {
        match dispatch {
            Dispatch::Threads(threads) => self.record(pass, bind_group, threads),
            Dispatch::Indirect(buffer, offset) => {
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, bind_group, &[]);
                pass.dispatch_workgroups_indirect(buffer, offset);
            }
        }
    }
}

/// Every kernel of a step.
#[derive(Debug)]
pub(crate) struct Kernels {
    pub(crate) advance_clock: ComputeKernel,
    pub(crate) spring_forces: ComputeKernel,
    pub(crate) external_forces: ComputeKernel,
    pub(crate) integrate: ComputeKernel,
    pub(crate) kick: ComputeKernel,
    pub(crate) xpbd_predict: ComputeKernel,
    pub(crate) xpbd_project: ComputeKernel,
    pub(crate) xpbd_finish: ComputeKernel,
    pub(crate) implicit_rhs: ComputeKernel,
    pub(crate) cg_apply: ComputeKernel,
    pub(crate) cg_reduce: ComputeKernel,
    pub(crate) cg_update: ComputeKernel,
    pub(crate) cg_direction: ComputeKernel,
    pub(crate) implicit_finish: ComputeKernel,
    pub(crate) collide_walls: ComputeKernel,
    pub(crate) grid_scan_blocks: ComputeKernel,
    pub(crate) grid_scan_sums: ComputeKernel,
    pub(crate) grid_scan_add: ComputeKernel,
    pub(crate) grid_scatter: ComputeKernel,
    pub(crate) collide_particles: ComputeKernel,
    pub(crate) collide_respond: ComputeKernel,
    pub(crate) apply_contacts: ComputeKernel,
    pub(crate) cut_links: ComputeKernel,
    pub(crate) init_labels: ComputeKernel,
    pub(crate) label_pieces: ComputeKernel,
    pub(crate) pick_nearest: ComputeKernel,
}

impl Kernels {
    pub(crate) fn new(device: &wgpu::Device, checked: bool) -> Self {
        use Binding::*;
        Self {
            // params, status
            advance_clock: ComputeKernel::new(device, shaders::ADVANCE_CLOCK, &[Uniform, ReadWrite], checked),
            // params, particles, motions (reach), forces, status
            spring_forces: ComputeKernel::new(
                device,
                shaders::SPRING_FORCES,
                &[Uniform, Read, ReadWrite, ReadWrite, Read],
                checked,
            ),
            // params, forces list, particles, forces
            external_forces: ComputeKernel::new(
                device,
                shaders::EXTERNAL_FORCES,
                &[Uniform, Read, Read, ReadWrite],
                checked,
            ),
            // params, particles, motions, forces (start positions of surface particles), status,
            // grid counters, ranks
            integrate: ComputeKernel::new(
                device,
                shaders::INTEGRATE,
                &[Uniform, ReadWrite, ReadWrite, ReadWrite, ReadWrite, ReadWrite, ReadWrite],
                checked,
            ),
            // params, particles, motions, forces, status
            kick: ComputeKernel::new(device, shaders::KICK, &[Uniform, Read, ReadWrite, Read, Read], checked),
            // params, particles, motions, forces, prev, lambda
            xpbd_predict: ComputeKernel::new(
                device,
                shaders::XPBD_PREDICT,
                &[Uniform, ReadWrite, ReadWrite, Read, ReadWrite, ReadWrite],
                checked,
            ),
            // params, colour, particles, prev, lambda
            xpbd_project: ComputeKernel::new(
                device,
                shaders::XPBD_PROJECT,
                &[Uniform, Uniform, ReadWrite, Read, ReadWrite],
                checked,
            ),
            // params, particles, motions, forces, dv, r, p, dots
            implicit_rhs: ComputeKernel::new(
                device,
                shaders::IMPLICIT_RHS,
                &[Uniform, Read, Read, Read, ReadWrite, ReadWrite, ReadWrite, ReadWrite],
                checked,
            ),
            // params, particles, p, ap, dots
            cg_apply: ComputeKernel::new(
                device,
                shaders::CG_APPLY,
                &[Uniform, Read, Read, ReadWrite, ReadWrite],
                checked,
            ),
            // params, stage, dots, cg
            cg_reduce: ComputeKernel::new(device, shaders::CG_REDUCE, &[Uniform, Uniform, Read, ReadWrite], checked),
            // params, cg, p, ap, dv, r, dots
            cg_update: ComputeKernel::new(
                device,
                shaders::CG_UPDATE,
                &[Uniform, Read, Read, Read, ReadWrite, ReadWrite, ReadWrite],
                checked,
            ),
            // params, cg, r, p
            cg_direction: ComputeKernel::new(device, shaders::CG_DIRECTION, &[Uniform, Read, Read, ReadWrite], checked),
            // params, particles, motions, dv
            implicit_finish: ComputeKernel::new(
                device,
                shaders::IMPLICIT_FINISH,
                &[Uniform, ReadWrite, ReadWrite, Read],
                checked,
            ),
            // params, particles, motions, prev
            xpbd_finish: ComputeKernel::new(device, shaders::XPBD_FINISH, &[Uniform, Read, ReadWrite, Read], checked),
            // params, particles, motions, forces, status, grid counters, ranks
            collide_walls: ComputeKernel::new(
                device,
                shaders::COLLIDE_WALLS,
                &[Uniform, ReadWrite, ReadWrite, Read, ReadWrite, ReadWrite, ReadWrite],
                checked,
            ),
            // params, starts, block sums
            grid_scan_blocks: ComputeKernel::new(
                device,
                shaders::GRID_SCAN_BLOCKS,
                &[Uniform, ReadWrite, ReadWrite],
                checked,
            ),
            // params, block sums, starts, contact stats, respond dispatch, pass dispatches
            grid_scan_sums: ComputeKernel::new(
                device,
                shaders::GRID_SCAN_SUMS,
                &[Uniform, ReadWrite, ReadWrite, ReadWrite, ReadWrite, ReadWrite],
                checked,
            ),
            // params, starts, block sums
            grid_scan_add: ComputeKernel::new(device, shaders::GRID_SCAN_ADD, &[Uniform, ReadWrite, Read], checked),
            // params, particles, starts, ranks, sorted
            grid_scatter: ComputeKernel::new(
                device,
                shaders::GRID_SCATTER,
                &[Uniform, Read, Read, Read, ReadWrite],
                checked,
            ),
            // params, particles, motions, forces, starts, sorted, corrections, status, stats,
            // cells (the ranks), responders, respond dispatch
            collide_particles: ComputeKernel::new(
                device,
                shaders::COLLIDE_PARTICLES,
                &[
                    Uniform, Read, Read, ReadWrite, Read, Read, ReadWrite, ReadWrite, ReadWrite, ReadWrite, ReadWrite,
                    ReadWrite,
                ],
                checked,
            ),
            // the same, cells and responders read
            collide_respond: ComputeKernel::new(
                device,
                shaders::COLLIDE_RESPOND,
                &[Uniform, Read, Read, ReadWrite, Read, Read, ReadWrite, ReadWrite, ReadWrite, Read, Read],
                checked,
            ),
            // params, particles, motions, forces, corrections, starts, sorted
            apply_contacts: ComputeKernel::new(
                device,
                shaders::APPLY_CONTACTS,
                &[Uniform, ReadWrite, ReadWrite, Read, Read, ReadWrite, Read],
                checked,
            ),
            // params, cut, particles (masks), motions (reach), stats
            cut_links: ComputeKernel::new(
                device,
                shaders::CUT_LINKS,
                &[Uniform, Uniform, ReadWrite, Read, ReadWrite],
                checked,
            ),
            // params, particles, forces as words (labels)
            init_labels: ComputeKernel::new(device, shaders::INIT_LABELS, &[Uniform, Read, ReadWrite], checked),
            // params, particles, forces as words (labels), stats
            label_pieces: ComputeKernel::new(
                device,
                shaders::LABEL_PIECES,
                &[Uniform, Read, ReadWrite, ReadWrite],
                checked,
            ),
            // params, pick, particles, candidates
            pick_nearest: ComputeKernel::new(
                device,
                shaders::PICK_NEAREST,
                &[Uniform, Uniform, Read, ReadWrite],
                checked,
            ),
        }
    }
}
