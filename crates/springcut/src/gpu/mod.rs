//! The wgpu compute engine: struct-of-arrays buffers, one pipeline per WGSL kernel, `n` steps
//! per submit and no readback unless asked. Its measurements are in `diagnostics.rs`.

pub(crate) mod buffers;
pub mod context;
mod diagnostics;
pub(crate) mod kernels;
pub(crate) mod step;

use glam::Vec3;

use crate::blade::Region;
use crate::engine::{Engine, Freshness, GpuView, SleepClock, Stepped, recorded};
use crate::error::Error;
use crate::geometry::Ray;
use crate::lattice::Layout;
use crate::params::Integrator;
use crate::passes::Scheme;
use crate::report::Hit;
use crate::snapshot::EngineState;
use crate::state::{State, flags};
use crate::uniforms::{
    CutParams, CutStats, ExternalForce, ForceRecord, KernelParams, MotionRecord, ParticleRecord, PickParams, StepStatus,
};
use buffers::{StateBuffers, read_back};
use context::GpuContext;
use kernels::{BindGroups, Kernel, Kernels};

/// Steps recorded per command buffer: long runs are split so one submission never holds the
/// GPU for too long (watchdogs on some drivers reset a device after a few seconds).
const STEPS_PER_SUBMIT: u64 = 512;

/// The GPU engine.
#[derive(Debug)]
pub(crate) struct GpuEngine {
    ctx: GpuContext,
    kernels: Kernels,
    buffers: StateBuffers,
    groups: BindGroups,
    params: KernelParams,
    /// The passes the integrator steps by.
    scheme: Scheme,
    external_count: u32,
    /// Whether the accelerations and the reach on the device describe the state.
    fresh: Freshness,
    /// What the host keeps of the state: the topology (the device changes the masks only in a
    /// cut, which reads them back), the inverse masses for re-uploads, the last labelling.
    host: HostMirror,
    /// The device's step status as last read or written, while nothing has changed it since
    /// (for the sleeping path of `run_steps`).
    status: Option<StepStatus>,
}

/// The sleep clock of a step status (the device keeps it there, with the watchdog's findings).
fn sleep_clock(status: &StepStatus) -> SleepClock {
    SleepClock { clock: status.clock, asleep: status.asleep, last_moved: status.last_moved }
}

/// Waits for submission `index` and reads the status it copied into `staging`; the work
/// submitted after it keeps running.
fn wait_for_status(
    device: &wgpu::Device,
    staging: &wgpu::Buffer,
    index: wgpu::SubmissionIndex,
) -> Result<StepStatus, Error> {
    let (tx, rx) = std::sync::mpsc::channel();
    staging.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::Wait { submission_index: Some(index), timeout: None })
        .map_err(|e| Error::gpu_because("waiting for the GPU", e))?;
    rx.recv()
        .map_err(|_| Error::gpu("reading the step status: the readback callback never ran"))?
        .map_err(|e| Error::gpu_because("mapping the step status", e))?;
    let status = {
        let view = staging.get_mapped_range(..).map_err(|e| Error::gpu_because("reading the step status", e))?;
        bytemuck::pod_read_unaligned(&view)
    };
    staging.unmap();
    Ok(status)
}

/// The GPU engine's host copy of what only the host changes or last read back.
#[derive(Debug)]
struct HostMirror {
    masks: Vec<u32>,
    flags: Vec<u32>,
    inv_mass: Vec<f32>,
    labels: Vec<u32>,
}

impl GpuEngine {
    /// Uploads `state`; `checked` keeps wgpu's runtime bounds checks in the shaders.
    pub(crate) fn new(
        ctx: GpuContext,
        layout: &Layout,
        params: KernelParams,
        integrator: Integrator,
        state: &State,
        checked: bool,
    ) -> Result<Self, Error> {
        let device = &ctx.device;
        let invalid = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let (table, rows) = crate::uniforms::segment_table(layout);
        let scheme = Scheme::of(integrator, params.iterations);
        let buffers = StateBuffers::new(device, &params, scheme, state, (&table, &rows))?;
        let kernels = Kernels::new(device, checked);
        let groups = BindGroups::new(device, &kernels, &buffers);
        let oom = pollster::block_on(oom.pop());
        let invalid = pollster::block_on(invalid.pop());
        if let Some(e) = oom {
            return Err(Error::TooLarge {
                particles: state.len() as u64,
                message: format!("the device is out of memory: {e}"),
            });
        }
        if let Some(e) = invalid {
            return Err(Error::gpu_because("creating the engine", e));
        }
        let host = HostMirror {
            masks: state.masks.clone(),
            flags: state.flags.clone(),
            inv_mass: state.inv_mass.clone(),
            labels: state.initial_labels(&params),
        };
        let status = Some(StepStatus::HEALTHY);
        Ok(Self {
            ctx,
            kernels,
            buffers,
            groups,
            params,
            scheme,
            external_count: 0,
            fresh: Freshness::NEW,
            host,
            status,
        })
    }

