//! The program under `mpirun`: `run`, `cut` and `bench` across 2 and 3 ranks give the files one
//! process gives (the snapshot byte for byte), and the faults a cluster meets end every rank
//! with a message naming the rank. They need `mpirun` on the PATH and a `springcut` built with
//! `--features mpi` named by `SPRINGCUT_MPI_BIN` (`.ci/run` builds one); without them they say
//! so and pass, unless `SPRINGCUT_REQUIRE_MPI=1`.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::{json, skip_unless_required, springcut};

/// The MPI build of the program, where this machine can run it.
fn mpi_build() -> Option<PathBuf> {
    let missing = |why: &str| {
        skip_unless_required("SPRINGCUT_REQUIRE_MPI", "no MPI run", why);
        None
    };
    if Command::new("mpirun").arg("--version").output().is_err() {
        return missing("mpirun is not on the PATH: apt-get install openmpi-bin libopenmpi-dev");
    }
    match std::env::var_os("SPRINGCUT_MPI_BIN").map(PathBuf::from) {
        Some(bin) if bin.is_file() => Some(bin),
        Some(bin) => missing(&format!("SPRINGCUT_MPI_BIN={} is not a file", bin.display())),
        None => missing("SPRINGCUT_MPI_BIN does not name a springcut built with `cargo build --features mpi`"),
    }
}

