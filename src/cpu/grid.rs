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
//! them. Each sphere writes only its own flag and force, so the parallel
//! loops need no atomics and the result does not depend on the thread count.
//!
//! The state is kept in cell order; `ids` maps each slot back to the
//! sphere's original index, and `read_state` returns the original order.

use std::ops::Range;
use std::time::Instant;

use glam::{Vec3, Vec3A, Vec4, Vec4Swizzles};
use rayon::prelude::*;

use crate::Error;
use crate::sim::contact::contact_offset;
use crate::sim::history::{ContactHistory, ContactTables, TableSet, TableSetMut, retain_spheres};
use crate::sim::integrate::{FreeMove, integrate_dem, integrate_sphere};
use crate::sim::physics::{min_image, spheres_overlap};
use crate::sim::summing::{SphereContacts, TableWrite, no_table, touches_boundary};
use crate::sim::{
    Engine, ListResume, ParticleState, Response, Resume, SimParams, StepStats, TimerKind,
};

/// The cells of one step.
#[derive(Clone, Debug, Default)]
pub struct CellGrid {
    /// Lower corner of cell (0, 0, 0).
    pub origin: Vec3,
    /// Edges of a cell along x, y, z, each ≥ the largest diameter plus the
    /// skin (along a periodic axis the period divided into whole cells).
    pub cell: Vec3,
    /// Whether x and z wrap (periodic axes).
    pub wraps: [bool; 2],
    /// Cells along x, y, z.
    pub dims: [u32; 3],
    /// Spheres of cell c are slots `start[c] .. start[c + 1]`.
    pub start: Vec<u32>,
}

impl CellGrid {
    /// Cell coordinates of a point inside the grid's box. (No `floor`:
    /// clamped to 0 first, the cast truncates as `floor` would, and a
    /// `floor` is a libm call on the baseline x86-64.)
    #[inline]
    fn coords(&self, p: Vec3) -> [u32; 3] {
        let q = (p - self.origin) / self.cell;
        [
            (q.x.max(0.0) as u32).min(self.dims[0] - 1),
            (q.y.max(0.0) as u32).min(self.dims[1] - 1),
            (q.z.max(0.0) as u32).min(self.dims[2] - 1),
        ]
    }

    /// Linear cell index: x fastest, then z, then y.
    #[inline]
    fn index(&self, c: [u32; 3]) -> usize {
        (c[0] + self.dims[0] * (c[2] + self.dims[2] * c[1])) as usize
    }

    /// The grid for these positions: cell edge at least `min_cell`, and at
    /// most `max_cells` cells (the edge grows when the box is large
    /// compared with the spheres, which keeps memory bounded). Periodic
    /// axes span their period exactly, in whole cells.
    fn cover(positions: &[Vec4], min_cell: f32, max_cells: usize, params: &SimParams) -> Self {
        let (lo, hi) = positions
            .par_iter()
            .fold(
                || (Vec3::INFINITY, Vec3::NEG_INFINITY),
                |(lo, hi), p| (lo.min(p.xyz()), hi.max(p.xyz())),
            )
            .reduce(
                || (Vec3::INFINITY, Vec3::NEG_INFINITY),
                |a, b| (a.0.min(b.0), a.1.max(b.1)),
            );
        let mut origin = lo;
        let extent = (hi - lo).max(Vec3::splat(0.0));
        let periods = [params.period_of(0), None, params.period_of(2)];
        for (axis, l) in periods.iter().enumerate() {
            if let Some(l) = l {
                origin[axis] = -0.5 * l;
            }
        }
        let layout = |edge: f32| -> (Vec3, [u32; 3]) {
            let mut cell = Vec3::splat(edge);
            let mut dims = [0u32; 3];
            for axis in 0..3 {
                // In floats, clamped before the cast: a far-flung sphere
                // must not overflow the count.
                let cells = match periods[axis] {
                    Some(l) => (l / edge).floor(),
                    None => (extent[axis] / edge).floor() + 1.0,
                };
                dims[axis] = cells.clamp(1.0, (1u32 << 20) as f32) as u32;
                if let Some(l) = periods[axis] {
                    cell[axis] = l / dims[axis] as f32;
                }
            }
            (cell, dims)
        };
        let mut edge = min_cell;
        let (mut cell, mut dims) = layout(edge);
        while dims.iter().map(|&d| d as usize).product::<usize>() > max_cells {
            edge *= 1.25;
            (cell, dims) = layout(edge);
        }
        CellGrid {
            origin,
            cell,
            wraps: [periods[0].is_some(), periods[2].is_some()],
            dims,
            start: Vec::new(),
        }
    }

