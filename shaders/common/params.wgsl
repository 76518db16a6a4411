// Shared by every kernel: the uniform, the watchdog status, flag bits and integrator codes.
// Mirrored in Rust by `GpuParams`, `GpuStatus` and `GpuExternalForce` (src/params.rs); a test
// compares the layouts.

// One body's lattice and material (`GpuBody`): bodies own consecutive index ranges, so slot k's
// neighbour inside a body is i + its offset_k.
struct Body {
    lattice: vec4<u32>,            // nx, ny, nz, index of the body's first particle
    rest: vec4<f32>,               // rest length per family, inverse mass of a free particle
    stiffness_damping: vec4<f32>,  // stiffness per family, axial damping
    slot_offsets: array<vec4<i32>, 6>, // index offset of slot k at [k / 4][k % 4]
    collision: vec4<f32>,          // collision radius of its particles, -, -, -
}

const MAX_BODIES: u32 = 16u;

struct Params {
    counts: vec4<u32>,             // particle count, body count, -, -
    gravity_dt: vec4<f32>,         // gravity, dt
    wind_drag: vec4<f32>,          // wind velocity, linear drag (1/s)
    room_min_restitution: vec4<f32>,
    room_max_friction: vec4<f32>,
    mode: vec4<u32>,               // integrator code, external force count, solver iterations, -
    limits: vec4<f32>,             // watchdog speed limit, CG tolerance, sleep speed (0: never), sleep steps
    contact: vec4<f32>,            // inverse grid cell size, largest contact distance, restitution, friction
    grid: vec4<u32>,               // hash table size (a power of two, a multiple of 256), contacts on, -, -
    bodies: array<Body, MAX_BODIES>,
}

// The neighbour of particle i at a slot's index offset (`Body.slot_offsets`). Only for
// alive slots: a slot's bit is set only where the neighbour exists (the lattice's full masks;
// cuts only clear bits), so the index is in range.
fn neighbour_at(i: u32, offset: i32) -> u32 {
    return u32(i32(i) + offset);
}

struct Status {
    clock: u32,                    // steps completed
    first_bad_step: atomic<u32>,   // u32::MAX while healthy
    bad_kind: atomic<u32>,         // 1 exploded, 2 non-finite
    asleep: u32,                   // sleep bins asleep during this step (`advance_clock`)
    last_moved: array<atomic<u32>, 32>, // per sleep bin, the last step in which a particle moved
}

// `Status` for kernels that only read it.
struct StatusView {
    clock: u32,
    first_bad_step: u32,
    bad_kind: u32,
    asleep: u32,
    last_moved: array<u32, 32>,
}

// Sleeping: pieces are hashed by label into 32 bins (`sleep_bin`). A particle that moves
// faster than the sleep speed stamps its bin with the step (`mark_moving`); at the start of
// each step `advance_clock` puts the bins unstamped for `sleep steps` to sleep, and every
// kernel of the step leaves their particles alone. The decision is made on the device, step
// by step, so it does not depend on how the host batches steps. Labels name whole pieces (a
// stale label a union of today's pieces: cuts only split), so a bin is a union of whole pieces,
// which no alive link joins to another: freezing it changes nothing for the rest, and waking
// it (the host) resumes exactly where it stopped.
fn sleep_bin(label: u32) -> u32 {
    return 1u << (label % 32u);
}

fn in_sleeping_bin(asleep: u32, label: u32) -> bool {
    return asleep != 0u && (asleep & sleep_bin(label)) != 0u;
}

// One blade position or step: the rectangle origin + u·edge + v·along, u in [0, length],
// v in [0, depth], in the plane with unit normal `normal`.
struct CutParams {
    origin_length: vec4<f32>,
    edge_depth: vec4<f32>,
    along: vec4<f32>,
    normal_tolerance: vec4<f32>,   // normal, absolute tolerance of the culling tests
    box_min: vec4<f32>,            // bounding box of the rectangle (not inflated)
    box_max: vec4<f32>,
    mode: vec4<u32>,               // culling on (1) or off (0), -, -, -
}

struct CutStats {
    particles_tested: atomic<u32>,
    links_tested: atomic<u32>,
    links_cut: atomic<u32>,
    labels_changed: atomic<u32>,
}

const NO_LABEL: u32 = 0xffffffffu;

// The contacts of the last step (`GpuContactStats`), reset by `grid_scan_sums`.
struct ContactStats {
    pairs: atomic<u32>,            // contact pairs, each once
    max_penetration: atomic<u32>,  // bits of the deepest overlap (non-negative f32s order as u32s)
    responders: atomic<u32>,       // slots listed for `collide_respond`
    pad: u32,
}

// `collide_respond`'s workgroups, an indirect dispatch (`GpuDispatch`): written by
// `collide_particles`, reset by `grid_scan_sums`.
struct Dispatch {
    x: atomic<u32>,
    y: u32,
    z: u32,
    pad: u32,
}

// A picking ray: origin and sphere radius, unit direction.
struct PickParams {
    origin_radius: vec4<f32>,
    direction: vec4<f32>,
}

struct PickResult {
    distance_bits: atomic<u32>,    // u32::MAX when nothing was hit
    index: atomic<u32>,
}

