//! `cpu-grid`: uniform-grid collision detection on all CPU cores (rayon).
//!
//! Every step the spheres are binned into cubic cells at least one largest
//! diameter wide, over the bounding box of their current positions (so no
//! sphere is ever outside the grid, however far it flies), by a counting
//! sort that also reorders the particle data by cell: spheres that are
//! neighbours in space are neighbours in memory. Each sphere then tests the
//! spheres of the 27 cells around its own (as 9 runs of 3 cells adjacent
//! in memory), writing only its own flag and force, so the parallel loop
//! needs no atomics and its result does not depend on the thread count.
//!
//! The state is kept in cell order; `ids` maps each slot back to the
//! sphere's original index, and `read_state` returns the original order.

use std::time::Instant;

use glam::{Vec3, Vec4, Vec4Swizzles};
use rayon::prelude::*;

use crate::Error;
use crate::sim::physics::{
    boundary_force, integrate_dem, integrate_sphere, pair_force, spheres_overlap,
};
use crate::sim::{Engine, ParticleState, Response, SimParams, StepStats, TimerKind};

/// The cells of one step.
#[derive(Clone, Debug, Default)]
pub struct CellGrid {
    /// Lower corner of cell (0, 0, 0).
    pub origin: Vec3,
    /// Edge of a cell, ≥ the largest diameter.
    pub cell: f32,
    /// Cells along x, y, z.
    pub dims: [u32; 3],
    /// Spheres of cell c are slots `start[c] .. start[c + 1]`.
    pub start: Vec<u32>,
}

impl CellGrid {
    /// Cell coordinates of a point inside the grid's box.
    #[inline]
    fn coords(&self, p: Vec3) -> [u32; 3] {
        let q = ((p - self.origin) / self.cell).floor();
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
    /// compared with the spheres, which keeps memory bounded).
    fn cover(positions: &[Vec4], min_cell: f32, max_cells: usize) -> Self {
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
        let extent = (hi - lo).max(Vec3::splat(0.0));
        let mut cell = min_cell;
        let dims_for = |cell: f32| -> [u32; 3] {
            let d = (extent / cell).floor() + Vec3::ONE;
            [d.x as u32, d.y as u32, d.z as u32].map(|v| v.clamp(1, 1 << 20))
        };
        let mut dims = dims_for(cell);
        while dims.iter().map(|&d| d as usize).product::<usize>() > max_cells {
            cell *= 1.25;
            dims = dims_for(cell);
        }
        CellGrid {
            origin: lo,
            cell,
            dims,
            start: Vec::new(),
        }
    }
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
    forces: Vec<Vec3>,
    hit: Vec<bool>,
    // Scratch for the counting sort, kept between steps.
    cell_of: Vec<u32>,
    order: Vec<u32>,
}

impl CpuGridEngine {
    pub fn new(params: SimParams, state: ParticleState) -> Result<Self, Error> {
        params.validate()?;
        state.validate()?;
        if params.response() == Response::Dem {
            state.validate_masses()?;
        }
        let r_max = state.positions.iter().map(|p| p.w).fold(0.0, f32::max);
        let n = state.len();
        Ok(CpuGridEngine {
            params,
            ids: (0..n as u32).collect(),
            min_cell: 2.0 * r_max,
            forces: vec![Vec3::ZERO; n],
            hit: vec![false; n],
            cell_of: vec![0; n],
            order: vec![0; n],
            grid: CellGrid::default(),
            state,
        })
    }

    /// Threads the engine runs on.
    pub fn threads() -> usize {
        rayon::current_num_threads()
    }

    /// The grid of the last step.
    pub fn grid(&self) -> &CellGrid {
        &self.grid
    }

    /// Bins the spheres and reorders the state by cell (counting sort).
    fn rebuild(&mut self) {
        let n = self.state.len();
        let max_cells = (2 * n).max(64);
        let mut grid = CellGrid::cover(&self.state.positions, self.min_cell, max_cells);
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
        let mut next = start.clone();
        for (i, &c) in self.cell_of.iter().enumerate() {
            let slot = &mut next[c as usize];
            self.order[*slot as usize] = i as u32;
            *slot += 1;
        }
        let order = &self.order;
        let gather =
            |v: &[Vec4]| -> Vec<Vec4> { order.par_iter().map(|&i| v[i as usize]).collect() };
        self.state.positions = gather(&self.state.positions);
        self.state.velocities = gather(&self.state.velocities);
        self.state.colours = gather(&self.state.colours);
        self.ids = order.par_iter().map(|&i| self.ids[i as usize]).collect();
        grid.start = start;
        self.grid = grid;
    }

