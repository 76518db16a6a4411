//! The [`Communicator`] on MPI (feature `mpi`, rsmpi on the system's MPI library): one
//! `MPI_Alltoall` of the message sizes, then one `MPI_Alltoallv` of the bytes.

use std::sync::{Arc, Mutex};

use mpi::Count;
use mpi::datatype::{Partition, PartitionMut};
use mpi::environment::Universe;
use mpi::topology::SimpleCommunicator;
use mpi::traits::{Communicator as _, CommunicatorCollectives as _};

use super::comm::Communicator;
use crate::error::Error;

/// `MPI_COMM_WORLD` of a process started by `mpirun`, initialized with
/// `MPI_THREAD_SERIALIZED`: the calls come one at a time (the mutex) from whichever thread
/// holds the simulation. Dropping the last reference finalizes MPI.
pub struct MpiWorld {
    world: Mutex<SimpleCommunicator>,
    rank: usize,
    size: usize,
    // Declared last: dropped (`MPI_Finalize`) after the communicator.
    _universe: Universe,
}

// SAFETY: MPI was initialized with `MPI_THREAD_SERIALIZED`, which lets any thread call MPI as
// long as no two calls overlap; every call goes through the mutex (`rank` and `size` are plain
// numbers read once).
unsafe impl Send for MpiWorld {}
// SAFETY: as above: shared references only reach MPI through the mutex.
unsafe impl Sync for MpiWorld {}

impl MpiWorld {
    /// Initializes MPI. `None` when this process was not started by an MPI launcher (the
    /// launchers' environment variables are absent), or MPI was initialized already.
    pub fn init() -> Option<Arc<MpiWorld>> {
        let launched = ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"].iter().any(|v| std::env::var_os(v).is_some());
        if !launched {
            return None;
        }
        let (universe, _) = mpi::initialize_with_threading(mpi::Threading::Serialized)?;
        let world = universe.world();
        let (rank, size) = (world.rank() as usize, world.size() as usize);
        Some(Arc::new(MpiWorld { world: Mutex::new(world), rank, size, _universe: universe }))
    }
}

impl Communicator for MpiWorld {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.size
    }

    fn exchange(&self, outgoing: Vec<Vec<u8>>) -> Result<Vec<Vec<u8>>, Error> {
        let too_long = |n: usize| Error::Distributed {
            rank: self.rank,
            message: format!("a message of {n} bytes is over MPI's count limit of {} bytes", Count::MAX),
        };
        let world = self.world.lock().map_err(|_| Error::Distributed {
            rank: self.rank,
            message: "a thread panicked while it talked to MPI".to_string(),
        })?;
        let send_counts = outgoing
            .iter()
            .map(|m| Count::try_from(m.len()).map_err(|_| too_long(m.len())))
            .collect::<Result<Vec<Count>, Error>>()?;
        let mut recv_counts = vec![0 as Count; self.size];
        world.all_to_all_into(&send_counts[..], &mut recv_counts[..]);
        let offsets = |counts: &[Count]| -> Vec<Count> {
            counts
                .iter()
                .scan(0, |at, &c| {
                    let here = *at;
                    *at += c;
                    Some(here)
                })
                .collect()
        };
        let (send_at, recv_at) = (offsets(&send_counts), offsets(&recv_counts));
        // Never an empty buffer: two empty Vecs share one dangling address, and MPI refuses a
        // send buffer that is the receive buffer (MPI_ERR_ARG). The counts say what is read.
        let mut flat: Vec<u8> = outgoing.concat();
        flat.push(0);
        let total: usize = recv_counts.iter().map(|&c| c as usize).sum();
        let mut inbox = vec![0u8; total + 1];
        {
            let send = Partition::new(&flat[..], &send_counts[..], &send_at[..]);
            let mut recv = PartitionMut::new(&mut inbox[..], &recv_counts[..], &recv_at[..]);
            world.all_to_all_varcount_into(&send, &mut recv);
        }
        Ok(recv_at.iter().zip(&recv_counts).map(|(&at, &c)| inbox[at as usize..(at + c) as usize].to_vec()).collect())
    }

    fn abort(&self, _message: &str) {
        // The message was printed; MPI_Abort ends every rank (mpirun reports the code).
        match self.world.lock() {
            Ok(world) => world.abort(1),
            Err(poisoned) => poisoned.into_inner().abort(1),
        }
    }
}