    /// The runs of neighbouring cells along x around cell `c` (each run
    /// adjacent in memory) and the distinct neighbouring z cells; periodic
    /// axes wrap, and a period of one or two cells lists each cell once.
    fn neighbour_runs(&self, c: [u32; 3]) -> ([(u32, u32); 2], usize, [u32; 3], usize) {
        let (dx, dz) = (self.dims[0], self.dims[2]);
        let (runs, n_runs) = if !self.wraps[0] {
            (
                [(c[0].saturating_sub(1), (c[0] + 1).min(dx - 1)), (0, 0)],
                1,
            )
        } else if dx <= 3 {
            ([(0, dx - 1), (0, 0)], 1)
        } else if c[0] == 0 {
            ([(0, 1), (dx - 1, dx - 1)], 2)
        } else if c[0] == dx - 1 {
            ([(dx - 2, dx - 1), (0, 0)], 2)
        } else {
            ([(c[0] - 1, c[0] + 1), (0, 0)], 1)
        };
        let mut zs = [0u32; 3];
        let mut n_z = 0;
        if !self.wraps[1] {
            for z in c[2].saturating_sub(1)..=(c[2] + 1).min(dz - 1) {
                zs[n_z] = z;
                n_z += 1;
            }
        } else if dz <= 3 {
            for z in 0..dz {
                zs[n_z] = z;
                n_z += 1;
            }
        } else {
            zs = [(c[2] + dz - 1) % dz, c[2], (c[2] + 1) % dz];
            n_z = 3;
        }
        (runs, n_runs, zs, n_z)
    }
}

/// Spheres per chunk of the Verlet lists: each chunk is built by one task
/// into its own buffers, kept from one build to the next.
const LIST_CHUNK: usize = 512;

/// The Verlet lists of spheres `c·LIST_CHUNK ..` (slots): sphere
/// `c·LIST_CHUNK + k`'s neighbours are `list[start[k]..start[k + 1]]`.
/// Kept as chunks, not joined, so a rebuild never holds two copies.
#[derive(Clone, Debug, Default)]
struct ListChunk {
    start: Vec<u32>,
    list: Vec<u32>,
    /// The `k`s (ascending) of the own spheres that may touch something
    /// before the next rebuild: a neighbour listed, or the ground or a
    /// wall within r + skin of where the sphere was. The others move free
    /// until then ([`DemPass::block`]).
    busy: Vec<u32>,
    /// The `k`s (ascending) of the ghosts ([`Ghosted`]).
    ghosts: Vec<u32>,
}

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
    params: SimParams,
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
    /// `dem` with history: each slot's contacts, reordered with the state.
    tables: ContactTables,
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
    /// Whether the lists must be rebuilt before the next use.
    stale: bool,
    /// How many times the lists were rebuilt.
    rebuilds: u64,
    /// Whether every sphere was finite after the last integration.
    finite: bool,
    /// Steps run so far.
    steps_done: u64,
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

/// What makes a [`CpuGridEngine`] one process's part of a distributed run
/// (`distributed::Distributed`): its first `owned` spheres (original order) are
/// its own, the rest ghosts of its neighbours' spheres within contact
/// reach; `keys` are every sphere's global id (partners in the contact
/// tables are named by them, so tables mean the same on every process);
/// `r_max` is the largest radius of the whole run, so the skin and the
/// cells are those of the whole run.
#[derive(Clone, Debug)]
pub struct Ghosted {
    pub owned: usize,
    pub keys: Vec<u32>,
    pub r_max: f32,
}

/// What one `dem` step reads ([`CpuGridEngine::contacts_and_moves`]),
/// shared by the threads: the state before the step, the lists, and the
/// contact tables of the step before.
struct DemPass<'a> {
    params: &'a SimParams,
    pos: &'a [Vec4],
    vel: &'a [Vec4],
    omg: &'a [Vec4],
    lists: &'a [ListChunk],
    ids: &'a [u32],
    keys: Option<&'a [u32]>,
    /// Where each slot was when the lists were built (the pass runs after
    /// they are).
    anchor: &'a [Vec3A],
    /// (Half the skin)², the move that makes the lists stale.
    limit: f32,
    old: TableSet<'a>,
}