    /// What the next steps' dispatches depend on.
    fn shape(&self) -> step::StepShape {
        step::StepShape {
            scheme: self.scheme,
            contacts: self.contact_grid(),
            external_forces: self.external_count,
            volume: self.params.volume(),
        }
    }

    /// The contact grid's table size when particles collide.
    fn contact_grid(&self) -> Option<u32> {
        self.params.contacts().then_some(self.params.grid_table_size)
    }

    /// Runs up to `n` steps; returns the watchdog and sleep status after the last, and the steps
    /// recorded.
    ///
    /// Without sleeping, the steps go out in batches and the status is read once at the end.
    /// With sleeping, every batch ends by copying the status out, and the host reads it while
    /// the next batch runs: a status says in how many steps every bin will sleep if nothing
    /// moves again ([`SleepClock::steps_until_all_asleep`]), and no batch is recorded past that
    /// step until a later status moves it. The last step recorded is then the first in which every bin slept, where the
    /// CPU engine stops too: the rest of the call costs nothing, and `step(n)` leaves the same
    /// state and clock as `n` single steps (the facade skips every call after that one).
    fn run_steps(&mut self, n: u64) -> Result<(StepStatus, u64), Error> {
        if self.params.sleep_speed <= 0.0 {
            let mut left = n;
            while left > 0 {
                let steps = left.min(STEPS_PER_SUBMIT);
                self.submit_steps(steps, None);
                left -= steps;
            }
            let status = read_back::<StepStatus>(&self.ctx.device, &self.ctx.queue, &self.buffers.status)?[0];
            return Ok((status, n));
        }
        let quiet = self.params.sleep_steps;
        let mut status = match self.status {
            Some(s) => s,
            None => read_back::<StepStatus>(&self.ctx.device, &self.ctx.queue, &self.buffers.status)?[0],
        };
        // Steps that may be recorded after `status`, and those recorded after it (in flight).
        let mut horizon = sleep_clock(&status).steps_until_all_asleep(quiet);
        let (mut ahead, mut left) = (0u64, n);
        let mut in_flight = std::collections::VecDeque::new();
        loop {
            let steps = left.min(STEPS_PER_SUBMIT).min(horizon.saturating_sub(ahead));
            if steps > 0 {
                let staging = self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("step status"),
                    size: std::mem::size_of::<StepStatus>() as u64,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                let index = self.submit_steps(steps, Some(&staging));
                in_flight.push_back((steps, staging, index));
                (ahead, left) = (ahead + steps, left - steps);
                if in_flight.len() < 2 && left > 0 {
                    continue; // a second batch queued behind the first keeps the device busy
                }
            }
            let Some((steps, staging, index)) = in_flight.pop_front() else { break };
            status = wait_for_status(&self.ctx.device, &staging, index)?;
            ahead -= steps;
            horizon = sleep_clock(&status).steps_until_all_asleep(quiet);
        }
        self.status = Some(status);
        Ok((status, n - left))
    }

