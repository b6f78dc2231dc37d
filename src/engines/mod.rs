//! The engine registry: every engine by name, and how to build one. The
//! CLI, the tests and the benchmarks all go through here, so a new engine
//! is added in one place.

mod outlet;

use std::sync::Arc;

pub use outlet::{Look, OUTLET_EVERY, OutletEngine};

use crate::Error;
use crate::cpu::{CpuGridEngine, CpuSeqEngine};
use crate::gpu::{GpuBruteEngine, GpuContext, GpuGridEngine, GpuResident};
use crate::sim::history::ContactHistory;
use crate::sim::{Engine, ParticleState, Physics, PourResume, Response, Resume, SimParams};

/// The engines jostle has.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum EngineKind {
    /// The paper's sequential version: one CPU thread, O(N²) double loop.
    /// The reference every other engine is checked against.
    CpuSeq,
    /// The paper's parallel version: compute shaders, brute-force detection
    /// tiled through workgroup shared memory.
    GpuBrute,
    /// A uniform grid on every CPU core (rayon): cost grows with N, not N².
    CpuGrid,
    /// A hashed uniform grid in compute shaders: counting sort by cell
    /// through a parallel prefix scan, particle data reordered by cell.
    GpuGrid,
}

impl EngineKind {
    /// Every engine, the reference first.
    pub const ALL: [EngineKind; 4] = [
        EngineKind::CpuSeq,
        EngineKind::GpuBrute,
        EngineKind::CpuGrid,
        EngineKind::GpuGrid,
    ];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            EngineKind::CpuSeq => "cpu-seq",
            EngineKind::GpuBrute => "gpu-brute",
            EngineKind::CpuGrid => "cpu-grid",
            EngineKind::GpuGrid => "gpu-grid",
        }
    }

    /// The best engine for this machine, and why when that needs saying:
    /// `gpu-grid` on a hardware GPU; `cpu-grid` with no adapter, or with
    /// only a software one (lavapipe runs compute shaders on the CPU,
    /// slower than native code).
    pub fn auto(gpu: Option<&GpuContext>) -> (EngineKind, Option<String>) {
        match gpu {
            Some(ctx) if !ctx.is_software() => (EngineKind::GpuGrid, None),
            Some(ctx) => (
                EngineKind::CpuGrid,
                Some(format!(
                    "the only adapter, {}, is a software rasterizer: compute shaders run on the \
                     CPU there, slower than native code, so auto chose cpu-grid (--engine \
                     gpu-grid or gpu-brute runs them anyway)",
                    ctx.info.name
                )),
            ),
            None => (EngineKind::CpuGrid, None),
        }
    }

    /// Whether the engine needs a GPU adapter.
    pub fn needs_gpu(self) -> bool {
        matches!(self, EngineKind::GpuBrute | EngineKind::GpuGrid)
    }

    /// Checks, before any state is built, that the engine can take N
    /// spheres with these parameters on this device.
    pub fn check(
        self,
        gpu: Option<&GpuContext>,
        params: &SimParams,
        count: u32,
    ) -> Result<(), Error> {
        params.validate()?;
        match (self.needs_gpu(), gpu) {
            (false, _) => Ok(()),
            (true, Some(ctx)) => {
                crate::gpu::check_limits(ctx, count, params.workgroup_size)?;
                let split = crate::gpu::Split::for_spheres(&ctx.limits(), count);
                let need = match self {
                    EngineKind::GpuGrid => crate::gpu::grid::storage_buffers_per_stage(split),
                    _ => crate::gpu::brute::storage_buffers_per_stage(split),
                };
                crate::gpu::check_storage_buffers(ctx, self.name(), need, split)
            }
            (true, None) => Err(no_gpu(self)),
        }
    }

    /// Builds the engine on `state`. GPU engines need `gpu`.
    pub fn build(
        self,
        gpu: Option<&Arc<GpuContext>>,
        params: impl Into<Physics>,
        state: &ParticleState,
    ) -> Result<Box<dyn AnyEngine>, Error> {
        self.build_with_history(gpu, params, state, None)
    }

    /// As [`EngineKind::build`], going on from `history` (what another
    /// engine's [`Engine::read_history`] gave, for the same spheres).
    pub fn build_with_history(
        self,
        gpu: Option<&Arc<GpuContext>>,
        params: impl Into<Physics>,
        state: &ParticleState,
        history: Option<&ContactHistory>,
    ) -> Result<Box<dyn AnyEngine>, Error> {
        let params: Physics = params.into();
        params.check_types(state)?;
        if !params.walls.is_empty() && self == EngineKind::GpuBrute {
            return Err(Error::invalid(
                "gpu-brute takes no walls of any shape ([[walls]]): choose --engine gpu-grid \
                 (or cpu-grid)",
            ));
        }
        Ok(match self {
            EngineKind::CpuSeq => {
                Box::new(CpuSeqEngine::with_history(params, state.clone(), history)?)
            }
            EngineKind::CpuGrid => {
                Box::new(CpuGridEngine::with_history(params, state.clone(), history)?)
            }
            EngineKind::GpuBrute => {
                let ctx = gpu.ok_or_else(|| no_gpu(self))?;
                Box::new(GpuBruteEngine::with_history(
                    ctx.clone(),
                    params,
                    state,
                    history,
                )?)
            }
            EngineKind::GpuGrid => {
                let ctx = gpu.ok_or_else(|| no_gpu(self))?;
                Box::new(GpuGridEngine::with_history(
                    ctx.clone(),
                    params,
                    state,
                    history,
                )?)
            }
        })
    }
}

