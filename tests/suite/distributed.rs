//! One body across ranks (`springcut::distributed`): the same answer as one process, bit for
//! bit, with the ranks as threads of this process ([`ThreadGroup`]); the MPI runs of the same
//! scenes are in `mpi.rs`.

use std::sync::Arc;

use glam::Vec3;
use springcut::distributed::{Communicator, ThreadGroup};
use springcut::{Backend, Error, Integrator, Scene, Simulation};

use crate::common::scene;

/// Positions and velocities after `steps` steps of one process.
fn one_process(scene: &Scene, steps: u64) -> (Vec<Vec3>, Vec<Vec3>) {
    let mut sim = Simulation::new(scene, Backend::Cpu).unwrap();
    sim.step(steps).unwrap();
    (sim.positions().unwrap(), sim.velocities().unwrap())
}

/// What `run` returns on every rank of an `n`-rank group, by rank.
fn on_ranks<T: Send>(n: usize, run: impl Fn(Arc<dyn Communicator>) -> T + Sync) -> Vec<T> {
    let ranks: Vec<Arc<dyn Communicator>> = ThreadGroup::new(n).into_iter().map(Arc::from).collect();
    std::thread::scope(|s| {
        let handles: Vec<_> = ranks.into_iter().map(|c| s.spawn(|| run(c))).collect();
        handles.into_iter().map(|h| h.join().expect("a rank panicked")).collect()
    })
}

/// Positions and velocities after `steps` steps of `n` ranks, as every rank reports them.
fn distributed(scene: &Scene, n: usize, steps: u64) -> Vec<(Vec<Vec3>, Vec<Vec3>)> {
    on_ranks(n, |comm| {
        let mut sim = Simulation::builder().backend(Backend::Cpu).communicator(comm).build(scene).unwrap();
        sim.step(steps).unwrap();
        (sim.positions().unwrap(), sim.velocities().unwrap())
    })
}

/// The first particle whose position or velocity differs in any bit.
fn first_difference(a: &(Vec<Vec3>, Vec<Vec3>), b: &(Vec<Vec3>, Vec<Vec3>)) -> Option<String> {
    let bits = |v: &Vec3| v.to_array().map(f32::to_bits);
    for (name, x, y) in [("position", &a.0, &b.0), ("velocity", &a.1, &b.1)] {
        assert_eq!(x.len(), y.len());
        if let Some(i) = (0..x.len()).find(|&i| bits(&x[i]) != bits(&y[i])) {
            return Some(format!("particle {i}'s {name}: {:?} against {:?}", x[i], y[i]));
        }
    }
    None
}

const EXPLICIT: [Integrator; 4] =
    [Integrator::SeedVerlet, Integrator::SymplecticEuler, Integrator::ExplicitEuler, Integrator::VelocityVerlet];

fn assert_same_as_one_process(scene: &Scene, steps: u64, ranks: &[usize], what: &str) {
    let one = one_process(scene, steps);
    assert!(one.0.iter().all(|p| p.is_finite()), "{what}: one process diverged");
    for &n in ranks {
        for (rank, got) in distributed(scene, n, steps).iter().enumerate() {
            if let Some(d) = first_difference(&one, got) {
                panic!("{what}, {n} ranks, as rank {rank} sees it: {d}");
            }
        }
    }
}

#[test]
fn the_dropped_cube_is_the_same_bit_for_bit_on_2_3_and_4_ranks_with_each_explicit_integrator() {
    for integrator in EXPLICIT {
        let mut s = scene("cube-drop.toml");
        s.sim.integrator = integrator;
        assert_same_as_one_process(&s, 2000, &[2, 3, 4], &format!("cube-drop, {integrator}"));
    }
}

#[test]
fn two_bodies_in_contact_are_the_same_bit_for_bit_on_2_3_and_4_ranks() {
    let s = scene("two-bodies.toml");
    assert_same_as_one_process(&s, 2000, &[2, 3, 4], "two-bodies");
}

#[test]
fn a_more_ranks_than_planes_split_is_refused_naming_the_count() {
    let s = scene("cube-drop.toml").with_cube_of(4).unwrap();
    let errors = on_ranks(3, |comm| Simulation::builder().backend(Backend::Cpu).communicator(comm).build(&s).err());
    for e in errors {
        match e {
            Some(Error::Distributed { message, .. }) => {
                assert!(message.contains("3 ranks") && message.contains("4 planes"), "{message}")
            }
            other => panic!("expected a refusal, got {other:?}"),
        }
    }
}

#[test]
fn ranks_that_built_different_scenes_are_told_which_one_differs() {
    let errors = on_ranks(2, |comm| {
        let mut s = scene("cube-drop.toml");
        if comm.rank() == 1 {
            s.forces.gravity.y = -1.0;
        }
        Simulation::builder().backend(Backend::Cpu).communicator(comm).build(&s).err()
    });
    for e in errors {
        match e {
            Some(Error::Distributed { message, .. }) => assert!(message.contains("different scene"), "{message}"),
            other => panic!("expected the scenes to disagree, got {other:?}"),
        }
    }
}
