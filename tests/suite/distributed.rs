//! One body across ranks (`springcut::distributed`): the same answer as one process, bit for
//! bit, with the ranks as threads of this process ([`ThreadGroup`]); the MPI runs of the same
//! scenes are in `mpi.rs`.

use std::sync::Arc;

use glam::Vec3;
use springcut::distributed::{Communicator, ThreadGroup};
use springcut::experiment::sweep_blade;
use springcut::{Backend, CutMode, Error, Integrator, Ray, Scene, Simulation, Snapshot};

use crate::common::scene;

/// What a user gets from a run: motion, the links left, the pieces, a pick and the snapshot.
#[derive(Debug, PartialEq)]
struct Outcome {
    positions: Vec<[u32; 3]>,
    velocities: Vec<[u32; 3]>,
    masks: Vec<u32>,
    labels: Vec<u32>,
    pieces: usize,
    links_cut: Option<u32>,
    picked: Option<u32>,
    snapshot_positions: Vec<[u32; 3]>,
}

/// What the test does with a simulation: cut with the scene's first blade (after a few steps,
/// the body moving), drag the middle particle for a while, then step to `steps`.
#[derive(Clone, Copy)]
struct Flow {
    steps: u64,
    cut: bool,
    drag: bool,
}

fn bits(v: &[Vec3]) -> Vec<[u32; 3]> {
    v.iter().map(|x| x.to_array().map(f32::to_bits)).collect()
}

fn play(sim: &mut Simulation, flow: Flow) -> Outcome {
    let scene = sim.scene().clone();
    let before = 100.min(flow.steps);
    sim.step(before).unwrap();
    let links_cut = match (flow.cut, scene.blades.first()) {
        (true, Some(b)) => Some(sweep_blade(sim, &mut b.clone(), CutMode::Swept, None).unwrap().0.links_cut),
        _ => None,
    };
    let middle = (sim.particle_count() / 2) as u32;
    let mut rest = flow.steps - before;
    if flow.drag {
        let target = sim.positions().unwrap()[middle as usize] + Vec3::new(0.0, 0.3, 0.1);
        sim.set_drag(middle, target, 500.0).unwrap();
        sim.step(rest / 2).unwrap();
        sim.clear_external_forces();
        rest -= rest / 2;
    }
    sim.step(rest).unwrap();
    let centre = sim.centroid().unwrap();
    // Oblique, so that a ray normalised twice would differ in its last bits.
    let ray = Ray::new(centre + Vec3::new(-1.5, 5.0, -1.0), Vec3::new(0.3, -1.0, 0.2));
    Outcome {
        positions: bits(&sim.positions().unwrap()),
        velocities: bits(&sim.velocities().unwrap()),
        masks: sim.alive_masks().to_vec(),
        labels: sim.piece_labels().unwrap(),
        pieces: sim.piece_count(),
        links_cut,
        picked: sim.pick(&ray).unwrap().map(|h| h.particle),
        snapshot_positions: bits(&sim.snapshot().unwrap().positions()),
    }
}

/// What `run` returns on every rank of an `n`-rank group, by rank.
fn on_ranks<T: Send>(n: usize, run: impl Fn(Arc<dyn Communicator>) -> T + Sync) -> Vec<T> {
    let ranks: Vec<Arc<dyn Communicator>> = ThreadGroup::new(n).into_iter().map(Arc::from).collect();
    std::thread::scope(|s| {
        let handles: Vec<_> = ranks.into_iter().map(|c| s.spawn(|| run(c))).collect();
        handles.into_iter().map(|h| h.join().expect("a rank panicked")).collect()
    })
}

/// The first field and particle where two outcomes differ.
fn first_difference(a: &Outcome, b: &Outcome) -> Option<String> {
    let motion = [("position", &a.positions, &b.positions), ("velocity", &a.velocities, &b.velocities)];
    for (name, x, y) in motion {
        assert_eq!(x.len(), y.len());
        if let Some(i) = (0..x.len()).find(|&i| x[i] != y[i]) {
            let f = |v: [u32; 3]| v.map(f32::from_bits);
            return Some(format!("particle {i}'s {name}: {:?} against {:?}", f(x[i]), f(y[i])));
        }
    }
    (a != b).then(|| format!("{a:?}\nagainst\n{b:?}").chars().take(4000).collect())
}

