//! [`Comm`] over MPI (the `mpi` crate, rsmpi): the `mpi` cargo feature.

use mpi::Tag;
use mpi::collective::SystemOperation;
use mpi::environment::Universe;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;

use super::comm::Comm;

const EXCHANGE: Tag = 11;
const GATHER: Tag = 12;

/// `MPI_COMM_WORLD`. MPI is called from the main thread only (the engine's
/// rayon threads never call it), so `MPI_THREAD_FUNNELED` is asked for.
pub struct Mpi {
    world: SimpleCommunicator,
}

/// Initialises MPI; `None` when it was initialised already. The universe
/// finalises MPI when dropped, so it must outlive every [`Mpi`].
pub fn init() -> Option<(Universe, Mpi)> {
    let (universe, _) = mpi::initialize_with_threading(mpi::Threading::Funneled)?;
    let world = universe.world();
    Some((universe, Mpi { world }))
}

impl Mpi {
    /// Ends every process of the run with `code` (`MPI_Abort`): one
    /// process's error must not leave the others waiting for it.
    pub fn abort(&self, code: i32) -> ! {
        self.world.abort(code)
    }

    /// Waits for every process.
    pub fn barrier(&self) {
        self.world.barrier();
    }
}

impl Comm for Mpi {
    fn rank(&self) -> usize {
        self.world.rank() as usize
    }

    fn size(&self) -> usize {
        self.world.size() as usize
    }

    fn sum_u64(&self, v: &mut [u64]) {
        let send = v.to_vec();
        self.world
            .all_reduce_into(&send[..], v, SystemOperation::sum());
    }

    fn min_f32(&self, v: &mut [f32]) {
        let send = v.to_vec();
        self.world
            .all_reduce_into(&send[..], v, SystemOperation::min());
    }

    fn max_f32(&self, v: &mut [f32]) {
        let send = v.to_vec();
        self.world
            .all_reduce_into(&send[..], v, SystemOperation::max());
    }

    fn min_f64(&self, v: &mut [f64]) {
        let send = v.to_vec();
        self.world
            .all_reduce_into(&send[..], v, SystemOperation::min());
    }

    fn max_f64(&self, v: &mut [f64]) {
        let send = v.to_vec();
        self.world
            .all_reduce_into(&send[..], v, SystemOperation::max());
    }

    fn gather_each(
        &self,
        bytes: &[u8],
        f: &mut dyn FnMut(Vec<u8>) -> Result<(), crate::Error>,
    ) -> Result<(), crate::Error> {
        if self.rank() == 0 {
            for r in 1..self.size() {
                let (got, _) = self
                    .world
                    .process_at_rank(r as i32)
                    .receive_vec_with_tag::<u8>(GATHER);
                f(got)?;
            }
        } else {
            self.world.process_at_rank(0).send_with_tag(bytes, GATHER);
        }
        Ok(())
    }

    fn exchange(&self, sends: &[(usize, Vec<u8>)], from: &[usize]) -> Vec<Vec<u8>> {
        mpi::request::scope(|scope| {
            let requests: Vec<_> = sends
                .iter()
                .map(|(to, bytes)| {
                    self.world
                        .process_at_rank(*to as i32)
                        .immediate_send_with_tag(scope, &bytes[..], EXCHANGE)
                })
                .collect();
            // Messages between two ranks with one tag arrive in the order
            // sent, so each exchange receives its own.
            let got = from
                .iter()
                .map(|&r| {
                    self.world
                        .process_at_rank(r as i32)
                        .receive_vec_with_tag::<u8>(EXCHANGE)
                        .0
                })
                .collect();
            for r in requests {
                r.wait();
            }
            got
        })
    }

    fn gather(&self, bytes: &[u8]) -> Option<Vec<Vec<u8>>> {
        if self.rank() == 0 {
            let mut all = vec![bytes.to_vec()];
            for r in 1..self.size() {
                all.push(
                    self.world
                        .process_at_rank(r as i32)
                        .receive_vec_with_tag::<u8>(GATHER)
                        .0,
                );
            }
            Some(all)
        } else {
            self.world.process_at_rank(0).send_with_tag(bytes, GATHER);
            None
        }
    }
}
