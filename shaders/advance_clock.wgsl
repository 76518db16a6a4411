// One thread: counts the step, so that the watchdog in `collide_walls` can name the step at
// which the state went bad without a readback per step.

@group(0) @binding(0) var<storage, read_write> status: Status;

@compute @workgroup_size(1)
fn advance_clock() {
    status.clock = status.clock + 1u;
}