const EXPLICIT: [Integrator; 4] =
    [Integrator::SeedVerlet, Integrator::SymplecticEuler, Integrator::ExplicitEuler, Integrator::VelocityVerlet];

fn assert_same_as_one_process(scene: &Scene, flow: Flow, ranks: &[usize], what: &str) {
    assert_same_with_exchanges(scene, flow, ranks, None, what)
}

/// As [`assert_same_as_one_process`], with the halo exchanged every `exchange` steps where given.
fn assert_same_with_exchanges(scene: &Scene, flow: Flow, ranks: &[usize], exchange: Option<u32>, what: &str) {
    let one = play(&mut Simulation::new(scene, Backend::Cpu).unwrap(), flow);
    assert!(one.positions.iter().flatten().all(|&p| f32::from_bits(p).is_finite()), "{what}: one process diverged");
    if flow.cut {
        assert!(one.links_cut.unwrap() > 0 && one.pieces >= 2, "{what}: the blade cut the body in two");
    }
    for &n in ranks {
        let runs = on_ranks(n, |comm| {
            let mut builder = Simulation::builder().backend(Backend::Cpu).communicator(comm);
            if let Some(m) = exchange {
                builder = builder.steps_per_exchange(m);
            }
            let mut sim = builder.build(scene).unwrap();
            let d = sim.distribution().expect("a distributed run reports its split");
            assert_eq!((d.ranks, d.owned.iter().sum::<usize>()), (n, sim.particle_count()));
            if let Some(m) = exchange {
                assert_eq!((d.steps_per_exchange, d.halo_planes), (m, 2 * m), "{what}: the exchange asked for");
            }
            play(&mut sim, flow)
        });
        for (rank, got) in runs.iter().enumerate() {
            if let Some(d) = first_difference(&one, got) {
                panic!("{what}, {n} ranks, as rank {rank} sees it: {d}");
            }
        }
    }
}

const DROP: Flow = Flow { steps: 2000, cut: false, drag: true };
const CUT: Flow = Flow { steps: 2000, cut: true, drag: false };

#[test]
fn the_dropped_cube_is_the_same_bit_for_bit_on_2_3_and_4_ranks_with_each_explicit_integrator() {
    for integrator in EXPLICIT {
        let mut s = scene("cube-drop.toml");
        s.sim.integrator = integrator;
        assert_same_as_one_process(&s, DROP, &[2, 3, 4], &format!("cube-drop, {integrator}"));
    }
}

#[test]
fn a_halo_exchanged_every_2_or_3_steps_gives_the_same_bits_with_each_explicit_integrator() {
    for integrator in EXPLICIT {
        // Sleeping and contacts need every step's motion of every rank: both off.
        let mut s = scene("cube-drop.toml").with_cube_of(20).unwrap();
        (s.sim.integrator, s.sim.sleep_speed, s.collision.enabled) = (integrator, 0.0, false);
        for m in [2, 3] {
            assert_same_with_exchanges(
                &s,
                DROP,
                &[2, 3],
                Some(m),
                &format!("a 20³ cube, {integrator}, every {m} steps"),
            );
        }
    }
}

#[test]
fn xpbd_exchanging_after_every_colour_is_the_same_bit_for_bit_on_2_3_and_4_ranks() {
    for (name, flow) in [("cube-drop.toml", DROP), ("cut-demo.toml", CUT)] {
        let mut s = scene(name);
        s.sim.integrator = Integrator::Xpbd;
        assert_same_as_one_process(&s, flow, &[2, 3, 4], &format!("{name}, xpbd"));
    }
}

#[test]
fn implicit_euler_is_refused_naming_the_integrators_that_run_distributed() {
    let mut s = scene("cube-drop.toml");
    s.sim.integrator = Integrator::ImplicitEuler;
    let errors = on_ranks(2, |comm| Simulation::builder().backend(Backend::Cpu).communicator(comm).build(&s).err());
    for e in errors {
        match e {
            Some(Error::Distributed { message, .. }) => assert!(message.contains("xpbd"), "{message}"),
            other => panic!("expected a refusal, got {other:?}"),
        }
    }
}