/// One block's rows of the state after the step.
struct Rows<'a> {
    hits: &'a mut [u8],
    pos: &'a mut [Vec4],
    vel: &'a mut [Vec4],
    omg: &'a mut [Vec4],
}

/// What a block of a `dem` step reports: how many collide, the first
/// overflowing table, whether a sphere moved half the skin, whether every
/// row is finite.
type PassOut = (u32, Overflow, bool, bool);

/// Two blocks' reports as one (the overflow of the lowest id).
fn merge(a: PassOut, b: PassOut) -> PassOut {
    let over = match (a.1, b.1) {
        (Some(x), Some(y)) => Some(if x.0 <= y.0 { x } else { y }),
        (x, y) => x.or(y),
    };
    (a.0 + b.0, over, a.2 || b.2, a.3 && b.3)
}

impl DemPass<'_> {
    /// The id slot `slot`'s sphere has in the contact tables.
    fn key(&self, slot: usize) -> u32 {
        let i = self.ids[slot];
        self.keys.map_or(i, |k| k[i as usize])
    }

    /// Steps the spheres of slots `first..first + rows.len()` (one list
    /// chunk), writing their tables into `tables` (`None`: a run without
    /// history), in three loops over the block: every own sphere moves as
    /// if it touched nothing
    /// ([`DemPass::free_moves`]; ghosts keep their rows); each busy one
    /// ([`ListChunk::busy`]) is tested against its list and the
    /// boundaries, and the ones in contact are moved again from their
    /// rows before the step ([`DemPass::touching`]); then the moves are
    /// checked ([`DemPass::check_moves`]). Most of a falling or flying
    /// cloud is never busy, and a busy sphere touching nothing costs its
    /// list's test.
    fn block(&self, first: usize, rows: Rows<'_>, mut tables: Option<TableSetMut<'_>>) -> PassOut {
        let params = self.params;
        let Rows {
            hits,
            pos,
            vel,
            omg,
        } = rows;
        let len = hits.len();
        let chunk = &self.lists[first / LIST_CHUNK];
        // A run without history writes its tables' slots in use here, so
        // that the free loop stays one loop.
        let mut no_used = [0u32; LIST_CHUNK];
        let used = match &mut tables {
            Some(t) => &mut *t.used,
            None => &mut no_used[..len],
        };
        self.free_moves(first, &chunk.ghosts, (hits, used), (pos, vel, omg));
        let mut out: PassOut = (0, None, false, true);
        for &k in &chunk.busy {
            let (k, i) = (k as usize, first + k as usize);
            let p0 = self.pos[i];
            let list = &chunk.list[chunk.start[k] as usize..chunk.start[k + 1] as usize];
            // A sphere in contact a step ago most likely still is (a bed,
            // a heap): summed at once (with nothing to sum, `touching`
            // gives the free move's bits). The others are tested first,
            // without an early exit: one branch a sphere, not one a
            // neighbour (the lists of a cloud hold neighbours within the
            // skin, rarely touching).
            let was_touching = self.old.used.get(i).is_some_and(|&u| u > 0);
            if !was_touching {
                let touches = list.iter().fold(false, |any, &j| {
                    any | contact_offset(p0, self.pos[j as usize], params).is_some()
                });
                if !touches && !touches_boundary(p0, params) {
                    continue;
                }
            }
            let table = match &mut tables {
                Some(t) => t.writer(k),
                None => no_table(),
            };
            let (p, v, w) = (&mut pos[k], &mut vel[k], &mut omg[k]);
            (*p, *v, *w) = (p0, self.vel[i], self.omg[i]);
            let (h, count) = self.touching(i, list, (p, v, w), table);
            hits[k] = u8::from(h);
            out.0 += u32::from(h);
            let slots = self.old.slots;
            if slots > 0 && count as usize > slots {
                out = merge(out, (0, Some((self.key(i) as usize, count)), false, true));
            }
        }
        (out.2, out.3) = self.check_moves(first, &chunk.ghosts, (pos, vel, omg));
        out
    }

    /// The runs of a block of `len` slots between its ghosts (`ghosts`:
    /// their places, ascending), each followed by the ghost that ends it
    /// (`None` for the last).
    fn runs(ghosts: &[u32], len: usize) -> impl Iterator<Item = (Range<usize>, Option<usize>)> {
        let ends = ghosts.iter().map(|&k| Some(k as usize)).chain([None]);
        ends.scan(0, move |k0, g| {
            let run = *k0..g.unwrap_or(len);
            *k0 = run.end + 1;
            Some((run, g))
        })
    }

    /// Moves the spheres of slots `first..first + p.len()` as if none
    /// touched anything ([`FreeMove`]: the same bits as [`integrate_dem`]
    /// with no force) into `(p, v, w)`, and clears their flags and tables
    /// (`hits`, `used`); ghosts (`ghosts`, places in the block) keep their
    /// rows. Loops that do nothing else (the clearing is part of them, not
    /// a call to `memset`).
    fn free_moves(
        &self,
        first: usize,
        ghosts: &[u32],
        (hits, used): (&mut [u8], &mut [u32]),
        (p, v, w): (&mut [Vec4], &mut [Vec4], &mut [Vec4]),
    ) {
        let free_move = FreeMove::new(self.params);
        for (run, ghost) in Self::runs(ghosts, p.len()) {
            let slots = first + run.start..first + run.end;
            let before = self.pos[slots.clone()]
                .iter()
                .zip(&self.vel[slots.clone()])
                .zip(&self.omg[slots]);
            let rows = p[run.clone()]
                .iter_mut()
                .zip(&mut v[run.clone()])
                .zip(&mut w[run.clone()])
                .zip(hits[run.clone()].iter_mut().zip(&mut used[run]));
            for ((((p, v), w), (hit, used)), ((&p0, &v0), &w0)) in rows.zip(before) {
                (*hit, *used) = (0, 0);
                (*p, *v, *w) = (p0, v0, w0);
                free_move.apply(p, v, w, self.params);
            }
            if let Some(k) = ghost {
                let i = first + k;
                (p[k], v[k], w[k]) = (self.pos[i], self.vel[i], self.omg[i]);
                (hits[k], used[k]) = (0, 0);
            }
        }
    }

    /// Whether one of the moved spheres of slots `first..first + p.len()`
    /// (ghosts excepted) is half the skin from where the lists were built,
    /// and whether all are finite.
    fn check_moves(
        &self,
        first: usize,
        ghosts: &[u32],
        (p, v, w): (&[Vec4], &[Vec4], &[Vec4]),
    ) -> (bool, bool) {
        let mut moved = false;
        // 0·x is ±0 for every finite x and NaN for ±inf and NaN, and a
        // NaN stays in a sum: the rows are all finite iff this stays 0.
        let mut probe = Vec4::ZERO;
        for (run, _) in Self::runs(ghosts, p.len()) {
            let anchors = &self.anchor[first + run.start..first + run.end];
            let rows = p[run.clone()].iter().zip(&v[run.clone()]).zip(&w[run]);
            for (((&p, &v), &w), &a) in rows.zip(anchors) {
                moved |= (Vec3A::from_vec4(p) - a).length_squared() > self.limit;
                probe += p * 0.0 + v * 0.0 + w * 0.0;
            }
        }
        (moved, probe == Vec4::ZERO)
    }

    /// Sums the contacts of slot `i` (listed neighbours `list`, the
    /// boundaries), writes its table and moves it; returns whether it
    /// touches another sphere and how many contacts it has. Kept out of
    /// line so that [`DemPass::block`]'s loop stays small.
    #[inline(never)]
    fn touching(
        &self,
        i: usize,
        list: &[u32],
        (p, v, w): (&mut Vec4, &mut Vec4, &mut Vec4),
        table: TableWrite<'_>,
    ) -> (bool, u32) {
        let params = self.params;
        let mut c = SphereContacts::new(*p, *v, *w, self.old.get(i), table);
        for &j in list {
            let j = j as usize;
            c.add_sphere(self.key(j), self.pos[j], self.vel[j], self.omg[j], params);
        }
        c.add_boundaries(params);
        let (f, t, h, count) = c.finish();
        integrate_dem(p, v, w, f, t, params);
        (h, count)
    }
}

