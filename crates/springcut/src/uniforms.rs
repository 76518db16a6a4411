//! What the kernels read and write, as the host sees it: `#[repr(C)]` + [`bytemuck::Pod`]
//! mirrors of the structs in `shaders/common/params.wgsl`, field for field and name for name
//! (the CPU twins read the same structs), and the packing of a scene into [`KernelParams`].
//!
//! A WGSL `vec3` followed by a scalar shares one 16-byte row: here `[f32; 3]` (or `[u32; 3]`)
//! and the scalar, and `_pad*` fields fill what a row leaves over, so no padding is implicit. The
//! tests in `src/shaders.rs` compare every struct's size and offsets with naga's layout, by name.

use bytemuck::Zeroable;

use crate::lattice::{self, Layout};
use crate::params::{Integrator, MAX_BODIES};
use crate::scene::Scene;

/// Mirrors `struct BodyParams` in `shaders/common/params.wgsl`: one body's lattice and
/// material.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct BodyParams {
    /// Particles along x, y and z.
    pub dims: [u32; 3],
    /// Index of the body's first particle.
    pub base: u32,
    /// Rest length per family (structural, shear, bend).
    pub rest: [f32; 3],
    /// Inverse mass of a free particle with all 8 of its cells (a pinned one has none).
    pub inverse_mass: f32,
    /// Stiffness per family, of a link with all the cells it borders.
    pub stiffness: [f32; 3],
    /// κ·V₀ of a cell ([`crate::LatticeConstants::volume_stiffness`]; 0: no volume term).
    pub volume_stiffness: f32,
    /// Axial damping per family, of a link with all its cells.
    pub damping: [f32; 3],
    /// The volume term's damping ([`crate::LatticeConstants::volume_damping`]).
    pub volume_damping: f32,
    /// Index offset of each of the 24 slots (`Lattice::index_offset`) at `[k / 4][k % 4]`: a
    /// thread finds slot `k`'s neighbour as `i + offset` without computing its coordinates.
    pub slot_offsets: [[i32; 4]; 6],
    /// Collision radius of the body's particles.
    pub collision_radius: f32,
    /// 1 when links and masses are weighed by the cells they border (elastic materials,
    /// [`crate::LatticeConstants::weighted`]), else 0.
    pub weighted: u32,
    /// Where a mesh body's segments start in the segment table ([`SegmentRecord`]s of every
    /// body); [`NOT_SPARSE`] for a full box, whose kernels take the offsets above.
    pub first_segment: u32,
    pub _pad2: f32,
}

impl BodyParams {
    /// The fields that say where the body lies in the arrays: its lattice's dims and slot
    /// offsets, its first particle, its first segment (`segments` counts the rows before it).
    fn place(&mut self, span: &lattice::Span, segments: &mut u32) {
        let l = &span.lattice;
        self.dims = l.dims;
        self.base = span.base as u32;
        self.slot_offsets = std::array::from_fn(|q| std::array::from_fn(|r| l.index_offset(4 * q + r) as i32));
        self.first_segment = match l.as_sparse() {
            Some(sparse) => {
                *segments += sparse.segments().len() as u32;
                *segments - sparse.segments().len() as u32
            }
            None => NOT_SPARSE,
        };
    }
}

/// [`BodyParams::first_segment`] of a full box (`NOT_SPARSE` in WGSL).
pub(crate) const NOT_SPARSE: u32 = u32::MAX;

/// Mirrors `struct Segment` in `shaders/common/params.wgsl`: one [`lattice::Segment`] of a mesh
/// body in global indices (112 bytes). Inside it, slot `k`'s neighbour of particle `i` is
/// `i + offsets[k / 4][k % 4]` and `i` sits at lattice coordinates `start + (i − first, 0, 0)`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct SegmentRecord {
    /// Index offset of each slot's neighbour at `[k / 4][k % 4]`.
    pub offsets: [[i32; 4]; 6],
    /// Lattice coordinates (the body's own) of the first particle.
    pub start: [i32; 3],
    /// Global index of the first particle.
    pub first: u32,
}