    /// Records `steps` steps (after the force passes when the state is stale), with the status
    /// copied to `staging` at the end, and submits them.
    fn submit_steps(&mut self, steps: u64, staging: Option<&wgpu::Buffer>) -> wgpu::SubmissionIndex {
        let mut encoder =
            self.ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("step") });
        let (k, g, b) = (&self.kernels, &self.groups, &self.buffers);
        step::record_steps(&mut encoder, k, g, b, self.shape(), steps as u32, self.fresh.stale());
        if let Some(staging) = staging {
            encoder.copy_buffer_to_buffer(&self.buffers.status, 0, staging, 0, staging.size());
        }
        self.fresh.refreshed();
        self.status = None;
        self.ctx.queue.submit([encoder.finish()])
    }

    /// Brings accelerations and reach up to date with the current state.
    fn refresh(&mut self) {
        let mut encoder =
            self.ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("refresh") });
        let (k, g, b) = (&self.kernels, &self.groups, &self.buffers);
        step::record_steps(&mut encoder, k, g, b, self.shape(), 0, true);
        self.ctx.queue.submit([encoder.finish()]);
        self.fresh.refreshed();
    }

    /// Rewrites one particle's topology word ([`crate::uniforms::topology_word`]) from the host
    /// mirror.
    fn write_topology(&self, i: usize) {
        let h = &self.host;
        let word = crate::uniforms::topology_word(h.masks[i], h.flags[i], h.inv_mass[i] == 0.0);
        let at = (i * std::mem::size_of::<ParticleRecord>() + std::mem::offset_of!(ParticleRecord, bits)) as u64;
        self.ctx.queue.write_buffer(&self.buffers.particles, at, bytemuck::bytes_of(&word));
    }

    /// The alive masks on the device.
    fn read_masks(&self) -> Result<Vec<u32>, Error> {
        let p: Vec<ParticleRecord> = read_back(&self.ctx.device, &self.ctx.queue, &self.buffers.particles)?;
        Ok(p.iter().map(|q| q.bits & crate::lattice::FULL_MASK).collect())
    }

    /// Uploads positions and velocities with the host's topology (the piece labels stay).
    fn upload_state(&mut self, positions: &[Vec3], velocities: &[Vec3]) {
        self.fresh.state_replaced();
        let h = &self.host;
        let mut state = State {
            pos: std::array::from_fn(|_| vec![0.0; positions.len()]),
            vel: std::array::from_fn(|_| vec![0.0; positions.len()]),
            inv_mass: h.inv_mass.clone(),
            masks: h.masks.clone(),
            flags: h.flags.clone(),
        };
        state.set_positions(positions);
        state.set_velocities(velocities);
        let q = &self.ctx.queue;
        q.write_buffer(&self.buffers.particles, 0, bytemuck::cast_slice(&state.particle_records()));
        q.write_buffer(&self.buffers.motions, 0, bytemuck::cast_slice(&state.motion_records()));
    }
}

impl Engine for GpuEngine {
    fn step(&mut self, n: u64) -> Result<Stepped, Error> {
        let (status, ran) = self.run_steps(n)?;
        let diverged = (status.first_bad_step != u32::MAX).then_some((status.first_bad_step as u64, status.bad_kind));
        Ok(Stepped { diverged, asleep: status.asleep, ran })
    }

    /// Wakes every sleep bin as of step `steps` in the device's status (and its cached copy):
    /// the sleepers' accelerations are recomputed first.
    fn wake(&mut self, steps: u64) {
        let woken = SleepClock::woken(steps);
        use std::mem::offset_of;
        let write = |at: usize, bytes: &[u8]| self.ctx.queue.write_buffer(&self.buffers.status, at as u64, bytes);
        write(offset_of!(StepStatus, clock), bytemuck::bytes_of(&woken.clock));
        write(offset_of!(StepStatus, asleep), bytemuck::bytes_of(&woken.asleep));
        write(offset_of!(StepStatus, last_moved), bytemuck::cast_slice(&woken.last_moved));
        if let Some(s) = &mut self.status {
            (s.clock, s.asleep, s.last_moved) = (woken.clock, woken.asleep, woken.last_moved);
        }
        self.fresh.forces_changed();
    }

    fn positions(&self) -> Result<Vec<Vec3>, Error> {
        let p: Vec<ParticleRecord> = read_back(&self.ctx.device, &self.ctx.queue, &self.buffers.particles)?;
        Ok(p.iter().map(|q| Vec3::from_array(q.x)).collect())
    }

    fn velocities(&self) -> Result<Vec<Vec3>, Error> {
        let v: Vec<MotionRecord> = read_back(&self.ctx.device, &self.ctx.queue, &self.buffers.motions)?;
        Ok(v.iter().map(|q| Vec3::from_array(q.v)).collect())
    }

