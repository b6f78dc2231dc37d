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

use glam::{DVec3, Vec3, Vec4, Vec4Swizzles};

mod checkpoint;
mod output;

use super::comm::{Comm, sum_f64_in_rank_order};
use super::decomp::{Cuts, Decomposition, depth_inside, point_distance};
use super::local::Local;
use super::part::Part;
use super::traffic::Traffic;
use crate::Error;
use crate::cpu::{CpuGridEngine, Ghosted};
use crate::sim::geometry::{Servos, WallLoad};
use crate::sim::history::ContactHistory;
use crate::sim::{ParticleState, Physics, Response, SimParams, StepStats};

/// One process's part of a distributed run on engine `L` (see the module
/// docs).
pub struct Distributed<C: Comm, L: Local = CpuGridEngine> {
    comm: C,
    /// What each rebuild's engine is made with (`gpu-grid`: the GPU).
    setup: L::Setup,
    params: Physics,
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
    /// The whole run's load on each wall (`[[walls]]`) in the last step,
    /// and where the servo walls stand: the same on every process.
    loads: Vec<WallLoad>,
    servos: Servos,
    /// The run's time at the last rebuild, and the servos' shifts then:
    /// where the walls were in the engine's lists.
    rebuilt_at: f64,
    servos_at_rebuild: Vec<f64>,
}

impl<C: Comm> Distributed<C> {
    /// [`Distributed::with_engine`] on `cpu-grid`.
    pub fn new(
        comm: C,
        params: impl Into<Physics>,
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
        params: impl Into<Physics>,
        part: Part,
        balance_every: u32,
        cuts: Cuts,
    ) -> Result<Self, Error> {
        let params: Physics = params.into();
        if params.walls.servos() && !L::SERVOS {
            return Err(Error::invalid(format!(
                "{} does not take servo walls over MPI (its servo pass moves them on the GPU \
                 before the processes' loads are summed): give --engine cpu-grid",
                L::NAME
            )));
        }
        let mut r_max = [part.state.positions.iter().map(|p| p.w).fold(0.0, f32::max)];
        comm.max_f32(&mut r_max);
        let params = params.for_radius(r_max[0]);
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
            loads: vec![WallLoad::default(); params.walls.len()],
            servos: params.start_servos(),
            rebuilt_at: 0.0,
            servos_at_rebuild: Vec::new(),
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
        r + self.r_max + self.skin + self.params.cohesion_reach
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
        self.params = self.params.clone().for_radius(self.r_max);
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
        let mut params = self.params.clone();
        // The engine built now starts at the run's step and with the
        // servos where they stand.
        params.first_step += self.steps_done;
        params.servos = Some(self.servos.clone());
        self.rebuilt_at = params.time_at(0);
        self.servos_at_rebuild.clone_from(&self.servos.shift);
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
        let reach_boxes = 2.0 * self.r_max + self.skin + self.params.cohesion_reach;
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
            if !self.loads.is_empty() {
                self.sum_wall_loads()?;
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
            let mut stale = [u64::from(moved || self.walls_due())];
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

    /// The parameters of the run.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// The whole run's force and torque on each wall in the last step.
    pub fn wall_loads(&self) -> &[WallLoad] {
        &self.loads
    }

    /// Where the servo walls stand (a run with servos).
    pub fn servos(&self) -> Option<Servos> {
        self.params.walls.servos().then(|| self.servos.clone())
    }

    /// Whether the walls will have moved (or switched) by the next step so
    /// far from where the lists were built that they no longer hold: the
    /// rule `cpu-grid` applies at the start of that step, applied here at
    /// the end of this one, so that the processes rebuild together (ghosts
    /// chosen again) rather than each engine rebuilding its lists alone
    /// with the anchors its moves are measured from — and at the very step
    /// one process's `cpu-grid` rebuilds. The same on every process.
    fn walls_due(&self) -> bool {
        let next = self.params.time_at(self.steps_done);
        L::WALL_LISTS
            && self.params.walls.lists_stale(
                (self.rebuilt_at, next),
                &self.servos,
                &self.servos_at_rebuild,
                self.skin,
            )
    }

    /// After a step (`steps_done` not yet counted): each wall's load
    /// summed over the processes in rank order, and the servos moved on
    /// from it as one process moves them ([`Servos::update`], with the
    /// walls where that step had them), the same bits on every process,
    /// then handed to the engine. Collective.
    fn sum_wall_loads(&mut self) -> Result<(), Error> {
        let own = match &self.local {
            Some(l) => l.wall_loads(),
            None => vec![WallLoad::default(); self.loads.len()],
        };
        let mut flat: Vec<f64> = own
            .iter()
            .flat_map(|l| {
                let (f, t) = (l.force, l.torque);
                [f.x, f.y, f.z, t.x, t.y, t.z, f64::from(l.contacts)]
            })
            .collect();
        let t = Instant::now();
        sum_f64_in_rank_order(&self.comm, &mut flat);
        self.traffic.comm += t.elapsed();
        for (l, v) in self.loads.iter_mut().zip(flat.chunks_exact(7)) {
            *l = WallLoad {
                force: DVec3::new(v[0], v[1], v[2]),
                torque: DVec3::new(v[3], v[4], v[5]),
                contacts: v[6] as u32,
            };
        }
        if self.params.walls.servos() {
            let mut placed = self.params.walls.at(self.params.time_at(self.steps_done));
            self.servos.apply(&mut placed);
            self.servos
                .update(&placed, &self.loads, f64::from(self.params.dt));
            if let Some(l) = self.local.as_mut() {
                l.set_servos(&self.servos)?;
            }
        }
        Ok(())
    }
}
