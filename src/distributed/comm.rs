//! What a distributed run needs from its processes' transport: the few
//! collective and neighbour operations of [`Comm`]. MPI gives them
//! (`distributed::mpi`, behind the `mpi` feature); [`Solo`] is a run of one
//! process without MPI.

/// The operations a distributed run uses. Every call is collective: each
/// process of the run makes the same calls in the same order.
pub trait Comm {
    /// This process's rank, 0 ≤ rank < size.
    fn rank(&self) -> usize;
    /// Processes in the run.
    fn size(&self) -> usize;
    /// Element-wise sum over every process, in place.
    fn sum_u64(&self, v: &mut [u64]);
    /// Element-wise minimum over every process, in place.
    fn min_f32(&self, v: &mut [f32]);
    /// Element-wise maximum over every process, in place.
    fn max_f32(&self, v: &mut [f32]);
    /// Element-wise minimum and maximum of f64s, in place.
    fn min_f64(&self, v: &mut [f64]);
    fn max_f64(&self, v: &mut [f64]);
    /// Sends `sends[k].1` to rank `sends[k].0` and returns what each rank
    /// of `from` sent this process, in that order. Every rank this process
    /// sends to lists it in its own `from` (the pattern is symmetric), an
    /// empty message included.
    fn exchange(&self, sends: &[(usize, Vec<u8>)], from: &[usize]) -> Vec<Vec<u8>>;
    /// Every process's bytes on rank 0 (in rank order); `None` elsewhere.
    fn gather(&self, bytes: &[u8]) -> Option<Vec<Vec<u8>>>;
    /// Every other process's bytes handed to `f` on rank 0, one process at
    /// a time in rank order (rank 0 holds one message at a time, not all);
    /// elsewhere `bytes` is sent and `f` not called.
    fn gather_each(
        &self,
        bytes: &[u8],
        f: &mut dyn FnMut(Vec<u8>) -> Result<(), crate::Error>,
    ) -> Result<(), crate::Error>;
}

/// One process, no MPI: every reduction is the identity.
#[derive(Clone, Copy, Debug, Default)]
pub struct Solo;

impl Comm for Solo {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn sum_u64(&self, _: &mut [u64]) {}
    fn min_f32(&self, _: &mut [f32]) {}
    fn max_f32(&self, _: &mut [f32]) {}
    fn min_f64(&self, _: &mut [f64]) {}
    fn max_f64(&self, _: &mut [f64]) {}
    fn gather_each(
        &self,
        _: &[u8],
        _: &mut dyn FnMut(Vec<u8>) -> Result<(), crate::Error>,
    ) -> Result<(), crate::Error> {
        Ok(())
    }
    fn exchange(&self, sends: &[(usize, Vec<u8>)], from: &[usize]) -> Vec<Vec<u8>> {
        from.iter()
            .map(|&r| {
                sends
                    .iter()
                    .find(|(to, _)| *to == r)
                    .map(|(_, b)| b.clone())
                    .unwrap_or_default()
            })
            .collect()
    }
    fn gather(&self, bytes: &[u8]) -> Option<Vec<Vec<u8>>> {
        Some(vec![bytes.to_vec()])
    }
}

impl<C: Comm + ?Sized> Comm for &C {
    fn rank(&self) -> usize {
        (**self).rank()
    }
    fn size(&self) -> usize {
        (**self).size()
    }
    fn sum_u64(&self, v: &mut [u64]) {
        (**self).sum_u64(v)
    }
    fn min_f32(&self, v: &mut [f32]) {
        (**self).min_f32(v)
    }
    fn max_f32(&self, v: &mut [f32]) {
        (**self).max_f32(v)
    }
    fn min_f64(&self, v: &mut [f64]) {
        (**self).min_f64(v)
    }
    fn max_f64(&self, v: &mut [f64]) {
        (**self).max_f64(v)
    }
    fn gather_each(
        &self,
        bytes: &[u8],
        f: &mut dyn FnMut(Vec<u8>) -> Result<(), crate::Error>,
    ) -> Result<(), crate::Error> {
        (**self).gather_each(bytes, f)
    }
    fn exchange(&self, sends: &[(usize, Vec<u8>)], from: &[usize]) -> Vec<Vec<u8>> {
        (**self).exchange(sends, from)
    }
    fn gather(&self, bytes: &[u8]) -> Option<Vec<Vec<u8>>> {
        (**self).gather(bytes)
    }
}

/// Rank 0's `bytes` on every process (what the others pass is ignored).
/// Collective.
pub fn broadcast<C: Comm + ?Sized>(comm: &C, bytes: Vec<u8>) -> Vec<u8> {
    if comm.rank() != 0 {
        return comm.exchange(&[], &[0]).remove(0);
    }
    let sends: Vec<(usize, Vec<u8>)> = (1..comm.size()).map(|r| (r, bytes.clone())).collect();
    comm.exchange(&sends, &[]);
    bytes
}

/// Element-wise sum of `v` over every process, added up in rank order on
/// rank 0 and sent back, so every process holds the same bits whatever
/// order MPI's reductions would add in (a servo wall moved by the sum
/// must stand in the same place on every process). Collective.
pub fn sum_f64_in_rank_order<C: Comm + ?Sized>(comm: &C, v: &mut [f64]) {
    if comm.size() == 1 {
        return;
    }
    let mine: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    let summed = comm.gather(&mine).map(|all| {
        let mut sum = vec![0.0f64; v.len()];
        for bytes in all {
            for (s, b) in sum.iter_mut().zip(bytes.chunks_exact(8)) {
                *s += f64::from_le_bytes(b.try_into().expect("8 bytes"));
            }
        }
        sum.iter()
            .flat_map(|x| x.to_le_bytes())
            .collect::<Vec<u8>>()
    });
    let summed = broadcast(comm, summed.unwrap_or_default());
    for (x, b) in v.iter_mut().zip(summed.chunks_exact(8)) {
        *x = f64::from_le_bytes(b.try_into().expect("8 bytes"));
    }
}
