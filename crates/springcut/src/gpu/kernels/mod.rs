//! Every compute kernel declared once: [`Kernel`]'s table gives each its WGSL (entry point =
//! file name, after the prelude and the shared files it needs) and its bindings in binding
//! order, by buffer and access. The bind group layout, the pipeline layout and the bind groups
//! are all made from that table, and a test checks it against the globals naga finds in each
//! module. Buffers live in [`super::buffers`], the order of passes in [`super::step`].

use super::buffers::{BufferId, StateBuffers};
use crate::gpu::step::Dispatch;
use crate::shaders::{KernelSource, kernel};

/// Threads per workgroup (`WORKGROUP` in `shaders/common/params.wgsl`). 64 beat 256 on
/// lavapipe for the spring kernel.
pub(crate) const WORKGROUP: u32 = 64;

/// Largest workgroup count per dimension that every device accepts.
pub(crate) const MAX_GROUPS_PER_DIM: u32 = 65535;

/// How a kernel uses one of its bindings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Access {
    /// `var<uniform>`.
    Uniform,
    /// `var<storage, read>`.
    Read,
    /// `var<storage, read_write>`.
    ReadWrite,
}

impl Access {
    /// The bind group layout entry of buffer binding `binding` used this way, seen by the
    /// stages `visibility` (the renderer's pipelines are declared with the same accesses).
    pub(crate) fn layout_entry(self, binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
        wgpu::BindGroupLayoutEntry {
            binding,
            visibility,
            ty: wgpu::BindingType::Buffer {
                ty: match self {
                    Access::Uniform => wgpu::BufferBindingType::Uniform,
                    Access::Read => wgpu::BufferBindingType::Storage { read_only: true },
                    Access::ReadWrite => wgpu::BufferBindingType::Storage { read_only: false },
                },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }
    }
}

/// `kernels! { Name = "file" + "common" ... { Buffer: Access, ... } ... }`: the [`Kernel`] enum
/// with one variant per entry, its source and its bindings in binding order.
macro_rules! kernels {
    ($(
        $(#[$doc:meta])*
        $id:ident = $name:literal $(+ $common:literal)* { $($buffer:ident: $access:ident),* $(,)? }
    )*) => {
        /// A compute kernel: a WGSL file in `shaders/`, named after its entry point.
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        pub(crate) enum Kernel {
            $($(#[$doc])* $id,)*
        }

        impl Kernel {
            /// Every kernel, in the order of the table.
            pub(crate) const ALL: &[Kernel] = &[$(Kernel::$id),*];

            /// The WGSL: the prelude, the shared files named, the kernel's own file.
            pub(crate) fn source(self) -> KernelSource {
                match self {
                    $(Kernel::$id => kernel!($name $(, $common)*),)*
                }
            }

            /// The bindings of group 0, binding `n` at index `n`.
            pub(crate) fn bindings(self) -> &'static [(BufferId, Access)] {
                use Access::*;
                use BufferId::*;
                match self {
                    $(Kernel::$id => &[$(($buffer, $access)),*],)*
                }
            }

            /// Entry point and file stem.
            pub(crate) fn name(self) -> &'static str {
                self.source().name
            }
        }
    };
}

kernels! {
    /// Counts the step and decides which sleep bins sleep during it.
    AdvanceClock = "advance_clock" { Params: Uniform, Status: ReadWrite }
    /// Accelerations (springs, body forces) and reach.
    SpringForces = "spring_forces" + "slots" + "mass" {
        Params: Uniform, Particles: Read, Motions: ReadWrite, Forces: ReadWrite, Status: Read,
        Segments: Read, SegmentOf: Read,
    }
    /// The lattice cells' volume term, 1 of 2: each cell's cof(F) and pressure, once.
    CellTerms = "cell_terms" + "slots" + "cells" {
        Params: Uniform, Particles: Read, Motions: Read, CellTerms: ReadWrite, Segments: Read, SegmentOf: Read,
    }
    /// The lattice cells' volume term, 2 of 2: gathered from the cells and added to the
    /// accelerations.
    VolumeForces = "volume_forces" + "slots" + "mass" + "cells" {
        Params: Uniform, Particles: Read, CellTerms: Read, Forces: ReadWrite, Status: Read,
        Segments: Read, SegmentOf: Read,
    }
    /// User forces added to the accelerations.
    ExternalForces = "external_forces" + "mass" { Params: Uniform, External: Read, Particles: Read, Forces: ReadWrite }
    /// The explicit integrators, walls, watchdog and grid entry (forces: start positions of
    /// the surface particles).
    Integrate = "integrate" + "walls" + "grid" + "grid_enter" {
        Params: Uniform, Particles: ReadWrite, Motions: ReadWrite, Forces: ReadWrite, Status: ReadWrite,
        Starts: ReadWrite, Ranks: ReadWrite,
    }
    /// Velocity Verlet's second half-kick.
    Kick = "kick" { Params: Uniform, Particles: Read, Motions: ReadWrite, Forces: Read, Status: Read }
    /// XPBD, 1 of 4.
    XpbdPredict = "xpbd_predict" {
        Params: Uniform, Particles: ReadWrite, Motions: ReadWrite, Forces: Read, Prev: ReadWrite, Lambda: ReadWrite,
    }
    /// XPBD, 2 of 4: the links, one bind group per colour (the link colours' 24 used).
    XpbdProject = "xpbd_project" + "slots" + "mass" {
        Params: Uniform, XpbdSweeps: Uniform, Particles: ReadWrite, Prev: Read, Lambda: ReadWrite,
        Segments: Read, SegmentOf: Read,
    }
    /// XPBD, 3 of 4: the cells' volume constraints, one bind group per colour (the cell
    /// colours' 8 used).
    XpbdVolume = "xpbd_volume" + "slots" + "mass" + "cells" {
        Params: Uniform, XpbdSweeps: Uniform, Particles: ReadWrite, Prev: Read, Lambda: ReadWrite,
        Segments: Read, SegmentOf: Read,
    }
    /// XPBD, after each sweep: the room's walls clamp the positions.
    XpbdWalls = "xpbd_walls" { Params: Uniform, Particles: ReadWrite }
    /// XPBD, 4 of 4.
    XpbdFinish = "xpbd_finish" { Params: Uniform, Particles: Read, Motions: ReadWrite, Prev: Read }
    /// Implicit Euler: the right-hand side, r = b, p = z = D⁻¹·r (Jacobi), Δv = 0.
    ImplicitRhs = "implicit_rhs" + "slots" + "jacobi" + "mass" + "cells" {
        Params: Uniform, Particles: Read, Motions: Read, Forces: Read, Dv: ReadWrite, R: ReadWrite, P: ReadWrite,
        Dots: ReadWrite,
        Segments: Read, SegmentOf: Read,
    }
    /// Implicit Euler: each cell's Σ_r ∇_r J·p_r, once.
    CgCellSums = "cg_cell_sums" + "slots" + "cells" {
        Params: Uniform, Particles: Read, CellTerms: Read, P: Read, CellSums: ReadWrite, Segments: Read, SegmentOf: Read,
    }
    /// Implicit Euler: Ap.
    CgApply = "cg_apply" + "slots" + "mass" + "cells" + "jacobi" {
        Params: Uniform, Particles: Read, P: Read, Ap: ReadWrite, Dots: ReadWrite, Segments: Read, SegmentOf: Read,
        CellTerms: Read, CellSums: Read,
    }
    /// Implicit Euler: one workgroup sums the dot products; one bind group per stage.
    CgReduce = "cg_reduce" { Params: Uniform, CgReductions: Uniform, Dots: Read, Cg: ReadWrite }
    /// Implicit Euler: Δv and r.
    CgUpdate = "cg_update" + "jacobi" + "mass" {
        Params: Uniform, Particles: Read, Cg: Read, P: Read, Ap: Read, Dv: ReadWrite, R: ReadWrite,
        Dots: ReadWrite,
    }
    /// Implicit Euler: the next direction.
    CgDirection = "cg_direction" + "jacobi" + "mass" { Params: Uniform, Particles: Read, Cg: Read, R: Read, P: ReadWrite }
    /// Implicit Euler: v += Δv, x += dt·v.
    ImplicitFinish = "implicit_finish" { Params: Uniform, Particles: ReadWrite, Motions: ReadWrite, Dv: Read }
    /// Walls, watchdog and grid entry for the solvers with their own kernels.
    CollideWalls = "collide_walls" + "walls" + "grid" + "grid_enter" {
        Params: Uniform, Particles: ReadWrite, Motions: ReadWrite, Forces: Read, Status: ReadWrite,
        Starts: ReadWrite, Ranks: ReadWrite,
    }
    /// Contact grid, 1 of 4.
    GridScanBlocks = "grid_scan_blocks" + "grid" { Params: Uniform, Starts: ReadWrite, BlockSums: ReadWrite }
    /// Contact grid, 2 of 4 (also writes the next passes' indirect dispatches).
    GridScanSums = "grid_scan_sums" + "grid" {
        Params: Uniform, BlockSums: ReadWrite, Starts: ReadWrite, ContactStats: ReadWrite,
        RespondDispatch: ReadWrite, PassDispatch: ReadWrite,
    }
    /// Contact grid, 3 of 4.
    GridScanAdd = "grid_scan_add" + "grid" { Params: Uniform, Starts: ReadWrite, BlockSums: Read }
    /// Contact grid, 4 of 4.
    GridScatter = "grid_scatter" + "grid" {
        Params: Uniform, Particles: Read, Starts: Read, Ranks: Read, Sorted: ReadWrite,
    }
    /// Contacts, phase 1: who may touch (a listed particle's cells kept in its rank record).
    CollideParticles = "collide_particles" + "slots" + "grid" + "walls" + "contacts" {
        Params: Uniform, Particles: Read, Motions: Read, Forces: ReadWrite, Starts: Read, Sorted: Read,
        Corrections: ReadWrite, Status: ReadWrite, ContactStats: ReadWrite, Ranks: ReadWrite,
        Responders: ReadWrite, RespondDispatch: ReadWrite,
        Segments: Read, SegmentOf: Read,
    }
    /// Contacts, phase 2: the listed answer; phase 1's bindings but the dispatch it does not
    /// write.
    CollideRespond = "collide_respond" + "slots" + "grid" + "walls" + "contacts" + "mass" {
        Params: Uniform, Particles: Read, Motions: Read, Forces: ReadWrite, Starts: Read, Sorted: Read,
        Corrections: ReadWrite, Status: ReadWrite, ContactStats: ReadWrite, Ranks: Read, Responders: Read,
        Segments: Read, SegmentOf: Read,
    }
    /// Contacts applied (and the grid counters zeroed for the next step).
    ApplyContacts = "apply_contacts" {
        Params: Uniform, Particles: ReadWrite, Motions: ReadWrite, Forces: Read, Corrections: Read,
        Starts: ReadWrite, Sorted: Read,
    }
    /// Breaks the links crossing the blade.
    CutLinks = "cut_links" + "slots" {
        Params: Uniform, Cut: Uniform, Particles: ReadWrite, Motions: Read, CutStats: ReadWrite,
        Segments: Read, SegmentOf: Read,
    }
    /// Labelling: every active particle its own piece (the force records seen as words).
    InitLabels = "init_labels" { Params: Uniform, Particles: Read, Forces: ReadWrite }
    /// Labelling: one round of smallest-label propagation.
    LabelPieces = "label_pieces" + "slots" { Params: Uniform, Particles: Read, Forces: ReadWrite, CutStats: ReadWrite, Segments: Read, SegmentOf: Read }
    /// Picking: each thread's nearest hit.
    PickNearest = "pick_nearest" { Params: Uniform, Pick: Uniform, Particles: Read, PickCandidates: ReadWrite }
}

/// A compute pipeline with its bind group layout.
#[derive(Debug)]
pub(crate) struct ComputeKernel {
    id: Kernel,
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
}

impl ComputeKernel {
    /// Builds the kernel. With `checked == false` the module is built without wgpu's injected
    /// bounds checks; every kernel file states why its indices are in range by construction.
    pub(crate) fn new(device: &wgpu::Device, id: Kernel, checked: bool) -> Self {
        let kernel = id.source();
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
        let entries: Vec<wgpu::BindGroupLayoutEntry> = (0u32..)
            .zip(id.bindings())
            .map(|(n, &(_, access))| access.layout_entry(n, wgpu::ShaderStages::COMPUTE))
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
        Self { id, pipeline, layout }
    }

    /// The bind groups of the kernel's table over `buffers`: one, or one per colour or stage
    /// when a binding names one buffer per dispatch.
    fn bind(&self, device: &wgpu::Device, buffers: &StateBuffers) -> Vec<wgpu::BindGroup> {
        let bindings = self.id.bindings();
        let instances = bindings.iter().map(|&(buffer, _)| buffers.instances(buffer)).max().unwrap_or(1);
        (0..instances)
            .map(|instance| {
                let entries: Vec<wgpu::BindGroupEntry> = bindings
                    .iter()
                    .enumerate()
                    .map(|(n, &(buffer, _))| wgpu::BindGroupEntry {
                        binding: n as u32,
                        resource: buffers.buffer(buffer, instance).as_entire_binding(),
                    })
                    .collect();
                device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some(self.id.name()),
                    layout: &self.layout,
                    entries: &entries,
                })
            })
            .collect()
    }