/// `mpirun` with `ranks` (each a rank count and its arguments: more than one is MPMD, each
/// group its own arguments), killed after 300 s: exit code, stdout, stderr.
fn mpirun(bin: &Path, ranks: &[(usize, Vec<String>)]) -> (i32, String, String) {
    let mut cmd = Command::new("timeout");
    cmd.args(["300", "mpirun", "--allow-run-as-root", "--oversubscribe"]);
    for (i, (n, args)) in ranks.iter().enumerate() {
        if i > 0 {
            cmd.arg(":");
        }
        cmd.args(["-np", &n.to_string()]).arg(bin).args(args);
    }
    // One thread a rank: the ranks share this machine's cores.
    let out = cmd.env("RAYON_NUM_THREADS", "1").current_dir(env!("CARGO_MANIFEST_DIR")).output().expect("mpirun runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

fn strings(args: &[&str]) -> Vec<String> {
    args.iter().map(|s| s.to_string()).collect()
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("springcut-mpi-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// `args` then `--save FILE`, in one process and on 2 and 3 ranks: the three files are equal.
fn assert_same_snapshot(bin: &Path, args: &[&str], what: &str) {
    let one = temp(&format!("{what}-1.snap"));
    let mut with_save = strings(args);
    with_save.extend(["--save".into(), one.display().to_string(), "--backend".into(), "cpu".into()]);
    let single = Command::new(bin).args(&with_save).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap();
    assert!(single.status.success(), "{what}, one process: {}", String::from_utf8_lossy(&single.stderr));
    for n in [2, 3] {
        let file = temp(&format!("{what}-{n}.snap"));
        let mut a = with_save.clone();
        a[with_save.len() - 3] = file.display().to_string();
        let (code, out, err) = mpirun(bin, &[(n, a)]);
        assert_eq!(code, 0, "{what} on {n} ranks: {out}{err}");
        assert!(
            std::fs::read(&one).unwrap() == std::fs::read(&file).unwrap(),
            "{what}: {n} ranks saved another snapshot than one process"
        );
        // Printed once, by rank 0.
        assert_eq!(out.matches("snapshot ").count(), 1, "{what} on {n} ranks printed: {out}");
    }
}

#[test]
fn run_under_mpirun_saves_the_snapshot_one_process_saves_with_each_explicit_integrator_and_xpbd() {
    let Some(bin) = mpi_build() else { return };
    for integrator in ["seed-verlet", "symplectic-euler", "explicit-euler", "velocity-verlet", "xpbd"] {
        let args = ["run", "--scene", "scenes/cube-drop.toml", "--steps", "2000", "--integrator", integrator];
        assert_same_snapshot(&bin, &args, &format!("cube-drop-{integrator}"));
    }
    let args = ["run", "--scene", "scenes/two-bodies.toml", "--steps", "2000"];
    assert_same_snapshot(&bin, &args, "two-bodies");
}

#[test]
fn cut_under_mpirun_saves_the_snapshot_one_process_saves() {
    let Some(bin) = mpi_build() else { return };
    for scene in ["cut-demo", "mesh-cut"] {
        let path = format!("scenes/{scene}.toml");
        let args = ["cut", "--scene", &path, "--settle", "0.05", "--after", "0.5"];
        assert_same_snapshot(&bin, &args, scene);
    }
}

#[test]
fn bench_under_mpirun_reports_the_split_and_the_halo_once() {
    let Some(bin) = mpi_build() else { return };
    let args = strings(&["bench", "--sizes", "16", "--backends", "cpu", "--seconds", "0.2", "--json"]);
    let (code, out, err) = mpirun(&bin, &[(2, args)]);
    assert_eq!(code, 0, "{out}{err}");
    let lines: Vec<serde_json::Value> = out.lines().filter(|l| l.starts_with('{')).map(json).collect();
    let steps: Vec<&serde_json::Value> = lines.iter().filter(|l| l["particles"] == 16 * 16 * 16).collect();
    assert_eq!(steps.len(), 1, "the 16³ case once, from rank 0: {out}");
    let d = &steps[0]["distribution"];
    assert_eq!(d["ranks"], 2, "{d}");
    assert_eq!(d["owned"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).sum::<u64>(), 16 * 16 * 16);
    assert!(d["steps_per_exchange"].as_u64().unwrap() >= 1 && d["halo_bytes_per_exchange"].as_u64().unwrap() > 0);
}

#[test]
fn a_rank_that_fails_ends_every_rank_naming_it() {
    let Some(bin) = mpi_build() else { return };
    let good = strings(&["run", "--scene", "scenes/cube-drop.toml", "--steps", "200000", "--backend", "cpu"]);
    let bad = strings(&["run", "--scene", "scenes/no-such-scene.toml", "--steps", "200000", "--backend", "cpu"]);
    let started = std::time::Instant::now();
    let (code, out, err) = mpirun(&bin, &[(1, good), (1, bad)]);
    assert_ne!(code, 0, "{out}{err}");
    assert!(code != 124, "the run hung until the timeout: {out}{err}");
    assert!(err.contains("rank 1") && err.contains("no-such-scene.toml"), "{err}");
    assert!(started.elapsed().as_secs() < 60, "took {:?}", started.elapsed());
}

#[test]
fn a_rank_with_another_scene_is_found_at_start() {
    let Some(bin) = mpi_build() else { return };
    let run = |dt: &str| strings(&["run", "--scene", "scenes/cube-drop.toml", "--steps", "200000", "--dt", dt]);
    let (code, out, err) = mpirun(&bin, &[(1, run("5e-4")), (1, run("4e-4"))]);
    assert_ne!(code, 0, "{out}{err}");
    assert!(code != 124, "the run hung until the timeout: {out}{err}");
    assert!(err.contains("rank 1") && err.contains("different scene"), "{err}");
}

#[test]
fn more_ranks_than_the_lattice_has_planes_for_is_refused_naming_the_count() {
    let Some(bin) = mpi_build() else { return };
    let args = strings(&["run", "--scene", "scenes/cube-drop.toml", "--size", "4", "--steps", "10"]);
    let (code, out, err) = mpirun(&bin, &[(3, args)]);
    assert_ne!(code, 0, "{out}{err}");
    assert!(err.contains("3 ranks cannot split this scene"), "{err}");
}

#[test]
fn a_rank_that_diverges_stops_every_rank_at_that_step() {
    let Some(bin) = mpi_build() else { return };
    let args = ["run", "--scene", "scenes/cube-drop.toml", "--dt", "0.02", "--steps", "5000", "--json"];
    let (one_code, one_out, _) = springcut(&[&args[..], &["--backend", "cpu"]].concat());
    assert_ne!(one_code, 0, "dt = 0.02 s diverges in one process: {one_out}");
    let (code, out, err) = mpirun(&bin, &[(2, strings(&args))]);
    assert_eq!(code, one_code, "{out}{err}");
    let step = |out: &str| json(out.lines().find(|l| l.starts_with('{')).unwrap())["steps"].clone();
    assert_eq!(step(&out), step(&one_out), "the ranks stopped at another step than one process");
}

#[test]
fn a_springcut_without_the_mpi_feature_under_mpirun_says_how_to_build_one() {
    if cfg!(feature = "mpi") {
        return; // this test build's program is the MPI one
    }
    if Command::new("mpirun").arg("--version").output().is_err() {
        return skip_unless_required("SPRINGCUT_REQUIRE_MPI", "no MPI run", "mpirun is not on the PATH");
    }
    let plain = PathBuf::from(env!("CARGO_BIN_EXE_springcut"));
    let (code, out, err) =
        mpirun(&plain, &[(2, strings(&["run", "--scene", "scenes/cube-drop.toml", "--steps", "1"]))]);
    assert_ne!(code, 0, "{out}{err}");
    assert!(err.contains("--features mpi"), "{err}");
}

#[cfg(feature = "app")]
#[test]
fn the_app_under_mpirun_ends_a_scripted_session_in_the_state_one_process_ends_in() {
    let Some(bin) = mpi_build() else { return };
    if !crate::window::have_display() {
        return;
    }
    let dir = crate::window::fresh_dir("mpi", "app");
    let script = dir.join("session.txt");
    // The session `app_record.rs` replays: selection, three blade steps, a drag, a new blade.
    std::fs::write(&script, crate::app_record::SESSION).unwrap();
    let args = |name: &str| {
        let report = dir.join(format!("{name}.json"));
        let a = ["app", "--scene", "scenes/cut-demo.toml", "--frames", "34", "--script"];
        let mut a = strings(&a);
        a.extend([script.display().to_string(), "--report".into(), report.display().to_string()]);
        (a, report)
    };
    let (one_args, one_report) = args("one");
    let one = crate::window::app_report(
        Command::new(env!("CARGO_BIN_EXE_springcut"))
            .args(&one_args)
            .env("XDG_STATE_HOME", dir.join("state-one"))
            .current_dir(env!("CARGO_MANIFEST_DIR")),
        &one_report,
    );
    let (two_args, two_report) = args("two");
    // The ranks inherit mpirun's environment: their own state directory.
    let (code, out, err) = {
        let mut cmd = Command::new("timeout");
        cmd.args(["300", "mpirun", "--allow-run-as-root", "--oversubscribe", "-np", "2"]).arg(&bin).args(&two_args);
        let o = cmd
            .env("RAYON_NUM_THREADS", "1")
            .env("XDG_STATE_HOME", dir.join("state-two"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        (
            o.status.code().unwrap_or(-1),
            String::from_utf8_lossy(&o.stdout).to_string(),
            String::from_utf8_lossy(&o.stderr).to_string(),
        )
    };
    assert_eq!(code, 0, "{out}{err}");
    assert!(!out.contains("no display"), "the app fell back to headless: {out}");
    let two: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&two_report).unwrap()).unwrap();
    assert!(one["pieces"].as_u64().unwrap() >= 2, "the session split the block: {one}");
    for key in ["state_hash", "steps", "springs", "pieces", "selected", "blade"] {
        assert_eq!(one[key], two[key], "{key}: one process {one}\n2 ranks {two}");
    }
    assert_eq!(two["distribution"]["ranks"], 2, "the 2-rank app stepped a split body: {two}");
    assert!(one["distribution"].is_null(), "{one}");
}

#[test]
fn cut_under_mpirun_exports_the_pieces_one_process_exports() {
    let Some(bin) = mpi_build() else { return };
    let dir = |n: usize| temp(&format!("export-{n}"));
    let args = |n: usize| {
        let a = ["cut", "--scene", "scenes/mesh-cut.toml", "--after", "0.2", "--backend", "cpu", "--export"];
        let mut a = strings(&a);
        a.push(dir(n).display().to_string());
        a
    };
    let single = Command::new(&bin).args(args(1)).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap();
    assert!(single.status.success(), "{}", String::from_utf8_lossy(&single.stderr));
    let (code, out, err) = mpirun(&bin, &[(2, args(2))]);
    assert_eq!(code, 0, "{out}{err}");
    let files = |d: PathBuf| {
        let mut names: Vec<PathBuf> = std::fs::read_dir(d).unwrap().map(|e| e.unwrap().path()).collect();
        names.sort();
        names
    };
    let (one, two) = (files(dir(1)), files(dir(2)));
    assert_eq!(one.len(), 4, "two pieces, each as OBJ and GLB: {one:?}");
    assert_eq!(
        one.iter().map(|p| p.file_name()).collect::<Vec<_>>(),
        two.iter().map(|p| p.file_name()).collect::<Vec<_>>()
    );
    for (a, b) in one.iter().zip(&two) {
        assert!(std::fs::read(a).unwrap() == std::fs::read(b).unwrap(), "{} differs on 2 ranks", b.display());
    }
}

#[test]
fn a_rank_killed_mid_run_ends_every_rank_within_seconds() {
    let Some(bin) = mpi_build() else { return };
    let run =
        strings(&["run", "--scene", "scenes/cube-drop.toml", "--size", "40", "--steps", "1000000", "--backend", "cpu"]);
    // Rank 1 runs under `timeout`, which kills it with SIGKILL after 3 s.
    let mut killed = strings(&["-s", "KILL", "3"]);
    killed.push(bin.display().to_string());
    killed.extend(run.iter().cloned());
    let started = std::time::Instant::now();
    let mut cmd = Command::new("timeout");
    cmd.args(["120", "mpirun", "--allow-run-as-root", "--oversubscribe", "-np", "1"]).arg(&bin).args(&run);
    cmd.args([":", "-np", "1", "timeout"]).args(&killed);
    let out = cmd.env("RAYON_NUM_THREADS", "1").current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap();
    let code = out.status.code().unwrap_or(-1);
    assert!(code != 0 && code != 124, "mpirun: {code}, {}", String::from_utf8_lossy(&out.stderr));
    assert!(started.elapsed().as_secs() < 60, "the other rank outlived the killed one by {:?}", started.elapsed());
}

#[test]
fn a_command_that_runs_in_one_process_is_refused_under_mpirun() {
    let Some(bin) = mpi_build() else { return };
    let (code, out, err) = mpirun(&bin, &[(2, strings(&["soak", "--scale", "0.01", "--backends", "cpu"]))]);
    assert_ne!(code, 0, "{out}{err}");
    assert!(err.contains("`soak` runs in one process"), "{err}");
}
