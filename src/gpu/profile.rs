//! Where a step's time goes: real explicit steps, each kernel submitted on its own and waited
//! for, timed from submit to completion (wall clock, so it works on every adapter, timestamp
//! queries or not); the fixed cost of one submission is measured and subtracted.

use std::time::Instant;

use super::GpuEngine;
use super::kernels::ComputeKernel;
use crate::error::Error;

impl GpuEngine {
    /// Seconds per dispatch of each kernel of an explicit step, averaged over `repeats` steps,
    /// and the fixed cost of a submission ("submit + wait", already taken off the others).
    pub(crate) fn profile(&mut self, repeats: u32) -> Result<Vec<(&'static str, f64)>, Error> {
        let n = self.buffers.particles;
        let kick = matches!(self.scheme(), super::step::Scheme::Explicit { kick: true });
        let empty = (0..5).map(|_| self.time_pass(None)).collect::<Result<Vec<_>, _>>()?;
        let empty = empty.into_iter().fold(f64::INFINITY, f64::min);
        let mut totals = [0.0f64; 4];
        for _ in 0..repeats {
            let k = &self.kernels;
            let g = &self.groups;
            let list: [(&ComputeKernel, &wgpu::BindGroup, u32); 4] = [
                (&k.advance_clock, &g.advance_clock, 1),
                (&k.integrate, &g.integrate, n),
                (&k.spring_forces, &g.spring_forces, n),
                (&k.kick, &g.kick, n),
            ];
            for (slot, (kernel, group, threads)) in list.into_iter().enumerate() {
                if slot == 3 && !kick {
                    continue;
                }
                totals[slot] += (self.time_pass(Some((kernel, group, threads)))? - empty).max(0.0);
            }
        }
        let names = ["advance_clock", "integrate", "spring_forces", "kick"];
        let mut out: Vec<(&'static str, f64)> =
            names.iter().zip(totals).take(if kick { 4 } else { 3 }).map(|(&n, t)| (n, t / repeats as f64)).collect();
        out.push(("submit + wait", empty));
        Ok(out)
    }

    fn time_pass(&self, kernel: Option<(&ComputeKernel, &wgpu::BindGroup, u32)>) -> Result<f64, Error> {
        let device = &self.ctx.device;
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("profile") });
        {
            let mut pass = encoder
                .begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("profile"), timestamp_writes: None });
            if let Some((kernel, group, threads)) = kernel {
                kernel.record(&mut pass, group, threads);
            }
        }
        let t = Instant::now();
        self.ctx.queue.submit([encoder.finish()]);
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
        Ok(t.elapsed().as_secs_f64())
    }
}
