//! `cpu-grid`: uniform-grid collision detection on all CPU cores (rayon).
//!
//! The spheres are binned into cubic cells one largest diameter plus a
//! skin wide, over the bounding box of their positions (so no sphere is ever
//! outside the grid, however far it flies), by a counting sort that also
//! reorders the particle data by cell: spheres that are neighbours in space
//! are neighbours in memory. From the 27 cells around its own (9 runs of 3
//! cells adjacent in memory) each sphere then gets a Verlet list: every
//! sphere within r_i + r_j + skin. The lists stay valid while no sphere has
//! moved more than half the skin since they were built, so most steps only
//! walk the lists; the first step after a sphere moves further rebuilds
//! them. Under `dem` each sphere–sphere contact is computed once, as a pair
//! of the lists (`pairs.rs`), and each sphere then sums its pairs' results
//! itself, in list order: every loop writes only its own rows, so none
//! needs atomics and the result does not depend on the thread count.
//!
//! The state is kept in cell order; `ids` maps each slot back to the
//! sphere's original index, and `read_state` returns the original order.
//!
//! Here: the engine, its sort by cell and its `none` step; `cells.rs` the
//! grid, `lists.rs` the Verlet lists, `pairs.rs` the pairs they hold and
//! their history, `dem.rs` the `dem` pass, `ghosts.rs` what a distributed
//! run adds (ghosts, packing their rows).

use std::ops::Range;
use std::time::Instant;

use glam::{Vec3, Vec3A, Vec4, Vec4Swizzles};
use rayon::prelude::*;

mod cells;
mod dem;
mod ghosts;
mod handover;
mod lanes;
mod lists;
mod pairs;

pub use cells::CellGrid;
pub use ghosts::Ghosted;
use handover::Handover;
use lists::{LIST_CHUNK, ListChunk};
use pairs::PairChunk;

use crate::Error;
use crate::sim::contact::Ledger;
use crate::sim::history::{ContactHistory, ContactTables, TableSet, TableSetMut, retain_spheres};
use crate::sim::integrate::{FreeMove, integrate_dem, integrate_sphere};
use crate::sim::physics::{min_image, spheres_overlap};
use crate::sim::summing::{SphereContacts, TableWrite, no_table, touches_boundary};
use crate::sim::{
    Engine, ListResume, ParticleState, Physics, Response, Resume, SimParams, StepStats, TimerKind,
};

/// The first sphere (original index) whose contacts overflow its contact
/// table in a step, and how many contacts it has.
type Overflow = Option<(usize, u32)>;

/// Arrays of state rows beside the state ([`CpuGridEngine`]'s `spare`).
#[derive(Clone, Debug, Default)]
struct Spare {
    positions: Vec<Vec4>,
    velocities: Vec<Vec4>,
    omegas: Vec<Vec4>,
}