impl EngineKind {
    /// The engine for a built-in scene, and its start state: a
    /// [`PouringEngine`] for `pour` (the start is its first batch), else
    /// the engine on the scene's state.
    pub fn build_scene(
        self,
        gpu: Option<&Arc<GpuContext>>,
        params: impl Into<Physics>,
        spec: &crate::sim::SceneSpec,
    ) -> Result<(Box<dyn AnyEngine>, ParticleState), Error> {
        let params: Physics = params.into();
        if spec.kind == crate::sim::SceneKind::Pour {
            if params.response() != crate::sim::Response::Dem {
                return Err(Error::invalid(
                    "the pour scene piles spheres up: use it with --response dem",
                ));
            }
            let pour = spec.pour(&params);
            let (engine, start) = PouringEngine::start(self, gpu, params, pour)?;
            return Ok((Box::new(engine), start));
        }
        // The device's limits before the scene is made: N over a buffer
        // limit is refused without building millions of spheres first.
        self.check(gpu.map(|g| g.as_ref()), &params, spec.count)?;
        let start = spec.build(&params)?;
        Ok((self.build(gpu, params, &start)?, start))
    }
}

/// The engine a run settled on ([`EngineKind::choose`]).
pub struct Chosen {
    pub kind: EngineKind,
    /// The context GPU engines run on (`None` for CPU engines).
    pub gpu: Option<Arc<GpuContext>>,
    /// Why `auto` chose what it chose, when that needs saying.
    pub note: Option<String>,
}