    fn set_motion(&mut self, positions: &[Vec3], velocities: &[Vec3]) -> Result<(), Error> {
        self.upload_state(positions, velocities);
        Ok(())
    }

    fn masks(&self) -> &[u32] {
        &self.host.masks
    }

    fn flags(&self) -> &[u32] {
        &self.host.flags
    }

    fn set_flags(&mut self, particle: usize, flags: u32) {
        self.host.flags[particle] = flags;
        self.write_topology(particle);
    }

    fn deactivate(&mut self, particles: &[usize]) -> Result<(), Error> {
        let (x, v) = (self.positions()?, self.velocities()?);
        for &i in particles {
            self.host.flags[i] &= !flags::ACTIVE;
            self.host.masks[i] = 0;
        }
        self.upload_state(&x, &v);
        Ok(())
    }

    /// What the next step reads (see [`EngineState`]), read back from the particle, motion
    /// and force records and the status; the topology from the host mirror.
    fn export_state(&self) -> Result<EngineState, Error> {
        let (device, q) = (&self.ctx.device, &self.ctx.queue);
        let p: Vec<ParticleRecord> = read_back(device, q, &self.buffers.particles)?;
        let m: Vec<MotionRecord> = read_back(device, q, &self.buffers.motions)?;
        let f: Vec<ForceRecord> = read_back(device, q, &self.buffers.forces)?;
        let clock = sleep_clock(&read_back::<StepStatus>(device, q, &self.buffers.status)?[0]);
        let axes =
            |get: &dyn Fn(usize, usize) -> f32| std::array::from_fn(|a| (0..p.len()).map(|i| get(i, a)).collect());
        Ok(EngineState {
            pos: axes(&|i, a| p[i].x[a]),
            vel: axes(&|i, a| m[i].v[a]),
            masks: self.host.masks.clone(),
            flags: self.host.flags.clone(),
            labels: f.iter().map(|r| r.label).collect(),
            acc: axes(&|i, a| f[i].a[a]),
            reach: m.iter().map(|r| r.reach).collect(),
            ..recorded(self.fresh, clock)
        })
    }

    /// Uploads what [`Engine::export_state`] gives; the inverse masses stay (they follow from
    /// the scene), the watchdog starts healthy.
    fn import_state(&mut self, s: &EngineState) -> Result<(), Error> {
        let EngineState { pos, vel, masks, flags, labels, acc, reach, .. } = s;
        self.host.masks.clone_from(masks);
        self.host.flags.clone_from(flags);
        self.host.labels.clone_from(labels);
        let h = &self.host;
        let n = masks.len();
        let particles: Vec<ParticleRecord> = (0..n)
            .map(|i| ParticleRecord {
                x: [pos[0][i], pos[1][i], pos[2][i]],
                bits: crate::uniforms::topology_word(h.masks[i], h.flags[i], h.inv_mass[i] == 0.0),
            })
            .collect();
        let motions: Vec<MotionRecord> =
            (0..n).map(|i| MotionRecord { v: [vel[0][i], vel[1][i], vel[2][i]], reach: reach[i] }).collect();
        let forces: Vec<ForceRecord> =
            (0..n).map(|i| ForceRecord { a: [acc[0][i], acc[1][i], acc[2][i]], label: labels[i] }).collect();
        let SleepClock { clock, asleep, last_moved } = SleepClock::of(s);
        let status = StepStatus { clock, asleep, last_moved, ..StepStatus::HEALTHY };
        let q = &self.ctx.queue;
        q.write_buffer(&self.buffers.particles, 0, bytemuck::cast_slice(&particles));
        q.write_buffer(&self.buffers.motions, 0, bytemuck::cast_slice(&motions));
        q.write_buffer(&self.buffers.forces, 0, bytemuck::cast_slice(&forces));
        q.write_buffer(&self.buffers.status, 0, bytemuck::bytes_of(&status));
        // The sleep prediction of the next `step` reads the cached status: it is the one written.
        self.status = Some(status);
        self.fresh = Freshness::of(s);
        Ok(())
    }

