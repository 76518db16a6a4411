//! The wgpu compute engine: struct-of-arrays buffers, one pipeline per WGSL kernel, `n` steps
//! per submit and no readback unless asked.

pub(crate) mod buffers;
pub mod context;
pub(crate) mod kernels;
pub(crate) mod step;

use glam::Vec3;

use crate::error::Error;
use crate::params::{GpuExternalForce, GpuParams, GpuStatus};
use crate::state::State;
use buffers::{StateBuffers, read_back};
use context::GpuContext;
use kernels::Kernels;
use step::BindGroups;

/// Steps recorded per command buffer: long runs are split so one submission never holds the
/// GPU for too long (watchdogs on some drivers reset a device after a few seconds).
const STEPS_PER_SUBMIT: u64 = 512;

/// The GPU engine.
#[derive(Debug)]
pub(crate) struct GpuEngine {
    pub(crate) ctx: GpuContext,
    kernels: Kernels,
    buffers: StateBuffers,
    groups: BindGroups,
    params: GpuParams,
    external_count: u32,
}

impl GpuEngine {
    /// Uploads `state`; `checked` keeps wgpu's runtime bounds checks in the shaders.
    pub(crate) fn new(ctx: GpuContext, params: GpuParams, state: &State, checked: bool) -> Result<Self, Error> {
        let device = &ctx.device;
        let invalid = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let buffers = StateBuffers::new(device, &params, state)?;
        let kernels = Kernels::new(device, checked);
        let groups = bind_groups(device, &kernels, &buffers);
        let oom = pollster::block_on(oom.pop());
        let invalid = pollster::block_on(invalid.pop());
        if let Some(e) = oom {
            return Err(Error::TooLarge {
                particles: state.len() as u64,
                message: format!("the device is out of memory: {e}"),
            });
        }
        if let Some(e) = invalid {
            return Err(Error::Gpu(format!("creating the engine: {e}")));
        }
        Ok(Self { ctx, kernels, buffers, groups, params, external_count: 0 })
    }

    /// Runs `n` steps, then reads the 16-byte watchdog status (the only readback).
    pub(crate) fn step(&mut self, n: u64) -> Result<GpuStatus, Error> {
        let mut left = n;
        while left > 0 {
            let steps = left.min(STEPS_PER_SUBMIT);
            let mut encoder =
                self.ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("step") });
            step::record_steps(
                &mut encoder,
                &self.kernels,
                &self.groups,
                self.buffers.particles,
                self.external_count,
                steps as u32,
            );
            self.ctx.queue.submit([encoder.finish()]);
            left -= steps;
        }
        Ok(read_back::<GpuStatus>(&self.ctx.device, &self.ctx.queue, &self.buffers.status)?[0])
    }

    pub(crate) fn positions(&self) -> Result<Vec<Vec3>, Error> {
        let p: Vec<[f32; 4]> = read_back(&self.ctx.device, &self.ctx.queue, &self.buffers.positions)?;
        Ok(p.iter().map(|q| Vec3::new(q[0], q[1], q[2])).collect())
    }

    pub(crate) fn velocities(&self) -> Result<Vec<Vec3>, Error> {
        let v: Vec<[f32; 4]> = read_back(&self.ctx.device, &self.ctx.queue, &self.buffers.velocities)?;
        Ok(v.iter().map(|q| Vec3::new(q[0], q[1], q[2])).collect())
    }

    pub(crate) fn upload_state(&self, state: &State) {
        let q = &self.ctx.queue;
        q.write_buffer(&self.buffers.positions, 0, bytemuck::cast_slice(&state.positions_vec4()));
        q.write_buffer(&self.buffers.velocities, 0, bytemuck::cast_slice(&state.velocities_vec4()));
        q.write_buffer(&self.buffers.masks, 0, bytemuck::cast_slice(&state.masks));
        q.write_buffer(&self.buffers.flags, 0, bytemuck::cast_slice(&state.flags));
    }

    pub(crate) fn set_params(&mut self, params: GpuParams) {
        self.params = params;
        self.ctx.queue.write_buffer(&self.buffers.params, 0, bytemuck::bytes_of(&self.params));
    }

    pub(crate) fn set_external_forces(&mut self, forces: &[GpuExternalForce]) {
        if self.buffers.set_external(&self.ctx.device, &self.ctx.queue, forces) {
            self.groups = bind_groups(&self.ctx.device, &self.kernels, &self.buffers);
        }
        self.external_count = forces.len() as u32;
        let mut params = self.params;
        params.mode[1] = self.external_count;
        self.set_params(params);
    }

    /// Bytes of GPU memory per particle for the state.
    pub(crate) fn bytes_per_particle(&self) -> u64 {
        buffers::BYTES_PER_PARTICLE
    }
}

fn bind_groups(device: &wgpu::Device, k: &Kernels, b: &StateBuffers) -> BindGroups {
    BindGroups {
        advance_clock: k.advance_clock.bind(device, &[&b.status]),
        spring_forces: k
            .spring_forces
            .bind(device, &[&b.params, &b.positions, &b.velocities, &b.masks, &b.flags, &b.accelerations]),
        external_forces: k
            .external_forces
            .bind(device, &[&b.params, &b.external, &b.positions, &b.flags, &b.accelerations]),
        integrate: k.integrate.bind(device, &[&b.params, &b.positions, &b.velocities, &b.accelerations, &b.flags]),
        collide_walls: k.collide_walls.bind(device, &[&b.params, &b.positions, &b.velocities, &b.flags, &b.status]),
    }
}
