//! `Distributed`: one run of `cpu-grid` or `gpu-grid` ([`Local`]) split
//! over the processes of a [`Comm`] by spatial domain decomposition.
//!
//! Each process owns the spheres whose centres are in its box
//! ([`Decomposition`]) and holds, as ghosts, copies of the other
//! processes' spheres within contact reach of its box plus the Verlet skin
//! (r_i + r_max + skin). Its engine sums its own spheres'
//! contacts with its own and ghost neighbours — each sphere computes its
//! own side of every contact, so no force goes back to a ghost's owner —
//! and moves only its own. After every integration the owners send their
//! ghosts' new positions, velocities and spins to the processes holding
//! them (the "forward communication" of LAMMPS). Lists and ghosts stay
//! valid while no sphere has moved half the skin since they were made,
//! exactly as in `cpu-grid`; when one has (a sum over every process each
//! step), the processes rebuild together: spheres that left a box
//! migrate to their new owner with their contact history (tables keyed by
//! the spheres' global ids, so they mean the same everywhere), ghosts are
//! chosen again, and every `balance_every` steps the boxes are cut again
//! first, so each process keeps about N/P spheres.

use std::time::{Duration, Instant};

use glam::{Vec3, Vec4, Vec4Swizzles};

use super::comm::Comm;
use super::decomp::{Cuts, Decomposition, depth_inside, point_distance};
use super::local::Local;
use crate::Error;
use crate::cpu::{CpuGridEngine, Ghosted};
use crate::sim::contact::{ContactHistory, retain_spheres};
use crate::sim::{ParticleState, Response, SimParams, StepStats};

/// What reads the spheres of a range of ids and their contact tables
/// (`Part::scatter_ranges_from_root`).
pub type RangeReader<'a> =
    dyn FnMut(std::ops::Range<usize>) -> Result<(ParticleState, ContactHistory), Error> + 'a;

/// A process's own spheres, outside any engine: what migrates.
#[derive(Clone, Debug, Default)]
pub struct Part {
    pub state: ParticleState,
    /// Each sphere's global id (its index in the whole run's order).
    pub ids: Vec<u32>,
    /// Their contact tables (K = 0 without history).
    pub history: ContactHistory,
}

impl Part {
    /// The spheres of `state` (the whole run, as every process built it)
    /// that process `rank` of `size` starts with: every `size`-th one. A
    /// start, not a decomposition: [`Distributed::new`] sends each sphere
    /// to its owner.
    pub fn strided(
        state: &ParticleState,
        history: &ContactHistory,
        rank: usize,
        size: usize,
    ) -> Self {
        let ids: Vec<u32> = (rank..state.len())
            .step_by(size.max(1))
            .map(|i| i as u32)
            .collect();
        let history = if history.slots > 0 {
            history.gathered(&ids)
        } else {
            history.clone()
        };
        Part {
            state: state.gathered(&ids),
            ids,
            history,
        }
    }

    /// Rank 0's start (`whole`: state and contact tables, in original
    /// order) cut as [`Part::strided`] and sent to each process, so that
    /// only rank 0 reads or builds it: no other process ever holds all of
    /// it. Collective; the other processes pass `None`.
    pub fn scatter_from_root<C: Comm>(
        comm: &C,
        whole: Option<(&ParticleState, &ContactHistory)>,
    ) -> Part {
        let (rank, size) = (comm.rank(), comm.size());
        if rank != 0 {
            let got = comm.exchange(&[], &[0]);
            return Part::from_bytes(&got[0]);
        }
        let empty = (ParticleState::default(), ContactHistory::default());
        let (state, history) = whole.unwrap_or((&empty.0, &empty.1));
        // One process's part at a time, so rank 0 holds at most one more
        // part than the start.
        for r in 1..size {
            comm.exchange(
                &[(r, Part::strided(state, history, r, size).to_bytes())],
                &[],
            );
        }
        Part::strided(state, history, 0, size)
    }