impl EngineKind {
    /// The engine `want`, or with `None` the best one here
    /// ([`EngineKind::auto`]), opening a GPU context when one is needed or
    /// worth trying unless the caller has one (`have`). A GPU engine with
    /// no adapter is [`Error::NoGpu`]; `auto` falls back to the CPU and
    /// says why in the note. Native only: a page awaits its device
    /// ([`GpuContext::open`]).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn choose(
        want: Option<EngineKind>,
        have: Option<Arc<GpuContext>>,
    ) -> Result<Chosen, Error> {
        let open = || match have.clone() {
            Some(ctx) => Ok(ctx),
            None => GpuContext::new().map(Arc::new),
        };
        let cpu = |kind, note| Chosen {
            kind,
            gpu: None,
            note,
        };
        match want {
            Some(kind) if !kind.needs_gpu() => Ok(cpu(kind, None)),
            Some(kind) => open()
                .map(|ctx| Chosen {
                    kind,
                    gpu: Some(ctx),
                    note: None,
                })
                .map_err(|e| {
                    Error::NoGpu(format!("engine {} needs a GPU adapter: {e}", kind.name()))
                }),
            None => Ok(match open() {
                Ok(ctx) => match EngineKind::auto(Some(&ctx)) {
                    (kind, note) if !kind.needs_gpu() => cpu(kind, note),
                    (kind, note) => Chosen {
                        kind,
                        gpu: Some(ctx),
                        note,
                    },
                },
                Err(e) => {
                    let (kind, _) = EngineKind::auto(None);
                    cpu(kind, Some(format!("{e}; falling back to {}", kind.name())))
                }
            }),
        }
    }

    /// The engine named `name` as on the command line (`cpu-seq`, …).
    pub fn from_name(name: &str) -> Option<EngineKind> {
        EngineKind::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// What the program and its threads take before any sphere
/// ([`EngineKind::memory_estimate`]).
const PROGRAM_BYTES: u64 = 32 << 20;

/// Contact history per sphere: two copies of K slots of 36 B (a partner
/// id, two vec4); nothing for runs without history.
fn history_bytes_per_sphere(params: &SimParams) -> u64 {
    if params.needs_history() {
        2 * u64::from(params.contact_slots) * 36
    } else {
        0
    }
}

/// What `cpu-grid` adds per sphere under `dem`: its pairs (about two a
/// sphere held: the other sphere, this step's result, with history its
/// displacements and whether it is a contact) and each list entry's pair;
/// with history the boundary tables (five slots, two copies, whose ids and
/// counts are written at once; their rows only where a sphere touches a
/// boundary).
fn grid_dem_bytes(params: &SimParams) -> u64 {
    if params.response() != Response::Dem {
        return 0;
    }
    let history = params.needs_history();
    let pair = 4 + 48 + if history { 33 } else { 0 };
    let boundary_tables = if history { 2 * 5 * 4 + 2 * 4 } else { 0 };
    2 * pair + 6 * 4 + 1 + boundary_tables
}

/// Memory a run needs, estimated before anything is allocated
/// ([`EngineKind::memory_estimate`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MemoryEstimate {
    /// Host bytes: the engine's arrays, its contact history, the copies
    /// the command keeps, and on a software adapter its GPU buffers too.
    pub host: u64,
    /// GPU buffer bytes.
    pub gpu: u64,
}

impl EngineKind {
    /// What a run of `n` spheres with `params` needs; `software`: the GPU
    /// is a software adapter (lavapipe), whose buffers are host memory.
    /// Per sphere: the state is four vec4 arrays (64 B); contact history
    /// 2 copies × K slots × 36 B (a partner id, two vec4) — on `cpu-grid`
    /// its pairs and boundary tables instead ([`grid_dem_bytes`]);
    /// `cpu-grid` adds spare rows (the moved spheres under `dem`), its sort
    /// scratch and Verlet lists (about 6 partners within the skin on
    /// average in the built-in scenes, kept in chunks); the GPU engines their force and scratch buffers,
    /// `gpu-grid` two state sets, ids and bucket arrays, and both an upload
    /// and a read-back staging copy; the command keeps the start state and
    /// a read-back. Plus 32 MiB for the program and its threads. On a
    /// software adapter GPU buffers cost about 1.5× their size in host
    /// memory, plus 100 MiB for its compiler (measured on lavapipe).
    /// `checkpoints`: the run writes checkpoints, each of which reads the
    /// state and one copy of the contact history back first. Checked
    /// against the peak resident memory of real runs (`tests/resources.rs`).
    pub fn memory_estimate(
        self,
        params: &SimParams,
        n: u64,
        software: bool,
        checkpoints: bool,
    ) -> MemoryEstimate {
        const STATE: u64 = 64;
        const COMMAND: u64 = 2 * STATE;
        // The lists (about 6 neighbours a sphere, and each one's start).
        const LISTS: u64 = 6 * 4 + 4;
        const SOFTWARE_BASE: u64 = 100 << 20;
        let tables = history_bytes_per_sphere(params);
        // (host, GPU buffers other than the tables)
        let (host, gpu) = match self {
            EngineKind::CpuSeq => (STATE + 32 + tables, 0),
            // State; spare rows (under `dem` the moved positions,
            // velocities and spins, else one array the sort gathers
            // through); ids / slots / cells / order, anchors, cell starts,
            // detection flags, lists, tables.
            EngineKind::CpuGrid => {
                let dem = params.response() == Response::Dem;
                let spare = if dem { 48 } else { 16 };
                (
                    STATE + spare + 16 + 12 + 8 + 1 + LISTS + grid_dem_bytes(params),
                    0,
                )
            }
            // Upload and read-back copies on the host; on the GPU the
            // state, forces and torques, a read-back staging buffer.
            EngineKind::GpuBrute => (3 * STATE, STATE + 32 + STATE),
            // Two state sets with their scratch and ids, bucket arrays.
            EngineKind::GpuGrid => (3 * STATE, 2 * (STATE + 36) + 28 + STATE),
        };
        let gpu_bytes = n.saturating_mul(gpu + if self.needs_gpu() { tables } else { 0 });
        let on_host = if software && self.needs_gpu() {
            SOFTWARE_BASE + n.saturating_mul(gpu * 3 / 2 + tables)
        } else {
            0
        };
        let checkpoint = match (checkpoints, self) {
            (false, _) => 0,
            // The history leaves cpu-grid as K-slot tables written only
            // where there are contacts: about half their pages.
            (true, EngineKind::CpuGrid) => STATE + tables / 4,
            (true, _) => STATE + tables / 2,
        };
        MemoryEstimate {
            host: PROGRAM_BYTES + n.saturating_mul(COMMAND + host + checkpoint) + on_host,
            gpu: gpu_bytes,
        }
    }

