//! The order of passes in a step, and `n` steps recorded into one compute pass.

use super::kernels::{ComputeKernel, Kernels};

/// Buckets per block of the contact grid's scan (`SCAN_BLOCK` in `shaders/common/grid.wgsl`).
pub(crate) const SCAN_BLOCK: u32 = 64;

/// Bind groups of every kernel over the state buffers.
#[derive(Debug)]
pub(crate) struct BindGroups {
    pub(crate) advance_clock: wgpu::BindGroup,
    pub(crate) spring_forces: wgpu::BindGroup,
    pub(crate) external_forces: wgpu::BindGroup,
    pub(crate) integrate: wgpu::BindGroup,
    pub(crate) kick: wgpu::BindGroup,
    pub(crate) xpbd_predict: wgpu::BindGroup,
    /// One per colour.
    pub(crate) xpbd_project: Vec<wgpu::BindGroup>,
    pub(crate) xpbd_finish: wgpu::BindGroup,
    pub(crate) implicit_rhs: wgpu::BindGroup,
    pub(crate) cg_apply: wgpu::BindGroup,
    /// One per stage.
    pub(crate) cg_reduce: Vec<wgpu::BindGroup>,
    pub(crate) cg_update: wgpu::BindGroup,
    pub(crate) cg_direction: wgpu::BindGroup,
    pub(crate) implicit_finish: wgpu::BindGroup,
    pub(crate) collide_walls: wgpu::BindGroup,
    pub(crate) grid_scan_blocks: wgpu::BindGroup,
    pub(crate) grid_scan_sums: wgpu::BindGroup,
    pub(crate) grid_scan_add: wgpu::BindGroup,
    pub(crate) grid_scatter: wgpu::BindGroup,
    pub(crate) collide_particles: wgpu::BindGroup,
    pub(crate) collide_respond: wgpu::BindGroup,
    /// `collide_respond`'s indirect dispatch, written by `collide_particles`.
    pub(crate) respond_dispatch: wgpu::Buffer,
    /// Those of `collide_particles` and `apply_contacts`, written by `grid_scan_sums`.
    pub(crate) pass_dispatch: wgpu::Buffer,
    pub(crate) apply_contacts: wgpu::BindGroup,
    pub(crate) cut_links: wgpu::BindGroup,
    pub(crate) init_labels: wgpu::BindGroup,
    pub(crate) label_pieces: wgpu::BindGroup,
    pub(crate) pick_nearest: wgpu::BindGroup,
}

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
    particles: u32,
    external_forces: u32,
    steps: u32,
    refresh_first: bool,
    scheme: Scheme,
    contacts: Option<u32>,
) {
    let mut pass =
        encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("steps"), timestamp_writes: None });
    let forces = |pass: &mut wgpu::ComputePass<'_>| {
        kernels.spring_forces.record(pass, &groups.spring_forces, particles);
        if external_forces > 0 {
            kernels.external_forces.record(pass, &groups.external_forces, external_forces);
        }
    };
    if refresh_first {
        forces(&mut pass);
    }
    for _ in 0..steps {
        kernels.advance_clock.record(&mut pass, &groups.advance_clock, 1);
        match scheme {
            Scheme::Xpbd { iterations } => {
                kernels.xpbd_predict.record(&mut pass, &groups.xpbd_predict, particles);
                for _ in 0..iterations {
                    for colour in &groups.xpbd_project {
                        kernels.xpbd_project.record(&mut pass, colour, particles);
                    }
                }
                kernels.xpbd_finish.record(&mut pass, &groups.xpbd_finish, particles);
            }
            Scheme::Implicit { iterations } => {
                let reduce = |pass: &mut wgpu::ComputePass<'_>, stage: usize| {
                    // One workgroup of 256 threads (`REDUCE`): `record` counts threads in 64s.
                    kernels.cg_reduce.record(pass, &groups.cg_reduce[stage], 1);
                };
                kernels.implicit_rhs.record(&mut pass, &groups.implicit_rhs, particles);
                reduce(&mut pass, 0);
                for _ in 0..iterations {
                    kernels.cg_apply.record(&mut pass, &groups.cg_apply, particles);
                    reduce(&mut pass, 1);
                    kernels.cg_update.record(&mut pass, &groups.cg_update, particles);
                    reduce(&mut pass, 2);
                    kernels.cg_direction.record(&mut pass, &groups.cg_direction, particles);
                }
                kernels.implicit_finish.record(&mut pass, &groups.implicit_finish, particles);
            }
            // Walls and watchdog included.
            Scheme::Explicit { .. } => kernels.integrate.record(&mut pass, &groups.integrate, particles),
        }
        if !matches!(scheme, Scheme::Explicit { .. }) {
            kernels.collide_walls.record(&mut pass, &groups.collide_walls, particles);
        }
        if let Some(table) = contacts {
            for (kernel, group, dispatch) in contact_passes(kernels, groups, particles, table) {
                kernel.record_dispatch(&mut pass, group, dispatch);
            }
        }
        forces(&mut pass);
        if let Scheme::Explicit { kick: true } = scheme {
            kernels.kick.record(&mut pass, &groups.kick, particles);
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

/// The contact passes of a step in order, each with its bind group and dispatch (the profile
/// times the same list): build the grid, find who may touch, answer those, apply.
pub(crate) fn contact_passes<'a>(
    kernels: &'a Kernels,
    groups: &'a BindGroups,
    particles: u32,
    table: u32,
) -> [(&'a ComputeKernel, &'a wgpu::BindGroup, Dispatch<'a>); 7] {
    let (k, g) = (kernels, groups);
    let respond = Dispatch::Indirect(&g.respond_dispatch, 0);
    [
        (&k.grid_scan_blocks, &g.grid_scan_blocks, Dispatch::Threads(table / SCAN_BLOCK)),
        // One workgroup of 256 threads: `record` counts threads in 64s.
        (&k.grid_scan_sums, &g.grid_scan_sums, Dispatch::Threads(1)),
        (&k.grid_scan_add, &g.grid_scan_add, Dispatch::Threads(table)),
        (&k.grid_scatter, &g.grid_scatter, Dispatch::Threads(particles)),
        // One thread per sorted particle.
        (&k.collide_particles, &g.collide_particles, Dispatch::Indirect(&g.pass_dispatch, 0)),
        (&k.collide_respond, &g.collide_respond, respond),
        // Also one thread per bucket, which zeroes the counters.
        (&k.apply_contacts, &g.apply_contacts, Dispatch::Indirect(&g.pass_dispatch, 16)),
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
        kernels.init_labels.record(&mut pass, &groups.init_labels, particles);
    }
    for _ in 0..rounds {
        kernels.label_pieces.record(&mut pass, &groups.label_pieces, particles);
    }
}
