//! The small trait between the engines and everything that drives them
//! (the CLI, tests, benchmarks).

use rand_chacha::ChaCha8Rng;
use std::time::Duration;

use super::ParticleState;
use crate::Error;

/// How a stage time was measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimerKind {
    /// A monotonic clock around CPU work.
    CpuClock,
    /// GPU timestamp queries written at the start and end of each pass.
    GpuTimestamps,
    /// Wall clock around submit-and-wait, on adapters without timestamps:
    /// includes submission and synchronisation overhead.
    WallClock,
}

impl TimerKind {
    pub fn describe(self) -> &'static str {
        match self {
            TimerKind::CpuClock => "CPU monotonic clock",
            TimerKind::GpuTimestamps => "GPU timestamp queries",
            TimerKind::WallClock => "wall clock around submit-and-wait (no timestamp queries)",
        }
    }
}

/// What one step produced, without reading the particle state back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepStats {
    /// Spheres that overlapped at least one other sphere in this step.
    pub colliding: u32,
    /// Time of the integration + ground-plane stage; zero where the
    /// engine moves the spheres inside its detection pass (`cpu-grid`
    /// under `dem`), whose time is then all in `detect`.
    pub integrate: Duration,
    /// Time of the sphere–sphere detection stage.
    pub detect: Duration,
}

/// A simulation engine: owns a particle state and advances it.
///
/// Engines never read their state back unless asked: a GPU engine keeps it
/// in GPU buffers between steps, and [`Engine::read_state`] is the one
/// explicit copy back. Nothing here names the GPU: what a GPU engine offers
/// beyond this (its buffers, recording into a caller's encoder) is
/// `gpu::GpuResident`, reached through `engines::AnyEngine`.
pub trait Engine {
    /// The name used on the command line, e.g. `cpu-seq`.
    fn name(&self) -> &'static str;

    /// What it runs on, e.g. the CPU or the adapter's name and backend.
    fn device(&self) -> String;

    /// How [`StepStats`] times are measured.
    fn timer(&self) -> TimerKind;

    /// Number of spheres.
    fn len(&self) -> usize;

    /// True when the engine holds no spheres (never, once built).
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Advances `steps` steps and returns one [`StepStats`] per step. When
    /// a sphere becomes non-finite the run stops at that step (GPU engines:
    /// at the end of its batch of up to 64 steps) with [`Error::Diverged`]
    /// naming the step and the sphere.
    fn run(&mut self, steps: u32) -> Result<Vec<StepStats>, Error>;

    /// With `true`, every [`Engine::run`] call first keeps a copy of the
    /// state, which [`Engine::last_good`] gives after a run that failed
    /// ([`Error::Diverged`], [`Error::GpuFault`]). Off by default: it costs
    /// a copy (a read-back, on the GPU) per call.
    fn keep_last_good(&mut self, keep: bool);

    /// The state kept at the start of the last [`Engine::run`] call (see
    /// [`Engine::keep_last_good`]) and the steps done then, taken out of
    /// the engine; `None` when none was kept.
    fn last_good(&mut self) -> Option<(u64, ParticleState)>;

    /// Copies the current state back (for GPU engines, from the GPU).
    fn read_state(&mut self) -> Result<ParticleState, Error>;

    /// Calls `f` with the state as the engine holds it, without a copy
    /// where it is on the CPU ([`StateView`]: `cpu-grid` keeps its spheres
    /// in cell order and says each row's original index). The default
    /// reads the state back first ([`Engine::read_state`]). For callers
    /// that want one array out in one copy (the Python binding).
    fn view_state(&mut self, f: &mut dyn FnMut(StateView<'_>)) -> Result<(), Error> {
        let state = self.read_state()?;
        f(StateView {
            state: &state,
            ids: None,
        });
        Ok(())
    }

    /// Copies the contact history back, spheres in their original order
    /// (empty for runs without history), so another engine can go on from
    /// it (`EngineKind::build_with_history`).
    fn read_history(&mut self) -> Result<super::history::ContactHistory, Error>;

    /// The force and torque the spheres put on each wall of any shape
    /// (`[[walls]]`, in their order) in the last step; empty when the run
    /// has none.
    fn wall_loads(&self) -> Vec<super::geometry::WallLoad> {
        Vec::new()
    }

    /// Where the servo walls have got to (for drawing the walls where they
    /// are); `None` when the engine moves none.
    fn servos(&self) -> Option<super::geometry::Servos> {
        None
    }

    /// Keeps the energy books from now on, starting from `from` (every
    /// contact's spent energy and the walls' work,
    /// [`super::contact::energy`]), or stops keeping them (`None`). Off by
    /// default: it costs a little on every contact. An engine that cannot
    /// keep them says so.
    fn meter_energy(&mut self, from: Option<super::contact::Ledger>) -> Result<(), Error> {
        if from.is_some() {
            return Err(Error::InvalidInput(format!(
                "the `{}` engine does not keep the energy books yet (the energy \
                 dissipated by the contacts, the walls' work): run on cpu-seq or \
                 cpu-grid for those columns",
                self.name()
            )));
        }
        Ok(())
    }

    /// The energy books: what [`Engine::meter_energy`] started them from
    /// and everything since; `None` when they are not kept.
    fn ledger(&self) -> Option<super::contact::Ledger> {
        None
    }

    /// What a checkpoint must keep beyond state and history ([`Resume`]);
    /// nothing by default.
    fn resume_data(&mut self) -> Result<Resume, Error> {
        Ok(Resume::default())
    }
}

/// An engine's state as it holds it ([`Engine::view_state`]).
#[derive(Clone, Copy)]
pub struct StateView<'a> {
    pub state: &'a ParticleState,
    /// Row k is sphere `ids[k]` of the original order; `None`: row k is
    /// sphere k.
    pub ids: Option<&'a [u32]>,
}