/// The segment table of every mesh body of `layout`, one after the other, and each particle's
/// row in it (0 for particles of full boxes, which never read it); both empty when no body is
/// sparse. Body `b`'s first row is [`BodyParams::first_segment`] as [`KernelParams::new`] sets it.
#[cfg(feature = "gpu")]
pub(crate) fn segment_table(layout: &Layout) -> (Vec<SegmentRecord>, Vec<u32>) {
    if layout.spans().iter().all(|s| s.lattice.as_sparse().is_none()) {
        return (Vec::new(), Vec::new());
    }
    let mut table = Vec::new();
    let mut rows = vec![0u32; layout.len()];
    for span in layout.spans() {
        let Some(sparse) = span.lattice.as_sparse() else { continue };
        let first = table.len() as u32;
        table.extend(sparse.segments().iter().map(|s| SegmentRecord {
            offsets: std::array::from_fn(|q| std::array::from_fn(|r| s.offsets[4 * q + r])),
            start: s.start.to_array(),
            first: span.base as u32 + s.first,
        }));
        for (row, &seg) in rows[span.range()].iter_mut().zip(sparse.segment_of()) {
            *row = first + seg;
        }
    }
    (table, rows)
}

/// Mirrors `struct KernelParams` in `shaders/common/params.wgsl`: the one uniform of every
/// kernel, GPU and CPU twin alike.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct KernelParams {
    pub particle_count: u32,
    pub body_count: u32,
    /// 1 when a body has a volume term (`volume_stiffness` > 0): `volume_forces` runs; else 0
    /// and it is not dispatched.
    pub volume_on: u32,
    pub _pad1: u32,
    /// m/s².
    pub gravity: [f32; 3],
    /// Length of one step in seconds.
    pub dt: f32,
    /// Wind velocity (m/s).
    pub wind: [f32; 3],
    /// Linear drag coefficient (1/s) towards the wind's velocity.
    pub drag: f32,
    /// The room's minimum corner.
    pub room_min: [f32; 3],
    /// Restitution of the room's walls.
    pub wall_restitution: f32,
    /// The room's maximum corner.
    pub room_max: [f32; 3],
    /// Friction coefficient of the room's walls.
    pub wall_friction: f32,
    /// The integrator's code ([`integrator_code`], `INTEGRATOR_*` in WGSL); the host matches
    /// on the typed [`Integrator`] and nothing decodes this.
    pub integrator: u32,
    /// Entries of the external-force list.
    pub external_force_count: u32,
    /// Solver iterations (XPBD sweeps, implicit Euler's most CG iterations).
    pub iterations: u32,
    pub _pad2: u32,
    /// Speed above which the watchdog calls the state exploded ([`speed_limit`]).
    pub speed_limit: f32,
    /// Implicit Euler's CG stops once the residual fell by this factor.
    pub tolerance: f32,
    /// Sleep speed (0: nothing sleeps); see `sleep_bin` in `shaders/common/params.wgsl`.
    pub sleep_speed: f32,
    /// Steps of quiet before a sleep bin sleeps.
    pub sleep_steps: u32,
    /// Inverse edge of a contact grid cell (cells a little over twice the largest contact
    /// distance, [`CELL_PER_REACH`]).
    pub inverse_cell_size: f32,
    /// The largest contact distance (sum of two radii).
    pub contact_distance: f32,
    pub contact_restitution: f32,
    pub contact_friction: f32,
    /// Hash table size of the contact grid (a power of two, a multiple of 256).
    pub grid_table_size: u32,
    /// Particles collide (1) or not (0).
    pub contacts_on: u32,
    pub _pad3: u32,
    pub _pad4: u32,
    /// Every body's constants, indexed by the body bits of the topology word.
    pub bodies: [BodyParams; MAX_BODIES],
}

impl KernelParams {
    /// The uniform of `scene` laid out as `layout`.
    /// These parameters (a whole scene's) for a part of it: `layout` holds parts of the bodies
    /// `bodies` names, in order (a rank's subdomain, `crate::distributed`). Each body keeps its
    /// constants (masses, springs, volume term are the whole body's); where it lies changes.
    pub(crate) fn for_part(&self, layout: &Layout, bodies: &[usize]) -> Self {
        let mut part = *self;
        let mut segments = 0u32;
        part.bodies = [BodyParams::zeroed(); MAX_BODIES];
        for ((slot, &b), span) in part.bodies.iter_mut().zip(bodies).zip(layout.spans()) {
            *slot = self.bodies[b];
            slot.place(span, &mut segments);
        }
        part.particle_count = layout.len() as u32;
        part.body_count = bodies.len() as u32;
        part.grid_table_size = grid_table_size(layout.len(), layout.surface_len());
        part
    }

