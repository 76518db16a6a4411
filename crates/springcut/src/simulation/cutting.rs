//! Cutting and pieces: blade cuts (culled or brute force), the pieces they leave, removing one.

use std::collections::BTreeMap;

use glam::DVec3;

use super::Simulation;
use crate::blade::{Blade, CutMode, Region};
use crate::error::Error;
use crate::report::{CutReport, Piece};

/// How far behind the blade's plane, in lattice spacings, the cut decides sides (see
/// `Simulation::cut_region`).
const CUT_PLANE_OFFSET: f32 = 0.01;

impl Simulation {
    /// Breaks every alive link that crosses the blade's rectangle for `mode` (the blade body
    /// for `Discrete`, body plus the last step's sweep for `Swept`), culling particles that
    /// provably cannot be cut; then labels the pieces.
    pub fn cut(&mut self, blade: &Blade, mode: CutMode) -> Result<CutReport, Error> {
        self.cut_region(&blade.region(mode), true)
    }

    /// As [`Simulation::cut`] without culling: every particle tests every alive link. The
    /// reference the culled cut must equal, and the baseline of its benchmark.
    pub fn cut_brute_force(&mut self, blade: &Blade, mode: CutMode) -> Result<CutReport, Error> {
        self.cut_region(&blade.region(mode), false)
    }

    /// Moves the blade one step Δs edge first and cuts what the move covers (the part of it
    /// inside the room, where every particle is: exact for any Δs, see [`Blade::step_within`]).
    pub fn advance_blade(&mut self, blade: &mut Blade, mode: CutMode) -> Result<CutReport, Error> {
        let room = &self.scene.room;
        let region = blade.step_within(mode, Some((room.min, room.max)))?;
        self.cut_region(&region, true)
    }

    fn cut_region(&mut self, region: &Region, culling: bool) -> Result<CutReport, Error> {
        // Particles lying on the blade's plane (a blade placed along a lattice plane, as typed
        // or predefined blades often are) would be judged by the sign of rounding noise, which
        // changes between steps: one step cuts a particle's links to one side, a later one its
        // links to the other, and the halves stay joined through links tested at neither. The
        // decision plane therefore sits a hundredth of the spacing behind the blade, where no
        // particle of an axis- or diagonal-aligned lattice plane lies.
        let behind = CUT_PLANE_OFFSET * self.scene.min_spacing();
        let stats = self.engine.cut(&region.shifted_back(behind), culling)?;
        if stats.links_cut > 0 {
            self.wake();
            self.relabel()?;
            let started = std::time::Instant::now();
            self.slit_surfaces(region, behind)?;
            self.surfaces.last_update = started.elapsed();
        }
        Ok(CutReport {
            particles_tested: stats.particles_tested,
            links_tested: stats.links_tested,
            links_cut: stats.links_cut,
            pieces: self.piece_count,
        })
    }

    /// How long the last cut that broke links took to update the surfaces (slit them and bind
    /// the new vertices): what a cut costs beyond its links, measured for `springcut bench --cut`.
    pub fn last_surface_update(&self) -> std::time::Duration {
        self.surfaces.last_update
    }

    /// Labels the pieces after the topology changed and counts them.
    fn relabel(&mut self) -> Result<(), Error> {
        self.engine.label_pieces()?;
        let labels = self.engine.labels();
        self.piece_count = labels.iter().enumerate().filter(|&(i, &l)| l == i as u32).count();
        Ok(())
    }

    /// Piece label of every particle: the smallest particle index of its piece (`u32::MAX`
    /// for inactive particles). On the GPU engine the same labels stay in a storage buffer for
    /// the renderer.
    pub fn piece_labels(&self) -> Result<Vec<u32>, Error> {
        Ok(self.engine.labels().to_vec())
    }

    /// Number of pieces, as counted after the last cut (no GPU work: cheap every frame).
    pub fn piece_count(&self) -> usize {
        self.piece_count
    }

    /// The connected pieces, ordered by label.
    pub fn pieces(&self) -> Result<Vec<Piece>, Error> {
        let positions = self.positions()?;
        let mut pieces: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
        for (i, &l) in self.engine.labels().iter().enumerate() {
            if l != crate::cpu::NO_LABEL {
                pieces.entry(l).or_default().push(i as u32);
            }
        }
        Ok(pieces
            .into_iter()
            .map(|(label, particles)| {
                let sum: DVec3 = particles.iter().map(|&i| positions[i as usize].as_dvec3()).sum();
                let centroid = (sum / particles.len() as f64).as_vec3();
                Piece { label, particles, centroid }
            })
            .collect())
    }

    /// Removes the piece labelled `label` (see [`Simulation::piece_labels`]) from the
    /// simulation: its particles become inactive, link to nothing, are no longer drawn and cost
    /// nothing but the flag test each kernel makes. Returns how many particles it had.
    pub fn remove_piece(&mut self, label: u32) -> Result<usize, Error> {
        let labels = self.engine.labels();
        let members: Vec<usize> = (0..labels.len()).filter(|&i| labels[i] == label && self.active(i)).collect();
        if members.is_empty() {
            return Err(Error::field("piece", format!("no piece has label {label}; see Simulation::pieces")));
        }
        self.wake();
        // A piece has no alive link to any other particle, so clearing its own bits keeps every
        // link's two bits equal.
        self.engine.deactivate(&members)?;
        for &i in &members {
            self.external.remove(&(i as u32));
        }
        self.upload_external();
        self.relabel()?;
        Ok(members.len())
    }
}