    /// Breaks the links crossing `region` and returns the counters.
    fn cut(&mut self, region: &Region, culling: bool) -> Result<CutStats, Error> {
        if !self.fresh.reach_valid() {
            self.refresh();
        }
        let q = &self.ctx.queue;
        q.write_buffer(&self.buffers.cut, 0, bytemuck::bytes_of(&CutParams::new(region, culling)));
        q.write_buffer(&self.buffers.cut_stats, 0, bytemuck::bytes_of(&CutStats::default()));
        let mut encoder =
            self.ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("cut") });
        {
            let mut pass =
                encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("cut"), timestamp_writes: None });
            let threads = step::Dispatch::Threads(self.buffers.particle_count);
            self.kernels.record(&mut pass, &self.groups, Kernel::CutLinks, 0, threads);
        }
        q.submit([encoder.finish()]);
        let stats = read_back::<CutStats>(&self.ctx.device, q, &self.buffers.cut_stats)?[0];
        if stats.links_cut > 0 {
            self.fresh.forces_changed();
            self.host.masks = self.read_masks()?;
        }
        Ok(stats)
    }

    /// Labels the pieces on the GPU (rounds until no label changes) and reads the labels back.
    fn label_pieces(&mut self) -> Result<(), Error> {
        let (device, q) = (&self.ctx.device, &self.ctx.queue);
        let mut init = true;
        loop {
            q.write_buffer(&self.buffers.cut_stats, 0, bytemuck::bytes_of(&CutStats::default()));
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("labels") });
            step::record_labelling(
                &mut encoder,
                &self.kernels,
                &self.groups,
                self.buffers.particle_count,
                init,
                step::LABEL_ROUNDS_PER_SUBMIT,
            );
            q.submit([encoder.finish()]);
            init = false;
            if read_back::<CutStats>(device, q, &self.buffers.cut_stats)?[0].labels_changed == 0 {
                let forces: Vec<ForceRecord> = read_back(device, q, &self.buffers.forces)?;
                self.host.labels = forces.iter().map(|f| f.label).collect();
                return Ok(());
            }
        }
    }

    fn labels(&self) -> &[u32] {
        &self.host.labels
    }

    /// Uploads the list (growing its buffer, and so the bind groups, when it outgrew it).
    fn set_external_forces(&mut self, forces: &[ExternalForce]) {
        if self.buffers.set_external(&self.ctx.device, &self.ctx.queue, forces) {
            self.groups = BindGroups::new(&self.ctx.device, &self.kernels, &self.buffers);
        }
        self.external_count = forces.len() as u32;
        // The accelerations the next step integrates with include the user forces.
        self.fresh.forces_changed();
        self.params.external_force_count = self.external_count;
        self.ctx.queue.write_buffer(&self.buffers.params, 0, bytemuck::bytes_of(&self.params));
    }

    /// The nearest particle the ray hits: one pass leaves a candidate per thread, the host
    /// takes the nearest (then the smallest index).
    fn pick(&self, ray: &Ray, radius: f32) -> Result<Option<Hit>, Error> {
        let q = &self.ctx.queue;
        let params =
            PickParams { origin: ray.origin.to_array(), radius, direction: ray.direction.to_array(), _pad0: 0.0 };
        q.write_buffer(&self.buffers.pick, 0, bytemuck::bytes_of(&params));
        let mut encoder =
            self.ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("pick") });
        {
            let mut pass = encoder
                .begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("pick"), timestamp_writes: None });
            let threads = buffers::pick_candidates(self.buffers.particle_count);
            self.kernels.record(&mut pass, &self.groups, Kernel::PickNearest, 0, step::Dispatch::Threads(threads));
        }
        let (candidates, staging) = (&self.buffers.pick_candidates, &self.buffers.pick_staging);
        encoder.copy_buffer_to_buffer(candidates, 0, staging, 0, staging.size());
        q.submit([encoder.finish()]);
        let candidates = buffers::map_read::<[u32; 2]>(&self.ctx.device, staging)?;
        // (distance bits, index) in lexicographic order: nearest first, then smallest index.
        let [bits, index] = candidates.into_iter().min().unwrap_or([u32::MAX; 2]);
        Ok((index != u32::MAX).then(|| Hit { particle: index, distance: f32::from_bits(bits) }))
    }

    fn gpu_view(&self) -> Option<GpuView<'_>> {
        Some(GpuView { context: &self.ctx, particles: &self.buffers.particles, forces: &self.buffers.forces })
    }
}

#[cfg(test)]
mod tests;