/// The CPU grid engine.
pub struct CpuGridEngine {
    /// The uniform and the pair table.
    params: Physics,
    /// The state in cell order of the last rebuild.
    state: ParticleState,
    /// Original index of the sphere in each slot.
    ids: Vec<u32>,
    grid: CellGrid,
    /// Smallest cell edge: the largest diameter.
    min_cell: f32,
    /// Scratch arrays the size of the state, kept between steps: under
    /// `dem` the step writes the moved spheres here and swaps them in (the
    /// detection reads every neighbour's old values); the sort gathers
    /// through them.
    spare: Spare,
    /// Each slot's detection flag of the last step (1: it overlaps
    /// another sphere); copied into `colour.w` only when the state is
    /// looked at ([`CpuGridEngine::sync_flags`]), not every step.
    hits: Vec<u8>,
    /// Whether `hits` holds flags not yet in `colour.w`.
    hits_pending: bool,
    /// `dem` with history: each slot's contacts with the ground and the
    /// walls (`handover.rs`), reordered with the state; the contacts with
    /// spheres are the pairs'.
    tables: ContactTables,
    /// `dem` with history: the contacts with spheres on their way to the
    /// next pairs (across a rebuild, or from the history the engine was
    /// built with).
    handover: Handover,
    // Scratch for the counting sort, kept between steps.
    cell_of: Vec<u32>,
    order: Vec<u32>,
    /// Verlet skin, m: lists hold pairs within r_i + r_j + skin.
    skin: f32,
    /// Positions when the lists were built, by slot (`Vec3A`: one SIMD
    /// load a sphere in the step's check).
    anchor: Vec<Vec3A>,
    /// The Verlet lists, [`LIST_CHUNK`] spheres to a chunk.
    lists: Vec<ListChunk>,
    /// Under `dem`: the pairs of the lists, by chunk, each computed once a
    /// step with its history (`pairs.rs`).
    pairs: Vec<PairChunk>,
    /// Under `dem`: each own sphere's list entries' pairs, by chunk, beside
    /// `lists` (`pairs.rs`).
    refs: Vec<Vec<u32>>,
    /// Whether `pairs` match the lists and hold the latest history (else
    /// the handover holds it).
    pairs_current: bool,
    /// Under `dem`: each slot's sums over its pairs this step, made by the
    /// pair pass and read (and cleared) by the sphere's move.
    acc: Vec<pairs::Acc>,
    /// Under `dem`: the chunks of a pair group (`pairs.rs`), set at each
    /// rebuild.
    group: usize,
    /// How many pairs of the last step sent b's share as a record
    /// (`pairs.rs`).
    far_pairs: usize,
    /// The law four contacts at a time, when the run's law fits
    /// (`lanes.rs`); `None`: one contact at a time.
    law: Option<lanes::Law>,
    /// The energy books, when kept (the pairs then go one at a time, not
    /// in lanes).
    ledger: Option<Ledger>,
    /// Whether the lists must be rebuilt before the next use.
    stale: bool,
    /// How many times the lists were rebuilt.
    rebuilds: u64,
    /// Whether every sphere was finite after the last integration.
    finite: bool,
    /// Steps run so far.
    steps_done: u64,
    /// The run's time of the step being made, and of the last rebuild, s
    /// (walls of any shape move with it).
    now: f64,
    lists_time: f64,
    /// The force and torque on each wall (`[[walls]]`) in the last step.
    loads: Vec<crate::sim::geometry::WallLoad>,
    /// Where the servo walls have got to, and had at the last rebuild.
    servos: crate::sim::geometry::Servos,
    servos_at_build: Vec<f64>,
    /// Keep a copy of the state at the start of each `run`.
    keep: bool,
    /// The state at the start of the last `run`, when `keep`.
    last_good: Option<(u64, ParticleState)>,
    /// Spheres of original index `owned..` are ghosts: copies of another
    /// process's spheres ([`Ghosted`]), neighbours of the others but never
    /// moved or summed here. `len()` when there are none.
    owned: usize,
    /// Each original index's id in the contact tables (a distributed run's
    /// global ids); `None`: the original index itself.
    keys: Option<Vec<u32>>,
    /// The slot of each original index (the inverse of `ids`).
    slot_of: Vec<u32>,
}

impl CpuGridEngine {
    pub fn new(params: impl Into<Physics>, state: ParticleState) -> Result<Self, Error> {
        Self::with_history(params, state, None)
    }

    /// As [`CpuGridEngine::new`], going on from `history` (original order,
    /// which is the slot order until the first sort).
    pub fn with_history(
        params: impl Into<Physics>,
        state: ParticleState,
        history: Option<&ContactHistory>,
    ) -> Result<Self, Error> {
        let params: Physics = params.into();
        let (tables, handover) = Self::history_parts(state.len(), &params, history)?;
        Self::build(params, state, (tables, handover), None)
    }

