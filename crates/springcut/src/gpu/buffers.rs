//! The GPU state: struct-of-arrays storage buffers, the uniform, the watchdog status and the
//! external-force list, plus readback.

use wgpu::util::DeviceExt;

use crate::error::Error;
use bytemuck::Zeroable;

use super::step::{XPBD_CELL_COLOURS, XPBD_LINK_COLOURS};
use crate::passes::Scheme;
use crate::state::State;
use crate::uniforms::{
    CgReduction, CgScalars, ContactStats, CutParams, CutStats, ExternalForce, ForceRecord, IndirectDispatch,
    KernelParams, PickParams, SegmentRecord, StepStatus, XpbdSweep,
};

/// Bytes of GPU memory per particle held by [`StateBuffers`]: three 16-byte records, each a
/// vec3 and one 32-bit field (`ParticleRecord`, `MotionRecord`, `ForceRecord` in
/// `shaders/common/params.wgsl`): position + topology word (alive mask, flags, pinned),
/// velocity + reach, acceleration + piece label. The inverse mass is not stored: it is the body's, or 0 with the pinned bit.
pub(crate) const BYTES_PER_PARTICLE: u64 = 16 + 16 + 16;
/// What XPBD adds: the step's start positions (16), 12 link multipliers and that of the cell
/// whose minimum corner the particle is (52).
pub(crate) const XPBD_BYTES_PER_PARTICLE: u64 = 16 + 52;
/// What implicit Euler adds: Δv, r, p, Ap (4 × 16) and a dot-product term (4).
pub(crate) const IMPLICIT_BYTES_PER_PARTICLE: u64 = 4 * 16 + 4;
/// What the volume term adds when a body has one (but for XPBD, which projects it): one
/// `CellTerm` per particle (`shaders/common/cells.wgsl`), the cell whose minimum corner it is,
/// written by `cell_terms` and gathered by `volume_forces`.
pub(crate) const CELL_TERM_BYTES: u64 = 48;
/// What implicit Euler adds when a body has a volume term: each cell's sum for the CG product
/// (`cg_cell_sums`), one per particle.
pub(crate) const CELL_SUM_BYTES: u64 = 4;
/// What the contact grid adds when particles collide: a rank and a sorted slot per particle, and
/// at most one bucket start per particle (the table is the largest power of two not above the
/// count, for 256 particles or more), plus a block sum per 64 buckets.
pub(crate) const GRID_BYTES_PER_PARTICLE: u64 = 4 + 4 + 4;
/// What the contact response adds: each particle's position change and contact count (its
/// velocity change borrows the acceleration record, free between integration and the forces).
/// The list of particles `collide_respond` answers adds 4 more.
pub(crate) const CONTACT_BYTES_PER_PARTICLE: u64 = 16 + 4;

/// Bytes an explicit step must move per particle at the least, each element read or written
/// once (neighbours' records come from cache): `integrate` reads the three records (48) and
/// writes position and velocity (24); `spring_forces` reads position and velocity with their
/// words (32) and writes acceleration and reach (16).
pub(crate) const EXPLICIT_TRAFFIC_PER_PARTICLE: u64 = 48 + 24 + 32 + 16;
/// What velocity Verlet's `kick` adds: reads the three records, writes the velocity.
pub(crate) const KICK_TRAFFIC_PER_PARTICLE: u64 = 48 + 12;
/// What the volume term adds when a body has one: `cell_terms` reads position and velocity
/// with their words (32, the other corners' from cache) and writes a cell term (48);
/// `volume_forces` reads the particle and force records (32) and its cell terms (48, the other
/// cells' from cache) and writes the acceleration (12).
pub(crate) const VOLUME_TRAFFIC_PER_PARTICLE: u64 = 32 + CELL_TERM_BYTES + 32 + CELL_TERM_BYTES + 12;

/// Particles one picking thread scans (`PICK_PER_THREAD` in `shaders/pick_nearest.wgsl`).
pub(crate) const PICK_PER_THREAD: u32 = 32;

/// Picking threads (and candidate slots) for `particles`: whole workgroups.
pub(crate) fn pick_candidates(particles: u32) -> u32 {
    particles.div_ceil(PICK_PER_THREAD).div_ceil(super::kernels::WORKGROUP).max(1) * super::kernels::WORKGROUP
}

