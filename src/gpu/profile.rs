//! Where a step's time goes: each kernel of the explicit step dispatched alone, many times in
//! one pass, timed from submit to completion (wall clock, so it works on every adapter,
//! timestamp queries or not; the fixed cost of one submission is measured and subtracted).

use std::time::Instant;

use super::GpuEngine;
use super::kernels::ComputeKernel;
use crate::error::Error;

impl GpuEngine {
    /// Seconds per dispatch of each kernel of an explicit step, over `repeats` dispatches.
    /// The state is garbage afterwards (kernels run out of order): profile a throwaway engine.
    pub(crate) fn profile(&mut self, repeats: u32) -> Result<Vec<(&'static str, f64)>, Error> {
        let k = &self.kernels;
        let g = &self.groups;
        let n = self.buffers.particles;
        let list: [(&ComputeKernel, &wgpu::BindGroup, u32); 5] = [
            (&k.advance_clock, &g.advance_clock, 1),
            (&k.integrate, &g.integrate, n),
            (&k.collide_walls, &g.collide_walls, n),
            (&k.spring_forces, &g.spring_forces, n),
            (&k.kick, &g.kick, n),
        ];
        let empty = self.time_pass(&[], 0)?;
        let mut out = Vec::new();
        for (kernel, group, threads) in list {
            let t = self.time_pass(&[(kernel, group, threads)], repeats)?;
            out.push((kernel.name, ((t - empty) / repeats as f64).max(0.0)));
        }
        out.push(("submit + wait", empty));
        Ok(out)
    }

    fn time_pass(&self, kernels: &[(&ComputeKernel, &wgpu::BindGroup, u32)], repeats: u32) -> Result<f64, Error> {
        let device = &self.ctx.device;
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("profile") });
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("profile"),
                    timestamp_writes: None,
                });
                for _ in 0..repeats {
                    for (kernel, group, threads) in kernels {
                        kernel.record(&mut pass, group, *threads);
                    }
                }
            }
            let t = Instant::now();
            self.ctx.queue.submit([encoder.finish()]);
            device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
            best = best.min(t.elapsed().as_secs_f64());
        }
        Ok(best)
    }
}
