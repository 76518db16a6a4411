//! The order of passes in a step, and `n` steps recorded into one compute pass.

use super::buffers::StateBuffers;
use super::kernels::{BindGroups, Kernel, Kernels};

/// Buckets per block of the contact grid's scan (`SCAN_BLOCK` in `shaders/common/grid.wgsl`).
pub(crate) const SCAN_BLOCK: u32 = 64;

/// Records `steps` steps: count the step, integrate, walls and watchdog (one kernel for the
/// explicit integrators), the particle contacts when `contacts` gives the grid's table size
/// (build the grid, gather each particle's contacts, apply them), then the accelerations
/// (springs and body forces, then user forces when there are any) and reach of the new state,
/// which the next step integrates with and a cut culls with, and for velocity Verlet
/// (`kick`) the second half-kick. With `refresh_first`, the accelerations are first brought up
/// to date with a state the host changed. wgpu orders the dispatches of a pass and makes each
/// one's writes visible to the next.
#[allow(clippy::too_many_arguments)]
pub(crate) fn record_steps(
    encoder: &mut wgpu::CommandEncoder,
    kernels: &Kernels,
    groups: &BindGroups,
    buffers: &StateBuffers,
    external_forces: u32,
    steps: u32,
    refresh_first: bool,
    scheme: Scheme,
    contacts: Option<u32>,
) {
    let particles = buffers.particle_count;
    let mut pass =
        encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("steps"), timestamp_writes: None });
    let record = |pass: &mut wgpu::ComputePass<'_>, k: Kernel, instance: usize, dispatch: Dispatch<'_>| {
        kernels.record(pass, groups, k, instance, dispatch)
    };
    let threads = Dispatch::Threads(particles);
    let forces = |pass: &mut wgpu::ComputePass<'_>| {
        record(pass, Kernel::SpringForces, 0, threads);
        if external_forces > 0 {
            record(pass, Kernel::ExternalForces, 0, Dispatch::Threads(external_forces));
        }
    };
    if refresh_first {
        forces(&mut pass);
    }
    for _ in 0..steps {
        record(&mut pass, Kernel::AdvanceClock, 0, Dispatch::Threads(1));
        match scheme {
            Scheme::Xpbd { iterations } => {
                record(&mut pass, Kernel::XpbdPredict, 0, threads);
                for _ in 0..iterations {
                    for colour in 0..buffers.xpbd_sweeps.len() {
                        record(&mut pass, Kernel::XpbdProject, colour, threads);
                    }
                }
                record(&mut pass, Kernel::XpbdFinish, 0, threads);
            }
            Scheme::Implicit { iterations } => {
                // One workgroup of 256 threads (`REDUCE`): `record` counts threads in 64s.
                let reduce = Dispatch::Threads(1);
                record(&mut pass, Kernel::ImplicitRhs, 0, threads);
                record(&mut pass, Kernel::CgReduce, 0, reduce);
                for _ in 0..iterations {
                    record(&mut pass, Kernel::CgApply, 0, threads);
                    record(&mut pass, Kernel::CgReduce, 1, reduce);
                    record(&mut pass, Kernel::CgUpdate, 0, threads);
                    record(&mut pass, Kernel::CgReduce, 2, reduce);
                    record(&mut pass, Kernel::CgDirection, 0, threads);
                }
                record(&mut pass, Kernel::ImplicitFinish, 0, threads);
            }
            // Walls and watchdog included.
            Scheme::Explicit { .. } => record(&mut pass, Kernel::Integrate, 0, threads),
        }
        if !matches!(scheme, Scheme::Explicit { .. }) {
            record(&mut pass, Kernel::CollideWalls, 0, threads);
        }
        if let Some(table) = contacts {
            for (k, dispatch) in contact_passes(buffers, table) {
                record(&mut pass, k, 0, dispatch);
            }
        }
        forces(&mut pass);
        if let Scheme::Explicit { kick: true } = scheme {
            record(&mut pass, Kernel::Kick, 0, threads);
        }
    }
}

/// How many threads a pass runs: a count, or the indirect arguments at an offset of a buffer
/// that an earlier pass of the step wrote.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Dispatch<'a> {
    Threads(u32),
    Indirect(&'a wgpu::Buffer, u64),
}

/// The contact passes of a step in order, each with its dispatch (the profile times the same
/// list): build the grid, find who may touch, answer those, apply.
pub(crate) fn contact_passes(buffers: &StateBuffers, table: u32) -> [(Kernel, Dispatch<'_>); 7] {
    let passes = &buffers.pass_dispatch;
    [
        (Kernel::GridScanBlocks, Dispatch::Threads(table / SCAN_BLOCK)),
        // One workgroup of 256 threads: `record` counts threads in 64s.
        (Kernel::GridScanSums, Dispatch::Threads(1)),
        (Kernel::GridScanAdd, Dispatch::Threads(table)),
        (Kernel::GridScatter, Dispatch::Threads(buffers.particle_count)),
        // One thread per sorted particle.
        (Kernel::CollideParticles, Dispatch::Indirect(passes, 0)),
        (Kernel::CollideRespond, Dispatch::Indirect(&buffers.respond_dispatch, 0)),
        // Also one thread per bucket, which zeroes the counters.
        (Kernel::ApplyContacts, Dispatch::Indirect(passes, 16)),
    ]
}

/// How a step moves the particles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Scheme {
    /// `integrate.wgsl`, then for velocity Verlet (`kick`) the second half-kick.
    Explicit { kick: bool },
    /// Predict, `iterations` sweeps of the 24 link colours, velocities from the motion.
    Xpbd { iterations: u32 },
    /// The linearised backward-Euler system by at most `iterations` CG iterations.
    Implicit { iterations: u32 },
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