    /// Rank 0's start read a range of ids at a time (`read`: the spheres
    /// of ids `range`, with their tables, as a checkpoint or a scene
    /// builder gives them; `None` on the other processes), process r
    /// getting ids [r·⌈n/P⌉, (r+1)·⌈n/P⌉), asked for in that order (rank
    /// 0's own first): rank 0 holds its own range and one other at a time,
    /// never the whole start. A failed read on rank 0 is its error (the
    /// caller ends the run: the others wait for their range). Collective:
    /// the others receive as in [`Part::scatter_from_root`].
    pub fn scatter_ranges_from_root<C: Comm>(
        comm: &C,
        n: usize,
        read: Option<&mut RangeReader<'_>>,
    ) -> Result<Part, Error> {
        let (rank, size) = (comm.rank(), comm.size());
        let Some(read) = read.filter(|_| rank == 0) else {
            let got = comm.exchange(&[], &[0]);
            return Ok(Part::from_bytes(&got[0]));
        };
        let per = n.div_ceil(size).max(1);
        let mut part = |r: usize| -> Result<Part, Error> {
            let range = (r * per).min(n)..((r + 1) * per).min(n);
            let ids = (range.start as u32..range.end as u32).collect();
            let (state, history) = read(range)?;
            Ok(Part {
                state,
                ids,
                history,
            })
        };
        let own = part(0)?;
        for r in 1..size {
            let p = part(r)?;
            comm.exchange(&[(r, p.to_bytes())], &[]);
        }
        Ok(own)
    }

    fn len(&self) -> usize {
        self.ids.len()
    }

    /// The spheres at `indices`, with their tables if `history` (ghosts
    /// go without).
    fn pick(&self, indices: &[u32], history: bool) -> Part {
        Part {
            state: self.state.gathered(indices),
            ids: indices.iter().map(|&i| self.ids[i as usize]).collect(),
            history: if history && self.history.slots > 0 {
                self.history.gathered(indices)
            } else {
                ContactHistory::default()
            },
        }
    }

    /// Keeps the spheres whose flag is set, in order, in place.
    fn retain(&mut self, keep: &[bool]) {
        retain_spheres(&mut self.state, &mut self.ids, &mut self.history, |r| {
            keep[r]
        });
    }

    /// Appends `other`'s spheres.
    fn append(&mut self, other: Part) {
        let s = &mut self.state;
        s.positions.extend(other.state.positions);
        s.velocities.extend(other.state.velocities);
        s.colours.extend(other.state.colours);
        s.omegas.extend(other.state.omegas);
        self.ids.extend(other.ids);
        self.history.slots = self.history.slots.max(other.history.slots);
        self.history.ids.extend(other.history.ids);
        self.history.hist.extend(other.history.hist);
    }

    /// The bytes that carry it to another process.
    fn to_bytes(&self) -> Vec<u8> {
        let s = &self.state;
        let mut out = Vec::new();
        out.extend_from_slice(&(self.len() as u64).to_le_bytes());
        out.extend_from_slice(&(self.history.slots as u64).to_le_bytes());
        out.extend_from_slice(bytemuck::cast_slice(&self.ids));
        for v in [&s.positions, &s.velocities, &s.colours, &s.omegas] {
            out.extend_from_slice(bytemuck::cast_slice(v));
        }
        out.extend_from_slice(bytemuck::cast_slice(&self.history.ids));
        out.extend_from_slice(bytemuck::cast_slice(&self.history.hist));
        out
    }

    fn from_bytes(bytes: &[u8]) -> Part {
        let word =
            |k: usize| u64::from_le_bytes(bytes[8 * k..8 * k + 8].try_into().expect("8")) as usize;
        let (n, slots) = (word(0), word(1));
        let mut at = 16;
        let mut take = |len: usize| {
            let b = &bytes[at..at + len];
            at += len;
            b
        };
        let ids: Vec<u32> = bytemuck::pod_collect_to_vec(take(4 * n));
        let mut rows = || -> Vec<Vec4> { bytemuck::pod_collect_to_vec(take(16 * n)) };
        let state = ParticleState {
            positions: rows(),
            velocities: rows(),
            colours: rows(),
            omegas: rows(),
        };
        let history = ContactHistory {
            slots,
            ids: bytemuck::pod_collect_to_vec(take(4 * n * slots)),
            hist: bytemuck::pod_collect_to_vec(take(32 * n * slots)),
        };
        Part {
            state,
            ids,
            history,
        }
    }
}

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

