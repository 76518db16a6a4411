//! Where a step's time goes: real explicit steps, each kernel submitted on its own and waited
//! for, timed from submit to completion (wall clock, so it works on every adapter, timestamp
//! queries or not); the fixed cost of one submission is measured and subtracted.

use std::time::Instant;

use super::GpuEngine;
use super::kernels::Kernel;
use super::step::Dispatch;
use crate::error::Error;

impl GpuEngine {
    /// Seconds per dispatch of each kernel of an explicit step, averaged over `repeats` steps,
    /// and the fixed cost of a submission ("submit + wait", already taken off the others).
    pub(crate) fn profile(&mut self, repeats: u32) -> Result<Vec<(&'static str, f64)>, Error> {
        let n = self.buffers.particle_count;
        let kick = matches!(self.scheme(), super::step::Scheme::Explicit { kick: true });
        let empty = (0..5).map(|_| self.time_pass(None)).collect::<Result<Vec<_>, _>>()?;
        let empty = empty.into_iter().fold(f64::INFINITY, f64::min);
        let table = self.contacts();
        let passes = || {
            let mut list: Vec<(Kernel, Dispatch)> =
                vec![(Kernel::AdvanceClock, Dispatch::Threads(1)), (Kernel::Integrate, Dispatch::Threads(n))];
            if let Some(t) = table {
                list.extend(super::step::contact_passes(&self.buffers, t));
            }
            list.push((Kernel::SpringForces, Dispatch::Threads(n)));
            if kick {
                list.push((Kernel::Kick, Dispatch::Threads(n)));
            }
            list
        };
        let names: Vec<&'static str> = passes().iter().map(|(kernel, _)| kernel.name()).collect();
        let mut totals = vec![0.0f64; names.len()];
        for _ in 0..repeats {
            for (slot, entry) in passes().into_iter().enumerate() {
                totals[slot] += (self.time_pass(Some(entry))? - empty).max(0.0);
            }
        }
        let mut out: Vec<(&'static str, f64)> =
            names.into_iter().zip(totals).map(|(n, t)| (n, t / repeats as f64)).collect();
        out.push(("submit + wait", empty));
        Ok(out)
    }

    fn time_pass(&self, kernel: Option<(Kernel, Dispatch)>) -> Result<f64, Error> {
        let device = &self.ctx.device;
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("profile") });
        {
            let mut pass = encoder
                .begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("profile"), timestamp_writes: None });
            if let Some((kernel, dispatch)) = kernel {
                self.kernels.record(&mut pass, &self.groups, kernel, 0, dispatch);
            }
        }
        let t = Instant::now();
        self.ctx.queue.submit([encoder.finish()]);
        device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| Error::gpu_because("waiting for the GPU", e))?;
        Ok(t.elapsed().as_secs_f64())
    }
}
