// Implicit Euler, CG: p = z + β·p with z = D⁻¹·r (`jacobi`).
//
// Index safety: `i` is checked against the particle count, the length of every buffer here.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read> particles: array<ParticleRecord>;
@group(0) @binding(2) var<storage, read> cg: CgScalars;
@group(0) @binding(3) var<storage, read> r: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> p: array<vec4<f32>>;

@compute @workgroup_size(64)
fn cg_direction(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.particle_count {
        return;
    }
    // p.w keeps the particle's wall filter (`implicit_rhs`).
    p[i] = vec4(r[i].xyz * jacobi(i, particles[i].bits) + cg.beta * p[i].xyz, p[i].w);
}