/// One process's part of a distributed run on engine `L` (see the module
/// docs).
pub struct Distributed<C: Comm, L: Local = CpuGridEngine> {
    comm: C,
    /// What each rebuild's engine is made with (`gpu-grid`: the GPU).
    setup: L::Setup,
    params: SimParams,
    decomp: Decomposition,
    /// The engine over own spheres (original indices `0..owned`) and
    /// ghosts (`owned..`); `None` while this process holds no sphere.
    local: Option<L>,
    /// Global ids of own spheres then ghosts.
    keys: Vec<u32>,
    owned: usize,
    /// Largest radius of the whole run, and the Verlet skin (0.1 r_max,
    /// as `cpu-grid`).
    r_max: f32,
    skin: f32,
    /// Spheres in the whole run.
    total: u64,
    /// Ranks within reach, and per rank: own spheres (original index) it
    /// holds as ghosts, and the first of its ghosts here.
    neighbours: Vec<usize>,
    sends: Vec<Vec<u32>>,
    ghost_start: Vec<usize>,
    /// Re-cut the boxes at the first rebuild this many steps after the
    /// last cut (0: only at the start), and how.
    balance_every: u64,
    cuts: Cuts,
    steps_done: u64,
    last_balance: u64,
    traffic: Traffic,
    /// Sum over every process of the ids after each migration, checked
    /// against the whole run (a lost or duplicated sphere changes it).
    check_ids: bool,
}

impl<C: Comm> Distributed<C> {
    /// [`Distributed::with_engine`] on `cpu-grid`.
    pub fn new(
        comm: C,
        params: SimParams,
        part: Part,
        balance_every: u32,
        cuts: Cuts,
    ) -> Result<Self, Error> {
        Self::with_engine((), comm, params, part, balance_every, cuts)
    }
}

impl<C: Comm, L: Local> Distributed<C, L> {
    /// Starts a run from each process's `part` (together, every sphere of
    /// the run once; any split will do): cuts the boxes, sends every
    /// sphere to its owner, chooses ghosts; cuts again every
    /// `balance_every` steps (0: never). Each process steps its part with
    /// the engine `L`, built from `setup`. Collective.
    pub fn with_engine(
        setup: L::Setup,
        comm: C,
        params: SimParams,
        part: Part,
        balance_every: u32,
        cuts: Cuts,
    ) -> Result<Self, Error> {
        let mut r_max = [part.state.positions.iter().map(|p| p.w).fold(0.0, f32::max)];
        comm.max_f32(&mut r_max);
        let mut total = [part.len() as u64];
        comm.sum_u64(&mut total);
        let mut part = part;
        if params.needs_history() && part.history.slots == 0 {
            part.history = ContactHistory {
                slots: params.contact_slots as usize,
                ..ContactHistory::default()
            };
            part.history.extend_empty(part.len());
        }
        part.state.wrap_into(&params);
        let mut d = Distributed {
            decomp: Decomposition::bisect(&[], &params, &super::comm::Solo, cuts),
            local: None,
            keys: Vec::new(),
            owned: 0,
            r_max: r_max[0],
            skin: 0.1 * r_max[0],
            total: total[0],
            neighbours: Vec::new(),
            sends: Vec::new(),
            ghost_start: Vec::new(),
            balance_every: u64::from(balance_every),
            cuts,
            steps_done: 0,
            last_balance: 0,
            traffic: Traffic::default(),
            check_ids: cfg!(debug_assertions) || std::env::var_os("JOSTLE_CHECK_IDS").is_some(),
            setup,
            comm,
            params,
        };
        d.rebuild(part, true)?;
        Ok(d)
    }

    /// This process's rank and the number of processes.
    pub fn rank(&self) -> usize {
        self.comm.rank()
    }

    pub fn size(&self) -> usize {
        self.comm.size()
    }

    /// The transport.
    pub fn comm(&self) -> &C {
        &self.comm
    }

    /// Spheres in the whole run.
    pub fn total(&self) -> u64 {
        self.total
    }

    /// The boxes as last cut.
    pub fn decomposition(&self) -> &Decomposition {
        &self.decomp
    }

    /// What this process has spent and sent so far.
    pub fn traffic(&self) -> Traffic {
        Traffic {
            owned: self.owned as u64,
            ghosts: (self.keys.len() - self.owned) as u64,
            ..self.traffic
        }
    }

    fn reach(&self, r: f32) -> f32 {
        r + self.r_max + self.skin
    }

    /// Own spheres out of the engine (which is taken apart: a rebuild
    /// follows), with their contact tables, moved rather than copied.
    fn take_part(&mut self) -> Result<Part, Error> {
        let Some(local) = self.local.take() else {
            let slots = if self.params.needs_history() {
                self.params.contact_slots as usize
            } else {
                0
            };
            return Ok(Part {
                history: ContactHistory {
                    slots,
                    ..ContactHistory::default()
                },
                ..Part::default()
            });
        };
        let (state, originals, history) = local.into_owned()?;
        Ok(Part {
            state,
            ids: originals.iter().map(|&o| self.keys[o as usize]).collect(),
            history,
        })
    }