    fn build(
        params: Physics,
        mut state: ParticleState,
        (tables, handover): (ContactTables, Handover),
        ghosted: Option<Ghosted>,
    ) -> Result<Self, Error> {
        state.validate_for(&params)?;
        state.wrap_into(&params);
        let n = state.len();
        let own_max = state.positions.iter().map(|p| p.w).fold(0.0, f32::max);
        let (r_max, owned, keys) = match ghosted {
            Some(g) => (g.r_max.max(own_max), g.owned, Some(g.keys)),
            None => (own_max, n, None),
        };
        let skin = 0.1 * r_max;
        let params = params.for_radius(r_max);
        let reach = params.cohesion_reach;
        let law =
            lanes::fits(&params, &params.pairs).then(|| lanes::Law::of(&params, &params.pairs));
        Ok(CpuGridEngine {
            now: params.time_at(0),
            lists_time: params.time_at(0),
            loads: vec![Default::default(); params.walls.len()],
            servos: params.start_servos(),
            servos_at_build: params.start_servos().shift,
            owned,
            keys,
            slot_of: (0..n as u32).collect(),
            params,
            ids: (0..n as u32).collect(),
            min_cell: 2.0 * r_max + skin + reach,
            skin,
            anchor: Vec::new(),
            lists: Vec::new(),
            pairs: Vec::new(),
            refs: Vec::new(),
            pairs_current: false,
            acc: Vec::new(),
            group: 1,
            far_pairs: 0,
            law,
            ledger: None,
            stale: true,
            rebuilds: 0,
            finite: true,
            steps_done: 0,
            keep: false,
            last_good: None,
            spare: Spare::default(),
            hits: vec![0; n],
            hits_pending: false,
            tables,
            handover,
            cell_of: vec![0; n],
            order: vec![0; n],
            grid: CellGrid::default(),
            state,
        })
    }

    /// As [`CpuGridEngine::with_history`], going on from a checkpoint's
    /// [`ListResume`] bit for bit: the state and history (original order)
    /// are put back in the saved slot order, and the grid and lists are
    /// rebuilt from the saved anchors, so they hold the same pairs in the
    /// same order as when the checkpoint was taken.
    pub fn resume(
        params: impl Into<Physics>,
        state: ParticleState,
        history: Option<&ContactHistory>,
        lists: &ListResume,
    ) -> Result<Self, Error> {
        let n = state.len();
        let mut seen = vec![false; n];
        let permutation = lists.ids.len() == n
            && lists
                .ids
                .iter()
                .all(|&i| (i as usize) < n && !std::mem::replace(&mut seen[i as usize], true));
        if !permutation || !(lists.anchor.is_empty() || lists.anchor.len() == n) {
            return Err(Error::invalid(format!(
                "the checkpoint's cpu-grid lists do not fit its {n} spheres (slot order of {}, \
                 {} anchors)",
                lists.ids.len(),
                lists.anchor.len()
            )));
        }
        let mut e = Self::with_history(params, state, history)?;
        e.state = e.state.gathered(&lists.ids);
        e.tables.gather(&lists.ids);
        e.ids = lists.ids.clone();
        for (slot, &id) in e.ids.iter().enumerate() {
            e.slot_of[id as usize] = slot as u32;
        }
        if !(lists.servo_shift.is_empty() || lists.servo_shift.len() == e.params.walls.len()) {
            return Err(Error::invalid(format!(
                "the checkpoint's cpu-grid lists name {} servo walls, the run has {} walls",
                lists.servo_shift.len(),
                e.params.walls.len()
            )));
        }
        // The walls where they were when the lists were built.
        e.lists_time = lists.time;
        if !lists.servo_shift.is_empty() {
            e.servos_at_build.clone_from(&lists.servo_shift);
        }
        if !lists.anchor.is_empty() {
            // Bin and list the anchors (the positions the lists were built
            // from, already in cell order), then put the current ones back.
            let anchors = e
                .state
                .positions
                .iter()
                .zip(&lists.anchor)
                .map(|(p, a)| a.extend(p.w))
                .collect();
            let current = std::mem::replace(&mut e.state.positions, anchors);
            let shift = std::mem::replace(&mut e.servos.shift, e.servos_at_build.clone());
            e.grid = e.bin();
            e.check_list_size()?;
            e.build_lists();
            e.build_pairs_if_dem();
            e.state.positions = current;
            e.servos.shift = shift;
        }
        e.stale = lists.stale || lists.anchor.is_empty();
        e.rebuilds = lists.rebuilds;
        Ok(e)
    }

