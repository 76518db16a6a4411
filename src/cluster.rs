//! The ranks this process runs with: under `mpirun` (feature `mpi`) every rank runs the same
//! command on the same scene, each stepping its slab of the bodies
//! ([`springcut::distributed`]); rank 0 alone prints and writes files. Without `mpirun`, or
//! with one rank, the program is one process as always.

use std::sync::{Arc, Mutex};

use springcut::distributed::Communicator;
use springcut::{Error, SimulationBuilder};

/// The world this process joined ([`join`]); `None`: one process.
static WORLD: Mutex<Option<Arc<dyn Communicator>>> = Mutex::new(None);

/// Environment variables an MPI launcher (OpenMPI's `mpirun`, PMI, PMIx) sets in its ranks.
const LAUNCHER_VARIABLES: [&str; 3] = ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"];

/// Joins the ranks `mpirun` started, when it started this process: ranks other than 0 stop
/// writing to stdout. Returns (rank, ranks) when there is more than one rank. A launched
/// process built without the `mpi` feature is an error (each rank would run the whole scene).
pub fn join() -> Result<Option<(usize, usize)>, Error> {
    let launched = LAUNCHER_VARIABLES.iter().any(|v| std::env::var_os(v).is_some());
    if !launched {
        return Ok(None);
    }
    #[cfg(feature = "mpi")]
    {
        let Some(world) = springcut::distributed::MpiWorld::init() else { return Ok(None) };
        let (rank, size) = (world.rank(), world.size());
        if size < 2 {
            return Ok(None);
        }
        if rank != 0 {
            crate::stdout::silence();
        }
        *WORLD.lock().expect("the world's lock") = Some(world);
        Ok(Some((rank, size)))
    }
    #[cfg(not(feature = "mpi"))]
    {
        let ranks = std::env::var("OMPI_COMM_WORLD_SIZE").or_else(|_| std::env::var("PMI_SIZE")).unwrap_or_default();
        if ranks == "1" {
            return Ok(None);
        }
        Err(Error::Distributed {
            rank: 0,
            message: "this springcut was started by an MPI launcher but built without the `mpi` feature, so every \
                      rank would run the whole scene; build it with `cargo build --release --features mpi`"
                .to_string(),
        })
    }
}

/// The world's communicator, when there is more than one rank.
pub fn world() -> Option<Arc<dyn Communicator>> {
    WORLD.lock().expect("the world's lock").clone()
}

/// Whether this process prints and writes files: rank 0, or the only process.
pub fn is_root() -> bool {
    world().is_none_or(|w| w.rank() == 0)
}

/// A builder that splits the scene across the world's ranks, when there are several.
pub fn builder() -> SimulationBuilder {
    match world() {
        Some(w) => SimulationBuilder::default().communicator(w),
        None => SimulationBuilder::default(),
    }
}

/// A builder for a program only rank 0 runs (the app): with several ranks, rank 0 leads and the
/// others wait in [`serve`].
pub fn lead(builder: SimulationBuilder) -> SimulationBuilder {
    match world() {
        Some(w) => builder.leader(w),
        None => builder,
    }
}

/// On a rank other than 0 of a led program: makes rank 0's engine calls until rank 0 is done.
pub fn serve() -> Result<(), Error> {
    match world() {
        Some(w) => springcut::distributed::serve(w),
        None => Ok(()),
    }
}

/// On rank 0 of a led program, once it is done: the other ranks leave [`serve`].
pub fn release() -> Result<(), Error> {
    match world() {
        Some(w) if w.rank() == 0 => springcut::distributed::release(&*w),
        _ => Ok(()),
    }
}

/// Ends every rank after this one failed (its error already printed), so none waits for it.
pub fn abort(message: &str) {
    if let Some(w) = world() {
        w.abort(message);
    }
}

/// Leaves the world: the last reference to MPI goes, and with it `MPI_Finalize`.
pub fn leave() {
    WORLD.lock().expect("the world's lock").take();
}