    pub(crate) fn new(scene: &Scene, layout: &Layout) -> Self {
        let (r, f, sim) = (&scene.room, &scene.forces, &scene.sim);
        let mut bodies = [BodyParams::zeroed(); MAX_BODIES];
        let mut segments = 0u32;
        for ((slot, body), span) in bodies.iter_mut().zip(&scene.bodies).zip(layout.spans()) {
            let (p, l) = (body.spacing, &span.lattice);
            let constants = body.constants(l);
            *slot = BodyParams {
                rest: lattice::Family::ALL.map(|family| family.rest_length(p)),
                // The GPU derives every free particle's inverse mass from this and a pinned bit.
                inverse_mass: 1.0 / body.particle_mass(l),
                stiffness: constants.stiffness.map(|k| k as f32),
                volume_stiffness: constants.volume_stiffness as f32,
                damping: constants.damping.map(|c| c as f32),
                volume_damping: constants.volume_damping as f32,
                weighted: constants.weighted as u32,
                collision_radius: scene.collision.radius_of(body),
                ..BodyParams::zeroed()
            };
            slot.place(span, &mut segments);
        }
        let c = &scene.collision;
        // The largest contact distance R; grid cells a little over 2R wide, so that the cells from
        // x − R to x + R are at most two per axis however the products round.
        let reach = scene.bodies.iter().map(|b| 2.0 * c.radius_of(b)).fold(0.0, f32::max);
        Self {
            particle_count: layout.len() as u32,
            body_count: scene.bodies.len() as u32,
            gravity: f.gravity.to_array(),
            dt: sim.dt,
            wind: f.wind.to_array(),
            drag: f.drag,
            room_min: r.min.to_array(),
            wall_restitution: r.restitution,
            room_max: r.max.to_array(),
            wall_friction: r.friction,
            integrator: integrator_code(sim.integrator),
            external_force_count: 0,
            iterations: sim.iterations,
            speed_limit: speed_limit(scene),
            tolerance: sim.tolerance,
            sleep_speed: sim.sleep_speed,
            sleep_steps: (sim.sleep_after / sim.dt).ceil().max(1.0) as u32,
            inverse_cell_size: 1.0 / (CELL_PER_REACH * reach),
            contact_distance: reach,
            contact_restitution: c.restitution,
            contact_friction: c.friction,
            grid_table_size: grid_table_size(layout.len(), layout.surface_len()),
            contacts_on: c.enabled as u32,
            volume_on: bodies.iter().any(|b| b.volume_stiffness > 0.0) as u32,
            bodies,
            ..Self::zeroed()
        }
    }

    /// Whether particles collide.
    pub(crate) fn contacts(&self) -> bool {
        self.contacts_on == 1
    }

    /// Whether a body has a volume term (`volume_forces` runs).
    pub(crate) fn volume(&self) -> bool {
        self.volume_on == 1
    }
}

/// The code the kernels switch on for `integrator` (`INTEGRATOR_*` in
/// `shaders/common/params.wgsl`): where the integrator crosses into the uniform, and only there.
fn integrator_code(integrator: Integrator) -> u32 {
    match integrator {
        Integrator::SeedVerlet => 0,
        Integrator::SymplecticEuler => 1,
        Integrator::ExplicitEuler => 2,
        Integrator::VelocityVerlet => 3,
        Integrator::Xpbd => 4,
        Integrator::ImplicitEuler => 5,
    }
}

/// Contact grid cell edge over the largest contact distance: over 2, so that a particle's
/// contacts lie in at most 2 × 2 × 2 cells. (Cells of 1.01 R and up to 27 per particle measured
/// slower on both engines: fewer candidates, but more buckets and a cell test per candidate.)
pub(crate) const CELL_PER_REACH: f32 = 2.02;

/// Speed above which the watchdog calls the state exploded: a particle crossing a lattice
/// cell per step has left the regime a mass-spring lattice can represent, and no honest motion
/// in the room comes near ten times the speed of a fall from its ceiling plus wind and launch.
/// Computed in f64 and capped at [`MAX_SPEED_LIMIT`], so that the kernels' test v·v > limit²
/// never compares an overflowed speed² with an overflowed limit² (inf > inf is false).
pub(crate) fn speed_limit(scene: &Scene) -> f32 {
    let launch = scene.bodies.iter().map(|b| b.velocity.as_dvec3().length()).fold(0.0, f64::max);
    let room = (scene.room.max - scene.room.min).as_dvec3().max_element();
    let fall = (2.0 * scene.forces.gravity.as_dvec3().length() * room).sqrt();
    let natural = 10.0 * (fall + scene.forces.wind.as_dvec3().length() + launch) + 1.0;
    let cell = scene.min_spacing() as f64 / scene.sim.dt as f64;
    cell.max(natural).min(MAX_SPEED_LIMIT as f64) as f32
}

/// The watchdog's largest speed limit, m/s: its square, 1e36, stays inside f32 (3.4e38).
pub(crate) const MAX_SPEED_LIMIT: f32 = 1e18;

