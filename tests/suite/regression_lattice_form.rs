//! The lattice form (spring constants, uniform masses, no volume term) gives the numbers it gave
//! before elastic materials existed, bit for bit: the CPU engine's positions and velocities of
//! `scenes/cube-drop.toml` after 400 steps of each integrator, hashed, against the values the
//! engine gave at the materials foundation (88e714f), before the weights and the volume term.

use crate::common;

use springcut::{Backend, Integrator, Simulation};

/// FNV-1a over the bits of every coordinate of the positions and velocities.
fn state_hash(sim: &Simulation) -> u64 {
    let mut h = 0xcbf29ce484222325u64;
    for v in sim.positions().unwrap().into_iter().chain(sim.velocities().unwrap()) {
        for c in v.to_array() {
            for b in c.to_bits().to_le_bytes() {
                h = (h ^ b as u64).wrapping_mul(0x100000001b3);
            }
        }
    }
    h
}

#[test]
fn cube_drop_is_bit_for_bit_what_it_was_before_elastic_materials() {
    // Measured at 88e714f (and equal on the GPU engine on lavapipe for the first three).
    let before = [
        (Integrator::SeedVerlet, 0x74f42370e6ad9235),
        (Integrator::VelocityVerlet, 0x7a8027d15da93a2b),
        (Integrator::Xpbd, 0x5c891366346d20bb),
        (Integrator::ImplicitEuler, 0x49895fbe1c7323b2),
    ];
    for (integrator, expected) in before {
        let mut scene = common::scene("cube-drop.toml");
        scene.sim.integrator = integrator;
        let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
        sim.step(400).unwrap();
        let hash = state_hash(&sim);
        assert_eq!(hash, expected, "{integrator}: {hash:#018x}, before {expected:#018x}");
    }
}
