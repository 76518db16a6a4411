// Implicit Euler, CG: sums `dots` in one workgroup (thread t adds t, t + 256, … in order,
// then a tree over the 256 partial sums; the CPU twin adds in exactly this order) and updates
// the CG scalars for `reduction.stage`: 0 after the setup (r·z), 1 after Ap (p·Ap → α), 2 after the
// update (r·z → β, convergence against `params.tolerance`, the tolerance).
//
// Index safety: the loop stays below the particle count, the length of `dots`; the shared
// array is indexed by the local index (< 256) and `t + stride` with stride < 256 − t.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<uniform> reduction: CgReduction;
@group(0) @binding(2) var<storage, read> dots: array<f32>;
@group(0) @binding(3) var<storage, read_write> cg: CgScalars;

const REDUCE: u32 = 256u;
var<workgroup> partial: array<f32, 256>;

@compute @workgroup_size(256)
fn cg_reduce(@builtin(local_invocation_index) t: u32) {
    var s = 0.0;
    for (var i = t; i < params.particle_count; i += REDUCE) {
        s += dots[i];
    }
    partial[t] = s;
    workgroupBarrier();
    for (var stride = REDUCE / 2u; stride > 0u; stride /= 2u) {
        if t < stride {
            partial[t] += partial[t + stride];
        }
        workgroupBarrier();
    }
    if t != 0u {
        return;
    }
    let sum = partial[0];
    switch reduction.stage {
        case 0u: {
            cg.rr = sum;
            cg.rr0 = sum;
            cg.done = select(0u, 1u, sum == 0.0);
            cg.iterations = 0u;
            cg.alpha = 0.0;
            cg.beta = 0.0;
        }
        case 1u: {
            cg.pap = sum;
            cg.alpha = select(cg.rr / sum, 0.0, cg.done == 1u || sum <= 0.0);
        }
        default: {
            if cg.done == 0u {
                cg.iterations += 1u;
                cg.beta = select(sum / cg.rr, 0.0, cg.rr <= 0.0);
                cg.rr = sum;
                let tol = params.tolerance;
                if sum <= tol * tol * cg.rr0 {
                    cg.done = 1u;
                }
            }
            if cg.done == 1u {
                cg.beta = 0.0;
            }
        }
    }
}