/// Mirrors `struct ContactStats` in `shaders/common/params.wgsl`: the contacts of the last
/// step on the GPU (the CPU engine keeps its own `cpu::ContactStats`, in f32).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct ContactStats {
    /// Contact pairs, each counted once.
    pub pairs: u32,
    /// The deepest overlap, as the bits of a non-negative f32 (whose order is the integers').
    pub max_penetration: u32,
    /// Slots listed for `collide_respond`.
    pub responders: u32,
    pub _pad: u32,
}

/// Mirrors `struct IndirectDispatch` in `shaders/common/params.wgsl`: the workgroups (x, y, z)
/// of an indirect dispatch.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct IndirectDispatch {
    pub x: u32,
    pub y: u32,
    pub z: u32,
    pub _pad: u32,
}

/// Mirrors `struct StepStatus` in `shaders/common/params.wgsl`: the watchdog's findings and
/// the sleep clock.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct StepStatus {
    /// Steps completed since the simulation began.
    pub clock: u32,
    /// First step (1-based) at which a particle went bad, `u32::MAX` while all is well.
    pub first_bad_step: u32,
    /// 1 for a speed over the limit, 2 for a non-finite value (the larger wins).
    pub bad_kind: u32,
    /// Sleep bins asleep during the last step.
    pub asleep: u32,
    /// Per sleep bin, the last step in which one of its particles moved.
    pub last_moved: [u32; 32],
}

#[cfg(feature = "gpu")]
impl StepStatus {
    /// Status of a fresh simulation.
    pub(crate) const HEALTHY: Self =
        Self { clock: 0, first_bad_step: u32::MAX, bad_kind: 0, asleep: 0, last_moved: [0; 32] };
}

/// Mirrors `struct ExternalForce` in `shaders/common/params.wgsl`: a user force on one
/// particle.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct ExternalForce {
    /// Constant force in newtons.
    pub force: [f32; 3],
    /// The particle it acts on.
    pub index: u32,
    /// Where the drag spring pulls.
    pub anchor: [f32; 3],
    /// Drag spring stiffness in N/m (0: no drag).
    pub stiffness: f32,
}

/// Mirrors `struct CutParams` in `shaders/common/params.wgsl`: one blade rectangle, origin +
/// u·edge + v·along with u in [0, length], v in [0, depth].
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct CutParams {
    /// The rectangle's origin (A).
    pub origin: [f32; 3],
    /// |AB|.
    pub length: f32,
    /// Unit edge direction.
    pub edge: [f32; 3],
    /// The rectangle's extent along `along`.
    pub depth: f32,
    /// Unit blade direction d.
    pub along: [f32; 3],
    pub _pad0: f32,
    /// Unit plane normal.
    pub normal: [f32; 3],
    /// Absolute tolerance of the culling tests.
    pub tolerance: f32,
    /// Bounding box of the rectangle, not inflated.
    pub box_min: [f32; 3],
    pub _pad1: f32,
    /// Bounding box of the rectangle, not inflated.
    pub box_max: [f32; 3],
    pub _pad2: f32,
    /// 1 = culling on, 0 = brute force.
    pub culling: u32,
    pub _pad3: u32,
    pub _pad4: u32,
    pub _pad5: u32,
}

impl CutParams {
    pub(crate) fn new(r: &crate::blade::Region, culling: bool) -> Self {
        let (lo, hi) = r.aabb();
        let scale = lo.abs().max(hi.abs()).max_element();
        Self {
            origin: r.origin.to_array(),
            length: r.length,
            edge: r.edge.to_array(),
            depth: r.depth,
            along: r.along.to_array(),
            normal: r.normal.to_array(),
            tolerance: CULL_TOLERANCE * (1.0 + scale),
            box_min: lo.to_array(),
            box_max: hi.to_array(),
            culling: culling as u32,
            ..Self::zeroed()
        }
    }
}

/// Relative width added to the culling bounds (see `shaders/cut_links.wgsl` for why it covers
/// the rounding).
pub(crate) const CULL_TOLERANCE: f32 = 1e-5;

/// Mirrors `struct CutStats` in `shaders/common/params.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct CutStats {
    /// Particles whose links were examined.
    pub particles_tested: u32,
    /// (particle, link) tests performed: each end of a link tests it.
    pub links_tested: u32,
    /// Links broken, each once.
    pub links_cut: u32,
    /// Set by a labelling round that changed a label.
    pub labels_changed: u32,
}