    /// Refuses, before anything is allocated, a run whose estimate
    /// ([`EngineKind::memory_estimate`]) is over the memory available here
    /// (with a software adapter, GPU buffers are host memory too);
    /// `checkpoints` as there.
    pub fn check_memory(
        self,
        gpu: Option<&GpuContext>,
        params: &SimParams,
        n: u64,
        checkpoints: bool,
    ) -> Result<MemoryEstimate, Error> {
        let software = gpu.is_some_and(|g| g.is_software());
        let e = self.memory_estimate(params, n, software, checkpoints);
        let need = e.host;
        let human = crate::resources::human_bytes;
        if let Some(avail) = crate::resources::available_memory()
            && need > avail
        {
            let per = (need - PROGRAM_BYTES) / n.max(1);
            let fits = avail.saturating_sub(PROGRAM_BYTES) / per.max(1);
            let history = if params.needs_history() {
                format!(
                    ", {} of it contact history ({} slots each: fewer --contact-slots is less)",
                    human(n.saturating_mul(history_bytes_per_sphere(params))),
                    params.contact_slots
                )
            } else {
                String::new()
            };
            return Err(Error::invalid(format!(
                "N = {n} spheres on {} needs about {} of memory ({per} B per sphere{history}), \
                 and {} is available here: use -n {fits} or less",
                self.name(),
                human(need),
                human(avail)
            )));
        }
        Ok(e)
    }

    /// Builds the engine from a checkpoint: `state` and `history` in
    /// original order, and what the engine that wrote it kept beyond them
    /// ([`Resume`]: `cpu-grid`'s lists, a pour's schedule). Bit for bit when
    /// `self` wrote it and its arithmetic is deterministic; another engine
    /// goes on from the same state and history.
    pub fn resume(
        self,
        gpu: Option<&Arc<GpuContext>>,
        params: impl Into<Physics>,
        state: &ParticleState,
        history: Option<&ContactHistory>,
        resume: &Resume,
    ) -> Result<Box<dyn AnyEngine>, Error> {
        let params: Physics = params.into();
        if let Some(pour) = &resume.pour {
            let engine = PouringEngine::resume(self, gpu, params, state, history, resume, pour)?;
            return Ok(Box::new(engine));
        }
        self.resume_inner(gpu, params, state, history, resume)
    }

    /// The engine going on from checkpoint `c` (its state, history,
    /// parameters and [`Resume`] data), after the up-front checks for the
    /// spheres it will hold (a pour's whole N): `jostle run --restart` and
    /// Python's `Simulation.restart`. Also the memory estimate (of the
    /// run; the checkpoint held beside the engine while it is built costs
    /// only the pages its contacts fill, from a few percent of a history
    /// copy to all of it, and goes once the engine holds it).
    pub fn restart(
        self,
        gpu: Option<&Arc<GpuContext>>,
        c: &crate::io::Checkpoint,
    ) -> Result<(Box<dyn AnyEngine>, MemoryEstimate), Error> {
        let total = c.resume.pour.map_or(c.state.len() as u32, |p| p.spec.total);
        self.check(gpu.map(|g| &**g), &c.params, total)?;
        let estimate = self.check_memory(gpu.map(|g| &**g), &c.params, u64::from(total), false)?;
        let history = (c.history.slots > 0).then_some(&c.history);
        let engine = self.resume(gpu, &c.params, &c.state, history, &c.resume)?;
        Ok((engine, estimate))
    }

