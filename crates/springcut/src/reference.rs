//! The accuracy reference: velocity Verlet in f64 on the CPU, written independently of the
//! engines (a plain loop over each particle's links, then one over the lattice cells for an
//! elastic material's volume term), for scenes that stay clear of the room's walls (it has none,
//! and says so when a particle reaches one). An elastic body's links are weighed by their share
//! of cells, its particles' masses by theirs, and each intact cell adds ½κV₀(J − 1)² with its
//! Kelvin–Voigt damping (docs/materials.md). [`Reference::converged`] halves its dt until
//! halving changes the trajectory by less than 1e-6 of the body's size.

use glam::DVec3;

use crate::error::Error;
use crate::lattice::{self, Family, Lattice, OFFSETS, SLOTS};
use crate::scene::Scene;
use crate::state::flags;

/// A trajectory sampled at fixed times.
#[derive(Debug, Clone)]
pub struct Trajectory {
    /// Sample times, seconds.
    pub times: Vec<f64>,
    /// Positions at each sample time.
    pub positions: Vec<Vec<DVec3>>,
    /// Mechanical energy (kinetic + elastic + gravitational) at each sample time, joules.
    pub energy: Vec<f64>,
    /// The same at t = 0.
    pub energy0: f64,
    /// The reference's time step.
    pub dt: f64,
}

/// The f64 model of one scene's body.
#[derive(Debug, Clone)]
pub struct Reference {
    lattice: Lattice,
    masks: Vec<u32>,
    inv_mass: Vec<f64>,
    /// Each particle's mass (its share of cells for an elastic body).
    mass: Vec<f64>,
    rest: [f64; 3],
    stiffness: [f64; 3],
    damping: [f64; 3],
    /// Links and masses weighed by their cells.
    weighted: bool,
    /// κV₀ and c_V of every cell (0 without a volume term).
    volume_stiffness: f64,
    volume_damping: f64,
    spacing: f64,
    /// Minimum corners of the cells intact at the start, each with its 8 corners' indices.
    cells: Vec<[usize; 8]>,
    gravity: DVec3,
    wind: DVec3,
    drag: f64,
    room: (DVec3, DVec3),
    x0: Vec<DVec3>,
    v0: Vec<DVec3>,
}

impl Reference {
    /// The scene's body in its initial state.
    pub fn new(scene: &Scene) -> Result<Self, Error> {
        if scene.bodies.len() != 1 {
            return Err(Error::field(
                "body",
                format!(
                    "the f64 reference steps one body and the scene has {}; study one body at a time",
                    scene.bodies.len()
                ),
            ));
        }
        if scene.collision.enabled {
            return Err(Error::field(
                "collision.enabled",
                "the f64 reference models no particle contacts; study a scene with [collision] enabled = false \
                 whose body never touches itself (e.g. scenes/study-cube.toml)",
            ));
        }
        let body = scene.body();
        let lattice = body.lattice()?;
        let n = lattice.len();
        let state = crate::state::State::from_scene(scene, &crate::lattice::Layout::new([lattice.clone()]));
        let active = |i: usize| state.flags[i] & flags::ACTIVE != 0;
        let p = body.spacing as f64;
        let constants = body.constants(&lattice);
        let masks = state.masks.clone();
        let cells = if constants.volume_stiffness > 0.0 { intact_cells(&lattice, &masks) } else { Vec::new() };
        Ok(Self {
            lattice: lattice.clone(),
            masks,
            inv_mass: (0..n).map(|i| if active(i) { state.inv_mass[i] as f64 } else { 0.0 }).collect(),
            mass: (0..n).map(|i| body.particle_mass_at(&lattice, i) as f64).collect(),
            rest: [p, p * std::f64::consts::SQRT_2, 2.0 * p],
            stiffness: constants.stiffness,
            damping: constants.damping,
            weighted: constants.weighted,
            volume_stiffness: constants.volume_stiffness,
            volume_damping: constants.volume_damping,
            spacing: p,
            cells,
            gravity: scene.forces.gravity.as_dvec3(),
            wind: scene.forces.wind.as_dvec3(),
            drag: scene.forces.drag as f64,
            room: (scene.room.min.as_dvec3(), scene.room.max.as_dvec3()),
            x0: (0..n)
                .map(|i| DVec3::new(state.pos[0][i] as f64, state.pos[1][i] as f64, state.pos[2][i] as f64))
                .collect(),
            v0: (0..n)
                .map(|i| DVec3::new(state.vel[0][i] as f64, state.vel[1][i] as f64, state.vel[2][i] as f64))
                .collect(),
        })
    }

