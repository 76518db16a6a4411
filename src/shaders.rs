//! WGSL sources of the kernels. WGSL has no `#include`, so each kernel is compiled as the
//! shared prelude (`shaders/common/*.wgsl`) followed by its own file.

/// One compute kernel: its entry point (also its file name) and full source.
#[derive(Debug, Clone, Copy)]
pub struct KernelSource {
    /// Entry point and file stem.
    pub name: &'static str,
    /// Prelude plus the kernel's own file.
    pub source: &'static str,
}

macro_rules! kernel {
    ($name:literal) => {
        KernelSource {
            name: $name,
            source: concat!(
                include_str!("../shaders/common/params.wgsl"),
                "\n",
                include_str!("../shaders/common/lattice.wgsl"),
                "\n",
                include_str!(concat!("../shaders/", $name, ".wgsl")),
            ),
        }
    };
}

/// `shaders/advance_clock.wgsl`.
pub const ADVANCE_CLOCK: KernelSource = kernel!("advance_clock");
/// `shaders/spring_forces.wgsl`.
pub const SPRING_FORCES: KernelSource = kernel!("spring_forces");
/// `shaders/external_forces.wgsl`.
pub const EXTERNAL_FORCES: KernelSource = kernel!("external_forces");
/// `shaders/integrate.wgsl`.
pub const INTEGRATE: KernelSource = kernel!("integrate");
/// `shaders/collide_walls.wgsl`.
pub const COLLIDE_WALLS: KernelSource = kernel!("collide_walls");

/// Every kernel, for validation.
pub const ALL: [KernelSource; 5] = [ADVANCE_CLOCK, SPRING_FORCES, EXTERNAL_FORCES, INTEGRATE, COLLIDE_WALLS];

/// Only the shared prelude (the structs the Rust mirrors are checked against).
pub const PRELUDE: &str = concat!(
    include_str!("../shaders/common/params.wgsl"),
    "\n",
    include_str!("../shaders/common/lattice.wgsl"),
);