    /// A copy of this process's own spheres and their global ids.
    pub fn own_spheres(&mut self) -> Result<(ParticleState, Vec<u32>), Error> {
        let p = self.copy_part()?;
        Ok((p.state, p.ids))
    }

    /// This process's own spheres (position and radius) whose centres pass
    /// `pick`, in no particular order.
    pub fn own_positions_where(&mut self, pick: impl Fn(Vec3) -> bool) -> Result<Vec<Vec4>, Error> {
        let owned = self.owned as u32;
        let mut out = Vec::new();
        if let Some(local) = self.local.as_mut() {
            local.view_state(&mut |v| {
                for (k, p) in v.state.positions.iter().enumerate() {
                    let original = v.ids.map_or(k as u32, |ids| ids[k]);
                    if original < owned && pick(p.xyz()) {
                        out.push(*p);
                    }
                }
            })?;
        }
        Ok(out)
    }

    /// Adds spheres to the run: rank 0 passes them (`new`, the others
    /// `None`), they take the next global ids (the run's count on), start
    /// with empty contact tables and go to their owners; the boxes are cut
    /// again first when the run balances (`balance_every` > 0), as the
    /// load has changed. Returns how many were added. Collective.
    pub fn insert_from_root(&mut self, new: Option<ParticleState>) -> Result<u64, Error> {
        let new = new.unwrap_or_default();
        let mut added = [new.len() as u64];
        self.comm.sum_u64(&mut added);
        if added[0] == 0 {
            return Ok(0);
        }
        if self.total + added[0] > u64::from(u32::MAX) {
            return Err(Error::invalid(format!(
                "{} spheres in all: over MPI a run holds at most {} (ids are 32-bit)",
                self.total + added[0],
                u32::MAX
            )));
        }
        let mut r_max = [new.positions.iter().map(|p| p.w).fold(self.r_max, f32::max)];
        self.comm.max_f32(&mut r_max);
        self.r_max = r_max[0];
        self.skin = 0.1 * self.r_max;
        let first = self.total as u32;
        self.total += added[0];
        let mut part = self.take_part()?;
        let mut fresh = Part {
            ids: (first..first + new.len() as u32).collect(),
            state: new,
            history: ContactHistory {
                slots: part.history.slots,
                ..ContactHistory::default()
            },
        };
        fresh.state.wrap_into(&self.params);
        fresh.history.extend_empty(fresh.len());
        part.append(fresh);
        self.rebuild(part, self.balance_every > 0)?;
        Ok(added[0])
    }

    /// A copy of the own spheres' state and ids (no history), the engine
    /// left as it is.
    fn copy_part(&mut self) -> Result<Part, Error> {
        let Some(local) = self.local.as_mut() else {
            return Ok(Part::default());
        };
        let n = self.owned;
        let all = local.read_state()?;
        let order: Vec<u32> = (0..n as u32).collect();
        Ok(Part {
            state: all.gathered(&order),
            ids: self.keys[..n].to_vec(),
            history: ContactHistory::default(),
        })
    }

    /// Sends each of `part`'s spheres to the process whose box holds it,
    /// and returns what this process now owns. `to_all`: any process may
    /// be the owner (a re-cut); else messages go to the neighbours only,
    /// unless some sphere, anywhere, flew past them in its last step (one
    /// sum over the processes decides). Collective.
    fn migrate(&mut self, part: Part, to_all: bool) -> Part {
        let me = self.rank();
        let to_all = to_all || {
            let far = part.state.positions.iter().any(|p| {
                let r = self.decomp.rank_of(p.xyz());
                r != me && !self.neighbours.contains(&r)
            });
            let mut any = [u64::from(far)];
            self.comm.sum_u64(&mut any);
            any[0] > 0
        };
        let peers: Vec<usize> = if to_all {
            (0..self.size()).filter(|&r| r != me).collect()
        } else {
            self.neighbours.clone()
        };
        let mut slot = vec![usize::MAX; self.size()];
        for (k, &r) in peers.iter().enumerate() {
            slot[r] = k;
        }
        let mut stay = vec![true; part.len()];
        let mut leave: Vec<Vec<u32>> = vec![Vec::new(); peers.len()];
        for (i, p) in part.state.positions.iter().enumerate() {
            let r = self.decomp.rank_of(p.xyz());
            if r != me {
                stay[i] = false;
                leave[slot[r]].push(i as u32);
            }
        }
        let sends: Vec<(usize, Vec<u8>)> = peers
            .iter()
            .zip(&leave)
            .map(|(&r, idx)| (r, part.pick(idx, true).to_bytes()))
            .collect();
        self.count(&sends);
        self.traffic.migrated += leave.iter().map(|l| l.len() as u64).sum::<u64>();
        let got = self.comm.exchange(&sends, &peers);
        let mut own = part;
        own.retain(&stay);
        for bytes in got {
            own.append(Part::from_bytes(&bytes));
        }
        own
    }

