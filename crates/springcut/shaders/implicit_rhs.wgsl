// Implicit Euler, setup: the right-hand side b = dt·(f + dt·∂f/∂x·v) of the mass-weighted
// system, with f = m·a from the force passes; the solve starts at Δv = 0, so r = b and
// p = z = D⁻¹·r (`jacobi`). dots[i] = r·z for the first reduction. Pinned and inactive particles have b = 0.
// ∂f/∂x holds the links' blocks and each intact cell's κV₀·∇J ∇Jᵀ (as in `cg_apply`). The
// axes on which a particle rests on a wall are held (`wall_filter`): zero in b, their bits in
// p.w for the products.
//
// Index safety: `i` is checked against the particle count, the length of every per-particle
// buffer; `j` is the neighbour of an alive slot (`slot_neighbour`), below the count too; the
// cells' corners are below it (`common/cells.wgsl`).

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read> particles: array<ParticleRecord>;
@group(0) @binding(2) var<storage, read> motions: array<MotionRecord>;
@group(0) @binding(3) var<storage, read> forces: array<ForceRecord>;
@group(0) @binding(4) var<storage, read_write> dv: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> r: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> p: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> dots: array<f32>;
// The segment table and each particle's row in it (`common/slots.wgsl`; mesh bodies only).
@group(0) @binding(8) var<storage, read> segments: array<Segment>;
@group(0) @binding(9) var<storage, read> segment_of: array<u32>;

@compute @workgroup_size(64)
fn implicit_rhs(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.particle_count {
        return;
    }
    dv[i] = vec4(0.0);
    let mask = particles[i].bits;
    let body = body_of(mask);
    if !moves(mask) {
        r[i] = vec4(0.0);
        p[i] = vec4(0.0);
        dots[i] = 0.0;
        return;
    }
    let dt = params.dt;
    let xi = particles[i].x;
    let vi = motions[i].v;
    let shares = axis_shares(i, body);
    var kv = vec3(0.0);
    for (var k = 0u; k < SLOTS; k++) {
        if ((mask >> k) & 1u) == 0u {
            continue;
        }
        let j = slot_neighbour(i, body, k);
        let family = slot_family(k);
        let axis = implicit_axis(particles[j].x - xi, params.bodies[body].rest[family]);
        if axis.w < 0.0 {
            continue;
        }
        let u = axis.xyz;
        let g = axis.w;
        // Stiffness only (c = 0, dt = 1): K·(vᵢ − vⱼ) for this link.
        // A weighted body's link has its share of the family's stiffness (`link_weight`).
        let w = link_weight(shares, k);
        kv += implicit_link(vi - motions[j].v, u, g, w * params.bodies[body].stiffness[family], 0.0, 1.0);
    }
    let stiffness = params.bodies[body].volume_stiffness;
    if stiffness > 0.0 {
        var kvol = vec3(0.0);
        for (var q = 0u; q < 8u; q++) {
            let cell = cell_corners(body, i, q);
            if !cell.found || !cell_intact(cell.corners) {
                continue;
            }
            var values: array<vec3<f32>, 8>;
            for (var r = 0u; r < 8u; r++) {
                values[r] = motions[cell.corners[r]].v;
            }
            kvol += cell_block_row(body, cell.corners, q, values, stiffness);
        }
        kv += kvol;
    }
    let free_axes = wall_filter(xi, vi, forces[i].a);
    let b = dt * (forces[i].a * (1.0 / particle_inverse_mass(i, mask)) - dt * kv) * free_axes;
    let z = b * jacobi(i, mask);
    r[i] = vec4(b, 0.0);
    p[i] = vec4(z, filter_bits(free_axes));
    // A held axis ends the step at rest on the wall (Δv = −v there; the others start at 0).
    dv[i] = vec4(-vi * (1.0 - free_axes), 0.0);
    dots[i] = b.x * z.x + b.y * z.y + b.z * z.z;
}
