//! How ranks talk: [`Communicator`], one collective (every rank sends a message to every rank)
//! that the halo exchange, the gathers and the reductions are built on; [`ThreadGroup`], ranks
//! as threads of one process (the library's tests, and a machine without MPI); the MPI
//! communicator is in `mpi.rs` (feature `mpi`).

use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use crate::error::Error;

/// The ranks of one distributed run, as seen from one of them.
///
/// Every rank calls the same collectives in the same order (the simulation facade is the same
/// on every rank, and every rank steps the same steps); a rank that stops calling them is a
/// fault the others must report, never wait on forever.
pub trait Communicator: Send + Sync {
    /// This rank, `0..size()`.
    fn rank(&self) -> usize;

    /// How many ranks there are.
    fn size(&self) -> usize;

    /// Sends `outgoing[r]` to rank `r` (one message per rank, this rank's own included) and
    /// returns the message each rank sent to this one, by rank.
    fn exchange(&self, outgoing: Vec<Vec<u8>>) -> Result<Vec<Vec<u8>>, Error>;

    /// Ends every rank: the run cannot go on (MPI: `MPI_Abort`). Called after the error was
    /// printed; the threads of a [`ThreadGroup`] see it as an error from their next exchange.
    fn abort(&self, message: &str);
}

impl dyn Communicator + '_ {
    /// `bytes` to every rank; what every rank sent, by rank.
    pub fn all_gather(&self, bytes: &[u8]) -> Result<Vec<Vec<u8>>, Error> {
        self.exchange(vec![bytes.to_vec(); self.size()])
    }

    /// The largest of every rank's `value`.
    pub fn max_u32(&self, value: u32) -> Result<u32, Error> {
        let all = self.all_gather(&value.to_le_bytes())?;
        Ok(all.iter().map(|b| u32::from_le_bytes(b[..4].try_into().expect("4 bytes"))).max().unwrap_or(value))
    }

    /// The largest of every rank's `value` (a clock: the slowest rank's).
    pub fn max_f64(&self, value: f64) -> Result<f64, Error> {
        let all = self.all_gather(&value.to_le_bytes())?;
        Ok(all.iter().map(|b| f64::from_le_bytes(b[..8].try_into().expect("8 bytes"))).fold(value, f64::max))
    }
}

/// How long a thread rank waits for the others at an exchange before calling it a fault.
const THREAD_TIMEOUT: Duration = Duration::from_secs(60);

/// Ranks as threads of this process: `ThreadGroup::new(n)` gives one [`Communicator`] per rank,
/// each to be moved into its own thread. The same collectives as MPI, by shared memory: the
/// in-process twin the identity tests run on where MPI is not installed.
pub struct ThreadGroup;

impl ThreadGroup {
    /// One communicator per rank of an `n`-rank group.
    #[allow(clippy::new_ret_no_self)]
    pub fn new(n: usize) -> Vec<Box<dyn Communicator>> {
        let shared = Arc::new(Shared {
            board: Mutex::new(Board { mail: vec![vec![None; n]; n], arrived: 0, generation: 0, fault: None }),
            turn: Condvar::new(),
        });
        (0..n)
            .map(|rank| Box::new(ThreadRank { rank, size: n, shared: shared.clone() }) as Box<dyn Communicator>)
            .collect()
    }
}

struct Shared {
    board: Mutex<Board>,
    turn: Condvar,
}

struct Board {
    /// `mail[to][from]`.
    mail: Vec<Vec<Option<Vec<u8>>>>,
    /// Ranks that have posted this round.
    arrived: usize,
    /// Rounds completed (two per exchange: post, then collect).
    generation: u64,
    /// A rank aborted or left: every exchange fails from then on.
    fault: Option<(usize, String)>,
}

struct ThreadRank {
    rank: usize,
    size: usize,
    shared: Arc<Shared>,
}