    /// Threads the engine runs on.
    pub fn threads() -> usize {
        rayon::current_num_threads()
    }

    /// The grid of the last rebuild.
    pub fn grid(&self) -> &CellGrid {
        &self.grid
    }

    /// How many times the neighbour lists have been rebuilt.
    pub fn rebuilds(&self) -> u64 {
        self.rebuilds
    }

    /// Counts a step made by [`CpuGridEngine::dem_step`] or
    /// [`CpuGridEngine::integrate`] outside [`Engine::run`] (a distributed
    /// run's): the walls move with the steps done.
    pub fn count_step(&mut self) {
        self.steps_done += 1;
    }

    /// Moves the servo walls to `servos` (a distributed run's, from the
    /// whole run's loads) before the next step.
    pub fn set_servos(&mut self, servos: &crate::sim::geometry::Servos) {
        self.servos.clone_from(servos);
    }

    /// Rebuilds the lists if they are stale: some sphere moved more than
    /// half the skin since they were built (the integration pass checks),
    /// so two spheres may have closed by more than the skin.
    fn refresh(&mut self) -> Result<(), Error> {
        if self.stale {
            // The pairs' history by partner id, for the new pairs.
            self.hand_over();
            self.pairs_current = false;
            self.rebuild();
            self.check_list_size()?;
            self.lists_time = self.now;
            self.servos_at_build.clone_from(&self.servos.shift);
            self.build_lists();
            self.build_pairs_if_dem();
            self.stale = false;
            self.rebuilds += 1;
        }
        Ok(())
    }

    /// Under `dem`, the pairs of the lists just built ([`pairs`]).
    fn build_pairs_if_dem(&mut self) {
        if self.params.response() == Response::Dem {
            self.build_pairs();
        }
    }

    /// The grid over the current positions, and each slot's cell (into
    /// `cell_of`); `start` counts spheres per cell.
    fn bin(&mut self) -> CellGrid {
        let n = self.state.len();
        let max_cells = (2 * n).max(64);
        let mut grid = CellGrid::cover(
            &self.state.positions,
            self.min_cell,
            max_cells,
            &self.params,
        );
        let cells = grid.dims.iter().map(|&d| d as usize).product::<usize>();
        {
            let g = &grid;
            self.cell_of
                .par_iter_mut()
                .zip(&self.state.positions)
                .for_each(|(c, p)| *c = g.index(g.coords(p.xyz())) as u32);
        }
        let mut start = vec![0u32; cells + 1];
        for &c in &self.cell_of {
            start[c as usize + 1] += 1;
        }
        for c in 0..cells {
            start[c + 1] += start[c];
        }
        grid.start = start;
        grid
    }

    /// Bins the spheres and reorders the state by cell (counting sort),
    /// gathering each array through a spare one (no allocation).
    fn rebuild(&mut self) {
        self.sync_flags();
        let grid = self.bin();
        let mut next = grid.start.clone();
        for (i, &c) in self.cell_of.iter().enumerate() {
            let slot = &mut next[c as usize];
            self.order[*slot as usize] = i as u32;
            *slot += 1;
        }
        let order = &self.order;
        let n = order.len();
        let spare = &mut self.spare.positions;
        spare.resize(n, Vec4::ZERO);
        let s = &mut self.state;
        for v in [
            &mut s.positions,
            &mut s.velocities,
            &mut s.colours,
            &mut s.omegas,
        ] {
            spare
                .par_iter_mut()
                .zip(order)
                .with_min_len(1024)
                .for_each(|(d, &i)| *d = v[i as usize]);
            std::mem::swap(v, spare);
        }
        self.ids = order.par_iter().map(|&i| self.ids[i as usize]).collect();
        for (slot, &id) in self.ids.iter().enumerate() {
            self.slot_of[id as usize] = slot as u32;
        }
        self.tables.gather(order);
        self.grid = grid;
    }