    /// A link's weight: its share of the cells around it for an elastic body, else 1.
    fn link_weight(&self, c: glam::IVec3, k: usize) -> f64 {
        if self.weighted { self.lattice.link_weight(c, k) as f64 } else { 1.0 }
    }

    /// The volume term's force on every particle at (x, v): per intact cell,
    /// −[κV₀(J − 1) + c_V·dJ/dt]·cof(F)·g_a on its corner a, F = Σ_a x_a g_aᵀ.
    fn volume_forces(&self, x: &[DVec3], v: &[DVec3]) -> Vec<DVec3> {
        let mut f = vec![DVec3::ZERO; x.len()];
        for corners in &self.cells {
            let g = |a: usize| corner_sign(a) / (4.0 * self.spacing);
            let (mut columns, mut rates) = ([DVec3::ZERO; 3], [DVec3::ZERO; 3]);
            for (a, &i) in corners.iter().enumerate() {
                for axis in 0..3 {
                    columns[axis] += x[i] * g(a)[axis];
                    rates[axis] += v[i] * g(a)[axis];
                }
            }
            let [f0, f1, f2] = columns;
            let j = f0.dot(f1.cross(f2));
            // cof(F)'s columns; cof(F)·g = Σ_α g_α·cof_α.
            let cof = [f1.cross(f2), f2.cross(f0), f0.cross(f1)];
            let dj_dt: f64 = (0..3).map(|axis| cof[axis].dot(rates[axis])).sum();
            let pressure = self.volume_stiffness * (j - 1.0) + self.volume_damping * dj_dt;
            for (a, &i) in corners.iter().enumerate() {
                let grad = cof[0] * g(a).x + cof[1] * g(a).y + cof[2] * g(a).z;
                f[i] -= pressure * grad;
            }
        }
        f
    }

    /// Accelerations at (x, v): springs with axial damping, the volume term, gravity, drag
    /// towards the wind.
    pub fn accelerations(&self, x: &[DVec3], v: &[DVec3]) -> Vec<DVec3> {
        let volume = if self.cells.is_empty() { None } else { Some(self.volume_forces(x, v)) };
        (0..x.len())
            .map(|i| {
                if self.inv_mass[i] == 0.0 {
                    return DVec3::ZERO;
                }
                let c = self.lattice.coord(i);
                let mut f = DVec3::ZERO;
                for k in 0..SLOTS {
                    if (self.masks[i] >> k) & 1 == 0 {
                        continue;
                    }
                    let n = c + glam::IVec3::from_array(OFFSETS[k]);
                    if !self.lattice.contains(n) {
                        continue;
                    }
                    let j = self.lattice.index(n);
                    let d = x[j] - x[i];
                    let length = d.length();
                    if length == 0.0 {
                        continue;
                    }
                    let u = d / length;
                    let family = family_index(lattice::family(k));
                    let w = self.link_weight(c, k);
                    let tension = w * self.stiffness[family] * (length - self.rest[family])
                        + w * self.damping[family] * (v[j] - v[i]).dot(u);
                    f += tension * u;
                }
                if let Some(volume) = &volume {
                    f += volume[i];
                }
                f * self.inv_mass[i] + self.gravity - self.drag * (v[i] - self.wind)
            })
            .collect()
    }

    /// Kinetic + elastic (springs and volume term) + gravitational energy (zero height at y = 0).
    pub fn energy(&self, x: &[DVec3], v: &[DVec3]) -> f64 {
        let mut e = 0.0;
        for corners in &self.cells {
            let mut columns = [DVec3::ZERO; 3];
            for (a, &i) in corners.iter().enumerate() {
                let g = corner_sign(a) / (4.0 * self.spacing);
                for (axis, column) in columns.iter_mut().enumerate() {
                    *column += x[i] * g[axis];
                }
            }
            let j = columns[0].dot(columns[1].cross(columns[2]));
            e += 0.5 * self.volume_stiffness * (j - 1.0) * (j - 1.0);
        }
        for i in 0..x.len() {
            if self.inv_mass[i] != 0.0 {
                e += 0.5 * self.mass[i] * v[i].length_squared() - self.mass[i] * self.gravity.dot(x[i]);
            }
            let c = self.lattice.coord(i);
            for k in (0..SLOTS).step_by(2) {
                let n = c + glam::IVec3::from_array(OFFSETS[k]);
                if (self.masks[i] >> k) & 1 == 0 || !self.lattice.contains(n) {
                    continue;
                }
                let family = family_index(lattice::family(k));
                let stretch = (x[self.lattice.index(n)] - x[i]).length() - self.rest[family];
                e += 0.5 * self.link_weight(c, k) * self.stiffness[family] * stretch * stretch;
            }
        }
        e
    }

