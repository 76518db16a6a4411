//! User forces: a constant force and a drag spring per particle, merged and uploaded as one
//! list (what `external_forces` in `shaders/` and `src/cpu/` apply).

use glam::Vec3;

use super::Simulation;
use crate::error::Error;
use crate::snapshot::UserForceEntry;
use crate::uniforms::ExternalForce;

/// The user forces on one particle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct UserForce {
    force: Vec3,
    target: Vec3,
    stiffness: f32,
}

impl Simulation {
    /// Applies a constant force (newtons) to one particle until replaced or cleared; a zero
    /// force removes it.
    pub fn set_external_force(&mut self, particle: u32, force: Vec3) -> Result<(), Error> {
        self.check_particle(particle)?;
        if !force.is_finite() {
            return Err(Error::field("force", format!("must be finite, got {force}")));
        }
        let entry = UserForce { force, ..self.external.get(&particle).copied().unwrap_or_default() };
        self.set_user_force(particle, entry);
        Ok(())
    }

    /// Pulls one particle towards `target` by a spring of `stiffness` N/m (dragging); stiffness
    /// 0 releases it.
    pub fn set_drag(&mut self, particle: u32, target: Vec3, stiffness: f32) -> Result<(), Error> {
        self.check_particle(particle)?;
        if !target.is_finite() {
            return Err(Error::field("drag target", format!("must be finite, got {target}")));
        }
        if !(stiffness.is_finite() && stiffness >= 0.0) {
            return Err(Error::field("drag strength", format!("must be finite and >= 0 N/m, got {stiffness}")));
        }
        let entry = UserForce { target, stiffness, ..self.external.get(&particle).copied().unwrap_or_default() };
        self.set_user_force(particle, entry);
        Ok(())
    }

    fn set_user_force(&mut self, particle: u32, entry: UserForce) {
        if entry.force == Vec3::ZERO && entry.stiffness == 0.0 {
            self.external.remove(&particle);
        } else {
            self.external.insert(particle, entry);
        }
        self.upload_external();
    }

    /// Removes every external force.
    pub fn clear_external_forces(&mut self) {
        self.external.clear();
        self.upload_external();
    }

    /// Wakes the bodies and gives the engine the merged list.
    pub(super) fn upload_external(&mut self) {
        self.wake();
        let list = self.external_list();
        self.engine.set_external_forces(&list);
    }

    /// The merged list the engine applies, in particle order.
    pub(super) fn external_list(&self) -> Vec<ExternalForce> {
        self.external
            .iter()
            .map(|(&index, f)| ExternalForce {
                force: f.force.to_array(),
                index,
                anchor: f.target.to_array(),
                stiffness: f.stiffness,
            })
            .collect()
    }
}

impl UserForce {
    /// The entry a snapshot keeps for `particle`.
    pub(super) fn to_entry(self, particle: u32) -> UserForceEntry {
        UserForceEntry {
            particle,
            force: self.force.to_array(),
            target: self.target.to_array(),
            stiffness: self.stiffness,
        }
    }

    /// The particle and its forces from a snapshot's entry.
    pub(super) fn from_entry(e: &UserForceEntry) -> (u32, Self) {
        (e.particle, Self { force: e.force.into(), target: e.target.into(), stiffness: e.stiffness })
    }
}