impl ThreadRank {
    /// Waits until every rank has arrived at this round.
    fn rendezvous<'a>(
        &self,
        mut board: std::sync::MutexGuard<'a, Board>,
    ) -> Result<std::sync::MutexGuard<'a, Board>, Error> {
        let generation = board.generation;
        board.arrived += 1;
        if board.arrived == self.size {
            board.arrived = 0;
            board.generation += 1;
            self.shared.turn.notify_all();
            return Ok(board);
        }
        loop {
            let (b, timeout) =
                self.shared.turn.wait_timeout(board, THREAD_TIMEOUT).expect("a rank panicked holding the board");
            board = b;
            // The round completed before any fault: a rank that finished and left after it
            // does not spoil it.
            if board.generation != generation {
                return Ok(board);
            }
            if let Some((rank, message)) = &board.fault {
                return Err(Error::Distributed { rank: *rank, message: message.clone() });
            }
            if timeout.timed_out() {
                let message =
                    format!("the other ranks did not reach an exchange within {} s", THREAD_TIMEOUT.as_secs());
                board.fault = Some((self.rank, message.clone()));
                self.shared.turn.notify_all();
                return Err(Error::Distributed { rank: self.rank, message });
            }
        }
    }
}

impl Communicator for ThreadRank {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.size
    }

    fn exchange(&self, outgoing: Vec<Vec<u8>>) -> Result<Vec<Vec<u8>>, Error> {
        assert_eq!(outgoing.len(), self.size, "one message per rank");
        let mut board = self.shared.board.lock().expect("a rank panicked holding the board");
        if let Some((rank, message)) = &board.fault {
            return Err(Error::Distributed { rank: *rank, message: message.clone() });
        }
        for (to, message) in outgoing.into_iter().enumerate() {
            board.mail[to][self.rank] = Some(message);
        }
        let mut board = self.rendezvous(board)?;
        let inbox = board.mail[self.rank].iter_mut().map(|m| m.take().expect("every rank posted")).collect();
        // Nobody posts the next round before everyone has collected this one.
        drop(self.rendezvous(board)?);
        Ok(inbox)
    }

    fn abort(&self, message: &str) {
        let mut board = self.shared.board.lock().expect("a rank panicked holding the board");
        board.fault.get_or_insert((self.rank, message.to_string()));
        self.shared.turn.notify_all();
    }
}

impl Drop for ThreadRank {
    /// A rank that goes away while the others run is a fault they see at their next exchange.
    fn drop(&mut self) {
        if let Ok(mut board) = self.shared.board.lock()
            && board.fault.is_none()
            && Arc::strong_count(&self.shared) > 1
        {
            board.fault = Some((self.rank, "the rank left the run (its thread ended or panicked)".to_string()));
            self.shared.turn.notify_all();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_rank_gets_what_each_rank_sent_it() {
        let ranks = ThreadGroup::new(3);
        let got: Vec<Vec<Vec<u8>>> = std::thread::scope(|s| {
            let handles: Vec<_> = ranks
                .iter()
                .map(|c| {
                    s.spawn(move || c.exchange((0..3).map(|to| vec![c.rank() as u8, to as u8]).collect()).unwrap())
                })
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        });
        for (me, inbox) in got.iter().enumerate() {
            for (from, m) in inbox.iter().enumerate() {
                assert_eq!(m, &vec![from as u8, me as u8]);
            }
        }
    }

    #[test]
    fn a_rank_that_leaves_fails_the_others_exchange_naming_it() {
        let mut ranks = ThreadGroup::new(2);
        let second = ranks.pop().unwrap();
        let first = ranks.pop().unwrap();
        let waiting = std::thread::spawn(move || first.exchange(vec![vec![], vec![]]).map(|_| ()));
        std::thread::sleep(Duration::from_millis(50));
        drop(second);
        match waiting.join().unwrap() {
            Err(Error::Distributed { rank: 1, message }) => assert!(message.contains("left"), "{message}"),
            other => panic!("expected rank 1's departure, got {other:?}"),
        }
    }
}