    /// Records one dispatch: of at least `threads` threads (a 2D grid of workgroups past
    /// `MAX_GROUPS_PER_DIM`), or indirect.
    fn record(&self, pass: &mut wgpu::ComputePass<'_>, bind_group: &wgpu::BindGroup, dispatch: Dispatch<'_>) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, bind_group, &[]);
        match dispatch {
            Dispatch::Threads(threads) => {
                let groups = threads.div_ceil(WORKGROUP).max(1);
                let (x, y) = if groups <= MAX_GROUPS_PER_DIM {
                    (groups, 1)
                } else {
                    (MAX_GROUPS_PER_DIM, groups.div_ceil(MAX_GROUPS_PER_DIM))
                };
                pass.dispatch_workgroups(x, y, 1);
            }
            Dispatch::Indirect(buffer, offset) => pass.dispatch_workgroups_indirect(buffer, offset),
        }
    }
}

/// Every kernel's pipeline, in the order of [`Kernel::ALL`].
#[derive(Debug)]
pub(crate) struct Kernels(Vec<ComputeKernel>);

impl Kernels {
    pub(crate) fn new(device: &wgpu::Device, checked: bool) -> Self {
        Self(Kernel::ALL.iter().map(|&k| ComputeKernel::new(device, k, checked)).collect())
    }