    fn resume_inner(
        self,
        gpu: Option<&Arc<GpuContext>>,
        params: Physics,
        state: &ParticleState,
        history: Option<&ContactHistory>,
        resume: &Resume,
    ) -> Result<Box<dyn AnyEngine>, Error> {
        match (self, &resume.lists) {
            (EngineKind::CpuGrid, Some(lists)) => Ok(Box::new(CpuGridEngine::resume(
                params,
                state.clone(),
                history,
                lists,
            )?)),
            _ => self.build_with_history(gpu, params, state, history),
        }
    }
}

fn no_gpu(kind: EngineKind) -> Error {
    Error::NoGpu(format!(
        "engine {} needs a GPU adapter and none was found: {}",
        kind.name(),
        crate::gpu::NO_ADAPTER_HELP
    ))
}

/// An engine that grows: spheres are inserted by [`crate::sim::pour`] every
/// [`PourSpec::every`] steps, until the spec's total, and the inner engine
/// is rebuilt around the larger state with its contact history carried
/// over (read back once per insertion, never per step). Drives like any
/// engine; `len` grows.
pub struct PouringEngine {
    kind: EngineKind,
    gpu: Option<Arc<GpuContext>>,
    params: Physics,
    spec: crate::sim::pour::PourSpec,
    inner: Box<dyn AnyEngine>,
    rng: rand_chacha::ChaCha8Rng,
    every: u32,
    steps_done: u64,
    keep: bool,
    /// The wall loads of the last step run (a rebuild's new engine has
    /// run none).
    loads: Vec<crate::sim::geometry::WallLoad>,
}

impl PouringEngine {
    /// Places the first batch and builds the inner engine on it; returns
    /// the engine and that batch (nothing is read back from a GPU: a
    /// browser cannot wait for it).
    pub fn start(
        kind: EngineKind,
        gpu: Option<&Arc<GpuContext>>,
        params: Physics,
        spec: crate::sim::pour::PourSpec,
    ) -> Result<(Self, ParticleState), Error> {
        let walls = params.walls.at(params.time_at(0));
        let (state, rng) = spec.first_batch_clear_of(&params, &walls)?;
        drop(walls);
        let every = spec.every(&params);
        kind.check(gpu.map(|g| g.as_ref()), &params, spec.total)?;
        let inner = kind.build(gpu, params.clone(), &state)?;
        let loads = inner.wall_loads();
        let engine = PouringEngine {
            kind,
            gpu: gpu.cloned(),
            params,
            spec,
            inner,
            rng,
            every,
            steps_done: 0,
            keep: false,
            loads,
        };
        Ok((engine, state))
    }

    /// Goes on from a checkpoint (see [`EngineKind::resume`]).
    fn resume(
        kind: EngineKind,
        gpu: Option<&Arc<GpuContext>>,
        params: Physics,
        state: &ParticleState,
        history: Option<&ContactHistory>,
        resume: &Resume,
        pour: &PourResume,
    ) -> Result<Self, Error> {
        pour.spec.validate()?;
        pour.spec.check_capacity(&params)?;
        if state.len() > pour.spec.total as usize {
            return Err(Error::invalid(format!(
                "the checkpoint holds {} spheres, more than its pour's total of {}",
                state.len(),
                pour.spec.total
            )));
        }
        kind.check(gpu.map(|g| g.as_ref()), &params, pour.spec.total)?;
        let rng = pour.rng();
        // The inner engine goes on at the pour's step; the pour counts its
        // own steps from the run's start.
        let mut inner_params = params.clone();
        inner_params.first_step = pour.steps_done;
        let inner = kind.resume_inner(gpu, inner_params, state, history, resume)?;
        let params = Physics {
            first_step: 0,
            ..params
        };
        let loads = inner.wall_loads();
        Ok(PouringEngine {
            kind,
            gpu: gpu.cloned(),
            every: pour.spec.every(&params),
            params,
            spec: pour.spec,
            inner,
            rng,
            steps_done: pour.steps_done,
            keep: false,
            loads,
        })
    }

