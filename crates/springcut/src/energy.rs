//! The energy diagnostic: kinetic, gravitational and elastic energy of a state, summed in f64
//! over the active particles, alive springs and intact cells, independently of either engine's
//! kernels. A weighted body (an elastic material) weighs each particle's mass and each link's
//! stiffness by its share of cells ([`Lattice::mass_weight`], [`Lattice::link_weight`]); a body
//! with a volume term adds ½·κV₀·(J − 1)² for every intact cell (all 12 edges and 12 face
//! diagonals alive), J the determinant of the cell's deformation gradient at its centre.

use glam::{DVec3, IVec3, Vec3};

use crate::lattice::{self, Family, Lattice, Layout, OFFSETS, SLOTS};
use crate::report::Energy;
use crate::scene::Scene;
use crate::state::flags;

/// Energies of positions `x` and velocities `v` with the topology `masks`, `flags`.
pub(crate) fn energy(
    scene: &Scene,
    layout: &Layout,
    masks: &[u32],
    flag_bits: &[u32],
    x: &[Vec3],
    v: &[Vec3],
) -> Energy {
    let g = scene.forces.gravity.as_dvec3();
    let mut e = Energy::default();
    for (body, span) in scene.bodies.iter().zip(layout.spans()) {
        let l = &span.lattice;
        let constants = body.constants(l);
        let weighted = constants.weighted;
        // The mass the kernels use: the inverse of the f32 inverse mass.
        let inverse = 1.0 / body.particle_mass(l);
        let rest = [Family::Structural, Family::Shear, Family::Bend].map(|f| f.rest_length(body.spacing));
        for i in span.range().filter(|&i| flag_bits[i] & flags::ACTIVE != 0) {
            let c = l.coord(i - span.base);
            let m = 1.0 / if weighted { inverse / l.mass_weight(c) } else { inverse } as f64;
            e.kinetic += 0.5 * m * v[i].as_dvec3().length_squared();
            e.gravity -= m * g.dot(x[i].as_dvec3());
            for k in (0..SLOTS).step_by(2) {
                if let Some(j) = layout.link_alive(masks, i, k) {
                    let family = lattice::family(k) as usize;
                    let w = if weighted { l.link_weight(c, k) as f64 } else { 1.0 };
                    let stretch = (x[j] - x[i]).as_dvec3().length() - rest[family] as f64;
                    e.elastic += 0.5 * w * constants.stiffness[family] * stretch * stretch;
                }
            }
        }
        if constants.volume_stiffness > 0.0 {
            e.elastic += volume_energy(layout, span.base, l, masks, x, body.spacing as f64, constants.volume_stiffness);
        }
    }
    e
}

/// Σ ½·κV₀·(J − 1)² over the intact cells of one body (`kappa_v0` = κV₀).
fn volume_energy(layout: &Layout, base: usize, l: &Lattice, masks: &[u32], x: &[Vec3], p: f64, kappa_v0: f64) -> f64 {
    let corner = |m: IVec3, r: i32| m + IVec3::new(r & 1, (r >> 1) & 1, r >> 2);
    let [nx, ny, nz] = l.dims.map(|d| d as i32);
    let mut total = 0.0;
    for mz in 0..nz - 1 {
        for my in 0..ny - 1 {
            for mx in 0..nx - 1 {
                let m = IVec3::new(mx, my, mz);
                // A mesh body's cell only where all 8 corners exist.
                let Some(corners) = (0..8).map(|r| l.find(corner(m, r))).collect::<Option<Vec<usize>>>() else {
                    continue;
                };
                let index = |r: i32| base + corners[r as usize];
                // Intact: every pair of corners an edge or a face diagonal apart is linked.
                let intact = (0..8).all(|r| {
                    (0..8).all(|t| {
                        let d = corner(m, t) - corner(m, r);
                        if !matches!(d.length_squared(), 1 | 2) {
                            return true;
                        }
                        let k = OFFSETS.iter().position(|o| IVec3::from_array(*o) == d).expect("a lattice slot");
                        layout.link_alive(masks, index(r), k) == Some(index(t))
                    })
                });
                if !intact {
                    continue;
                }
                // F = Σ_r x_r ⊗ g_r, g_r = (±1, ±1, ±1)/(4p), − on the low side.
                let mut f = [DVec3::ZERO; 3];
                for r in 0..8 {
                    let xr = x[index(r)].as_dvec3();
                    for (a, column) in f.iter_mut().enumerate() {
                        let sign = if (r >> a) & 1 == 1 { 1.0 } else { -1.0 };
                        *column += xr * (sign / (4.0 * p));
                    }
                }
                let j = f[0].dot(f[1].cross(f[2]));
                total += 0.5 * kappa_v0 * (j - 1.0) * (j - 1.0);
            }
        }
    }
    total
}
