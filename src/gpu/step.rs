//! The order of passes in a step, and `n` steps recorded into one compute pass.

use super::kernels::Kernels;

/// Bind groups of every kernel over the state buffers.
#[derive(Debug)]
pub(crate) struct BindGroups {
    pub(crate) advance_clock: wgpu::BindGroup,
    pub(crate) spring_forces: wgpu::BindGroup,
    pub(crate) external_forces: wgpu::BindGroup,
    pub(crate) integrate: wgpu::BindGroup,
    pub(crate) collide_walls: wgpu::BindGroup,
}

/// Records `steps` steps: count the step, accelerations, user forces (only when there are
/// any), integrate, walls and watchdog. wgpu orders the dispatches of a pass and makes each
/// one's writes visible to the next.
pub(crate) fn record_steps(
    encoder: &mut wgpu::CommandEncoder,
    kernels: &Kernels,
    groups: &BindGroups,
    particles: u32,
    external_forces: u32,
    steps: u32,
) {
    let mut pass =
        encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("steps"), timestamp_writes: None });
    for _ in 0..steps {
        kernels.advance_clock.record(&mut pass, &groups.advance_clock, 1);
        kernels.spring_forces.record(&mut pass, &groups.spring_forces, particles);
        if external_forces > 0 {
            kernels.external_forces.record(&mut pass, &groups.external_forces, external_forces);
        }
        kernels.integrate.record(&mut pass, &groups.integrate, particles);
        kernels.collide_walls.record(&mut pass, &groups.collide_walls, particles);
    }
}
