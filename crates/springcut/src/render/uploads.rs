//! The renderer's own buffers and their uploads: the segment table of the layout drawn, the
//! host state of a CPU-engine simulation in the GPU engine's layout, and the bodies' surfaces as
//! the surface passes read them. Each is made anew only when what it holds changed.

use glam::Vec3;
use wgpu::util::DeviceExt;

use super::Renderer;
use crate::error::Error;
use crate::simulation::Simulation;
use crate::uniforms::{ForceRecord, ParticleRecord, topology_word};

/// The bodies' surfaces as the surface shader reads them: per drawn vertex its row of
/// (particle, weight) entries and whether it is on a cut face; triangles as indices.
pub(super) struct SurfaceBuffers {
    /// Whether the points are shaded vertices with fans (smooth shading), not only split at
    /// cut faces' rims.
    smooth: bool,
    pub(super) points: wgpu::Buffer,
    pub(super) point_count: u32,
    pub(super) entries: wgpu::Buffer,
    /// Each point's position, piece and flags (`SurfacePoint` in `shaders/common/surface.wgsl`),
    /// written every frame.
    pub(super) positions: wgpu::Buffer,
    /// Each point's unit normal, written every frame after the positions.
    pub(super) normals: wgpu::Buffer,
    /// Per point its first entry in `fan`, one more for the end (`surface::shading::Fans`).
    pub(super) rows: wgpu::Buffer,
    pub(super) fan: wgpu::Buffer,
    /// Whether every surface is closed and consistently wound by index (then outward, as
    /// `Surface::of_body` and the cuts make them): back faces can be culled.
    pub(super) closed: bool,
    pub(super) indices: wgpu::Buffer,
    pub(super) index_count: u32,
}

/// Per body, its particle count and segment count (`usize::MAX` for a full box): what tells a
/// layout's segment table from another's.
pub(super) type LayoutKey = Vec<(usize, usize)>;

/// Copies of the host state in the GPU engine's layout, for simulations on the CPU engine.
pub(super) struct HostState {
    pub(super) particles: wgpu::Buffer,
    pub(super) forces: wgpu::Buffer,
}

/// A buffer holding `items`, or `placeholder` zeroed items where there are none (wgpu binds no
/// empty buffer).
pub(super) fn buffer_of<T: bytemuck::Pod>(
    device: &wgpu::Device,
    label: &str,
    items: &[T],
    placeholder: usize,
    usage: wgpu::BufferUsages,
) -> wgpu::Buffer {
    let zeros = if items.is_empty() { vec![0u8; placeholder * std::mem::size_of::<T>()] } else { Vec::new() };
    let contents = if items.is_empty() { &zeros[..] } else { bytemuck::cast_slice(items) };
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents, usage })
}

impl Renderer {
    /// The surfaces' buffers, made anew when the surfaces changed (a cut, a restore) or the
    /// view turned smooth: per drawn point its binding row, and for the smooth view its fan,
    /// the shading groups decided at the surfaces' shape now (one readback on the GPU engine).
    pub(super) fn upload_surfaces(&mut self, sim: &Simulation, smooth: bool) -> Result<(), Error> {
        let stale =
            |(revision, b): &(u64, SurfaceBuffers)| *revision != sim.surface_revision() || (smooth && !b.smooth);
        if self.surfaces.as_ref().is_none_or(stale) {
            let x = if smooth { Some(sim.positions()?) } else { None };
            let buffers = surface_buffers(&self.ctx.device, sim.surfaces(), sim.surfaces_closed(), x.as_deref());
            self.surfaces = Some((sim.surface_revision(), buffers));
        }
        Ok(())
    }

    /// The segment table of `sim`'s layout, uploaded when the layout is not the one last drawn.
    pub(super) fn upload_segments(&mut self, sim: &Simulation) {
        let key: LayoutKey = sim
            .layout()
            .spans()
            .iter()
            .map(|s| (s.lattice.len(), s.lattice.as_sparse().map_or(usize::MAX, |l| l.segments().len())))
            .collect();
        if self.segments.as_ref().is_some_and(|(k, _)| *k == key) {
            return;
        }
        let (table, rows) = crate::uniforms::segment_table(sim.layout());
        let (device, storage) = (&self.ctx.device, wgpu::BufferUsages::STORAGE);
        let table = buffer_of(device, "segments", &table, 1, storage);
        let rows = buffer_of(device, "segment of", &rows, 1, storage);
        self.segments = Some((key, [table, rows]));
    }

