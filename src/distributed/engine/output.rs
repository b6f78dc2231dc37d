//! Output of a distributed run without holding it whole where that can
//! be helped: the state gathered on rank 0 (small runs, single-frame
//! formats), streamed a range of ids at a time (`gather_ranges`: CSV,
//! dumps), and every process's traffic.

use glam::Vec4;

use super::Distributed;
use crate::Error;
use crate::distributed::comm::Comm;
use crate::distributed::local::Local;
use crate::distributed::part::Part;
use crate::distributed::traffic::Traffic;
use crate::sim::ParticleState;
use crate::sim::history::ContactHistory;

impl<C: Comm, L: Local> Distributed<C, L> {
    /// The whole run's state in global id order on rank 0 (`None` on the
    /// others). Collective.
    pub fn gather(&mut self) -> Result<Option<ParticleState>, Error> {
        Ok(self.gather_parts(false)?.map(|(s, _)| s))
    }

    /// The whole run's state and contact history in global id order on
    /// rank 0, `None` on the others: for small runs and tests (checkpoints
    /// are streamed instead, [`Distributed::write_checkpoint`]). Collective.
    pub fn gather_with_history(
        &mut self,
    ) -> Result<Option<(ParticleState, ContactHistory)>, Error> {
        self.gather_parts(true)
    }

    fn gather_parts(
        &mut self,
        history: bool,
    ) -> Result<Option<(ParticleState, ContactHistory)>, Error> {
        let part = self.own_part(history)?;
        let parts = self.comm.gather(&part.to_bytes());
        let Some(parts) = parts else {
            return Ok(None);
        };
        let n = self.total as usize;
        let mut state = ParticleState::zeroed(n);
        let mut all = ContactHistory::default();
        if history && self.params.needs_history() {
            all.slots = self.params.contact_slots as usize;
            all.extend_empty(n);
        }
        let k = all.slots;
        for bytes in parts {
            let p = Part::from_bytes(&bytes);
            for (r, &id) in p.ids.iter().enumerate() {
                let i = id as usize;
                state.positions[i] = p.state.positions[r];
                state.velocities[i] = p.state.velocities[r];
                state.colours[i] = p.state.colours[r];
                state.omegas[i] = p.state.omegas[r];
                if k > 0 && p.history.slots == k {
                    all.ids[i * k..(i + 1) * k].copy_from_slice(&p.history.ids[r * k..(r + 1) * k]);
                    all.hist[2 * i * k..2 * (i + 1) * k]
                        .copy_from_slice(&p.history.hist[2 * r * k..2 * (r + 1) * k]);
                }
            }
        }
        Ok(Some((state, all)))
    }

    /// This process's own spheres (in its order, with global ids) and,
    /// with `history`, their contact tables.
    pub(super) fn own_part(&mut self, history: bool) -> Result<Part, Error> {
        let mut part = self.copy_part()?;
        if history && let Some(l) = self.local.as_mut() {
            let mut h = l.read_history()?;
            let k = h.slots;
            h.ids.truncate(self.owned * k);
            h.hist.truncate(2 * self.owned * k);
            part.history = h;
        }
        Ok(part)
    }

    /// The whole run's state handed to `f` on rank 0 in P ranges of global
    /// ids, in id order, every process sending its spheres of each range in
    /// turn: rank 0 holds one range, about N/P spheres, at a time (a final
    /// state written without gathering it). An error from `f` is rank 0's
    /// alone and is returned once every range has passed (the others'
    /// calls succeed), so no process is left waiting. Collective.
    pub fn gather_ranges(
        &mut self,
        f: &mut dyn FnMut(ParticleState) -> Result<(), Error>,
    ) -> Result<(), Error> {
        let root = self.rank() == 0;
        let part = self.copy_part()?;
        let mut order: Vec<usize> = (0..part.len()).collect();
        order.sort_unstable_by_key(|&r| part.ids[r]);
        let n = self.total;
        let per = n.div_ceil(self.size() as u64).max(1);
        // A row: the id, then position, velocity, colour, spin.
        const ROW: usize = 4 + 4 * 16;
        let (mut at, mut lo) = (0, 0);
        let mut error = None;
        while lo < n {
            let hi = (lo + per).min(n);
            let first = at;
            while at < order.len() && u64::from(part.ids[order[at]]) < hi {
                at += 1;
            }
            let mut mine = Vec::with_capacity((at - first) * ROW);
            for &r in &order[first..at] {
                mine.extend_from_slice(&part.ids[r].to_le_bytes());
                let s = &part.state;
                for v in [s.positions[r], s.velocities[r], s.colours[r], s.omegas[r]] {
                    mine.extend_from_slice(bytemuck::bytes_of(&v));
                }
            }
            if !root {
                self.comm.gather_each(&mine, &mut |_| Ok(()))?;
                lo = hi;
                continue;
            }
            let rows = (hi - lo) as usize;
            let mut range = ParticleState {
                positions: vec![Vec4::ZERO; rows],
                velocities: vec![Vec4::ZERO; rows],
                colours: vec![Vec4::ZERO; rows],
                omegas: vec![Vec4::ZERO; rows],
            };
            let mut place = |bytes: &[u8]| {
                for row in bytes.chunks_exact(ROW) {
                    let id = u32::from_le_bytes(row[..4].try_into().expect("4 bytes"));
                    let k = (u64::from(id) - lo) as usize;
                    let v = |j: usize| bytemuck::pod_read_unaligned(&row[4 + 16 * j..20 + 16 * j]);
                    range.positions[k] = v(0);
                    range.velocities[k] = v(1);
                    range.colours[k] = v(2);
                    range.omegas[k] = v(3);
                }
            };
            place(&mine);
            self.comm.gather_each(&mine, &mut |b| {
                place(&b);
                Ok(())
            })?;
            if error.is_none()
                && let Err(e) = f(range)
            {
                error = Some(e);
            }
            lo = hi;
        }
        error.map_or(Ok(()), Err)
    }

    /// Every process's [`Traffic`] since `before` (what
    /// [`Distributed::traffic`] gave then; `Traffic::default()` for the
    /// whole run) on rank 0, in rank order. Collective.
    pub fn gather_traffic(&self, before: &Traffic) -> Option<Vec<Traffic>> {
        let words = self.traffic().since(before).to_words();
        let got = self.comm.gather(bytemuck::cast_slice(&words))?;
        Some(
            got.iter()
                .map(|b| Traffic::from_words(&bytemuck::pod_collect_to_vec::<u8, u64>(b)))
                .collect(),
        )
    }
}