    /// Copies the last step's detection flags into `colour.w`.
    fn sync_flags(&mut self) {
        if std::mem::take(&mut self.hits_pending) {
            self.state
                .colours
                .par_iter_mut()
                .zip(&self.hits)
                .with_min_len(1024)
                .for_each(|(c, &h)| c.w = f32::from(h));
        }
    }

    /// Under `none`: whether each sphere overlaps another (into `hits`),
    /// walking its Verlet list. Returns how many collide.
    fn flags(&mut self) -> Result<u32, Error> {
        self.refresh()?;
        let pos = &self.state.positions;
        let (lists, ids, owned) = (&self.lists, &self.ids, self.owned);
        let colliding = self
            .hits
            .par_iter_mut()
            .enumerate()
            .with_min_len(512)
            .map(|(i, hit)| {
                // A ghost's own process flags it.
                let h = (ids[i] as usize) < owned
                    && Self::list_of(lists, i)
                        .iter()
                        .any(|&j| spheres_overlap(pos[i], pos[j as usize]));
                *hit = u8::from(h);
                u32::from(h)
            })
            .sum();
        self.hits_pending = true;
        Ok(colliding)
    }

    /// Under `none`: moves every sphere (but ghosts) and marks the lists
    /// stale when one has moved more than half the skin since they were
    /// built; returns whether one has (a distributed run then builds them
    /// again on every process). A distributed run's integration stage
    /// (under `dem` the moves are part of [`CpuGridEngine::dem_step`]).
    pub fn integrate(&mut self) -> bool {
        debug_assert!(self.params.response() != Response::Dem);
        let params = &self.params;
        let (ids, owned) = (&self.ids, self.owned);
        let limit = 0.25 * self.skin * self.skin;
        let anchor = &self.anchor;
        let have_anchor = !anchor.is_empty();
        let (moved_far, finite) = self
            .state
            .positions
            .par_iter_mut()
            .zip(self.state.velocities.par_iter_mut())
            .enumerate()
            .with_min_len(1024)
            .map(|(i, (p, v))| {
                if ids[i] as usize >= owned {
                    return (false, true);
                }
                integrate_sphere(p, v, params);
                let far =
                    have_anchor && (Vec3A::from_vec4(*p) - anchor[i]).length_squared() > limit;
                (far, p.is_finite() && v.is_finite())
            })
            .reduce(|| (false, true), |a, b| (a.0 || b.0, a.1 && b.1));
        self.stale |= moved_far;
        self.finite = finite;
        moved_far
    }

    /// A distributed run's detection stage under `none`: which of its own
    /// spheres overlap another, ghosts as neighbours. Returns how many of
    /// its own collide.
    pub fn detect(&mut self) -> Result<u32, Error> {
        debug_assert!(self.params.response() != Response::Dem);
        self.flags()
    }

    /// A step under `dem`: every own sphere's contacts (ghosts as
    /// neighbours) and its move, in one pass
    /// ([`CpuGridEngine::contacts_and_moves`]). Returns how many of its
    /// own collide, and whether one has moved more than half the skin
    /// since the lists were built (a distributed run then builds them
    /// again on every process). Fails when a sphere's contacts overflow
    /// its contact table.
    pub fn dem_step(&mut self) -> Result<(u32, bool), Error> {
        let (colliding, over, moved_far) = self.contacts_and_moves()?;
        if let Some((i, count)) = over {
            return Err(Error::contact_overflow(i, count, self.params.contact_slots));
        }
        Ok((colliding, moved_far))
    }

