//! The GPU's kernels for each pass of `crate::passes`, and `n` steps recorded into one
//! compute pass.

use super::buffers::StateBuffers;
use super::kernels::{BindGroups, Kernel, Kernels};
use crate::passes::{Pass, Scheme, forces, passes};

/// XPBD's link colours (`XPBD_LINK_COLOURS` in `shaders/common/params.wgsl`): the sweep uniforms
/// 0..24, dispatched by `xpbd_project`.
pub(crate) const XPBD_LINK_COLOURS: usize = 24;
/// XPBD's cell colours: the sweep uniforms 24..32, dispatched by `xpbd_volume` (its cell colour
/// is the uniform's colour − 24).
pub(crate) const XPBD_CELL_COLOURS: usize = 8;

/// Buckets per block of the contact grid's scan (`SCAN_BLOCK` in `shaders/common/grid.wgsl`).
pub(crate) const SCAN_BLOCK: u32 = 64;

/// What a step's dispatches depend on besides the pass: the scheme, the contact grid's table
/// size when particles collide, the number of user forces and whether any body has a volume
/// term.
#[derive(Debug, Clone, Copy)]
pub(crate) struct StepShape {
    pub(crate) scheme: Scheme,
    pub(crate) contacts: Option<u32>,
    pub(crate) external_forces: u32,
    /// A body has a volume term (`KernelParams.volume_on`): `volume_forces` runs (XPBD:
    /// `xpbd_volume`).
    pub(crate) volume: bool,
}

/// Records `steps` steps, each the passes of `crate::passes` for the shape's scheme; with
/// `refresh_first`, the force passes first bring the accelerations up to date with a state the
/// host changed. wgpu orders the dispatches of a pass and makes each one's writes visible to
/// the next.
pub(crate) fn record_steps(
    encoder: &mut wgpu::CommandEncoder,
    kernels: &Kernels,
    groups: &BindGroups,
    buffers: &StateBuffers,
    shape: StepShape,
    steps: u32,
    refresh_first: bool,
) {
    let mut pass =
        encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("steps"), timestamp_writes: None });
    let mut record = |step: Pass| {
        dispatches(step, shape, buffers, |k, instance, dispatch| {
            kernels.record(&mut pass, groups, k, instance, dispatch)
        })
    };
    if refresh_first {
        forces(shape.scheme).iter().copied().for_each(&mut record);
    }
    let step = passes(shape.scheme, shape.contacts.is_some());
    for _ in 0..steps {
        step.clone().for_each(&mut record);
    }
}

/// How many threads a pass runs: a count, or the indirect arguments at an offset of a buffer
/// that an earlier pass of the step wrote.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Dispatch<'a> {
    Threads(u32),
    Indirect(&'a wgpu::Buffer, u64),
}