/// What an engine's next step depends on beyond its state and contact
/// history: its own order and bookkeeping. A checkpoint keeps it so that a
/// restart (`EngineKind::resume`) goes on bit for bit where the engine's
/// arithmetic is deterministic. Engines with nothing of the kind (`cpu-seq`,
/// the GPU engines, which sort from scratch every step) leave it empty.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Resume {
    /// `cpu-grid`'s Verlet lists as they were last built.
    pub lists: Option<ListResume>,
    /// A pour's schedule and random stream.
    pub pour: Option<PourResume>,
    /// Where the servo walls stand (a run with servos).
    pub servos: Option<super::geometry::Servos>,
    /// An outlets run's looks and reinsertion stream.
    pub outlets: Option<OutletResume>,
    /// The energy books, where the engine keeps them.
    pub ledger: Option<super::contact::Ledger>,
}

/// A run with outlets (`[[outlets]]`): where its looks' schedule and its
/// reinsertion stream stand, and every look so far (for the outlet log
/// and the summary's rates).
#[derive(Clone, Debug, PartialEq)]
pub struct OutletResume {
    /// Steps between looks.
    pub every: u32,
    /// Steps run since the outlets' engine started (a look falls at every
    /// multiple of `every`).
    pub steps_done: u64,
    pub stream: StreamAt,
    /// Each look: the run's step and each outlet's tally.
    pub looks: Vec<(u64, Vec<super::geometry::Tally>)>,
}

/// A random stream (ChaCha8) where it stands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StreamAt {
    pub seed: [u8; 32],
    pub stream: u64,
    pub word_pos: u128,
}

impl StreamAt {
    pub fn of(rng: &ChaCha8Rng) -> Self {
        StreamAt {
            seed: rng.get_seed(),
            stream: rng.get_stream(),
            word_pos: rng.get_word_pos(),
        }
    }

    /// The stream where it stood.
    pub fn rng(&self) -> ChaCha8Rng {
        use rand::SeedableRng;
        let mut rng = ChaCha8Rng::from_seed(self.seed);
        rng.set_stream(self.stream);
        rng.set_word_pos(self.word_pos);
        rng
    }
}

/// `cpu-grid`'s lists: rebuilt from these positions in this slot order they
/// come out exactly as they were, and so does every force sum.
#[derive(Clone, Debug, PartialEq)]
pub struct ListResume {
    /// Each slot's original sphere index.
    pub ids: Vec<u32>,
    /// Each slot's position when the lists were built.
    pub anchor: Vec<glam::Vec3>,
    /// Whether the lists are due for a rebuild before the next step.
    pub stale: bool,
    /// Rebuilds so far.
    pub rebuilds: u64,
    /// The run's time the lists were built at (s), and how far each servo
    /// had moved its wall then (m): where the walls were in them. Zero
    /// (and empty) for runs without walls.
    pub time: f64,
    pub servo_shift: Vec<f64>,
}

/// A pour: what it inserts, and where its schedule and its random stream
/// (ChaCha8) stand.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PourResume {
    pub spec: super::pour::PourSpec,
    /// Steps run (insertions are due by step count).
    pub steps_done: u64,
    pub rng_seed: [u8; 32],
    pub rng_stream: u64,
    pub rng_word_pos: u128,
}

impl PourResume {
    /// Where a pour of `spec` stands after `steps_done` steps, its random
    /// stream at `rng`.
    pub fn new(spec: super::pour::PourSpec, steps_done: u64, rng: &ChaCha8Rng) -> Self {
        PourResume {
            spec,
            steps_done,
            rng_seed: rng.get_seed(),
            rng_stream: rng.get_stream(),
            rng_word_pos: rng.get_word_pos(),
        }
    }

    /// The random stream where it stood.
    pub fn rng(&self) -> ChaCha8Rng {
        StreamAt {
            seed: self.rng_seed,
            stream: self.rng_stream,
            word_pos: self.rng_word_pos,
        }
        .rng()
    }
}
