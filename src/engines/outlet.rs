//! An engine with outlets ([`OutletEngine`]): every `every` steps the
//! spheres in an outlet region leave (or are put back in at its inlet),
//! and the inner engine is rebuilt on what is left, the contact history
//! carried over with the departed spheres' entries dropped and the others
//! renumbered. Read back once per look, never per step; rebuilt only when
//! a sphere left. Each look's tallies are kept for the outlet log.

use crate::sim::contact::energy::energy_of;
use std::sync::Arc;

use rand::SeedableRng;

use super::{AnyEngine, EngineKind};
use crate::Error;
use crate::gpu::{GpuContext, GpuResident};
use crate::sim::geometry::{Outlet, Tally, outlet};
use crate::sim::history::ContactHistory;
use crate::sim::{Engine, OutletResume, ParticleState, Physics, Resume, StreamAt};

/// Steps between looks at the outlets by default (`--outlet-every`).
pub const OUTLET_EVERY: u32 = 100;

/// One look at the outlets: the run's step and each outlet's tally.
#[derive(Clone, Debug, PartialEq)]
pub struct Look {
    pub step: u64,
    pub tallies: Vec<Tally>,
}

pub struct OutletEngine {
    kind: EngineKind,
    gpu: Option<Arc<GpuContext>>,
    params: Physics,
    outlets: Arc<Vec<Outlet>>,
    every: u32,
    inner: Box<dyn AnyEngine>,
    rng: rand_chacha::ChaCha8Rng,
    /// Steps since the outlets started (looks fall at its multiples of
    /// `every`), and the run's step they started at.
    steps_done: u64,
    first_step: u64,
    keep: bool,
    looks: Vec<Look>,
    /// The wall loads of the last step run (a rebuild's new engine has
    /// run none).
    loads: Vec<crate::sim::geometry::WallLoad>,
}

impl OutletEngine {
    /// Wraps `inner` (built by `kind` on `params`) with `outlets`, looked
    /// at every `every` steps. Refuses a pour (both rebuild the engine);
    /// servo walls go on through a rebuild from where they stand.
    pub fn new(
        kind: EngineKind,
        gpu: Option<&Arc<GpuContext>>,
        params: Physics,
        mut inner: Box<dyn AnyEngine>,
        outlets: Vec<Outlet>,
        every: u32,
    ) -> Result<Self, Error> {
        if every == 0 {
            return Err(Error::invalid("--outlet-every must be at least 1"));
        }
        if inner.pouring_mut().is_some() {
            return Err(Error::invalid(
                "outlets do not go with the pour scene yet (both rebuild the engine): fill the \
                 silo first and start from its state (--init), with reinsert to keep it full",
            ));
        }
        // Its own stream, apart from the scene's and the pour's.
        const OUTLETS: u64 = 0x0007_1e75;
        let rng = rand_chacha::ChaCha8Rng::seed_from_u64(u64::from(params.params.seed) ^ OUTLETS);
        let loads = inner.wall_loads();
        let first_step = params.first_step;
        Ok(OutletEngine {
            kind,
            gpu: gpu.cloned(),
            params,
            outlets: Arc::new(outlets),
            every,
            inner,
            rng,
            steps_done: 0,
            first_step,
            keep: false,
            loads,
            looks: Vec::new(),
        })
    }

    /// [`OutletEngine::new`] going on where `at` (a checkpoint's) left
    /// it: the looks so far, the next look's step and the reinsertion
    /// stream, so a restart looks and puts back in as the run would have.
    pub fn resume(
        kind: EngineKind,
        gpu: Option<&Arc<GpuContext>>,
        params: Physics,
        inner: Box<dyn AnyEngine>,
        outlets: Vec<Outlet>,
        at: &OutletResume,
    ) -> Result<Self, Error> {
        if at.looks.iter().any(|(_, t)| t.len() != outlets.len()) {
            return Err(Error::invalid(format!(
                "the checkpoint's outlet looks count other than its case's {} outlets",
                outlets.len()
            )));
        }
        let mut e = Self::new(kind, gpu, params, inner, outlets, at.every)?;
        e.rng = at.stream.rng();
        e.steps_done = at.steps_done;
        e.first_step = e
            .params
            .first_step
            .checked_sub(at.steps_done)
            .ok_or_else(|| {
                Error::invalid(format!(
                    "the checkpoint's outlets ran {} steps, more than its run's {}",
                    at.steps_done, e.params.first_step
                ))
            })?;
        e.looks = at
            .looks
            .iter()
            .map(|(step, tallies)| Look {
                step: *step,
                tallies: tallies.clone(),
            })
            .collect();
        Ok(e)
    }