/// Mirrors `struct PickParams` in `shaders/common/params.wgsl`: a picking ray.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct PickParams {
    pub origin: [f32; 3],
    /// Radius of each particle's sphere.
    pub radius: f32,
    /// Unit direction.
    pub direction: [f32; 3],
    pub _pad0: f32,
}

/// Mirrors `struct XpbdSweep` in `shaders/common/params.wgsl`: the colour one `xpbd_project`
/// (0..24) or `xpbd_volume` (24..32) dispatch projects.
#[cfg(feature = "gpu")]
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct XpbdSweep {
    pub colour: u32,
    pub _pad0: u32,
    pub _pad1: u32,
    pub _pad2: u32,
}

/// Mirrors `struct CgReduction` in `shaders/common/params.wgsl`: the stage one `cg_reduce`
/// dispatch finishes (0 setup, 1 p·Ap, 2 r·z).
#[cfg(feature = "gpu")]
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct CgReduction {
    pub stage: u32,
    pub _pad0: u32,
    pub _pad1: u32,
    pub _pad2: u32,
}

/// Mirrors `struct CgScalars` in `shaders/common/params.wgsl`: implicit Euler's
/// conjugate-gradient scalars.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct CgScalars {
    pub rr: f32,
    pub rr0: f32,
    pub pap: f32,
    pub alpha: f32,
    pub beta: f32,
    pub done: u32,
    pub iterations: u32,
    pub _pad: u32,
}

/// Mirrors `struct ParticleRecord` in `shaders/common/params.wgsl`: position, then the
/// topology word ([`topology_word`]).
#[cfg(feature = "gpu")]
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct ParticleRecord {
    pub x: [f32; 3],
    pub bits: u32,
}

/// Mirrors `struct MotionRecord`: velocity, then the reach (longest alive link).
#[cfg(feature = "gpu")]
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct MotionRecord {
    pub v: [f32; 3],
    pub reach: f32,
}

/// Mirrors `struct ForceRecord`: acceleration, then the piece label.
#[cfg(feature = "gpu")]
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct ForceRecord {
    pub a: [f32; 3],
    pub label: u32,
}

/// Bits of the GPU's topology word above the 24 link bits: the host's flags (`state::flags`),
/// then `FLAG_PINNED`.
#[cfg(feature = "gpu")]
pub(crate) const FLAG_SHIFT: u32 = 24;
#[cfg(feature = "gpu")]
pub(crate) const PINNED_BIT: u32 = 4 << FLAG_SHIFT;

/// The GPU's per-particle topology word: alive mask in bits 0..23, the host's flags from bit
/// 24 (the body index among them, in bits 28..31), and `FLAG_PINNED` for a particle without
/// inverse mass.
#[cfg(feature = "gpu")]
pub(crate) fn topology_word(mask: u32, flags: u32, pinned: bool) -> u32 {
    mask | (flags << FLAG_SHIFT) | if pinned { PINNED_BIT } else { 0 }
}

/// Size of the hash table for a scene of `particles` with `surface` of them on the faces of the
/// intact bodies (the only ones in the grid): the largest power of two not above four buckets
/// per surface particle (cuts add more; a fuller table costs candidates, never pairs), nor above
/// the particle count (one start per particle at most), at least 256 (whole scan blocks, and a
/// table worth hashing into). A small table keeps the starts in cache and the scans short.
pub(crate) fn grid_table_size(particles: usize, surface: usize) -> u32 {
    let floor_pow2 = |n: usize| (n.max(256) as u32 + 1).next_power_of_two() / 2;
    floor_pow2(particles).min(floor_pow2(4 * surface))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_size_is_a_power_of_two_near_four_per_surface_particle() {
        assert_eq!(grid_table_size(10, 10), 256);
        assert_eq!(grid_table_size(1000, 1000), 512);
        assert_eq!(grid_table_size(1024, 1024), 1024);
        assert_eq!(grid_table_size(32768, 5768), 16384);
        assert_eq!(grid_table_size(32768, 32768), 32768);
        assert_eq!(grid_table_size(40000, 9000), 32768);
        assert_eq!(grid_table_size(1 << 18, 6 * 64 * 64), 65536);
    }

    #[test]
    fn each_integrator_code_is_its_wgsl_constant() {
        let wgsl = include_str!("../shaders/common/params.wgsl");
        for integrator in Integrator::ALL {
            let name = format!("INTEGRATOR_{}", integrator.name().to_uppercase().replace('-', "_"));
            let line = format!("const {name}: u32 = {}u;", integrator_code(integrator));
            assert!(wgsl.contains(&line), "{line} in shaders/common/params.wgsl");
        }
    }
}