    /// Spheres inserted so far.
    pub fn inserted(&self) -> usize {
        self.inner.len()
    }

    /// Steps between insertions.
    pub fn every(&self) -> u32 {
        self.every
    }

    /// Steps the inner engine runs before the next insertion is looked at.
    pub fn steps_to_insertion(&self) -> u32 {
        self.every - (self.steps_done % u64::from(self.every)) as u32
    }

    /// The inner engine's GPU side, for a caller that records steps itself
    /// (the browser page, which cannot wait for `run`): at most
    /// [`PouringEngine::steps_to_insertion`] at a time, each counted with
    /// [`PouringEngine::advance`].
    pub fn inner_gpu_mut(&mut self) -> Option<&mut dyn GpuResident> {
        self.inner.gpu_mut()
    }

    /// Counts `steps` the caller ran on the inner engine. Whether a batch
    /// is now due: then read the inner engine's state and contact history
    /// back (without waiting, `GpuResident::request_snapshot`) and hand
    /// them to [`PouringEngine::insert_with`].
    pub fn advance(&mut self, steps: u32) -> bool {
        self.steps_done += u64::from(steps);
        self.steps_done.is_multiple_of(u64::from(self.every))
            && self.due() > self.inner.len() as u32
    }

    /// Spheres due by the next insertion.
    fn due(&self) -> u32 {
        self.spec
            .due(self.steps_done + u64::from(self.every), &self.params)
    }

    /// The next batch, if one is due: read state and history back, place,
    /// rebuild.
    fn insert_due(&mut self) -> Result<(), Error> {
        if self.due() <= self.inner.len() as u32 {
            return Ok(());
        }
        let state = self.inner.read_state()?;
        let history = self.inner.read_history()?;
        self.insert_with(state, history)
    }

    /// Places the batch due into `state` (the inner engine's, with its
    /// contact `history`, as read back now) and rebuilds the inner engine
    /// on the larger state, the history carried over.
    pub fn insert_with(
        &mut self,
        mut state: ParticleState,
        mut history: ContactHistory,
    ) -> Result<(), Error> {
        let have = state.len() as u32;
        // Clear of the walls where they are now: where the time and the
        // servos put them.
        let servos = self.inner.servos();
        let mut walls = self.params.walls.at(self.params.time_at(self.steps_done));
        if let Some(s) = &servos {
            s.apply(&mut walls);
        }
        let added = crate::sim::pour::insert_clear_of(
            &mut state,
            &self.spec,
            &self.params,
            &walls,
            self.due().saturating_sub(have),
            &mut self.rng,
        );
        drop(walls);
        if added == 0 {
            return Ok(());
        }
        // The books go on in the new engine, with what the new spheres
        // bring.
        let ledger = self.inner.ledger().map(|mut l| {
            l.exchanged +=
                crate::sim::contact::energy::energy_of(&state, have as usize.., &self.params);
            l
        });
        history.extend_empty(added as usize);
        // The new engine's first step is the pour's next: walls move on.
        let mut physics = self.params.clone();
        physics.first_step = self.steps_done;
        physics.servos = servos;
        let mut inner =
            self.kind
                .build_with_history(self.gpu.as_ref(), &physics, &state, Some(&history))?;
        inner.keep_last_good(self.keep);
        if ledger.is_some() {
            inner.meter_energy(ledger)?;
        }
        self.inner = inner;
        Ok(())
    }
}