/// Storage buffers of every per-particle field, each exactly `particles` elements long (the
/// kernels' index-safety argument relies on it).
#[derive(Debug)]
pub(crate) struct StateBuffers {
    pub(crate) particle_count: u32,
    /// The [`KernelParams`] uniform.
    pub(crate) params: wgpu::Buffer,
    /// `ParticleRecord`s: position, alive mask and flags.
    pub(crate) particles: wgpu::Buffer,
    /// `MotionRecord`s: velocity and reach (the longest alive link, written by
    /// `spring_forces`, read by `cut_links`).
    pub(crate) motions: wgpu::Buffer,
    /// `ForceRecord`s: acceleration and piece label. Between integration and the force passes
    /// the acceleration slot holds other things: an explicit step's start positions of the
    /// surface particles (for the sleep test), then the contact velocity change; the labelling
    /// kernels see the records as words (label = word 4i + 3).
    pub(crate) forces: wgpu::Buffer,
    pub(crate) status: wgpu::Buffer,
    /// The blade rectangle of the current cut.
    pub(crate) cut: wgpu::Buffer,
    /// Counters of the current cut and labelling.
    pub(crate) cut_stats: wgpu::Buffer,
    /// The picking ray.
    pub(crate) pick: wgpu::Buffer,
    /// Each picking thread's nearest hit, (distance bits, index); see `shaders/pick_nearest.wgsl`.
    pub(crate) pick_candidates: wgpu::Buffer,
    /// Where the candidates are copied for reading, kept so that a pick is one submission.
    pub(crate) pick_staging: wgpu::Buffer,
    /// XPBD: positions at the start of the step (one per particle when the integrator is
    /// XPBD, otherwise one element).
    pub(crate) prev: wgpu::Buffer,
    /// XPBD: one multiplier per link (12 per particle), likewise.
    pub(crate) lambda: wgpu::Buffer,
    /// XPBD: the `XpbdSweep` uniform of each of the 24 link colour dispatches, then of the 8
    /// cell colour dispatches (`xpbd_volume`).
    pub(crate) xpbd_sweeps: Vec<wgpu::Buffer>,
    /// Implicit Euler: Δv, r, p, Ap (one vec4 per particle each when the integrator is
    /// implicit Euler, otherwise one), the dot-product terms and the CG scalars.
    pub(crate) cg_vectors: [wgpu::Buffer; 4],
    pub(crate) dots: wgpu::Buffer,
    pub(crate) cg: wgpu::Buffer,
    /// Implicit Euler: the `CgReduction` uniform of each stage (0 setup, 1 p·Ap, 2 r·z).
    pub(crate) cg_reductions: Vec<wgpu::Buffer>,
    /// Contact grid (one element each while particles do not collide): each particle's rank in
    /// its bucket, the bucket starts (table + 1), the scan's block sums, the sorted particles.
    pub(crate) ranks: wgpu::Buffer,
    pub(crate) starts: wgpu::Buffer,
    pub(crate) block_sums: wgpu::Buffer,
    pub(crate) sorted: wgpu::Buffer,
    /// Each sorted slot's contact position change and count (zero from `collide_particles`,
    /// the rest from `collide_respond`).
    pub(crate) corrections: wgpu::Buffer,
    /// The sorted slots `collide_particles` lists for `collide_respond`.
    pub(crate) responders: wgpu::Buffer,
    /// `ContactStats` of the last step.
    pub(crate) contact_stats: wgpu::Buffer,
    /// `collide_respond`'s indirect dispatch.
    pub(crate) respond_dispatch: wgpu::Buffer,
    /// The indirect dispatches of `collide_particles` and `apply_contacts` (x, y, z, pad each),
    /// sized by `grid_scan_sums` to the particles sorted.
    pub(crate) pass_dispatch: wgpu::Buffer,
    /// Grows when more particles are forced at once than it holds.
    pub(crate) external: wgpu::Buffer,
    pub(crate) external_capacity: u32,
    /// The volume term's `CellTerm`s, one per particle when a body has a volume term and the
    /// scheme takes it as a force (not XPBD), otherwise one element.
    pub(crate) cell_terms: wgpu::Buffer,
    /// Implicit Euler: each cell's Σ_r ∇_r J·p_r (one per particle when a body has a volume
    /// term, otherwise one element).
    pub(crate) cell_sums: wgpu::Buffer,
    /// The mesh bodies' [`SegmentRecord`]s (`uniforms::segment_table`; one zero record while
    /// no body is sparse).
    pub(crate) segments: wgpu::Buffer,
    /// Each particle's row in `segments` (one element while no body is sparse).
    pub(crate) segment_of: wgpu::Buffer,
    /// Bytes of the two above when a body is sparse, else 0.
    pub(crate) segment_bytes: u64,
}