// Distance along the ray to the sphere around `centre`, 0 when the origin is inside, -1 for a
// miss. The same operations as `Ray::hit_sphere`.
fn sphere_hit(centre: vec3<f32>, origin: vec3<f32>, d: vec3<f32>, radius: f32) -> f32 {
    let oc = origin - centre;
    let b = oc.x * d.x + oc.y * d.y + oc.z * d.z;
    let c = oc.x * oc.x + oc.y * oc.y + oc.z * oc.z - radius * radius;
    if c <= 0.0 {
        return 0.0;
    }
    let disc = b * b - c;
    if disc < 0.0 || b > 0.0 {
        return -1.0;
    }
    return -b - sqrt(disc);
}

// A user force on one particle: constant `force` plus a spring of `stiffness` towards `anchor`
// (dragging), so F = force + stiffness · (anchor − x).
struct ExternalForce {
    force: vec3<f32>,
    index: u32,
    anchor: vec3<f32>,
    stiffness: f32,
}

// The state is three 16-byte records per particle (48 bytes; `StateBuffers` in
// src/gpu/buffers.rs): each vec3 shares its record with one 32-bit field. Kernels read and
// write the members, never the whole record, so a thread that writes its own `bits`, `reach`
// or `label` never races with a neighbour reading its `x`, `v` or `a` (disjoint bytes).
struct Particle {
    x: vec3<f32>,
    bits: u32,                     // alive-link mask (bits 0..23), FLAG_* (24..27), body (28..31)
}

struct Motion {
    v: vec3<f32>,
    reach: f32,                    // longest alive link (for the blade's culling)
}

struct Force {
    a: vec3<f32>,
    label: u32,                    // piece label (an atomic word 4i + 3 for the labelling)
}

const MASK_BITS: u32 = 0x00ffffffu;
const FLAG_ACTIVE: u32 = 0x01000000u;
const FLAG_SELECTED: u32 = 0x02000000u;
const FLAG_PINNED: u32 = 0x04000000u;
const BODY_SHIFT: u32 = 28u;

// The body a particle belongs to, from the top four bits of its topology word: always below
// MAX_BODIES, so indexing `params.bodies` with it is in bounds.
fn body_of(bits: u32) -> u32 {
    return bits >> BODY_SHIFT;
}

// Pinned particles have no inverse mass; every other one its body's (`Body.rest.w`).
fn inverse_mass(bits: u32, free: f32) -> f32 {
    return select(free, 0.0, (bits & FLAG_PINNED) != 0u);
}

// Active and free to move.
fn moves(bits: u32) -> bool {
    return (bits & (FLAG_ACTIVE | FLAG_PINNED)) == FLAG_ACTIVE;
}

const INTEGRATOR_SEED_VERLET: u32 = 0u;
const INTEGRATOR_SYMPLECTIC_EULER: u32 = 1u;
const INTEGRATOR_EXPLICIT_EULER: u32 = 2u;
const INTEGRATOR_VELOCITY_VERLET: u32 = 3u;
const INTEGRATOR_XPBD: u32 = 4u;
const INTEGRATOR_IMPLICIT_EULER: u32 = 5u;

const WORKGROUP: u32 = 64u;
// The most workgroups of a dispatch along one axis (`MAX_GROUPS_PER_DIM` in Rust).
const MAX_GROUPS: u32 = 65535u;

// Kernels dispatch a 2D grid of 1D workgroups so that more than 65535 · 64 particles fit.
fn thread_index(gid: vec3<u32>, groups: vec3<u32>) -> u32 {
    return gid.x + gid.y * groups.x * WORKGROUP;
}

// Implicit Euler's conjugate-gradient scalars (one per engine; see `cg_reduce.wgsl`).
struct Cg {
    rr: f32,          // r·r now
    rr0: f32,         // r·r at the start of the step
    pap: f32,         // p·Ap
    alpha: f32,
    beta: f32,
    done: u32,        // 1 once rr <= tolerance²·rr0 (or nothing to solve)
    iterations: u32,  // CG iterations that changed the solution this step
    pad: u32,
}

// A link's unit direction u from xᵢ towards xⱼ (e = xⱼ − xᵢ) and its geometric factor
// g = max(0, 1 − L0/L) for `implicit_link`; w < 0 for a zero-length link, which is skipped.
fn implicit_axis(e: vec3<f32>, rest: f32) -> vec4<f32> {
    let len = sqrt(e.x * e.x + e.y * e.y + e.z * e.z);
    if len == 0.0 {
        return vec4(0.0, 0.0, 0.0, -1.0);
    }
    return vec4(e * (1.0 / len), max(0.0, 1.0 - rest / len));
}

// Implicit Euler's matrix applied to one link's share: dt·c·(u·d)u + dt²·k·((u·d)u + g·(d − (u·d)u))
// with d the difference of the two ends' vectors and g = max(0, 1 − L0/L) (the geometric
// stiffness, dropped for compressed links so the matrix stays positive definite).
fn implicit_link(d: vec3<f32>, u: vec3<f32>, g: f32, k: f32, c: f32, dt: f32) -> vec3<f32> {
    let ud = u.x * d.x + u.y * d.y + u.z * d.z;
    let along = ud * u;
    return (dt * c) * along + (dt * dt * k) * (along + g * (d - along));
}
