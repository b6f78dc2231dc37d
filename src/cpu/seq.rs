//! `cpu-seq`: the paper's sequential version (its Code 1 and Code 2), and
//! the reference `dem` response.

use std::time::Instant;

use crate::Error;
use crate::sim::contact::Ledger;
use crate::sim::geometry::{Servos, WallLoad};
use crate::sim::history::{ContactHistory, ContactTables};
use crate::sim::integrate::{integrate_dem, integrate_sphere};
use crate::sim::physics::spheres_overlap;
use crate::sim::summing::{SphereContacts, no_table};
use crate::sim::{Engine, ParticleState, Physics, Response, StepStats, TimerKind};

/// One thread; an O(N) loop for motion and the ground plane, then the O(N²)
/// double loop over pairs for sphere–sphere detection.
pub struct CpuSeqEngine {
    /// The uniform and the pair table.
    params: Physics,
    state: ParticleState,
    /// `dem` with history: each sphere's contacts.
    tables: ContactTables,
    /// Steps run so far.
    steps_done: u64,
    /// The force and torque on each wall (`[[walls]]`) in the last step.
    loads: Vec<WallLoad>,
    /// Where the servo walls have got to.
    servos: Servos,
    /// The energy books, when kept.
    ledger: Option<Ledger>,
    /// Keep a copy of the state at the start of each `run`.
    keep: bool,
    /// The state at the start of the last `run`, when `keep`.
    last_good: Option<(u64, ParticleState)>,
}

impl CpuSeqEngine {
    /// Takes ownership of a validated start state.
    pub fn new(params: impl Into<Physics>, state: ParticleState) -> Result<Self, Error> {
        Self::with_history(params, state, None)
    }

    /// As [`CpuSeqEngine::new`], going on from `history` (original order).
    pub fn with_history(
        params: impl Into<Physics>,
        mut state: ParticleState,
        history: Option<&ContactHistory>,
    ) -> Result<Self, Error> {
        let params = params.into().for_state(&state);
        state.validate_for(&params)?;
        state.wrap_into(&params);
        Ok(CpuSeqEngine {
            tables: ContactTables::with_history(state.len(), &params, history)?,
            loads: vec![WallLoad::default(); params.walls.len()],
            servos: params.start_servos(),
            params,
            state,
            steps_done: 0,
            ledger: None,
            keep: false,
            last_good: None,
        })
    }

    /// The state, without copying.
    pub fn state(&self) -> &ParticleState {
        &self.state
    }

    /// One step; returns its statistics. Fails only when a sphere's
    /// contacts overflow its contact table.
    pub fn step(&mut self) -> Result<StepStats, Error> {
        if self.params.response() == Response::Dem {
            return self.step_dem();
        }
        let t0 = Instant::now();
        for (p, v) in self
            .state
            .positions
            .iter_mut()
            .zip(&mut self.state.velocities)
        {
            integrate_sphere(p, v, &self.params);
        }
        let t1 = Instant::now();
        let colliding = detect(&mut self.state);
        let t2 = Instant::now();
        Ok(StepStats {
            colliding,
            integrate: t1 - t0,
            detect: t2 - t1,
        })
    }
}

