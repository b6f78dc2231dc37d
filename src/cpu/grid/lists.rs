//! `cpu-grid`'s Verlet lists: every pair within r_i + r_j + skin, found
//! through the 27 cells around each sphere, built in chunks by parallel
//! tasks and kept from one build to the next; and the check, before any is
//! built, that they fit in memory.

use super::*;

/// Spheres per chunk of the Verlet lists: each chunk is built by one task
/// into its own buffers, kept from one build to the next. The pair groups
/// are whole chunks (`pairs.rs`): 256 gives a 3 K chute twelve of them,
/// six tasks a phase, where 512 left one of two threads idle a third of
/// the time (12 % of its step on 2 threads; 1 M spheres within the runs'
/// spread either way).
pub(super) const LIST_CHUNK: usize = 256;

/// The Verlet lists of spheres `c·LIST_CHUNK ..` (slots): sphere
/// `c·LIST_CHUNK + k`'s neighbours are `list[start[k]..start[k + 1]]`.
/// Kept as chunks, not joined, so a rebuild never holds two copies.
#[derive(Clone, Debug, Default)]
pub(super) struct ListChunk {
    pub(super) start: Vec<u32>,
    pub(super) list: Vec<u32>,
    /// The `k`s (ascending) of the own spheres that may touch something
    /// before the next rebuild: a neighbour listed, or the ground or a
    /// wall within r + skin of where the sphere was. The others move free
    /// until then ([`DemPass::block`]).
    pub(super) busy: Vec<u32>,
    /// The `k`s (ascending) of the ghosts ([`Ghosted`]).
    pub(super) ghosts: Vec<u32>,
    /// With walls of any shape (`[[walls]]`): for each of the chunk's
    /// spheres, bit w set when wall w was within r + skin of it at the
    /// build, the only walls it may touch before the next one (a wall
    /// moves less than half the skin between rebuilds, as a sphere
    /// does). Empty without walls.
    pub(super) walls: Vec<u64>,
}

impl CpuGridEngine {
    /// Calls `f` with the slot ranges of the cells around sphere `i`'s
    /// (the 27, fewer at the edges; each x run adjacent in memory).
    /// Always inlined: called once a sphere at every rebuild, with the
    /// per-neighbour test as `f` (out of line, the build costs 3.6× as
    /// many instructions; seen when `pairs.rs` changed the inliner's
    /// choice).
    #[inline(always)]
    pub(super) fn around(g: &CellGrid, p: Vec4, mut f: impl FnMut(usize, usize)) {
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
    pub(super) fn check_list_size(&self) -> Result<(), Error> {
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
                    let reach = p.w + q.w + skin + params.cohesion_reach;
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
    pub(super) fn build_lists(&mut self) {
        let (g, skin, params) = (&self.grid, self.skin, &self.params);
        let (ids, owned) = (&self.ids, self.owned);
        let periodic = params.periodic != 0;
        let pos = &self.state.positions;
        let n = pos.len();
        let mut walls = params.walls.at(self.lists_time);
        self.servos.apply(&mut walls);
        let walls = &walls;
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
                chunk.walls.clear();
                chunk.start.push(0);
                for i in c * LIST_CHUNK..((c + 1) * LIST_CHUNK).min(n) {
                    let p = pos[i];
                    let list = &mut chunk.list;
                    let before = list.len();
                    Self::around(g, p, |a, b| {
                        for (j, q) in (a..b).zip(&pos[a..b]) {
                            let reach = p.w + q.w + skin + params.cohesion_reach;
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
                    let grown = p.xyz().extend(p.w + skin);
                    let mut near = touches_boundary(grown, params);
                    if !walls.is_empty() {
                        let mask = walls
                            .iter()
                            .enumerate()
                            .filter(|(_, w)| w.near(grown, -params.cohesion_reach))
                            .fold(0u64, |m, (k, _)| m | 1 << k);
                        chunk.walls.push(mask);
                        near |= mask != 0;
                    }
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
    pub(super) fn list_of(lists: &[ListChunk], i: usize) -> &[u32] {
        let chunk = &lists[i / LIST_CHUNK];
        let k = i % LIST_CHUNK;
        &chunk.list[chunk.start[k] as usize..chunk.start[k + 1] as usize]
    }
}