/// A buffer of [`StateBuffers`] as the kernel tables (`src/gpu/kernels/mod.rs`) name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum BufferId {
    Params,
    Particles,
    Motions,
    Forces,
    Status,
    Cut,
    CutStats,
    Pick,
    PickCandidates,
    Prev,
    Lambda,
    /// One per colour: a kernel binding it gets a bind group per colour.
    XpbdSweeps,
    /// Implicit Euler's vectors Δv, r, p and Ap.
    Dv,
    R,
    P,
    Ap,
    Dots,
    Cg,
    /// One per stage: a kernel binding it gets a bind group per stage.
    CgReductions,
    Ranks,
    Starts,
    BlockSums,
    Sorted,
    Corrections,
    Responders,
    ContactStats,
    RespondDispatch,
    PassDispatch,
    External,
    /// The volume term's cell terms.
    CellTerms,
    /// Implicit Euler's per-cell sums.
    CellSums,
    /// The segment table and each particle's row in it (mesh bodies).
    Segments,
    SegmentOf,
}

const STORAGE: wgpu::BufferUsages =
    wgpu::BufferUsages::STORAGE.union(wgpu::BufferUsages::COPY_SRC).union(wgpu::BufferUsages::COPY_DST);

impl StateBuffers {
    /// Uploads `state` and the segment table (`uniforms::segment_table`: the records and each
    /// particle's row, both empty without mesh bodies); fails with [`Error::TooLarge`] when a
    /// buffer would exceed the device's limits.
    pub(crate) fn new(
        device: &wgpu::Device,
        params: &KernelParams,
        scheme: Scheme,
        state: &State,
        (segment_table, rows): (&[SegmentRecord], &[u32]),
    ) -> Result<Self, Error> {
        let n = state.len() as u64;
        check_fits(device, n)?;
        let xpbd = matches!(scheme, Scheme::Xpbd { .. });
        let implicit = matches!(scheme, Scheme::Implicit { .. });
        let init = |label: &str, contents: &[u8], usage| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents, usage })
        };
        let external_capacity = 16;
        let contacts = params.contacts();
        let table = params.grid_table_size as usize;
        let per_particle = |bytes: usize| vec![0u8; if contacts { n as usize * bytes } else { bytes }];
        let external = vec![ExternalForce::zeroed(); external_capacity as usize];
        Ok(Self {
            particle_count: n as u32,
            params: init(
                "params",
                bytemuck::bytes_of(params),
                wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            ),
            particles: init("particles", bytemuck::cast_slice(&state.particle_records()), STORAGE),
            motions: init("motions", bytemuck::cast_slice(&state.motion_records()), STORAGE),
            // Each intact body is one piece (and one sleep bin) until the first labelling.
            forces: init(
                "forces",
                bytemuck::cast_slice(
                    &state
                        .initial_labels(params)
                        .into_iter()
                        .map(|label| ForceRecord { a: [0.0; 3], label })
                        .collect::<Vec<_>>(),
                ),
                STORAGE,
            ),
            status: init("status", bytemuck::bytes_of(&StepStatus::HEALTHY), STORAGE),
            cut: init(
                "cut",
                bytemuck::bytes_of(&CutParams::zeroed()),
                wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            ),
            cut_stats: init("cut stats", bytemuck::bytes_of(&CutStats::default()), STORAGE),
            pick: init(
                "pick",
                bytemuck::bytes_of(&PickParams::zeroed()),
                wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            ),
            pick_candidates: init("pick candidates", &vec![0u8; pick_candidates(n as u32) as usize * 8], STORAGE),
            pick_staging: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("pick staging"),
                size: pick_candidates(n as u32) as u64 * 8,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            prev: init("xpbd prev", &vec![0u8; if xpbd { n as usize * 16 } else { 16 }], STORAGE),
            lambda: init("xpbd lambda", &vec![0u8; if xpbd { n as usize * 52 } else { 52 }], STORAGE),
            cg_vectors: std::array::from_fn(|_| {
                init("cg vector", &vec![0u8; if implicit { n as usize * 16 } else { 16 }], STORAGE)
            }),
            dots: init("cg dots", &vec![0u8; if implicit { n as usize * 4 } else { 4 }], STORAGE),
            cg: init("cg", bytemuck::bytes_of(&CgScalars::default()), STORAGE),
            cg_reductions: (0..3u32)
                .map(|stage| {
                    let reduction = CgReduction { stage, ..CgReduction::zeroed() };
                    init("cg stage", bytemuck::bytes_of(&reduction), wgpu::BufferUsages::UNIFORM)
                })
                .collect(),
            xpbd_sweeps: (0..(XPBD_LINK_COLOURS + XPBD_CELL_COLOURS) as u32)
                .map(|colour| {
                    let sweep = XpbdSweep { colour, ..XpbdSweep::zeroed() };
                    init("xpbd colour", bytemuck::bytes_of(&sweep), wgpu::BufferUsages::UNIFORM)
                })
                .collect(),
            ranks: init("grid ranks", &per_particle(4), STORAGE),
            // Zero: the counters of the first step's `grid_enter`.
            starts: init("grid starts", &vec![0u8; if contacts { (table + 1) * 4 } else { 4 }], STORAGE),
            block_sums: init(
                "grid block sums",
                &vec![0u8; if contacts { table / super::step::SCAN_BLOCK as usize * 4 } else { 4 }],
                STORAGE,
            ),
            sorted: init("grid sorted", &per_particle(4), STORAGE),
            corrections: init("contact corrections", &per_particle(16), STORAGE),
            responders: init("contact responders", &per_particle(4), STORAGE),
            contact_stats: init("contact stats", bytemuck::bytes_of(&ContactStats::default()), STORAGE),
            respond_dispatch: init(
                "respond dispatch",
                bytemuck::bytes_of(&IndirectDispatch::default()),
                STORAGE | wgpu::BufferUsages::INDIRECT,
            ),
            pass_dispatch: init(
                "contact pass dispatches",
                bytemuck::bytes_of(&[IndirectDispatch::default(); 2]),
                STORAGE | wgpu::BufferUsages::INDIRECT,
            ),
            external: init("external forces", bytemuck::cast_slice(&external), STORAGE),
            cell_terms: init(
                "cell terms",
                &vec![0u8; if cell_terms(params, scheme) { n as usize } else { 1 } * CELL_TERM_BYTES as usize],
                STORAGE,
            ),
            cell_sums: init(
                "cell sums",
                &vec![0u8; if implicit && params.volume() { n as usize } else { 1 } * CELL_SUM_BYTES as usize],
                STORAGE,
            ),
            external_capacity,
            segments: if segment_table.is_empty() {
                init("segments", bytemuck::bytes_of(&SegmentRecord::zeroed()), STORAGE)
            } else {
                init("segments", bytemuck::cast_slice(segment_table), STORAGE)
            },
            segment_of: init("segment of", bytemuck::cast_slice(if rows.is_empty() { &[0u32] } else { rows }), STORAGE),
            segment_bytes: std::mem::size_of_val(segment_table) as u64 + std::mem::size_of_val(rows) as u64,
        })
    }

    /// The buffer `id` names; of those with one buffer per dispatch (colours, stages), the
    /// `instance`th (the others have one).
    pub(crate) fn buffer(&self, id: BufferId, instance: usize) -> &wgpu::Buffer {
        use BufferId::*;
        match id {
            Params => &self.params,
            Particles => &self.particles,
            Motions => &self.motions,
            Forces => &self.forces,
            Status => &self.status,
            Cut => &self.cut,
            CutStats => &self.cut_stats,
            Pick => &self.pick,
            PickCandidates => &self.pick_candidates,
            Prev => &self.prev,
            Lambda => &self.lambda,
            XpbdSweeps => &self.xpbd_sweeps[instance],
            Dv => &self.cg_vectors[0],
            R => &self.cg_vectors[1],
            P => &self.cg_vectors[2],
            Ap => &self.cg_vectors[3],
            Dots => &self.dots,
            Cg => &self.cg,
            CgReductions => &self.cg_reductions[instance],
            Ranks => &self.ranks,
            Starts => &self.starts,
            BlockSums => &self.block_sums,
            Sorted => &self.sorted,
            Corrections => &self.corrections,
            Responders => &self.responders,
            ContactStats => &self.contact_stats,
            RespondDispatch => &self.respond_dispatch,
            PassDispatch => &self.pass_dispatch,
            External => &self.external,
            CellTerms => &self.cell_terms,
            CellSums => &self.cell_sums,
            Segments => &self.segments,
            SegmentOf => &self.segment_of,
        }
    }

    /// How many buffers `id` names: one per colour or stage, otherwise 1.
    pub(crate) fn instances(&self, id: BufferId) -> usize {
        match id {
            BufferId::XpbdSweeps => self.xpbd_sweeps.len(),
            BufferId::CgReductions => self.cg_reductions.len(),
            _ => 1,
        }
    }

    /// Replaces the external-force list; returns true when the buffer was reallocated (and
    /// bind groups over it must be rebuilt).
    pub(crate) fn set_external(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        forces: &[ExternalForce],
    ) -> bool {
        let grown = forces.len() as u32 > self.external_capacity;
        if grown {
            self.external_capacity = (forces.len() as u32).next_power_of_two();
            self.external = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("external forces"),
                size: self.external_capacity as u64 * std::mem::size_of::<ExternalForce>() as u64,
                usage: STORAGE,
                mapped_at_creation: false,
            });
        }
        if !forces.is_empty() {
            queue.write_buffer(&self.external, 0, bytemuck::cast_slice(forces));
        }
        grown
    }
}

