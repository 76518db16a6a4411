// One thread: counts the step, so that the watchdog can name the step at which the state went
// bad without a readback per step, and decides which sleep bins sleep during it: those no
// particle stamped in the last `sleep steps` steps (see `sleep_bin`). XPBD and implicit Euler
// solve the whole body as one system, so they sleep only when every bin is quiet.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read_write> status: StepStatus;

@compute @workgroup_size(1)
fn advance_clock() {
    let now = status.clock + 1u;
    status.clock = now;
    var asleep = 0u;
    if params.sleep_speed > 0.0 {
        let quiet = params.sleep_steps;
        for (var b = 0u; b < 32u; b++) {
            if now - atomicLoad(&status.last_moved[b]) > quiet {
                asleep |= 1u << b;
            }
        }
        let whole = params.integrator == INTEGRATOR_XPBD || params.integrator == INTEGRATOR_IMPLICIT_EULER;
        if whole && asleep != 0xffffffffu {
            asleep = 0u;
        }
    }
    status.asleep = asleep;
}
