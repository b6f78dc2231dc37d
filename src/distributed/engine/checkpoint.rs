//! A distributed run's checkpoint, written by rank 0 section by section
//! from every process's spheres of one range of ids at a time: the
//! ordinary checkpoint file, never gathered whole.

use super::Distributed;
use crate::Error;
use crate::distributed::comm::Comm;
use crate::distributed::local::Local;

impl<C: Comm, L: Local> Distributed<C, L> {
    /// Writes the whole run's checkpoint to `path` without gathering it:
    /// rank 0 writes the file section by section, each in P ranges of
    /// global ids, every process sending it its spheres of the range (so
    /// rank 0 holds one range, about N/P spheres, at a time). `head`'s
    /// sphere and history counts are the run's (filled in here). A write
    /// that fails on rank 0 (a full disk) leaves the previous checkpoint
    /// and fails on every process. Returns the bytes written (rank 0).
    /// Collective.
    pub fn write_checkpoint(
        &mut self,
        path: &std::path::Path,
        head: crate::io::CheckpointHead<'_>,
    ) -> Result<u64, Error> {
        use crate::io::checkpoint::{CheckpointWriter, entry_bytes, occupied};
        let root = self.rank() == 0;
        let part = self.own_part(true)?;
        let mut entries = [occupied(&part.history).count() as u64];
        self.comm.sum_u64(&mut entries);
        // The run's slots, which a process that owns no sphere (no tables)
        // knows too.
        let slots = if self.params.needs_history() {
            self.params.contact_slots as usize
        } else {
            0
        };
        let head = crate::io::CheckpointHead {
            spheres: self.total,
            history_slots: slots,
            history_entries: entries[0],
            ..head
        };
        let mut writer = if root {
            Some(CheckpointWriter::create(path, &head))
        } else {
            None
        };
        let mut failed = [u64::from(matches!(writer, Some(Err(_))))];
        self.comm.sum_u64(&mut failed);
        let mut writer = match writer.take() {
            Some(Err(e)) => return Err(e),
            Some(Ok(w)) => Some(w),
            None if failed[0] > 0 => {
                return Err(Error::invalid(format!(
                    "rank 0 could not start the checkpoint {}",
                    path.display()
                )));
            }
            None => None,
        };
        let mut error: Option<Error> = None;
        let mut order: Vec<usize> = (0..part.len()).collect();
        order.sort_unstable_by_key(|&r| part.ids[r]);
        let n = self.total;
        let per = n.div_ceil(self.size() as u64).max(1);
        let k = part.history.slots;
        for column in ["positions", "velocities", "colours", "omegas", "history"] {
            let rows = match column {
                "positions" => &part.state.positions,
                "velocities" => &part.state.velocities,
                "colours" => &part.state.colours,
                _ => &part.state.omegas,
            };
            let mut at = 0;
            let mut lo = 0;
            while lo < n {
                let hi = (lo + per).min(n);
                let first = at;
                while at < order.len() && u64::from(part.ids[order[at]]) < hi {
                    at += 1;
                }
                // This process's spheres of [lo, hi): id and row, or its
                // occupied slots as history entries.
                let mut mine = Vec::new();
                for &r in &order[first..at] {
                    let id = part.ids[r];
                    if column == "history" {
                        for s in 0..k {
                            let e = r * k + s;
                            let partner = part.history.ids[e];
                            if partner != crate::sim::history::EMPTY {
                                mine.extend_from_slice(&entry_bytes(
                                    id,
                                    s as u32,
                                    partner,
                                    part.history.hist[2 * e],
                                    part.history.hist[2 * e + 1],
                                ));
                            }
                        }
                    } else {
                        mine.extend_from_slice(&id.to_le_bytes());
                        mine.extend_from_slice(bytemuck::bytes_of(&rows[r]));
                    }
                }
                let Some(w) = writer.as_mut() else {
                    self.comm.gather_each(&mine, &mut |_| Ok(()))?;
                    lo = hi;
                    continue;
                };
                let mut chunk = if column == "history" {
                    mine.clone()
                } else {
                    vec![0u8; ((hi - lo) * 16) as usize]
                };
                let place = |bytes: &[u8], chunk: &mut Vec<u8>| {
                    if column == "history" {
                        chunk.extend_from_slice(bytes);
                        return;
                    }
                    for row in bytes.chunks_exact(20) {
                        let id = u32::from_le_bytes(row[..4].try_into().expect("4 bytes"));
                        let at = ((u64::from(id) - lo) * 16) as usize;
                        chunk[at..at + 16].copy_from_slice(&row[4..]);
                    }
                };
                if column != "history" {
                    place(&mine, &mut chunk);
                }
                self.comm.gather_each(&mine, &mut |b| {
                    place(&b, &mut chunk);
                    Ok(())
                })?;
                if column == "history" {
                    // Sphere then slot order, as one process writes them.
                    let mut e: Vec<&[u8]> =
                        chunk.chunks_exact(crate::io::checkpoint::ENTRY).collect();
                    let word = |x: &[u8], k: usize| {
                        u32::from_le_bytes(x[4 * k..4 * k + 4].try_into().expect("4 bytes"))
                    };
                    e.sort_unstable_by_key(|x| (word(x, 0), word(x, 1)));
                    chunk = e.concat();
                }
                if error.is_none()
                    && let Err(e) = w.write(&chunk)
                {
                    error = Some(e);
                }
                lo = hi;
            }
            if let (None, Some(w)) = (&error, writer.as_mut())
                && let Err(e) = w.end_section()
            {
                error = Some(e);
            }
        }
        let result = match (writer, error) {
            (Some(_), Some(e)) => Err(e),
            (Some(w), None) => w.finish(),
            (None, _) => Ok(0),
        };
        let mut failed = [u64::from(result.is_err())];
        self.comm.sum_u64(&mut failed);
        match result {
            Err(e) => Err(e),
            Ok(_) if failed[0] > 0 => Err(Error::invalid(format!(
                "rank 0 could not write the checkpoint {}",
                path.display()
            ))),
            ok => ok,
        }
    }
}
