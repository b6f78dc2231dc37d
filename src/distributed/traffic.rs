//! `Traffic`: what one process of a distributed run spent and sent, for
//! the run's summary and `bench mpi`.

use std::time::Duration;

/// What one process spent and sent, for the run's summary.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Traffic {
    /// Own spheres now, and ghosts held now.
    pub owned: u64,
    pub ghosts: u64,
    /// Bytes and messages sent to other processes, all kinds together.
    pub bytes: u64,
    pub messages: u64,
    /// Time in the engine's stages, and in communication (ghost updates,
    /// sums, rebuilds with their migration).
    pub compute: Duration,
    pub comm: Duration,
    /// Rebuilds (lists, ghosts, migration) and re-cuts of the boxes.
    pub rebuilds: u64,
    pub balances: u64,
    /// Spheres that left this process.
    pub migrated: u64,
}

impl Traffic {
    /// What was spent and sent after `earlier` (counts now held, owned and
    /// ghosts, as they are now).
    pub fn since(&self, earlier: &Traffic) -> Traffic {
        Traffic {
            bytes: self.bytes - earlier.bytes,
            messages: self.messages - earlier.messages,
            compute: self.compute.saturating_sub(earlier.compute),
            comm: self.comm.saturating_sub(earlier.comm),
            rebuilds: self.rebuilds - earlier.rebuilds,
            balances: self.balances - earlier.balances,
            migrated: self.migrated - earlier.migrated,
            ..*self
        }
    }

    /// As plain numbers (for gathering on rank 0).
    pub fn to_words(&self) -> [u64; 9] {
        [
            self.owned,
            self.ghosts,
            self.bytes,
            self.messages,
            self.compute.as_nanos() as u64,
            self.comm.as_nanos() as u64,
            self.rebuilds,
            self.balances,
            self.migrated,
        ]
    }

    pub fn from_words(w: &[u64]) -> Self {
        Traffic {
            owned: w[0],
            ghosts: w[1],
            bytes: w[2],
            messages: w[3],
            compute: Duration::from_nanos(w[4]),
            comm: Duration::from_nanos(w[5]),
            rebuilds: w[6],
            balances: w[7],
            migrated: w[8],
        }
    }
}
