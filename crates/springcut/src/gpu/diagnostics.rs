//! The GPU engine's [`Diagnostics`]: contacts and the CG scalars read back, the memory and
//! traffic of its buffers, and where a step's time goes — real explicit steps, each kernel
//! submitted on its own and waited for, timed from submit to completion (wall clock, so it
//! works on every adapter, timestamp queries or not); the fixed cost of one submission is
//! measured and subtracted.

use std::time::Instant;

use super::GpuEngine;
use super::buffers::{self, read_back};
use super::kernels::Kernel;
use super::step::{Dispatch, StepShape, dispatches};
use crate::engine::Diagnostics;
use crate::error::Error;
use crate::passes::{Scheme, passes};
use crate::report::{ContactReport, SolverReport};
use crate::uniforms::{CgScalars, ContactStats};

impl Diagnostics for GpuEngine {
    fn contacts(&self) -> Result<ContactReport, Error> {
        let s: ContactStats = read_back(&self.ctx.device, &self.ctx.queue, &self.buffers.contact_stats)?[0];
        Ok(ContactReport { pairs: s.pairs, max_penetration: f32::from_bits(s.max_penetration) })
    }

    /// Contacts per particle in the last step (for the particles that responded in it).
    fn contact_counts(&self) -> Result<Vec<u32>, Error> {
        if self.contact_grid().is_none() {
            return Ok(vec![0; self.buffers.particle_count as usize]);
        }
        let (device, q) = (&self.ctx.device, &self.ctx.queue);
        let c: Vec<[f32; 4]> = read_back(device, q, &self.buffers.corrections)?;
        let sorted: Vec<u32> = read_back(device, q, &self.buffers.sorted)?;
        let starts: Vec<u32> = read_back(device, q, &self.buffers.starts)?;
        let mut counts = vec![0; self.buffers.particle_count as usize];
        for s in 0..starts[self.params.grid_table_size as usize] as usize {
            counts[sorted[s] as usize] = c[s][3] as u32;
        }
        Ok(counts)
    }

    /// Implicit Euler's CG scalars after the last step.
    fn solver_report(&self) -> Result<Option<SolverReport>, Error> {
        if !matches!(self.scheme, Scheme::Implicit { .. }) {
            return Ok(None);
        }
        let cg: CgScalars = read_back(&self.ctx.device, &self.ctx.queue, &self.buffers.cg)?[0];
        Ok(Some(SolverReport::from_cg(cg.iterations, cg.rr, cg.rr0)))
    }

    /// Seconds per dispatch of each kernel of an explicit step (the passes of
    /// `crate::passes`, each kernel under its own name; for XPBD without the volume pass),
    /// averaged over `repeats` steps, and the fixed cost of a submission ("submit + wait",
    /// already taken off the others).
    fn profile(&mut self, repeats: u32) -> Result<Vec<(&'static str, f64)>, Error> {
        self.status = None; // the timed passes run the sleep clock too
        let empty = (0..5).map(|_| self.time_pass(None)).collect::<Result<Vec<_>, _>>()?;
        let empty = empty.into_iter().fold(f64::INFINITY, f64::min);
        // XPBD projects the volume term and holds no cell terms: its profile leaves the
        // explicit volume pass out.
        let volume = self.shape().volume && buffers::cell_terms(&self.params, self.scheme);
        let shape = StepShape { scheme: self.scheme.profiled(), volume, ..self.shape() };
        let mut list: Vec<(Kernel, usize, Dispatch)> = Vec::new();
        for pass in passes(shape.scheme, shape.contacts.is_some()) {
            dispatches(pass, shape, &self.buffers, |k, instance, dispatch| list.push((k, instance, dispatch)));
        }
        let mut totals = vec![0.0f64; list.len()];
        for _ in 0..repeats {
            for (slot, &entry) in list.iter().enumerate() {
                totals[slot] += (self.time_pass(Some(entry))? - empty).max(0.0);
            }
        }
        let mut out: Vec<(&'static str, f64)> =
            list.iter().zip(totals).map(|(&(k, _, _), t)| (k.name(), t / repeats as f64)).collect();
        out.push(("submit + wait", empty));
        Ok(out)
    }

    /// Bytes of GPU memory per particle for the state (the segment table of mesh bodies
    /// spread over every particle, rounded up; the volume term's cell terms when a step
    /// computes them).
    fn bytes_per_particle(&self) -> u64 {
        let segments = self.buffers.segment_bytes.div_ceil(self.buffers.particle_count.max(1) as u64);
        let contacts = if self.contact_grid().is_some() {
            buffers::GRID_BYTES_PER_PARTICLE + buffers::CONTACT_BYTES_PER_PARTICLE
        } else {
            0
        };
        let cells = if buffers::cell_terms(&self.params, self.scheme) { buffers::CELL_TERM_BYTES } else { 0 };
        buffers::BYTES_PER_PARTICLE
            + contacts
            + segments
            + cells
            + match self.scheme {
                Scheme::Xpbd { .. } => buffers::XPBD_BYTES_PER_PARTICLE,
                Scheme::Implicit { .. } => {
                    buffers::IMPLICIT_BYTES_PER_PARTICLE
                        + if self.params.volume() { buffers::CELL_SUM_BYTES } else { 0 }
                }
                Scheme::Explicit { .. } => 0,
            }
    }

    fn traffic_per_particle_step(&self) -> Option<u64> {
        match self.scheme {
            Scheme::Explicit { kick } => Some(
                buffers::EXPLICIT_TRAFFIC_PER_PARTICLE
                    + if kick { buffers::KICK_TRAFFIC_PER_PARTICLE } else { 0 }
                    + if self.params.volume() { buffers::VOLUME_TRAFFIC_PER_PARTICLE } else { 0 },
            ),
            Scheme::Xpbd { .. } | Scheme::Implicit { .. } => None,
        }
    }
}

impl GpuEngine {
    /// Seconds from submitting `kernel` (or nothing) alone to its completion.
    fn time_pass(&self, kernel: Option<(Kernel, usize, Dispatch)>) -> Result<f64, Error> {
        let device = &self.ctx.device;
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("profile") });
        {
            let mut pass = encoder
                .begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("profile"), timestamp_writes: None });
            if let Some((kernel, instance, dispatch)) = kernel {
                self.kernels.record(&mut pass, &self.groups, kernel, instance, dispatch);
            }
        }
        let t = Instant::now();
        self.ctx.queue.submit([encoder.finish()]);
        device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| Error::gpu_because("waiting for the GPU", e))?;
        Ok(t.elapsed().as_secs_f64())
    }
}
