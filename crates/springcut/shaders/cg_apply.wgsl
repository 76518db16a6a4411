// Implicit Euler, CG: Ap = (M(1 + dt·drag) + dt·C + dt²·K)·p over the lattice stencil, and
// dots[i] = p·Ap. Pinned and inactive particles are identity rows (their p is 0). C and K hold
// the links' blocks and, for a body with a volume term, each intact cell's Gauss–Newton blocks
// c_V·∇J ∇Jᵀ and κV₀·∇J ∇Jᵀ (∇J at the step's start positions): row i gathers
// ∇_q J·((dt·c_V + dt²·κV₀)·Σ_r ∇_r J·p_r) over its cells, the cell's sum recomputed here for
// each of its corners (the CPU twin computes it once per cell; the same operations).
//
// Index safety: `i` is checked against the particle count, the length of every per-particle
// buffer; `j` is the neighbour of an alive slot (`slot_neighbour`), below the count too; the
// cells' corners are below it (`common/cells.wgsl`).

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read> particles: array<ParticleRecord>;
@group(0) @binding(2) var<storage, read> p: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> ap: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> dots: array<f32>;
// The segment table and each particle's row in it (`common/slots.wgsl`; mesh bodies only).
@group(0) @binding(5) var<storage, read> segments: array<Segment>;
@group(0) @binding(6) var<storage, read> segment_of: array<u32>;

@compute @workgroup_size(64)
fn cg_apply(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.particle_count {
        return;
    }
    let mask = particles[i].bits;
    let body = body_of(mask);
    let vi = p[i].xyz;
    if !moves(mask) {
        ap[i] = vec4(vi, 0.0);
        dots[i] = vi.x * vi.x + vi.y * vi.y + vi.z * vi.z;
        return;
    }
    let dt = params.dt;
    let xi = particles[i].x;
    let shares = axis_shares(i, body);
    var y = vi * ((1.0 / particle_inverse_mass(i, mask)) * (1.0 + dt * params.drag));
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
        // A weighted body's link has its share of the family's stiffness and damping.
        let w = link_weight(shares, k);
        y += implicit_link(vi - p[j].xyz, u, g, w * params.bodies[body].stiffness[family], w * params.bodies[body].damping[family], dt);
    }
    let stiffness = params.bodies[body].volume_stiffness;
    if stiffness > 0.0 {
        let coefficient = dt * params.bodies[body].volume_damping + dt * dt * stiffness;
        var yv = vec3(0.0);
        for (var q = 0u; q < 8u; q++) {
            let cell = cell_corners(body, i, q);
            if !cell.found || !cell_intact(cell.corners) {
                continue;
            }
            var values: array<vec3<f32>, 8>;
            for (var r = 0u; r < 8u; r++) {
                values[r] = p[cell.corners[r]].xyz;
            }
            yv += cell_block_row(body, cell.corners, q, values, coefficient);
        }
        y += yv;
    }
    // The axes held on a wall (`wall_filter`, from `implicit_rhs`) stay out of the solve.
    y = y * filter_of(p[i].w);
    ap[i] = vec4(y, 0.0);
    dots[i] = vi.x * y.x + vi.y * y.y + vi.z * y.z;
}