    /// The host state of a simulation on the CPU engine, as the GPU engine's particle and force
    /// records.
    pub(super) fn upload_host(&mut self, sim: &Simulation) -> Result<(), Error> {
        let (masks, flags) = (sim.alive_masks(), sim.particle_flags());
        let particles: Vec<ParticleRecord> = sim
            .positions()?
            .iter()
            .enumerate()
            .map(|(i, p)| ParticleRecord { x: p.to_array(), bits: topology_word(masks[i], flags[i], false) })
            .collect();
        let forces: Vec<ForceRecord> =
            sim.piece_labels()?.into_iter().map(|label| ForceRecord { a: [0.0; 3], label }).collect();
        let device = &self.ctx.device;
        let usage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
        self.host = Some(HostState {
            particles: buffer_of(device, "host particles", &particles, 0, usage),
            forces: buffer_of(device, "host labels", &forces, 0, usage),
        });
        Ok(())
    }
}

/// Every surface as drawn vertices and their triangles: with particle positions `x`, for smooth
/// shading, its shaded vertices (a vertex drawn once per shading group it is in, so creases and
/// cut faces' rims stay sharp) and their fans; without, for flat shading, a vertex drawn once
/// for its cut faces and once for the others. Either way cut faces get their own colour.
/// `closed`: whether every surface is closed by index (back faces can be culled).
fn surface_buffers(
    device: &wgpu::Device,
    surfaces: &[crate::surface::embedded::Surface],
    closed: bool,
    x: Option<&[Vec3]>,
) -> SurfaceBuffers {
    use crate::surface::shading::{ARC_START, Fans, Shading, split_at_cut_rims};
    const CUT_FACE: u32 = 0x8000_0000;
    let (mut points, mut entries, mut indices) = (Vec::<[u32; 2]>::new(), Vec::<[u32; 2]>::new(), Vec::<u32>::new());
    let (mut rows, mut fan) = (Vec::<u32>::new(), Vec::<u32>::new());
    for surface in surfaces {
        let (corners, vertex, fans) = match x {
            Some(x) => {
                let Shading { corners, vertex, fans } = Shading::of(&surface.mesh(x), &surface.cut);
                (corners, vertex, fans)
            }
            None => {
                let (corners, vertex) = split_at_cut_rims(&surface.triangles, &surface.cut, surface.vertex_count());
                (corners, vertex, Fans::default())
            }
        };
        let first = points.len() as u32;
        // A drawn vertex is in cut faces only or in uncut ones only.
        let mut cut = vec![false; vertex.len()];
        for (corners, &c) in corners.iter().zip(&surface.cut) {
            corners.iter().for_each(|&s| cut[s as usize] = c);
        }
        for (&v, &c) in vertex.iter().zip(&cut) {
            let start = entries.len() as u32;
            entries.extend(surface.bindings.of(v as usize).iter().map(|&(i, w)| [i, w.to_bits()]));
            points.push([start, entries.len() as u32 | if c { CUT_FACE } else { 0 }]);
        }
        if x.is_some() {
            let base = fan.len() as u32;
            rows.extend(fans.rows[..fans.rows.len() - 1].iter().map(|r| r + base));
            fan.extend(fans.entries.iter().map(|e| (e & ARC_START) | ((e & !ARC_START) + first)));
        }
        indices.extend(corners.iter().flatten().map(|s| s + first));
    }
    rows.push(fan.len() as u32);
    let storage = wgpu::BufferUsages::STORAGE;
    let per_point = |label| {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: 16 * points.len().max(1) as u64,
            // Read back only by `Renderer::drawn_surface_points`.
            usage: storage | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        })
    };
    SurfaceBuffers {
        smooth: x.is_some(),
        points: buffer_of(device, "surface points", &points, 1, storage),
        point_count: points.len() as u32,
        closed,
        entries: buffer_of(device, "surface entries", &entries, 1, storage),
        positions: per_point("surface positions"),
        normals: per_point("surface normals"),
        rows: buffer_of(device, "surface fan rows", &rows, 1, storage),
        fan: buffer_of(device, "surface fans", &fan, 1, storage),
        index_count: indices.len() as u32,
        indices: buffer_of(device, "surface indices", &indices, 3, wgpu::BufferUsages::INDEX),
    }
}
