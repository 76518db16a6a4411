//! The GPU engine against its CPU twin, number for number, where the two are meant to do the
//! same operations in the same order.

use glam::Vec3;

use super::GpuEngine;
use super::context::GpuContext;
use crate::blade::{Blade, CutMode};
use crate::body::{BodyDesc, Face, Pin};
use crate::cpu::CpuEngine;
use crate::engine::Engine;
use crate::material::Material;
use crate::mesh::TriMesh;
use crate::params::{Integrator, SimParams};
use crate::scene::Scene;
use crate::snapshot::EngineState;
use crate::state::State;
use crate::uniforms::KernelParams;

/// The GPU, or `None` (the test skips, saying so) unless `SPRINGCUT_REQUIRE_GPU=1`, where a
/// missing adapter fails the test.
fn gpu() -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(ctx) => Some(ctx),
        Err(e) => {
            let required = std::env::var("SPRINGCUT_REQUIRE_GPU").is_ok_and(|v| v == "1");
            assert!(!required, "SPRINGCUT_REQUIRE_GPU=1 but no GPU device: {e}");
            eprintln!("skipping: no GPU device ({e})");
            None
        }
    }
}

/// A small deterministic generator (xorshift), uniform in [−1, 1) per component.
struct Noise(u64);

impl Noise {
    fn vec(&mut self) -> Vec3 {
        let mut next = || {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            ((self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) as f32
        };
        Vec3::new(next(), next(), next())
    }
}

/// The particles whose positions, velocities or accelerations differ in any bit.
fn differing(a: &EngineState, b: &EngineState) -> Vec<usize> {
    let axes = |x: &[Vec<f32>; 3], y: &[Vec<f32>; 3], i: usize| (0..3).any(|k| x[k][i].to_bits() != y[k][i].to_bits());
    (0..a.len()).filter(|&i| axes(&a.pos, &b.pos, i) || axes(&a.vel, &b.vel, i) || axes(&a.acc, &b.acc, i)).collect()
}

/// The volume term on both engines, bit for bit: `cell_terms` + `volume_forces` on the GPU do
/// the CPU twin's operations in its order. A pinned, weighted cuboid (cells by coordinates) and
/// a mesh ball (cells by links) of a nearly incompressible, viscous material (ν = 0.45), each
/// particle moved by up to a tenth of the spacing and given a random velocity (so both J − 1
/// and dJ/dt load every cell), stepped by symplectic Euler; then a cut through the cuboid
/// switches its crossed cells off, and a few more steps. Positions, velocities and
/// accelerations must agree in every bit after each stage (the springs already did; this
/// holds the cells to it).
#[test]
fn the_volume_term_agrees_with_the_cpu_twin_bit_for_bit() {
    let Some(ctx) = gpu() else { return };
    let p = 0.05;
    let material = Material::elastic(1.0e5, 0.45, 1000.0).with_viscosity(5.0);
    let block = BodyDesc::cuboid([0.4, 0.2, 0.2], p)
        .unwrap()
        .with_origin(Vec3::new(0.5, 1.5, 0.5))
        .with_material(material)
        .with_pin(Pin::Face(Face::MinX));
    let ball = BodyDesc::from_mesh(&TriMesh::uv_sphere(0.2, 16, 24), "ball", 1.0, p)
        .unwrap()
        .with_origin(Vec3::new(1.5, 1.5, 1.5))
        .with_material(material);
    let mut scene = Scene::new(block);
    scene.bodies.push(ball);
    scene.collision.enabled = false;
    scene.sim = SimParams {
        dt: 1.0 / 8192.0,
        substeps: 1,
        integrator: Integrator::SymplecticEuler,
        sleep_speed: 0.0,
        ..SimParams::default()
    };
    let layout = scene.layout().unwrap();
    let params = KernelParams::new(&scene, &layout);
    assert!(params.volume(), "the material has a volume term");
    let state = State::from_scene(&scene, &layout);
    let mut noise = Noise(0x9e3779b97f4a7c15);
    let x: Vec<Vec3> = state.positions().iter().map(|x| *x + noise.vec() * (0.1 * p)).collect();
    let v: Vec<Vec3> = x.iter().map(|_| noise.vec() * 0.1).collect();
    let mut cpu = CpuEngine::new(layout.clone(), params, scene.sim.integrator, state.clone());
    let mut gpu = GpuEngine::new(ctx, &layout, params, scene.sim.integrator, &state, false).unwrap();
    let compare = |cpu: &CpuEngine, gpu: &GpuEngine, stage: &str| {
        let (a, b) = (cpu.export_state().unwrap(), gpu.export_state().unwrap());
        let differ = differing(&a, &b);
        assert!(
            differ.is_empty(),
            "{stage}: {} of {} particles differ, first {:?}",
            differ.len(),
            a.len(),
            &differ[..1]
        );
    };
    for e in [&mut cpu as &mut dyn Engine, &mut gpu] {
        e.set_motion(&x, &v).unwrap();
        e.step(1).unwrap();
    }
    compare(&cpu, &gpu, "one step from the disturbed state");
    // A blade through the plane x = 0.675 across the whole cuboid.
    let a = Vec3::new(0.675, 1.45, 0.45);
    let blade = Blade::new(a, a + Vec3::new(0.0, 0.0, 0.3), a + Vec3::new(0.0, 1.0, 0.0), 0.3).unwrap();
    let mut cut = 0;
    for e in [&mut cpu as &mut dyn Engine, &mut gpu] {
        cut = e.cut(&blade.region(CutMode::Discrete), true).unwrap().links_cut;
        e.label_pieces().unwrap();
        e.step(3).unwrap();
    }
    assert!(cut > 0, "the blade cuts");
    compare(&cpu, &gpu, "three steps after the cut");
}