    /// For every sphere: whether it overlaps another, and (under `dem`) the
    /// total contact force on it, from the 27 cells around its own.
    fn neighbours(&mut self) -> u32 {
        let dem = self.params.response() == Response::Dem;
        let (g, params) = (&self.grid, &self.params);
        let (pos, vel) = (&self.state.positions, &self.state.velocities);
        self.hit
            .par_iter_mut()
            .zip(self.forces.par_iter_mut())
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, (hit, force))| {
                let (p, v) = (pos[i], vel[i]);
                let c = g.coords(p.xyz());
                let (x0, x1) = (c[0].saturating_sub(1), (c[0] + 1).min(g.dims[0] - 1));
                let mut h = false;
                let mut f = Vec3::ZERO;
                for cy in c[1].saturating_sub(1)..=(c[1] + 1).min(g.dims[1] - 1) {
                    for cz in c[2].saturating_sub(1)..=(c[2] + 1).min(g.dims[2] - 1) {
                        // Cells x0..=x1 of this row are adjacent in memory.
                        let a = g.start[g.index([x0, cy, cz])] as usize;
                        let b = g.start[g.index([x1, cy, cz]) + 1] as usize;
                        for j in a..b {
                            if j != i && spheres_overlap(p, pos[j]) {
                                h = true;
                                if dem {
                                    f += pair_force(p, v, pos[j], vel[j], params);
                                }
                            }
                        }
                    }
                }
                if dem {
                    f += boundary_force(p, v, params);
                }
                *hit = h;
                *force = f;
            });
        let colliding = self.hit.par_iter().filter(|&&h| h).count() as u32;
        let hit = &self.hit;
        self.state
            .colours
            .par_iter_mut()
            .zip(hit)
            .for_each(|(c, &h)| c.w = if h { 1.0 } else { 0.0 });
        colliding
    }

    fn integrate(&mut self) {
        let params = &self.params;
        let forces = &self.forces;
        let dem = params.response() == Response::Dem;
        self.state
            .positions
            .par_iter_mut()
            .zip(self.state.velocities.par_iter_mut())
            .enumerate()
            .with_min_len(1024)
            .for_each(|(i, (p, v))| {
                if dem {
                    integrate_dem(p, v, forces[i], params);
                } else {
                    integrate_sphere(p, v, params);
                }
            });
    }

    /// One step; the detection time includes binning the spheres.
    pub fn step(&mut self) -> StepStats {
        if self.params.response() == Response::Dem {
            let t0 = Instant::now();
            self.rebuild();
            let colliding = self.neighbours();
            let t1 = Instant::now();
            self.integrate();
            StepStats {
                colliding,
                integrate: t1.elapsed(),
                detect: t1 - t0,
            }
        } else {
            let t0 = Instant::now();
            self.integrate();
            let t1 = Instant::now();
            self.rebuild();
            let colliding = self.neighbours();
            StepStats {
                colliding,
                integrate: t1 - t0,
                detect: t1.elapsed(),
            }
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
        let mut stats = Vec::with_capacity(steps as usize);
        for _ in 0..steps {
            stats.push(self.step());
        }
        if let Some(i) = self.state.first_non_finite() {
            return Err(Error::NonFinite(format!(
                "sphere {} became non-finite (position {}, velocity {})",
                self.ids[i], self.state.positions[i], self.state.velocities[i]
            )));
        }
        Ok(stats)
    }

    fn read_state(&mut self) -> Result<ParticleState, Error> {
        let n = self.state.len();
        let mut out = ParticleState {
            positions: vec![Vec4::ZERO; n],
            velocities: vec![Vec4::ZERO; n],
            colours: vec![Vec4::ZERO; n],
        };
        for (slot, &id) in self.ids.iter().enumerate() {
            let id = id as usize;
            out.positions[id] = self.state.positions[slot];
            out.velocities[id] = self.state.velocities[slot];
            out.colours[id] = self.state.colours[slot];
        }
        Ok(out)
    }
}
