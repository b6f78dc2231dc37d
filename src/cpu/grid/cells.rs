//! The cells of `cpu-grid`: cubic cells one largest diameter plus a skin
//! wide over the bounding box of the positions (whole cells across each
//! period), and the runs of cells around a cell.

use super::*;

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
    /// The step in cell index along x (1), y and z (`CellGrid::index`).
    pub strides: [u32; 3],
    /// Spheres of cell c are slots `start[c] .. start[c + 1]`.
    pub start: Vec<u32>,
}

impl CellGrid {
    /// Cell coordinates of a point inside the grid's box. (No `floor`:
    /// clamped to 0 first, the cast truncates as `floor` would, and a
    /// `floor` is a libm call on the baseline x86-64.)
    #[inline]
    pub(super) fn coords(&self, p: Vec3) -> [u32; 3] {
        let q = (p - self.origin) / self.cell;
        [
            (q.x.max(0.0) as u32).min(self.dims[0] - 1),
            (q.y.max(0.0) as u32).min(self.dims[1] - 1),
            (q.z.max(0.0) as u32).min(self.dims[2] - 1),
        ]
    }

    /// Linear cell index: x fastest (the runs of `neighbour_runs` are
    /// adjacent in memory), then the shorter of y and z, then the longer
    /// ([`CellGrid::strides`]): a layer of cells across the slowest axis
    /// then holds the fewest spheres, and that layer is how far in memory
    /// a pair reaches (`pairs.rs` groups the pairs by it).
    #[inline]
    pub(super) fn index(&self, c: [u32; 3]) -> usize {
        let [_, sy, sz] = self.strides;
        (c[0] + sy * c[1] + sz * c[2]) as usize
    }

    /// The grid for these positions: cell edge at least `min_cell`, and at
    /// most `max_cells` cells (the edge grows when the box is large
    /// compared with the spheres, which keeps memory bounded). Periodic
    /// axes span their period exactly, in whole cells.
    pub(super) fn cover(
        positions: &[Vec4],
        min_cell: f32,
        max_cells: usize,
        params: &SimParams,
    ) -> Self {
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
            strides: if dims[2] > dims[1] {
                [1, dims[0], dims[0] * dims[1]]
            } else {
                [1, dims[0] * dims[2], dims[0]]
            },
            dims,
            start: Vec::new(),
        }
    }

    /// The runs of neighbouring cells along x around cell `c` (each run
    /// adjacent in memory) and the distinct neighbouring z cells; periodic
    /// axes wrap, and a period of one or two cells lists each cell once.
    pub(super) fn neighbour_runs(&self, c: [u32; 3]) -> ([(u32, u32); 2], usize, [u32; 3], usize) {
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