    /// Records one dispatch of kernel `k` over its bind group `instance`.
    pub(crate) fn record(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        groups: &BindGroups,
        k: Kernel,
        instance: usize,
        dispatch: Dispatch<'_>,
    ) {
        self.0[k as usize].record(pass, groups.get(k, instance), dispatch);
    }
}

/// Every kernel's bind groups over the state buffers, made from the kernel tables.
#[derive(Debug)]
pub(crate) struct BindGroups(Vec<Vec<wgpu::BindGroup>>);

impl BindGroups {
    pub(crate) fn new(device: &wgpu::Device, kernels: &Kernels, buffers: &StateBuffers) -> Self {
        Self(kernels.0.iter().map(|k| k.bind(device, buffers)).collect())
    }

    /// Kernel `k`'s bind group `instance` (the colour or stage; 0 for the others).
    pub(crate) fn get(&self, k: Kernel, instance: usize) -> &wgpu::BindGroup {
        &self.0[k as usize][instance]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shaders::tests::{bound_globals, parse};

    #[test]
    fn every_kernel_parses_and_validates() {
        for &k in Kernel::ALL {
            let source = k.source();
            let module = parse(source.source);
            naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::empty())
                .validate(&module)
                .unwrap_or_else(|e| panic!("{}: {}", source.name, e.emit_to_string(source.source)));
            assert!(
                module.entry_points.iter().any(|e| e.name == source.name),
                "{}.wgsl has no entry point named after its file",
                source.name
            );
        }
    }

