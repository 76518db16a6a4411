//! The cut experiment (Figure 12 of the original mass-spring cutting paper, measured): settle,
//! sweep a blade through the body, simulate on, and report how far each piece moved and how much
//! it lost its shape.

use glam::Vec3;
use serde::Serialize;

use crate::blade::{Blade, CutMode};
use crate::error::{Argument, Error};
use crate::scene::Scene;
use crate::shape::shape_error;
use crate::{Backend, CutReport, Simulation};

/// What to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CutExperiment {
    /// The blade, at its starting position.
    pub blade: Blade,
    /// Swept or discrete cutting.
    pub mode: CutMode,
    /// How far the blade advances; `None`: until its edge has passed the whole body.
    pub sweep: Option<f32>,
    /// Seconds simulated before the cut.
    pub settle: f64,
    /// Seconds simulated after it.
    pub after: f64,
}

/// One piece after the experiment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PieceReport {
    /// Particles in the piece.
    pub particles: usize,
    /// Distance its centroid moved from the moment of the cut to the end, metres.
    pub displacement: f32,
    /// RMS distance of its particles from the best rigid motion of their pre-cut positions.
    pub shape_error: f32,
}

/// The outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct ExperimentReport {
    /// Totals over all blade steps; `pieces` after the last.
    pub cut: CutReport,
    /// Blade steps taken.
    pub blade_steps: u32,
    /// Metres the blade's edge moved.
    pub blade_travel: f32,
    /// One per piece, largest first.
    pub pieces: Vec<PieceReport>,
    /// Engine that ran it.
    pub simulation_seconds: f64,
}

/// Runs the experiment on `scene`.
pub fn run_cut_experiment(scene: &Scene, backend: Backend, e: &CutExperiment) -> Result<ExperimentReport, Error> {
    check(e)?;
    let mut sim = Simulation::new(scene, backend)?;
    Ok(run_cut_experiment_on(&mut sim, e)?.0)
}

/// Refuses settle, after and sweep values that mean nothing.
fn check(e: &CutExperiment) -> Result<(), Error> {
    for (v, argument) in [(e.settle, Argument::ExperimentSettle), (e.after, Argument::ExperimentAfter)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(Error::on(argument, format!("must be a finite number of seconds >= 0, got {v}")));
        }
    }
    if let Some(s) = e.sweep
        && !(s.is_finite() && s > 0.0)
    {
        return Err(Error::on(Argument::ExperimentSweep, format!("must be a positive distance in metres, got {s}")));
    }
    Ok(())
}

/// As [`run_cut_experiment`] on a simulation the caller built (one resumed from a
/// [`crate::Snapshot`], say), continuing from its state; returns the blade where the sweep left
/// it too.
pub fn run_cut_experiment_on(sim: &mut Simulation, e: &CutExperiment) -> Result<(ExperimentReport, Blade), Error> {
    check(e)?;
    // The simulation's own step: `dt = "auto"` chooses it for the body as built.
    let dt = sim.sim_params().dt as f64;
    sim.step((e.settle / dt).round() as u64)?;
    let before = sim.positions()?;
    let mut blade = e.blade;
    let (total, steps) = sweep_blade(sim, &mut blade, e.mode, e.sweep)?;
    let blade_travel = (e.blade.a() - blade.a()).dot(e.blade.direction());
    let at_cut = sim.pieces()?;
    sim.step((e.after / dt).round() as u64)?;
    let now = sim.positions()?;
    let mut pieces: Vec<PieceReport> = at_cut
        .iter()
        .map(|piece| {
            let idx = |i: &u32| *i as usize;
            let was: Vec<Vec3> = piece.particles.iter().map(|i| before[idx(i)]).collect();
            let is: Vec<Vec3> = piece.particles.iter().map(|i| now[idx(i)]).collect();
            let centroid = is.iter().copied().sum::<Vec3>() / is.len() as f32;
            PieceReport {
                particles: piece.particles.len(),
                displacement: centroid.distance(piece.centroid),
                shape_error: shape_error(&was, &is),
            }
        })
        .collect();
    pieces.sort_by_key(|p| std::cmp::Reverse(p.particles));
    Ok((
        ExperimentReport { cut: total, blade_steps: steps, blade_travel, pieces, simulation_seconds: sim.time() },
        blade,
    ))
}

