//! The host's memory bandwidth: the roofline of the CPU engine, and of lavapipe, which runs on
//! the same memory.

use std::time::Instant;

use serde::Serialize;

/// `{"case": "memory", …}`: the host's copy bandwidth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MemoryCase {
    /// [`host_copy_bandwidth`], GB/s.
    pub host_copy_gb_s: f64,
}

/// Gigabytes per second of a large host memory copy (read + write), best of five.
pub fn host_copy_bandwidth() -> f64 {
    let n = 64 << 20; // 256 MB of f32
    let src = vec![1.0f32; n];
    let mut dst = vec![0.0f32; n];
    let best = (0..5)
        .map(|_| {
            let t = Instant::now();
            dst.copy_from_slice(&src);
            std::hint::black_box(&mut dst);
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min);
    2.0 * (n * 4) as f64 / best / 1e9
}
