// Implicit Euler, CG: Ap = (M(1 + dt·drag) + dt·C + dt²·K)·p over the lattice stencil, and
// dots[i] = p·Ap. Pinned and inactive particles are identity rows (their p is 0). C and K hold
// the links' blocks and, for a body with a volume term, each intact cell's Gauss–Newton blocks
// c_V·∇J ∇Jᵀ and κV₀·∇J ∇Jᵀ (∇J at the step's start positions): row i gathers
// ∇_q J·((dt·c_V + dt²·κV₀)·Σ_r ∇_r J·p_r) over its intact cells in the order of its corner
// number q in them, ∇J from the cell's term (`cell_terms`) and the cell's sum from
// `cg_cell_sums`, each computed once per cell; the CPU twin (`src/cpu/implicit.rs`) does the
// same operations in the same order.
//
// Index safety: `i` is checked against the particle count, the length of every per-particle
// buffer (`cells` and `sums` included when a body has a volume term); `j` is the neighbour of
// an alive slot (`slot_neighbour`), below the count too; a cell's minimum corner is below it
// (`common/cells.wgsl`).

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read> particles: array<ParticleRecord>;
@group(0) @binding(2) var<storage, read> p: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> ap: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> dots: array<f32>;
// The segment table and each particle's row in it (`common/slots.wgsl`; mesh bodies only).
@group(0) @binding(5) var<storage, read> segments: array<Segment>;
@group(0) @binding(6) var<storage, read> segment_of: array<u32>;
// The cells' terms (`cell_terms`) and their sums (`cg_cell_sums`), at their minimum corners.
@group(0) @binding(7) var<storage, read> cells: array<CellTerm>;
@group(0) @binding(8) var<storage, read> sums: array<f32>;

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
            let m = cell_minimum_corner(body, i, q);
            if m == NO_PARTICLE {
                continue;
            }
            let cell = cells[m];
            if cell.intact == 0u {
                continue;
            }
            let cof = mat3x3(cell.cof0, cell.cof1, cell.cof2);
            yv += corner_gradient(body, cof, q) * (coefficient * sums[m]);
        }
        y += yv;
    }
    // The axes held on a wall (`wall_filter`, from `implicit_rhs`) stay out of the solve.
    y = y * filter_of(p[i].w);
    ap[i] = vec4(y, 0.0);
    dots[i] = vi.x * y.x + vi.y * y.y + vi.z * y.z;
}
