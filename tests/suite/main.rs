//! springcut's integration tests: one test binary, each former `tests/*.rs` file a module
//! (vello_tests' layout). The helpers are written once (`common`, `window`), the GPU adapter is
//! opened once per run, and a missing GPU or display skips a test through one rule
//! (`common::skip_unless_required`) that CI turns into a failure.

/// The test's GPU device, or a skip (a failure under `SPRINGCUT_REQUIRE_GPU=1`): returns from
/// the test when there is none.
macro_rules! require_gpu {
    () => {
        match crate::common::gpu() {
            Some(ctx) => ctx,
            None => return,
        }
    };
}

/// Returns from the test when no display is there (a failure under
/// `SPRINGCUT_REQUIRE_DISPLAY=1`).
#[cfg(all(feature = "app", feature = "cli"))]
macro_rules! require_display {
    () => {
        if !crate::window::have_display() {
            return;
        }
    };
}

mod common;
#[cfg(all(feature = "app", feature = "cli"))]
mod window;

mod app_record;
mod app_script;
mod app_snapshot;
mod app_window;
mod bad_input;
mod bodies;
mod cli;
mod collisions;
mod culling;
mod cut_flows;
mod cut_invariants;
mod cutting;
mod defects;
mod distributed;
mod economy;
mod elasticity;
mod engines;
mod experiment;
mod fuzz;
mod gpu_vs_cpu;
mod integrators;
mod interaction;
mod layering;
mod materials;
mod mesh_bodies;
mod mesh_in_use;
mod mesh_io;
mod mesh_scenes;
#[cfg(feature = "cli")]
mod mpi;
mod physics;
mod reference;
mod regression_extremes;
mod regression_lattice_form;
mod render;
mod resting;
mod shipped_scenes;
mod snapshot;
mod soak;
mod spacing;
mod stability;
mod study;
mod surface_cuts;
mod surface_slit;
mod surface_split;
mod surfaces;
mod volume;
mod voxelize;
mod xpbd_volume;
