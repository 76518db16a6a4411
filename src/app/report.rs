//! `--report FILE`: the state a run ended in, as JSON, for the window tests (frames, engine,
//! selection, centroids, blade, every error shown, camera, steps, materials, a hash of the state).

use super::App;

impl App {
    /// The state a run ended in, as JSON; `None` before the simulation was built.
    pub(crate) fn report(&self) -> Option<serde_json::Value> {
        let sim = self.sim.as_ref()?;
        let c = self.camera;
        let v = |p: glam::Vec3| [p.x, p.y, p.z];
        let x = sim.positions().ok()?;
        let bodies: Vec<[f32; 3]> = sim
            .layout()
            .spans()
            .iter()
            .map(|s| v(s.range().map(|i| x[i]).sum::<glam::Vec3>() / s.lattice.len() as f32))
            .collect();
        Some(serde_json::json!({
            "frames": self.frame,
            "engine": sim.engine_choice().engine.name(),
            "engine_reason": sim.engine_choice().reason,
            // Under mpirun: how the body is split across the ranks (null in one process).
            "distribution": sim.distribution(),
            "time": sim.time(),
            "particles": sim.particle_count(),
            "pieces": sim.piece_count(),
            "selected": sim.selected(),
            "centroid_start": self.start_centroid.map(v),
            "centroid": sim.centroid().ok().map(v),
            "body_centroids": bodies,
            "blade": self.ui.blade.map(|b| serde_json::json!({
                "a": v(b.a()), "b": v(b.b()), "d": v(b.direction_point()),
                "width": b.width(), "step": b.step_length(),
            })),
            "blade_step": self.ui.blade_step,
            "error": self.ui.error,
            "errors_seen": self.errors_seen,
            "camera": {"target": v(c.target), "yaw": c.yaw, "pitch": c.pitch, "distance": c.distance,
                       "fov_y": c.fov_y, "near": c.near, "far": c.far},
            "viewport": v(self.viewport().extend(0.0))[..2],
            "steps": sim.steps_taken(),
            "dt": sim.sim_params().dt,
            "integrator": sim.sim_params().integrator.name(),
            // The Simulation panel's line for `integrator = "auto"` (empty otherwise).
            "integrator_auto": self.ui.stats.integrator,
            "notice": self.ui.notice,
            "recovery_prompt": self.ui.recovery_prompt,
            "springs": sim.spring_count(),
            // The Body panel's scene (what the next Reset builds): each body's material and mass.
            "materials": self.ui.scene.bodies.iter().map(|b| format!("{:?} {:?}", b.material, b.mass)).collect::<Vec<_>>(),
            "particle_mass_total": sim.scene().bodies.iter().zip(sim.layout().spans()).map(|(b, s)| {
                (0..s.lattice.len()).map(|i| b.particle_mass_at(&s.lattice, i) as f64).sum::<f64>()
            }).sum::<f64>(),
            "state_hash": sim.velocities().ok().map(|u| state_hash(&x, &u)),
            // The Stats panel's throughput line as it reads on the last frame.
            "stats_rate": super::panels::rate_text(self.ui.stats.particle_steps),
        }))
    }
}

/// FNV-1a over the bits of every position and velocity, as hex: two runs that end in the same
/// state bit for bit have the same hash (what the replay test compares).
fn state_hash(positions: &[glam::Vec3], velocities: &[glam::Vec3]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in positions.iter().chain(velocities) {
        for c in [v.x, v.y, v.z] {
            for byte in c.to_bits().to_le_bytes() {
                h = (h ^ byte as u64).wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
    }
    format!("{h:016x}")
}