impl CpuSeqEngine {
    /// A `dem` step: every sphere sums its own contacts (every other
    /// sphere, O(N²), then ground and walls) through its contact table,
    /// then semi-implicit Euler. Each sphere computes its side of each
    /// contact; the two sides are exact mirrors (see `sim::contact`).
    fn step_dem(&mut self) -> Result<StepStats, Error> {
        let t0 = Instant::now();
        let n = self.state.len();
        let s = &self.state;
        let mut walls = self.params.walls.at(self.params.time_at(self.steps_done));
        self.servos.apply(&mut walls);
        let loads = &mut self.loads;
        loads.fill(WallLoad::default());
        let metered = self.ledger.is_some();
        let mut spent = Ledger::default();
        let (force, hit) = {
            let (old, new) = self.tables.split();
            let mut writers = new.writers();
            let mut force = vec![(glam::Vec3::ZERO, glam::Vec3::ZERO); n];
            let mut hit = vec![false; n];
            let mut overflow = None;
            for i in 0..n {
                let table = writers.next().unwrap_or_else(no_table);
                let mut c = SphereContacts::new(
                    &self.params.pairs,
                    s.positions[i],
                    s.velocities[i],
                    s.omegas[i],
                    old.get(i),
                    table,
                );
                if metered {
                    c.ledger = Some(&mut spent);
                }
                for j in 0..n {
                    if j != i {
                        c.add_sphere(
                            j as u32,
                            s.positions[j],
                            s.velocities[j],
                            s.omegas[j],
                            &self.params,
                        );
                    }
                }
                c.add_boundaries(&self.params);
                c.add_walls(&walls, &self.params, Some(loads));
                if metered {
                    c.close_books();
                }
                let (f, t, h, count) = c.finish();
                if old.slots > 0 && count as usize > old.slots && overflow.is_none() {
                    overflow = Some((i, count));
                }
                force[i] = (f, t);
                hit[i] = h;
            }
            if let Some((i, count)) = overflow {
                return Err(Error::contact_overflow(i, count, self.params.contact_slots));
            }
            (force, hit)
        };
        if let Some(l) = &mut self.ledger {
            l.merge(&spent);
        }
        self.tables.swap();
        self.servos
            .update(&walls, &self.loads, f64::from(self.params.dt));
        let colliding = mark(&mut self.state, &hit);
        let t1 = Instant::now();
        let state = &mut self.state;
        for (((p, v), w), (f, t)) in state
            .positions
            .iter_mut()
            .zip(&mut state.velocities)
            .zip(&mut state.omegas)
            .zip(&force)
        {
            integrate_dem(p, v, w, *f, *t, &self.params);
        }
        Ok(StepStats {
            colliding,
            integrate: t1.elapsed(),
            detect: t1 - t0,
        })
    }

    /// The force and torque on each wall in the last step.
    pub fn wall_loads(&self) -> &[WallLoad] {
        &self.loads
    }

    /// The contact tables (empty without history).
    pub fn tables(&self) -> &ContactTables {
        &self.tables
    }
}

/// Sets `colour.w` from `hit` and returns how many are set.
fn mark(state: &mut ParticleState, hit: &[bool]) -> u32 {
    for (c, &h) in state.colours.iter_mut().zip(hit) {
        c.w = if h { 1.0 } else { 0.0 };
    }
    hit.iter().filter(|&&h| h).count() as u32
}

/// Marks `colours[i].w` for every sphere that overlaps another and returns
/// how many do. Each unordered pair is tested once and marks both spheres.
pub fn detect(state: &mut ParticleState) -> u32 {
    let n = state.len();
    let mut hit = vec![false; n];
    for i in 0..n {
        for j in i + 1..n {
            if spheres_overlap(state.positions[i], state.positions[j]) {
                hit[i] = true;
                hit[j] = true;
            }
        }
    }
    mark(state, &hit)
}

impl Engine for CpuSeqEngine {
    fn name(&self) -> &'static str {
        "cpu-seq"
    }

    fn device(&self) -> String {
        "CPU, 1 thread".to_string()
    }

    fn timer(&self) -> TimerKind {
        TimerKind::CpuClock
    }

    fn len(&self) -> usize {
        self.state.len()
    }

    fn run(&mut self, steps: u32) -> Result<Vec<StepStats>, Error> {
        self.last_good = self.keep.then(|| (self.steps_done, self.state.clone()));
        let mut stats = Vec::with_capacity(steps as usize);
        for _ in 0..steps {
            stats.push(self.step()?);
            self.steps_done += 1;
            if let Some(i) = self.state.first_non_finite() {
                return Err(self.state.diverged(i, self.steps_done));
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
        Ok(self.state.clone())
    }

    fn view_state(&mut self, f: &mut dyn FnMut(crate::sim::StateView<'_>)) -> Result<(), Error> {
        f(crate::sim::StateView {
            state: &self.state,
            ids: None,
        });
        Ok(())
    }

    fn wall_loads(&self) -> Vec<WallLoad> {
        self.loads.clone()
    }

    fn meter_energy(&mut self, from: Option<Ledger>) -> Result<(), Error> {
        self.ledger = from;
        Ok(())
    }

    fn ledger(&self) -> Option<Ledger> {
        self.ledger
    }

    fn servos(&self) -> Option<Servos> {
        self.params.walls.servos().then(|| self.servos.clone())
    }

    fn resume_data(&mut self) -> Result<crate::sim::Resume, Error> {
        Ok(crate::sim::Resume {
            servos: self.servos(),
            ledger: self.ledger,
            ..crate::sim::Resume::default()
        })
    }

    fn read_history(&mut self) -> Result<ContactHistory, Error> {
        Ok(self.tables.history())
    }
}