/// The [`Engine`] of a wrapper with an `inner` engine (a
/// [`PouringEngine`], an [`OutletEngine`]): stepped in pieces that end
/// where its `steps_done` reaches a multiple of its `every`, calling
/// `self.$due()` there; `keep_last_good` remembered in `keep` for the
/// engines it rebuilds; the wall loads of the last step kept in `loads`
/// (the inner engine a rebuild makes has run none); `resume_data` given as
/// `|self| expr`; the rest the inner engine's.
macro_rules! wrapping_engine {
    ($ty:ty, $due:ident, |$s:ident| $resume:expr) => {
        impl Engine for $ty {
            fn name(&self) -> &'static str {
                self.inner.name()
            }

            fn device(&self) -> String {
                self.inner.device()
            }

            fn timer(&self) -> crate::sim::TimerKind {
                self.inner.timer()
            }

            fn len(&self) -> usize {
                self.inner.len()
            }

            fn run(&mut self, steps: u32) -> Result<Vec<crate::sim::StepStats>, Error> {
                let mut out = Vec::with_capacity(steps as usize);
                let mut left = steps;
                while left > 0 {
                    let to_next = self.every - (self.steps_done % u64::from(self.every)) as u32;
                    let chunk = left.min(to_next);
                    out.extend(self.inner.run(chunk)?);
                    // Before a rebuild at `$due` replaces the inner engine.
                    self.loads = self.inner.wall_loads();
                    self.steps_done += u64::from(chunk);
                    left -= chunk;
                    if self.steps_done.is_multiple_of(u64::from(self.every)) {
                        self.$due()?;
                    }
                }
                Ok(out)
            }

            fn keep_last_good(&mut self, keep: bool) {
                self.keep = keep;
                self.inner.keep_last_good(keep);
            }

            fn last_good(&mut self) -> Option<(u64, ParticleState)> {
                self.inner.last_good()
            }

            fn read_state(&mut self) -> Result<ParticleState, Error> {
                self.inner.read_state()
            }

            fn view_state(
                &mut self,
                f: &mut dyn FnMut(crate::sim::StateView<'_>),
            ) -> Result<(), Error> {
                self.inner.view_state(f)
            }

            fn read_history(&mut self) -> Result<ContactHistory, Error> {
                self.inner.read_history()
            }

            fn wall_loads(&self) -> Vec<crate::sim::geometry::WallLoad> {
                self.loads.clone()
            }

            fn meter_energy(
                &mut self,
                from: Option<crate::sim::contact::Ledger>,
            ) -> Result<(), Error> {
                self.inner.meter_energy(from)
            }

            fn ledger(&self) -> Option<crate::sim::contact::Ledger> {
                self.inner.ledger()
            }

            fn servos(&self) -> Option<crate::sim::geometry::Servos> {
                self.inner.servos()
            }

            fn resume_data(&mut self) -> Result<Resume, Error> {
                let $s = self;
                $resume
            }
        }
    };
}
pub(crate) use wrapping_engine;

wrapping_engine!(PouringEngine, insert_due, |s| Ok(Resume {
    pour: Some(PourResume::new(s.spec, s.steps_done, &s.rng)),
    ..s.inner.resume_data()?
}));

/// An engine as the app shell (CLI, viewer, benchmarks) holds it: the
/// simulation ([`Engine`], which never names the GPU) and, for engines
/// whose state lives on the GPU, that side ([`GpuResident`]). This is
/// where the two meet, so `sim` stays free of GPU types.
pub trait AnyEngine: Engine + Send {
    /// The GPU side to draw from, for engines whose state is on the GPU.
    fn gpu(&self) -> Option<&dyn GpuResident> {
        None
    }

    /// The GPU side to record steps through; `None` where the engine must
    /// step through [`Engine::run`] (CPU engines, and a pour that grows).
    fn gpu_mut(&mut self) -> Option<&mut dyn GpuResident> {
        None
    }

    /// A pour, which grows between batches (stepped through `run`, or by
    /// a caller that inserts itself: `PouringEngine::advance`).
    fn pouring_mut(&mut self) -> Option<&mut PouringEngine> {
        None
    }

    /// An engine with outlets, whose looks are kept.
    fn with_outlets(&self) -> Option<&OutletEngine> {
        None
    }
}

impl AnyEngine for CpuSeqEngine {}
impl AnyEngine for CpuGridEngine {}

impl AnyEngine for GpuBruteEngine {
    fn gpu(&self) -> Option<&dyn GpuResident> {
        Some(self)
    }

    fn gpu_mut(&mut self) -> Option<&mut dyn GpuResident> {
        Some(self)
    }
}

impl AnyEngine for GpuGridEngine {
    fn gpu(&self) -> Option<&dyn GpuResident> {
        Some(self)
    }

    fn gpu_mut(&mut self) -> Option<&mut dyn GpuResident> {
        Some(self)
    }
}

impl AnyEngine for PouringEngine {
    fn gpu(&self) -> Option<&dyn GpuResident> {
        self.inner.gpu()
    }

    fn pouring_mut(&mut self) -> Option<&mut PouringEngine> {
        Some(self)
    }
}
