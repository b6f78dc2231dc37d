//! `cpu-seq`: the paper's sequential version (its Code 1 and Code 2), and
//! the reference `dem` response.

use std::time::Instant;

use crate::Error;
use crate::sim::physics::{
    boundary_force, integrate_dem, integrate_sphere, pair_force, spheres_overlap,
};
use crate::sim::{Engine, ParticleState, Response, SimParams, StepStats, TimerKind};

/// One thread; an O(N) loop for motion and the ground plane, then the O(N²)
/// double loop over pairs for sphere–sphere detection.
pub struct CpuSeqEngine {
    params: SimParams,
    state: ParticleState,
    /// Steps run so far.
    steps_done: u64,
    /// Keep a copy of the state at the start of each `run`.
    keep: bool,
}

impl CpuSeqEngine {
    /// Takes ownership of a validated start state.
    pub fn new(params: SimParams, state: ParticleState) -> Result<Self, Error> {
        state.validate_for(&params)?;
        Ok(CpuSeqEngine {
            params,
            state,
            steps_done: 0,
            keep: false,
        })
    }

    /// The state, without copying.
    pub fn state(&self) -> &ParticleState {
        &self.state
    }

    /// One step; returns its statistics.
    pub fn step(&mut self) -> StepStats {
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
        StepStats {
            colliding,
            integrate: t1 - t0,
            detect: t2 - t1,
        }
    }
}

impl CpuSeqEngine {
    /// A `dem` step: contact forces from the current positions (the O(N²)
    /// loop over unordered pairs, each force added to one sphere and
    /// subtracted from the other), ground and walls, then semi-implicit
    /// Euler.
    fn step_dem(&mut self) -> StepStats {
        let t0 = Instant::now();
        let n = self.state.len();
        let (p, v) = (&self.state.positions, &self.state.velocities);
        let mut force = vec![glam::Vec3::ZERO; n];
        let mut hit = vec![false; n];
        for i in 0..n {
            for j in i + 1..n {
                if spheres_overlap(p[i], p[j]) {
                    let f = pair_force(p[i], v[i], p[j], v[j], &self.params);
                    force[i] += f;
                    force[j] -= f;
                    hit[i] = true;
                    hit[j] = true;
                }
            }
        }
        for (i, f) in force.iter_mut().enumerate() {
            *f += boundary_force(p[i], v[i], &self.params);
        }
        let colliding = mark(&mut self.state, &hit);
        let t1 = Instant::now();
        let state = &mut self.state;
        for ((p, v), f) in state
            .positions
            .iter_mut()
            .zip(&mut state.velocities)
            .zip(&force)
        {
            integrate_dem(p, v, *f, &self.params);
        }
        StepStats {
            colliding,
            integrate: t1.elapsed(),
            detect: t1 - t0,
        }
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
        let last_good = self.keep.then(|| (self.steps_done, self.state.clone()));
        let mut stats = Vec::with_capacity(steps as usize);
        for _ in 0..steps {
            stats.push(self.step());
            self.steps_done += 1;
            if let Some(i) = self.state.first_non_finite() {
                return Err(self.state.diverged(i, self.steps_done, last_good));
            }
        }
        Ok(stats)
    }

    fn keep_last_good(&mut self, keep: bool) {
        self.keep = keep;
    }

    fn read_state(&mut self) -> Result<ParticleState, Error> {
        Ok(self.state.clone())
    }
}