impl CpuGridEngine {
    pub fn new(params: SimParams, state: ParticleState) -> Result<Self, Error> {
        Self::with_history(params, state, None)
    }

    /// As [`CpuGridEngine::new`], going on from `history` (original order,
    /// which is the slot order until the first sort).
    pub fn with_history(
        params: SimParams,
        state: ParticleState,
        history: Option<&ContactHistory>,
    ) -> Result<Self, Error> {
        let tables = ContactTables::with_history(state.len(), &params, history)?;
        Self::build(params, state, tables, None)
    }

    /// One process's part of a distributed run ([`Ghosted`]): `state` and
    /// `history` (original order, taken over) hold its own spheres first,
    /// then the ghosts (whose tables are never read).
    pub fn ghosted(
        params: SimParams,
        state: ParticleState,
        history: ContactHistory,
        ghosted: Ghosted,
    ) -> Result<Self, Error> {
        if ghosted.keys.len() != state.len() || ghosted.owned > state.len() {
            return Err(Error::invalid(format!(
                "{} spheres with {} ids, {} of them owned",
                state.len(),
                ghosted.keys.len(),
                ghosted.owned
            )));
        }
        let tables = ContactTables::from_history(state.len(), &params, history)?;
        Self::build(params, state, tables, Some(ghosted))
    }