    fn count(&mut self, sends: &[(usize, Vec<u8>)]) {
        self.traffic.messages += sends.len() as u64;
        self.traffic.bytes += sends.iter().map(|(_, b)| b.len() as u64).sum::<u64>();
    }

    /// Cuts the boxes again if asked, migrates, chooses the ghosts and
    /// builds the engine over own spheres and ghosts. Collective.
    fn rebuild(&mut self, part: Part, recut: bool) -> Result<(), Error> {
        let params = self.params;
        let me = self.rank();
        let own = if recut {
            let points: Vec<Vec3> = part.state.positions.iter().map(|p| p.xyz()).collect();
            self.decomp = Decomposition::bisect(&points, &params, &self.comm, self.cuts);
            self.last_balance = self.steps_done;
            self.traffic.balances += 1;
            self.migrate(part, true)
        } else {
            self.migrate(part, false)
        };
        self.traffic.rebuilds += 1;
        if self.check_ids {
            self.check_ids(&own.ids)?;
        }
        // Ghosts: own spheres within reach of a neighbour's box.
        let reach_boxes = 2.0 * self.r_max + self.skin;
        self.neighbours = self.decomp.neighbours(me, reach_boxes, &params);
        let mine = self.decomp.boxes[me];
        let mut sends: Vec<Vec<u32>> = vec![Vec::new(); self.neighbours.len()];
        for (i, p) in own.state.positions.iter().enumerate() {
            let reach = self.reach(p.w);
            if depth_inside(p.xyz(), &mine, &params) > reach {
                continue;
            }
            for (k, &r) in self.neighbours.iter().enumerate() {
                if point_distance(p.xyz(), &self.decomp.boxes[r], &params) <= reach {
                    sends[k].push(i as u32);
                }
            }
        }
        let messages: Vec<(usize, Vec<u8>)> = self
            .neighbours
            .iter()
            .zip(&sends)
            .map(|(&r, idx)| (r, own.pick(idx, false).to_bytes()))
            .collect();
        self.count(&messages);
        let got = self.comm.exchange(&messages, &self.neighbours);
        self.owned = own.len();
        let mut all = own;
        let slots = all.history.slots;
        self.ghost_start.clear();
        for bytes in got {
            self.ghost_start.push(all.len());
            let mut g = Part::from_bytes(&bytes);
            g.history = ContactHistory {
                slots,
                ..ContactHistory::default()
            };
            g.history.extend_empty(g.len());
            all.append(g);
        }
        self.sends = sends;
        self.keys = all.ids.clone();
        self.local = if all.len() == 0 {
            None
        } else {
            Some(L::ghosted(
                &self.setup,
                params,
                all.state,
                all.history,
                Ghosted {
                    owned: self.owned,
                    keys: all.ids,
                    r_max: self.r_max,
                },
                &self.sends,
                self.skin,
            )?)
        };
        Ok(())
    }

    /// Checks that every sphere of the run is owned exactly once: the
    /// count, the sum and the sum of squares of the ids over every process
    /// equal those of 0..N. Collective.
    fn check_ids(&self, ids: &[u32]) -> Result<(), Error> {
        let mut sums = [ids.len() as u64, 0, 0];
        for &i in ids {
            sums[1] = sums[1].wrapping_add(u64::from(i));
            sums[2] = sums[2].wrapping_add(u64::from(i) * u64::from(i));
        }
        self.comm.sum_u64(&mut sums);
        let n = self.total;
        let expect = [
            n,
            n.wrapping_mul(n.wrapping_sub(1)) / 2,
            (0..n).fold(0u64, |a, i| a.wrapping_add(i * i)),
        ];
        if sums != expect {
            return Err(Error::invalid(format!(
                "after a migration the processes own {} spheres (id sums {:?}), not the run's {n} \
                 once each ({expect:?}): a sphere was lost or duplicated",
                sums[0],
                &sums[1..]
            )));
        }
        Ok(())
    }

