//! The host-memory check made before a lattice is allocated: a scene too large for the machine
//! is refused with the sizes, instead of aborting on a failed allocation.

use crate::error::Error;

/// Host bytes per particle at the peak of building a simulation: the state (48), its GPU
/// layout while uploading (40), the GPU engine's mirror of the topology and inverse masses (12)
/// and a readback (16).
const HOST_BYTES_PER_PARTICLE: u64 = 116;

/// Refuses lattices the host cannot hold.
pub(crate) fn check_host_memory(particles: u64) -> Result<(), Error> {
    let need = particles * HOST_BYTES_PER_PARTICLE;
    let Some(available) = available_memory() else { return Ok(()) };
    if need > available {
        return Err(Error::TooLarge {
            particles,
            message: format!(
                "it needs about {:.1} GiB of host memory and {:.1} GiB is available; increase the spacing",
                need as f64 / (1u64 << 30) as f64,
                available as f64 / (1u64 << 30) as f64
            ),
        });
    }
    Ok(())
}

/// `MemAvailable` from `/proc/meminfo`, where there is one.
fn available_memory() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}