    /// A distributed run's rebuild ([`Ghosted`]): the engine taken apart
    /// into its own spheres (ghosts dropped) in its slot order, each one's
    /// original index, and their latest contact tables — compacted in
    /// place, not copied.
    pub fn into_owned(mut self) -> (ParticleState, Vec<u32>, ContactHistory) {
        self.sync_flags();
        let mut history = self.tables.take_latest();
        let (mut state, mut ids, owned) = (self.state, self.ids, self.owned);
        let own: Vec<bool> = ids.iter().map(|&i| (i as usize) < owned).collect();
        retain_spheres(&mut state, &mut ids, &mut history, |r| own[r]);
        (state, ids, history)
    }

    fn build(
        params: SimParams,
        mut state: ParticleState,
        tables: ContactTables,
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
        Ok(CpuGridEngine {
            owned,
            keys,
            slot_of: (0..n as u32).collect(),
            params,
            ids: (0..n as u32).collect(),
            min_cell: 2.0 * r_max + skin,
            skin,
            anchor: Vec::new(),
            lists: Vec::new(),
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
        params: SimParams,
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
            e.grid = e.bin();
            e.check_list_size()?;
            e.build_lists();
            e.state.positions = current;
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

    /// Rebuilds the lists if they are stale: some sphere moved more than
    /// half the skin since they were built (the integration pass checks),
    /// so two spheres may have closed by more than the skin.
    fn refresh(&mut self) -> Result<(), Error> {
        if self.stale {
            self.rebuild();
            self.check_list_size()?;
            self.build_lists();
            self.stale = false;
            self.rebuilds += 1;
        }
        Ok(())
    }

    /// Calls `f` with the slot ranges of the cells around sphere `i`'s
    /// (the 27, fewer at the edges; each x run adjacent in memory).
    fn around(g: &CellGrid, p: Vec4, mut f: impl FnMut(usize, usize)) {
        let c = g.coords(p.xyz());
        let (runs, n_runs, zs, n_z) = g.neighbour_runs(c);
        for cy in c[1].saturating_sub(1)..=(c[1] + 1).min(g.dims[1] - 1) {
            for &cz in &zs[..n_z] {
                for &(x0, x1) in &runs[..n_runs] {
                    let a = g.start[g.index([x0, cy, cz])] as usize;
                    let b = g.start[g.index([x1, cy, cz]) + 1] as usize;
                    f(a, b);
                }
            }
        }
    }

    /// Refuses lists that would not fit in memory: spheres piled on each
    /// other (a box far too small, a file with every sphere at one point)
    /// make them grow with the square of the overlap. Nothing is allocated
    /// first: the fullest cell gives a first bound at once (27 cells of it
    /// around each sphere), the cells around each sphere a closer one;
    /// past the budget, the
    /// pairs of an evenly spaced sample of 1024 spheres estimate the total
    /// (a pile too small to show in it holds too few pairs to matter), and
    /// only a close call is counted exactly (stopping once it passes).
    fn check_list_size(&self) -> Result<(), Error> {
        let (g, skin, params) = (&self.grid, self.skin, &self.params);
        let pos = &self.state.positions;
        let n = pos.len();
        let budget = crate::resources::allocation_budget();
        let limit = budget / 4;
        let fullest = g
            .start
            .par_windows(2)
            .map(|w| w[1] - w[0])
            .max()
            .unwrap_or(0);
        if 27 * u64::from(fullest) * n as u64 <= limit {
            return Ok(());
        }
        let bound: u64 = pos
            .par_iter()
            .with_min_len(1024)
            .map(|&p| {
                let mut k = 0u64;
                Self::around(g, p, |a, b| k += (b - a) as u64);
                k
            })
            .sum();
        if bound <= limit {
            return Ok(());
        }
        let pairs_of = |i: usize| {
            let p = pos[i];
            let mut k = 0u64;
            Self::around(g, p, |a, b| {
                for (j, q) in pos.iter().enumerate().take(b).skip(a) {
                    let reach = p.w + q.w + skin;
                    let d = min_image(p.xyz() - q.xyz(), params);
                    k += u64::from(j != i && d.length_squared() <= reach * reach);
                }
            });
            k
        };
        let stride = n.div_ceil(1024);
        let sample: Vec<usize> = (0..n).step_by(stride).collect();
        let sampled: u64 = sample.par_iter().map(|&i| pairs_of(i)).sum();
        let estimate = sampled as f64 * n as f64 / sample.len() as f64;
        let pairs = if estimate < 0.8 * limit as f64 {
            return Ok(());
        } else if estimate > 1.25 * limit as f64 {
            estimate as u64
        } else {
            let counted = std::sync::atomic::AtomicU64::new(0);
            let over = (0..n).into_par_iter().with_min_len(64).any(|i| {
                let k = pairs_of(i);
                counted.fetch_add(k, std::sync::atomic::Ordering::Relaxed) + k > limit
            });
            if !over {
                return Ok(());
            }
            counted.into_inner()
        };
        let human = crate::resources::human_bytes;
        Err(Error::invalid(format!(
            "the {n} spheres are piled on each other: each has about {:.0} others within \
             contact reach on average, so cpu-grid's neighbour lists would need about {}, more \
             than the {} this run may take (half the memory available): spread them out (a \
             larger --box, positions that do not overlap), or use --engine cpu-seq or gpu-grid, \
             which keep no lists",
            pairs as f64 / n as f64,
            human(pairs.saturating_mul(4)),
            human(budget),
        )))
    }

    /// Every pair within r_i + r_j + skin (minimum image along periodic
    /// axes), found through the 27 cells, into the chunks' buffers of the
    /// last build (each chunk a task; the lists are the same, in the same
    /// order, however the chunks are run).
    fn build_lists(&mut self) {
        let (g, skin, params) = (&self.grid, self.skin, &self.params);
        let (ids, owned) = (&self.ids, self.owned);
        let periodic = params.periodic != 0;
        let pos = &self.state.positions;
        let n = pos.len();
        self.lists
            .resize_with(n.div_ceil(LIST_CHUNK), ListChunk::default);
        self.lists
            .par_iter_mut()
            .enumerate()
            .for_each(|(c, chunk)| {
                chunk.start.clear();
                chunk.list.clear();
                chunk.busy.clear();
                chunk.ghosts.clear();
                chunk.start.push(0);
                for i in c * LIST_CHUNK..((c + 1) * LIST_CHUNK).min(n) {
                    let p = pos[i];
                    let list = &mut chunk.list;
                    let before = list.len();
                    Self::around(g, p, |a, b| {
                        for (j, q) in (a..b).zip(&pos[a..b]) {
                            let reach = p.w + q.w + skin;
                            let d = p.xyz() - q.xyz();
                            let d = if periodic { min_image(d, params) } else { d };
                            if d.length_squared() <= reach * reach && j != i {
                                list.push(j as u32);
                            }
                        }
                    });
                    chunk.start.push(list.len() as u32);
                    // A sphere stays within half the skin of here until
                    // the next rebuild: a boundary farther than r + skin
                    // cannot reach it, and with no neighbour listed it can
                    // touch no sphere (lists are symmetric, so none counts
                    // a contact with it either).
                    let near = touches_boundary(p.xyz().extend(p.w + skin), params);
                    let k = (i - c * LIST_CHUNK) as u32;
                    if ids[i] as usize >= owned {
                        chunk.ghosts.push(k);
                    } else if list.len() > before || near {
                        chunk.busy.push(k);
                    }
                }
            });
        let anchor = &mut self.anchor;
        anchor.resize(n, Vec3A::ZERO);
        anchor
            .par_iter_mut()
            .zip(pos)
            .for_each(|(a, &p)| *a = Vec3A::from_vec4(p));
    }

    /// Slot `i`'s Verlet list.
    #[inline]
    fn list_of(lists: &[ListChunk], i: usize) -> &[u32] {
        let chunk = &lists[i / LIST_CHUNK];
        let k = i % LIST_CHUNK;
        &chunk.list[chunk.start[k] as usize..chunk.start[k + 1] as usize]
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

    /// One `dem` step for every sphere (but ghosts) at once: its contacts
    /// walking its Verlet list (force, torque, flag into `hits`; partners
    /// named by original id in the contact tables), then its integration,
    /// written to the spare arrays, which then become the state — the
    /// neighbours are read at their old values, as when every force is
    /// summed before any sphere moves, so the result is the same bit for
    /// bit, in one pass over the state instead of two. Marks the lists
    /// stale when a sphere has moved more than half the skin since they
    /// were built. Returns how many collide, the first sphere (original
    /// index) whose contacts overflow its table, and whether one moved
    /// that far.
    fn contacts_and_moves(&mut self) -> Result<(u32, Overflow, bool), Error> {
        self.refresh()?;
        let n = self.state.len();
        let spare = &mut self.spare;
        for v in [
            &mut spare.positions,
            &mut spare.velocities,
            &mut spare.omegas,
        ] {
            v.resize(n, Vec4::ZERO);
        }
        let (old, new) = self.tables.split();
        let slots = old.slots;
        let pass = DemPass {
            params: &self.params,
            pos: &self.state.positions,
            vel: &self.state.velocities,
            omg: &self.state.omegas,
            lists: &self.lists,
            ids: &self.ids,
            keys: self.keys.as_deref(),
            anchor: &self.anchor,
            limit: 0.25 * self.skin * self.skin,
            old,
        };
        let blocks = self
            .hits
            .par_chunks_mut(LIST_CHUNK)
            .zip(spare.positions.par_chunks_mut(LIST_CHUNK))
            .zip(spare.velocities.par_chunks_mut(LIST_CHUNK))
            .zip(spare.omegas.par_chunks_mut(LIST_CHUNK))
            .enumerate();
        let rows = |(((hits, pos), vel), omg)| Rows {
            hits,
            pos,
            vel,
            omg,
        };
        let none: PassOut = (0, None, false, true);
        let (colliding, over, moved_far, finite) = if slots > 0 {
            blocks
                .zip(new.par_blocks(LIST_CHUNK))
                .map(|((b, r), t)| pass.block(b * LIST_CHUNK, rows(r), Some(t)))
                .reduce(|| none, merge)
        } else {
            blocks
                .map(|(b, r)| pass.block(b * LIST_CHUNK, rows(r), None))
                .reduce(|| none, merge)
        };
        self.tables.swap();
        let s = &mut self.state;
        std::mem::swap(&mut s.positions, &mut spare.positions);
        std::mem::swap(&mut s.velocities, &mut spare.velocities);
        std::mem::swap(&mut s.omegas, &mut spare.omegas);
        self.hits_pending = true;
        self.stale |= moved_far;
        self.finite = finite;
        Ok((colliding, over, moved_far))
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

    /// Appends position, velocity and angular velocity (three `vec4`s) of
    /// each sphere named by original index.
    pub fn pack(&self, originals: &[u32], out: &mut Vec<Vec4>) {
        let s = &self.state;
        for &i in originals {
            let k = self.slot_of[i as usize] as usize;
            out.extend([s.positions[k], s.velocities[k], s.omegas[k]]);
        }
    }

    /// Overwrites spheres `first..` (original order) from rows laid out as
    /// [`CpuGridEngine::pack`] writes them: a distributed run's ghosts,
    /// updated by their own processes.
    pub fn unpack(&mut self, first: usize, rows: &[Vec4]) {
        let s = &mut self.state;
        for (i, r) in rows.chunks_exact(3).enumerate() {
            let k = self.slot_of[first + i] as usize;
            (s.positions[k], s.velocities[k], s.omegas[k]) = (r[0], r[1], r[2]);
        }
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

    fn read_history(&mut self) -> Result<ContactHistory, Error> {
        // Sphere i is in slot slot_of[i]: gathered back into original order.
        Ok(self.tables.history_gathered(&self.slot_of))
    }

    fn resume_data(&mut self) -> Result<Resume, Error> {
        Ok(Resume {
            lists: Some(ListResume {
                ids: self.ids.clone(),
                anchor: self.anchor.iter().map(|&a| a.into()).collect(),
                stale: self.stale,
                rebuilds: self.rebuilds,
            }),
            pour: None,
        })
    }
}
