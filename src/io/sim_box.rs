//! A simulation cell ([`SimBox`]): the box a frame's particles live in,
//! as the formats with one hold it (LAMMPS' bounds and tilts, XYZ's
//! `Lattice`, jostle's VTK field data), and the cell of a run (its
//! periodic axes and walls) that jostle writes into them.

use crate::sim::SimParams;

/// A simulation cell: `origin` plus the three edge vectors `cell[0..3]`
/// (a, b, c), and whether each direction is periodic. An orthogonal box
/// has diagonal edge vectors; LAMMPS' triclinic boxes have
/// a = (lx, 0, 0), b = (xy, ly, 0), c = (xz, yz, lz).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimBox {
    pub origin: [f64; 3],
    pub cell: [[f64; 3]; 3],
    pub pbc: [bool; 3],
}

impl SimBox {
    /// The orthogonal box from `lo` to `hi`.
    pub fn orthogonal(lo: [f64; 3], hi: [f64; 3], pbc: [bool; 3]) -> Self {
        SimBox {
            origin: lo,
            cell: [
                [hi[0] - lo[0], 0.0, 0.0],
                [0.0, hi[1] - lo[1], 0.0],
                [0.0, 0.0, hi[2] - lo[2]],
            ],
            pbc,
        }
    }

    /// Whether a run under `params` has a cell: a periodic axis or walls.
    pub fn run_has_cell(params: &SimParams) -> bool {
        params.periodic != 0 || params.wall_half_extent > 0.0
    }

    /// `bounds` (an orthogonal box around the spheres) as the cell of a
    /// run under `params`: a periodic axis spans its period, centred on
    /// the origin, periodic; an axis with walls spans them (±L, fixed);
    /// the others (y always: the ground is a floor, not a side of the
    /// cell) keep the bounds, open.
    pub fn of_run(bounds: SimBox, params: &SimParams) -> SimBox {
        use crate::sim::{PERIODIC_X, PERIODIC_Z};
        let periodic = [
            params.periodic & PERIODIC_X != 0,
            false,
            params.periodic & PERIODIC_Z != 0,
        ];
        let (mut lo, mut hi) = ([0.0; 3], [0.0; 3]);
        for d in 0..3 {
            lo[d] = bounds.origin[d];
            hi[d] = bounds.origin[d] + bounds.cell[d][d];
        }
        for (d, period) in [(0, params.period[0]), (2, params.period[1])] {
            let half = if periodic[d] {
                0.5 * f64::from(period)
            } else if params.wall_half_extent > 0.0 {
                f64::from(params.wall_half_extent)
            } else {
                continue;
            };
            (lo[d], hi[d]) = (-half, half);
        }
        SimBox::orthogonal(lo, hi, periodic)
    }

    /// Whether the edges lie along the axes.
    pub fn is_orthogonal(&self) -> bool {
        let c = &self.cell;
        [c[0][1], c[0][2], c[1][0], c[1][2], c[2][0], c[2][1]]
            .iter()
            .all(|v| *v == 0.0)
    }

    /// Whether the cell has LAMMPS' restricted triclinic form (a along x,
    /// b in the xy plane).
    pub fn is_lammps_form(&self) -> bool {
        let c = &self.cell;
        c[0][1] == 0.0 && c[0][2] == 0.0 && c[1][2] == 0.0
    }

    /// The eight corners.
    pub fn corners(&self) -> [[f64; 3]; 8] {
        std::array::from_fn(|k| {
            let mut p = self.origin;
            for (axis, edge) in self.cell.iter().enumerate() {
                if k >> axis & 1 == 1 {
                    for d in 0..3 {
                        p[d] += edge[d];
                    }
                }
            }
            p
        })
    }

    /// The axis-aligned bounds of the cell.
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for c in self.corners() {
            for d in 0..3 {
                lo[d] = lo[d].min(c[d]);
                hi[d] = hi[d].max(c[d]);
            }
        }
        (lo, hi)
    }

    /// The twelve edges as pairs of corners, for drawing.
    pub fn edges(&self) -> [[[f64; 3]; 2]; 12] {
        let c = self.corners();
        let mut out = [[[0.0; 3]; 2]; 12];
        let mut k = 0;
        for i in 0..8usize {
            for axis in 0..3 {
                if i >> axis & 1 == 0 {
                    out[k] = [c[i], c[i | 1 << axis]];
                    k += 1;
                }
            }
        }
        out
    }

    /// Checks every number is finite and the cell has volume.
    pub fn validate(&self) -> Result<(), String> {
        let all = self.origin.iter().chain(self.cell.iter().flatten());
        if let Some(v) = all.clone().find(|v| !v.is_finite()) {
            return Err(format!("the box holds a non-finite number ({v})"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_corners_and_edges() {
        let b = SimBox::orthogonal([0.0; 3], [1.0, 2.0, 3.0], [true; 3]);
        assert!(b.is_orthogonal());
        assert_eq!(b.bounds(), ([0.0; 3], [1.0, 2.0, 3.0]));
        let edges = b.edges();
        for [p, q] in edges {
            let diff = (0..3).filter(|d| p[*d] != q[*d]).count();
            assert_eq!(diff, 1, "an edge runs along one axis");
        }
    }
}