#[test]
fn two_bodies_in_contact_are_the_same_bit_for_bit_on_2_3_and_4_ranks() {
    let s = scene("two-bodies.toml");
    assert_same_as_one_process(&s, DROP, &[2, 3, 4], "two-bodies");
}

#[test]
fn the_cut_demo_cut_while_the_block_moves_is_the_same_bit_for_bit_on_2_3_and_4_ranks() {
    for integrator in EXPLICIT {
        let mut s = scene("cut-demo.toml");
        s.sim.integrator = integrator;
        assert_same_as_one_process(&s, CUT, &[2, 3, 4], &format!("cut-demo, {integrator}"));
    }
}

#[test]
fn the_ball_cut_on_its_symmetry_plane_is_the_same_bit_for_bit_on_2_3_and_4_ranks() {
    let s = scene("mesh-cut.toml");
    assert_same_as_one_process(&s, CUT, &[2, 3, 4], "mesh-cut");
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
fn steps_per_exchange_out_of_range_is_refused_naming_the_range() {
    let s = scene("cube-drop.toml");
    let errors = on_ranks(2, |comm| {
        Simulation::builder().backend(Backend::Cpu).communicator(comm).steps_per_exchange(0).build(&s).err()
    });
    for e in errors {
        match e {
            Some(Error::Distributed { message, .. }) => assert!(message.contains("1 to 8"), "{message}"),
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

#[test]
fn a_snapshot_is_the_same_file_at_any_rank_count_and_resumes_at_any_other() {
    let s = scene("two-bodies.toml");
    let dir = std::env::temp_dir().join(format!("springcut-distributed-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (one_file, three_file) = (dir.join("one.snap"), dir.join("three.snap"));
    let mut one = Simulation::new(&s, Backend::Cpu).unwrap();
    one.step(1000).unwrap();
    one.snapshot().unwrap().write_to(&one_file).unwrap();
    one.step(1000).unwrap();
    let end = bits(&one.positions().unwrap());

    on_ranks(3, |comm| {
        let root = comm.rank() == 0;
        let mut sim = Simulation::builder().backend(Backend::Cpu).communicator(comm).build(&s).unwrap();
        sim.step(1000).unwrap();
        let snapshot = sim.snapshot().unwrap();
        if root {
            snapshot.write_to(&three_file).unwrap();
        }
    });
    assert!(std::fs::read(&one_file).unwrap() == std::fs::read(&three_file).unwrap(), "3 ranks wrote another file");

    let one_saved = Snapshot::read_from(&one_file).unwrap();
    let resumed = on_ranks(2, |comm| {
        let mut sim = Simulation::builder().backend(Backend::Cpu).communicator(comm).resume(&one_saved).unwrap();
        sim.step(1000).unwrap();
        bits(&sim.positions().unwrap())
    });
    assert!(resumed.iter().all(|r| *r == end), "one process's file resumed on 2 ranks ends elsewhere");
    let mut back = Simulation::from_snapshot(&Snapshot::read_from(&three_file).unwrap(), Backend::Cpu).unwrap();
    back.step(1000).unwrap();
    assert!(bits(&back.positions().unwrap()) == end, "3 ranks' file resumed in one process ends elsewhere");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_run_rank_0_leads_is_the_same_bit_for_bit_as_one_process() {
    for name in ["cut-demo.toml", "cube-drop.toml"] {
        let s = scene(name);
        let one = play(&mut Simulation::new(&s, Backend::Cpu).unwrap(), CUT);
        for n in [2, 3] {
            let led = on_ranks(n, |comm| {
                if comm.rank() != 0 {
                    springcut::distributed::serve(comm).unwrap();
                    return None;
                }
                let mut sim = Simulation::builder().backend(Backend::Cpu).leader(comm.clone()).build(&s).unwrap();
                let outcome = play(&mut sim, CUT);
                drop(sim);
                springcut::distributed::release(&*comm).unwrap();
                Some(outcome)
            });
            if let Some(d) = first_difference(&one, led[0].as_ref().unwrap()) {
                panic!("{name}, led on {n} ranks: {d}");
            }
        }
    }
}