    /// `inner` with `outlets` looked at every `every` steps, or going on
    /// from `at` (a checkpoint's, which gives the cadence); `inner` as it
    /// is without outlets.
    pub fn wrap(
        kind: EngineKind,
        gpu: Option<&Arc<GpuContext>>,
        params: &Physics,
        inner: Box<dyn AnyEngine>,
        outlets: &[Outlet],
        every: u32,
        at: Option<&OutletResume>,
    ) -> Result<Box<dyn AnyEngine>, Error> {
        if outlets.is_empty() {
            return Ok(inner);
        }
        let (params, outlets) = (params.clone(), outlets.to_vec());
        Ok(Box::new(match at {
            Some(at) => Self::resume(kind, gpu, params, inner, outlets, at)?,
            None => Self::new(kind, gpu, params, inner, outlets, every)?,
        }))
    }

    /// Where its looks and stream stand ([`OutletEngine::resume`]).
    fn outlet_resume(&self) -> OutletResume {
        OutletResume {
            every: self.every,
            steps_done: self.steps_done,
            stream: StreamAt::of(&self.rng),
            looks: self
                .looks
                .iter()
                .map(|l| (l.step, l.tallies.clone()))
                .collect(),
        }
    }

    /// The outlets.
    pub fn outlets(&self) -> &[Outlet] {
        &self.outlets
    }

    /// Every look so far.
    pub fn looks(&self) -> &[Look] {
        &self.looks
    }

    /// Looks at the outlets now: removes (or puts back) what entered,
    /// rebuilds the inner engine if anything did.
    fn look(&mut self) -> Result<(), Error> {
        let mut state = self.inner.read_state()?;
        let ledger = self.inner.ledger();
        let before = ledger.map(|_| energy_of(&state, 0.., &self.params));
        let (gone, moved, tallies) = outlet::apply(&self.outlets, &mut state, &mut self.rng);
        let step = self.first_step + self.steps_done;
        let any = tallies.iter().any(|t| t.count > 0);
        self.looks.push(Look { step, tallies });
        if !any {
            return Ok(());
        }
        let history: ContactHistory = self.inner.read_history()?;
        let history = history.without(&moved, false).without(&gone, true);
        let state = outlet::remove(&state, &gone);
        let mut physics = self.params.clone();
        physics.first_step = step;
        // The servo walls go on from where they stand.
        physics.servos = self.inner.servos();
        if state.is_empty() {
            return Err(Error::invalid(format!(
                "every sphere left through the outlets by step {step}: nothing is left to run"
            )));
        }
        let mut inner =
            self.kind
                .build_with_history(self.gpu.as_ref(), &physics, &state, Some(&history))?;
        inner.keep_last_good(self.keep);
        // The books go on in the new engine, with what the outlets took out
        // and put back.
        if let (Some(mut l), Some(before)) = (ledger, before) {
            l.exchanged += energy_of(&state, 0.., &self.params) - before;
            inner.meter_energy(Some(l))?;
        }
        self.inner = inner;
        Ok(())
    }
}

super::wrapping_engine!(OutletEngine, look, |s| Ok(Resume {
    outlets: Some(s.outlet_resume()),
    ..s.inner.resume_data()?
}));

impl AnyEngine for OutletEngine {
    fn gpu(&self) -> Option<&dyn GpuResident> {
        self.inner.gpu()
    }

    fn with_outlets(&self) -> Option<&OutletEngine> {
        Some(self)
    }
}