    /// Whether every sphere was finite after the last integration.
    pub fn all_finite(&self) -> bool {
        self.finite
    }

    /// One step; the detection time includes rebuilding the grid and
    /// lists when they are due. Under `dem` the spheres move inside the
    /// detection pass ([`CpuGridEngine::dem_step`]), so its time is all
    /// under `detect` and `integrate` is zero. Fails only when a sphere's
    /// contacts overflow its contact table.
    pub fn step(&mut self) -> Result<StepStats, Error> {
        let t0 = Instant::now();
        if self.params.response() == Response::Dem {
            let (colliding, _) = self.dem_step()?;
            Ok(StepStats {
                colliding,
                integrate: std::time::Duration::ZERO,
                detect: t0.elapsed(),
            })
        } else {
            self.integrate();
            let t1 = Instant::now();
            // The lists (rebuilt when stale, with the sort) find the pairs;
            // sorting again here would reorder the slots under them.
            let colliding = self.detect()?;
            Ok(StepStats {
                colliding,
                integrate: t1 - t0,
                detect: t1.elapsed(),
            })
        }
    }
}

impl Engine for CpuGridEngine {
    fn name(&self) -> &'static str {
        "cpu-grid"
    }

    fn device(&self) -> String {
        format!("CPU, {} threads", Self::threads())
    }

    fn timer(&self) -> TimerKind {
        TimerKind::CpuClock
    }

    fn len(&self) -> usize {
        self.state.len()
    }

    fn run(&mut self, steps: u32) -> Result<Vec<StepStats>, Error> {
        self.last_good = if self.keep {
            Some((self.steps_done, self.read_state()?))
        } else {
            None
        };
        let mut stats = Vec::with_capacity(steps as usize);
        for _ in 0..steps {
            stats.push(self.step()?);
            self.steps_done += 1;
            if !self.finite {
                // Name the first non-finite sphere in the original order.
                let state = self.read_state()?;
                let i = state.first_non_finite().expect("integrate saw one");
                return Err(state.diverged(i, self.steps_done));
            }
        }
        Ok(stats)
    }

    fn keep_last_good(&mut self, keep: bool) {
        self.keep = keep;
    }

    fn last_good(&mut self) -> Option<(u64, ParticleState)> {
        self.last_good.take()
    }

    fn read_state(&mut self) -> Result<ParticleState, Error> {
        self.sync_flags();
        Ok(self.state.scattered(&self.ids))
    }

    fn view_state(&mut self, f: &mut dyn FnMut(crate::sim::StateView<'_>)) -> Result<(), Error> {
        self.sync_flags();
        f(crate::sim::StateView {
            state: &self.state,
            ids: Some(&self.ids),
        });
        Ok(())
    }

    fn meter_energy(&mut self, from: Option<Ledger>) -> Result<(), Error> {
        self.ledger = from;
        Ok(())
    }

    fn ledger(&self) -> Option<Ledger> {
        self.ledger
    }

    fn wall_loads(&self) -> Vec<crate::sim::geometry::WallLoad> {
        self.loads.clone()
    }

    fn servos(&self) -> Option<crate::sim::geometry::Servos> {
        self.params.walls.servos().then(|| self.servos.clone())
    }

    fn read_history(&mut self) -> Result<ContactHistory, Error> {
        // Sphere i is in slot slot_of[i]: in original order.
        let slot_of = &self.slot_of;
        Ok(self.export(slot_of.len(), |i| slot_of[i] as usize))
    }

    fn resume_data(&mut self) -> Result<Resume, Error> {
        Ok(Resume {
            lists: Some(ListResume {
                ids: self.ids.clone(),
                anchor: self.anchor.iter().map(|&a| a.into()).collect(),
                stale: self.stale,
                rebuilds: self.rebuilds,
                time: self.lists_time,
                servo_shift: self.servos_at_build.clone(),
            }),
            outlets: None,
            pour: None,
            servos: self.servos(),
            ledger: self.ledger,
        })
    }
}