    /// Sends every ghost's new position, velocity and spin to the
    /// processes that hold it.
    fn forward(&mut self) -> Result<(), Error> {
        let mut rows = Vec::new();
        let messages: Vec<(usize, Vec<u8>)> = self
            .neighbours
            .iter()
            .zip(&self.sends)
            .enumerate()
            .map(|(k, (&r, idx))| {
                rows.clear();
                if let Some(l) = &self.local {
                    l.pack(k, idx, &mut rows);
                }
                (r, bytemuck::cast_slice(&rows).to_vec())
            })
            .collect();
        self.count(&messages);
        let got = self.comm.exchange(&messages, &self.neighbours);
        if let Some(l) = self.local.as_mut() {
            for (bytes, &first) in got.iter().zip(&self.ghost_start) {
                let rows: Vec<Vec4> = bytemuck::pod_collect_to_vec(bytes);
                l.unpack(first, &rows);
            }
            l.unpacked()?;
        }
        Ok(())
    }

    /// The first own sphere that is not finite, as the error `run` gives.
    fn diverged(&mut self) -> Result<(), Error> {
        let Some(l) = self.local.as_mut() else {
            return Ok(());
        };
        if l.all_finite() {
            return Ok(());
        }
        let state = l.read_state()?;
        let i = (0..self.owned)
            .find(|&i| {
                !(state.positions[i].is_finite()
                    && state.velocities[i].is_finite()
                    && state.omegas[i].is_finite())
            })
            .expect("integration saw one");
        Err(Error::Diverged {
            step: self.steps_done,
            sphere: self.keys[i] as usize,
            position: state.positions[i],
            velocity: state.velocities[i],
            last_good: None,
        })
    }

    /// Advances `steps` steps; the colliding counts are the whole run's.
    /// Collective. An error on one process (a sphere gone non-finite, a
    /// contact table overflowing) leaves the others waiting in the next
    /// collective call: the caller must end the whole run (`MPI_Abort`).
    pub fn run(&mut self, steps: u32) -> Result<Vec<StepStats>, Error> {
        let dem = self.params.response() == Response::Dem;
        let mut stats = Vec::with_capacity(steps as usize);
        let mut colliding = Vec::with_capacity(steps as usize);
        for _ in 0..steps {
            let t0 = Instant::now();
            let mut hits = 0;
            let mut t_detect = Duration::ZERO;
            // Under `dem` the spheres move in the contact pass
            // (`CpuGridEngine::dem_step`): its time is all detection.
            let mut moved = false;
            if dem && let Some(l) = self.local.as_mut() {
                (hits, moved) = l.dem_step()?;
                t_detect = t0.elapsed();
            }
            let t1 = Instant::now();
            // An engine that detects as it moves (gpu-grid) has the count
            // now; the others detect once the ghosts are in.
            let mut detected = None;
            if !dem && let Some(l) = self.local.as_mut() {
                (moved, detected) = l.integrate()?;
            }
            let mut t_integrate = t1.elapsed();
            if detected.is_some() {
                // One submission moved and detected: all of it detection,
                // as under `dem`.
                (t_detect, t_integrate) = (t_integrate, Duration::ZERO);
            }
            self.steps_done += 1;
            self.diverged()?;
            let t2 = Instant::now();
            self.forward()?;
            let mut stale = [u64::from(moved)];
            self.comm.sum_u64(&mut stale);
            if stale[0] > 0 {
                let recut = self.balance_every > 0
                    && self.steps_done - self.last_balance >= self.balance_every;
                let part = self.take_part()?;
                self.rebuild(part, recut)?;
            }
            let t3 = Instant::now();
            self.traffic.comm += t3 - t2;
            if let Some(h) = detected {
                hits = h;
            } else if !dem && let Some(l) = self.local.as_mut() {
                hits = l.detect()?;
                t_detect = t3.elapsed();
            }
            self.traffic.compute += t_detect + t_integrate;
            colliding.push(u64::from(hits));
            stats.push(StepStats {
                colliding: 0,
                integrate: t_integrate,
                detect: t_detect,
            });
        }
        let t = Instant::now();
        self.comm.sum_u64(&mut colliding);
        self.traffic.comm += t.elapsed();
        for (s, c) in stats.iter_mut().zip(colliding) {
            s.colliding = c as u32;
        }
        Ok(stats)
    }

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
    fn own_part(&mut self, history: bool) -> Result<Part, Error> {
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
                            if partner != crate::sim::contact::EMPTY {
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

    /// The parameters of the run.
    pub fn params(&self) -> &SimParams {
        &self.params
    }
}