    /// The names a buffer's binding has in the kernels: its own, or the view a kernel takes of
    /// it.
    fn wgsl_names(buffer: BufferId) -> &'static [&'static str] {
        use BufferId::*;
        match buffer {
            Params => &["params"],
            Particles => &["particles"],
            Motions => &["motions"],
            // The labelling sees the force records as words.
            Forces => &["forces", "labels"],
            Status => &["status"],
            Cut => &["cut"],
            CutStats | ContactStats => &["stats"],
            Pick => &["pick"],
            PickCandidates => &["candidates"],
            Prev => &["prev"],
            Lambda => &["lambda"],
            XpbdSweeps => &["sweep"],
            Dv => &["dv"],
            R => &["r"],
            P => &["p"],
            Ap => &["ap"],
            Dots => &["dots"],
            Cg => &["cg"],
            CgReductions => &["reduction"],
            // The contact phases keep each slot's cells in the ranks.
            Ranks => &["ranks", "cells_of"],
            Starts => &["starts"],
            BlockSums => &["block_sums"],
            Sorted => &["sorted"],
            Corrections => &["corrections"],
            Responders => &["responders"],
            RespondDispatch => &["respond"],
            PassDispatch => &["passes"],
            External => &["user_forces"],
            CellTerms => &["cells"],
            CellSums => &["sums"],
            Segments => &["segments"],
            SegmentOf => &["segment_of"],
        }
    }

    /// Every table entry against the module's globals: the same bindings (group 0, no index
    /// missing or extra), uniform vs storage, read vs read_write, and a buffer whose name fits
    /// the variable (so two bindings of the same kind cannot be swapped unnoticed).
    #[test]
    fn binding_tables_match_the_wgsl() {
        for &k in Kernel::ALL {
            let module = parse(k.source().source);
            let globals = bound_globals(&module, k.name());
            let table = k.bindings();
            let wgsl: Vec<u32> = globals.iter().map(|g| g.0).collect();
            assert_eq!(
                wgsl,
                (0..table.len() as u32).collect::<Vec<_>>(),
                "{}: bindings in WGSL vs the table",
                k.name()
            );
            for (&(binding, name, access), &(buffer, declared)) in globals.iter().zip(table) {
                assert_eq!(access, declared, "{} binding {binding} ({name}): WGSL vs the table", k.name());
                assert!(
                    wgsl_names(buffer).contains(&name),
                    "{} binding {binding}: the table binds {buffer:?} to `{name}`",
                    k.name()
                );
            }
        }
    }

    /// The volume term's scratch, as the memory count and the buffer's size take it.
    #[test]
    fn a_cell_term_takes_the_bytes_the_memory_count_says() {
        let (_, size) = crate::shaders::tests::wgsl_layout_in(Kernel::CellTerms.source().source, "CellTerm");
        assert_eq!(size as u64, crate::gpu::buffers::CELL_TERM_BYTES);
    }

    #[test]
    fn kernel_names_are_distinct() {
        for (n, a) in Kernel::ALL.iter().enumerate() {
            assert_eq!(*a as usize, n, "ALL is in declaration order");
            assert!(Kernel::ALL[n + 1..].iter().all(|b| a.name() != b.name()), "{} twice", a.name());
        }
    }
}
