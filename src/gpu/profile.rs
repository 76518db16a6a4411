//! Where a step's time goes: real explicit steps, each kernel submitted on its own and waited
//! for, timed from submit to completion (wall clock, so it works on every adapter, timestamp
//! queries or not); the fixed cost of one submission is measured and subtracted.

use std::time::Instant;

use super::GpuEngine;
use super::kernels::Kernel;
use super::step::{Dispatch, StepShape, dispatches};
use crate::error::Error;
use crate::passes::passes;

impl GpuEngine {
    /// Seconds per dispatch of each kernel of an explicit step (the passes of
    /// `crate::passes`, each kernel under its own name), averaged over `repeats` steps, and the
    /// fixed cost of a submission ("submit + wait", already taken off the others).
    pub(crate) fn profile(&mut self, repeats: u32) -> Result<Vec<(&'static str, f64)>, Error> {
        self.status = None; // the timed passes run the sleep clock too
        let empty = (0..5).map(|_| self.time_pass(None)).collect::<Result<Vec<_>, _>>()?;
        let empty = empty.into_iter().fold(f64::INFINITY, f64::min);
        let shape = StepShape { scheme: self.shape().scheme.profiled(), ..self.shape() };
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