    /// Velocity Verlet at `dt` from the initial state, sampled at `times` (each a multiple of
    /// dt within rounding). Damping and drag use the half-step velocity.
    pub fn run(&self, dt: f64, times: &[f64]) -> Result<Trajectory, Error> {
        let (mut x, mut v) = (self.x0.clone(), self.v0.clone());
        let mut a = self.accelerations(&x, &v);
        let energy0 = self.energy(&x, &v);
        let mut out = Trajectory { times: times.to_vec(), positions: Vec::new(), energy: Vec::new(), energy0, dt };
        let mut step = 0u64;
        for &t in times {
            let target = (t / dt).round() as u64;
            while step < target {
                for i in 0..x.len() {
                    v[i] += 0.5 * dt * a[i];
                    x[i] += dt * v[i];
                }
                a = self.accelerations(&x, &v);
                for i in 0..x.len() {
                    v[i] += 0.5 * dt * a[i];
                }
                step += 1;
            }
            if let Some(i) = x.iter().position(|p| p.cmplt(self.room.0).any() || p.cmpgt(self.room.1).any()) {
                return Err(Error::field(
                    "study scene",
                    format!(
                        "particle {i} reaches the room's walls by t = {t} s; the accuracy reference has no walls, \
                         so the study needs a scene whose bodies stay clear of them (e.g. scenes/study-cube.toml)"
                    ),
                ));
            }
            out.energy.push(self.energy(&x, &v));
            out.positions.push(x.clone());
        }
        Ok(out)
    }

    /// Halves dt from `dt` until two successive runs differ by less than `1e-6 × size` at every
    /// sample (at most `halvings` times); returns the finer run.
    pub fn converged(&self, dt: f64, times: &[f64], size: f64, halvings: u32) -> Result<Trajectory, Error> {
        let mut coarse = self.run(dt, times)?;
        for _ in 0..halvings {
            let fine = self.run(coarse.dt / 2.0, times)?;
            let change = max_distance(&coarse, &fine);
            if change < 1e-6 * size {
                return Ok(fine);
            }
            coarse = fine;
        }
        Err(Error::field(
            "study reference",
            format!("velocity Verlet in f64 did not converge to 1e-6 of the body size by dt = {} s", coarse.dt),
        ))
    }
}

/// Corner `a` of a cell (bits x, y, z; 1 = high side) as its sign pattern (±1, ±1, ±1).
fn corner_sign(a: usize) -> DVec3 {
    DVec3::new((a & 1) as f64, ((a >> 1) & 1) as f64, ((a >> 2) & 1) as f64) * 2.0 - DVec3::ONE
}

/// The cells whose 12 edges and 12 face diagonals are all alive in `masks`, each as its 8
/// corners' indices (corner a at the minimum corner + its bits).
fn intact_cells(l: &Lattice, masks: &[u32]) -> Vec<[usize; 8]> {
    use glam::IVec3;
    let dims = IVec3::new(l.dims[0] as i32, l.dims[1] as i32, l.dims[2] as i32);
    let corner = |a: usize| IVec3::new((a & 1) as i32, ((a >> 1) & 1) as i32, ((a >> 2) & 1) as i32);
    let alive = |from: IVec3, to: IVec3| {
        let d = (to - from).to_array();
        OFFSETS.iter().position(|o| *o == d).is_some_and(|k| (masks[l.index(from)] >> k) & 1 == 1)
    };
    (0..l.len())
        .map(|i| l.coord(i))
        .filter(|m| (*m + IVec3::ONE).cmplt(dims).all())
        // A mesh body's cell only where all 8 corners exist.
        .filter(|&m| (0..8).all(|a| l.contains(m + corner(a))))
        .filter(|&m| {
            // Every pair of corners one or two axes apart: the edges and the face diagonals.
            (0..8usize).all(|a| {
                (0..8usize).all(|b| {
                    let apart = (a ^ b).count_ones();
                    b <= a || apart == 3 || alive(m + corner(a), m + corner(b))
                })
            })
        })
        .map(|m| std::array::from_fn(|a| l.index(m + corner(a))))
        .collect()
}

fn family_index(f: Family) -> usize {
    match f {
        Family::Structural => 0,
        Family::Shear => 1,
        Family::Bend => 2,
    }
}

/// Largest distance between the two trajectories at any sample, any particle.
pub fn max_distance(a: &Trajectory, b: &Trajectory) -> f64 {
    a.positions
        .iter()
        .zip(&b.positions)
        .flat_map(|(p, q)| p.iter().zip(q).map(|(x, y)| x.distance(*y)))
        .fold(0.0, f64::max)
}