/// Calls `f` with each dispatch of `pass` in order: the kernel, its bind group (the colour or
/// stage) and how many threads. The step records them; the profile times them one by one.
pub(crate) fn dispatches<'a>(
    pass: Pass,
    shape: StepShape,
    buffers: &'a StateBuffers,
    mut f: impl FnMut(Kernel, usize, Dispatch<'a>),
) {
    let threads = Dispatch::Threads(buffers.particle_count);
    // One workgroup of 256 threads (`REDUCE`, `THREADS`): `Dispatch::Threads` counts in 64s.
    let one_workgroup = Dispatch::Threads(1);
    let iterations = shape.scheme.iterations();
    match pass {
        Pass::AdvanceClock => f(Kernel::AdvanceClock, 0, Dispatch::Threads(1)),
        // Walls, watchdog and grid entry included.
        Pass::Integrate => f(Kernel::Integrate, 0, threads),
        Pass::XpbdPredict => f(Kernel::XpbdPredict, 0, threads),
        Pass::XpbdProject => {
            for _ in 0..iterations {
                for colour in 0..XPBD_LINK_COLOURS {
                    f(Kernel::XpbdProject, colour, threads);
                }
                // The cells' volume constraints after the links, in every sweep.
                if shape.volume {
                    for colour in XPBD_LINK_COLOURS..XPBD_LINK_COLOURS + XPBD_CELL_COLOURS {
                        f(Kernel::XpbdVolume, colour, threads);
                    }
                }
                // The walls as constraints, in every sweep.
                f(Kernel::XpbdWalls, 0, threads);
            }
        }
        Pass::XpbdFinish => f(Kernel::XpbdFinish, 0, threads),
        Pass::ImplicitRhs => {
            f(Kernel::ImplicitRhs, 0, threads);
            f(Kernel::CgReduce, 0, one_workgroup);
        }
        Pass::ConjugateGradient => {
            for _ in 0..iterations {
                // The cells' sums once, then each row gathers them.
                if shape.volume {
                    debug_assert!(
                        buffers.cell_sums.size() >= buffers.particle_count as u64 * super::buffers::CELL_SUM_BYTES
                    );
                    f(Kernel::CgCellSums, 0, threads);
                }
                f(Kernel::CgApply, 0, threads);
                f(Kernel::CgReduce, 1, one_workgroup);
                f(Kernel::CgUpdate, 0, threads);
                f(Kernel::CgReduce, 2, one_workgroup);
                f(Kernel::CgDirection, 0, threads);
            }
        }
        Pass::ImplicitFinish => f(Kernel::ImplicitFinish, 0, threads),
        Pass::CollideWalls => f(Kernel::CollideWalls, 0, threads),
        Pass::BuildGrid => {
            let table = shape.contacts.expect("the contact passes run with contacts on");
            f(Kernel::GridScanBlocks, 0, Dispatch::Threads(table / SCAN_BLOCK));
            // Also writes the indirect dispatches of the next passes.
            f(Kernel::GridScanSums, 0, one_workgroup);
            f(Kernel::GridScanAdd, 0, Dispatch::Threads(table));
            f(Kernel::GridScatter, 0, threads);
        }
        Pass::CollideParticles => {
            // One thread per sorted particle, then one per particle it listed.
            f(Kernel::CollideParticles, 0, Dispatch::Indirect(&buffers.pass_dispatch, 0));
            f(Kernel::CollideRespond, 0, Dispatch::Indirect(&buffers.respond_dispatch, 0));
        }
        // Also one thread per bucket, which zeroes the counters.
        Pass::ApplyContacts => f(Kernel::ApplyContacts, 0, Dispatch::Indirect(&buffers.pass_dispatch, 16)),
        Pass::SpringForces => f(Kernel::SpringForces, 0, threads),
        Pass::VolumeForces => {
            if shape.volume {
                // `cell_terms` writes one term per particle: the buffer must hold them.
                debug_assert!(
                    buffers.cell_terms.size() >= buffers.particle_count as u64 * super::buffers::CELL_TERM_BYTES
                );
                // Each cell once, then each particle gathers from its cells.
                f(Kernel::CellTerms, 0, threads);
                f(Kernel::VolumeForces, 0, threads);
            }
        }
        Pass::ExternalForces => {
            if shape.external_forces > 0 {
                f(Kernel::ExternalForces, 0, Dispatch::Threads(shape.external_forces));
            }
        }
        Pass::Kick => f(Kernel::Kick, 0, threads),
    }
}

/// Labelling rounds recorded per submission; the host reads the changed flag after each batch.
pub(crate) const LABEL_ROUNDS_PER_SUBMIT: u32 = 8;

/// Records `rounds` labelling rounds, after `init_labels` when `init`.
pub(crate) fn record_labelling(
    encoder: &mut wgpu::CommandEncoder,
    kernels: &Kernels,
    groups: &BindGroups,
    particles: u32,
    init: bool,
    rounds: u32,
) {
    let mut pass =
        encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("labels"), timestamp_writes: None });
    if init {
        kernels.record(&mut pass, groups, Kernel::InitLabels, 0, Dispatch::Threads(particles));
    }
    for _ in 0..rounds {
        kernels.record(&mut pass, groups, Kernel::LabelPieces, 0, Dispatch::Threads(particles));
    }
}
