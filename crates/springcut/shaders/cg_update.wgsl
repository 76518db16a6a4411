// Implicit Euler, CG: Δv += α·p, r −= α·Ap, dots[i] = r·z with z = D⁻¹·r (`jacobi`; α = 0
// once converged).
//
// Index safety: `i` is checked against the particle count, the length of every buffer here.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read> particles: array<ParticleRecord>;
@group(0) @binding(2) var<storage, read> cg: CgScalars;
@group(0) @binding(3) var<storage, read> p: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> ap: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> dv: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> r: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> dots: array<f32>;

@compute @workgroup_size(64)
fn cg_update(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.particle_count {
        return;
    }
    let alpha = cg.alpha;
    dv[i] = vec4(dv[i].xyz + alpha * p[i].xyz, 0.0);
    let ri = r[i].xyz - alpha * ap[i].xyz;
    r[i] = vec4(ri, 0.0);
    let zi = ri * jacobi(i, particles[i].bits);
    dots[i] = ri.x * zi.x + ri.y * zi.y + ri.z * zi.z;
}