/// Advances `blade` step by step for `sweep` metres, or until its edge has passed every particle
/// (plus one spacing); returns the summed report and the number of steps. The blade stops at
/// that distance: where Δs does not divide it, the last step is the shorter rest (0.65 m in
/// steps of 0.1 m is six steps of 0.1 and one of 0.05). The blade keeps its Δs.
pub fn sweep_blade(
    sim: &mut Simulation,
    blade: &mut Blade,
    mode: CutMode,
    sweep: Option<f32>,
) -> Result<(CutReport, u32), Error> {
    let d = blade.direction();
    let spacing = sim.scene().min_spacing();
    let through = sim.positions()?.iter().map(|x| (blade.a() - *x).dot(d)).fold(f32::MIN, f32::max) + spacing;
    let sweep = f64::from(sweep.unwrap_or(through.max(0.0)));
    let full = blade.step_length();
    let mut total = CutReport::default();
    let mut travelled = 0.0f64;
    let mut steps = 0;
    let mut advance = |blade: &mut Blade| -> Result<(), Error> {
        // A rest below a millionth of the distance is rounding, not a step.
        while sweep - travelled > 1e-6 * sweep {
            let ds = (sweep - travelled).min(f64::from(full)) as f32;
            blade.set_step(ds)?;
            let r = sim.advance_blade(blade, mode)?;
            total.particles_tested += r.particles_tested;
            total.links_tested += r.links_tested;
            total.links_cut += r.links_cut;
            total.pieces = r.pieces;
            travelled += f64::from(ds);
            steps += 1;
        }
        Ok(())
    };
    let swept = advance(blade);
    blade.set_step(full)?;
    swept?;
    if steps == 0 {
        total.pieces = sim.pieces()?.len();
    }
    Ok((total, steps))
}

/// The blade the cut benchmarks use: a vertical blade entering the top face of the scene's
/// body, its edge spanning the middle tenth of the body's x extent, two spacings wide, moving
/// down half a spacing per step. Its swept rectangle covers well under 10% of the body.
pub fn benchmark_blade(scene: &Scene) -> Result<Blade, Error> {
    let body = scene.body();
    let lattice = body.lattice()?;
    let p = body.spacing;
    let extent =
        Vec3::new((lattice.dims[0] - 1) as f32 * p, (lattice.dims[1] - 1) as f32 * p, (lattice.dims[2] - 1) as f32 * p);
    let centre = body.origin + extent / 2.0;
    let top = body.origin.y + extent.y;
    // Half a spacing off the lattice planes in z, so the blade's plane meets links, not particles.
    let z = centre.z + 0.5 * p;
    let half = (0.05 * extent.x).max(p);
    let a = Vec3::new(centre.x - half, top + 0.25 * p, z);
    let b = Vec3::new(centre.x + half, top + 0.25 * p, z);
    let mut blade = Blade::new(a, b, a + Vec3::Y, 2.0 * p)?;
    blade.set_step(0.5 * p)?;
    Ok(blade)
}

/// The JSON line of `springcut cut --json`: the cut's totals, then one entry per piece.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExperimentLine {
    /// Links broken.
    pub links_cut: u32,
    /// Link tests performed.
    pub links_tested: u32,
    /// Particles whose links were examined.
    pub particles_tested: u32,
    /// Pieces after the last blade step.
    pub pieces: usize,
    /// Blade steps taken.
    pub blade_steps: u32,
    /// Metres the blade's edge moved.
    pub blade_travel: f64,
    /// Simulated seconds at the end.
    pub simulated_seconds: f64,
    /// One per piece, largest first.
    pub piece_reports: Vec<PieceLine>,
}

/// One piece in an [`ExperimentLine`], its lengths widened to f64 as the line always wrote them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PieceLine {
    /// Particles in the piece.
    pub particles: usize,
    /// Metres its centroid moved after the cut.
    pub displacement: f64,
    /// RMS distance from the best rigid motion of its pre-cut shape, metres.
    pub shape_error: f64,
}

impl From<&ExperimentReport> for ExperimentLine {
    fn from(r: &ExperimentReport) -> Self {
        Self {
            links_cut: r.cut.links_cut,
            links_tested: r.cut.links_tested,
            particles_tested: r.cut.particles_tested,
            pieces: r.cut.pieces,
            blade_steps: r.blade_steps,
            blade_travel: r.blade_travel.into(),
            simulated_seconds: r.simulation_seconds,
            piece_reports: r
                .pieces
                .iter()
                .map(|p| PieceLine {
                    particles: p.particles,
                    displacement: p.displacement.into(),
                    shape_error: p.shape_error.into(),
                })
                .collect(),
        }
    }
}