/// Whether the step computes the volume term's cell terms (`cell_terms`): a body has a volume
/// term and the scheme takes it as a force (XPBD projects it instead).
pub(crate) fn cell_terms(params: &KernelParams, scheme: Scheme) -> bool {
    params.volume() && !matches!(scheme, Scheme::Xpbd { .. })
}

/// Fails with [`Error::TooLarge`] when a per-particle buffer of `particles` `vec4`s would
/// exceed the device's limits.
pub(crate) fn check_fits(device: &wgpu::Device, particles: u64) -> Result<(), Error> {
    let limits = device.limits();
    let largest = particles * 16;
    let cap = limits.max_storage_buffer_binding_size.min(limits.max_buffer_size);
    if largest > cap {
        return Err(Error::TooLarge {
            particles,
            message: format!(
                "a per-particle buffer would take {largest} bytes, over this device's limit of {cap} \
                 ({} particles at most); increase the spacing or use the CPU backend",
                cap / 16
            ),
        });
    }
    Ok(())
}

/// Copies `buffer` back to the host. Blocks until the GPU is done.
pub(crate) fn read_back<T: bytemuck::Pod>(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    buffer: &wgpu::Buffer,
) -> Result<Vec<T>, Error> {
    let size = buffer.size();
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("readback") });
    encoder.copy_buffer_to_buffer(buffer, 0, &staging, 0, size);
    queue.submit([encoder.finish()]);
    map_read(device, &staging)
}

/// Waits for the submitted work, then copies a `MAP_READ` buffer's contents out and unmaps it.
pub(crate) fn map_read<T: bytemuck::Pod>(device: &wgpu::Device, staging: &wgpu::Buffer) -> Result<Vec<T>, Error> {
    let (tx, rx) = std::sync::mpsc::channel();
    staging.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| Error::gpu_because("waiting for the GPU", e))?;
    rx.recv()
        .map_err(|_| Error::gpu("reading a buffer back: the readback callback never ran"))?
        .map_err(|e| Error::gpu_because("mapping a readback buffer", e))?;
    let data = {
        let view = staging.get_mapped_range(..).map_err(|e| Error::gpu_because("reading a mapped buffer", e))?;
        bytemuck::cast_slice(&view).to_vec()
    };
    staging.unmap();
    Ok(data)
}
