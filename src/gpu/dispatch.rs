//! How N spheres map onto workgroups: m = ceil(N / n) groups, laid out in
//! 2D when m exceeds the per-dimension limit (65535 on most devices).

use bytemuck::{Pod, Zeroable};

use crate::Error;

/// Mirrors `struct Dispatch` in `common.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Pod, Zeroable)]
pub struct Dispatch {
    /// N, the number of spheres.
    pub num_spheres: u32,
    /// Workgroups per row of the dispatch grid.
    pub groups_x: u32,
    /// m = ceil(N / workgroup size): the workgroups that hold spheres.
    pub num_groups: u32,
    pub _pad: u32,
}

impl Dispatch {
    /// The layout for `count` spheres in workgroups of `workgroup_size`,
    /// with at most `max_per_dim` workgroups per dimension.
    pub fn new(count: u32, workgroup_size: u32, max_per_dim: u32) -> Result<Self, Error> {
        let groups = count.div_ceil(workgroup_size);
        let groups_x = groups.min(max_per_dim).max(1);
        let rows = groups.div_ceil(groups_x);
        if rows > max_per_dim {
            return Err(Error::invalid(format!(
                "N = {count} needs {groups} workgroups of {workgroup_size}, more than this \
                 adapter's {max_per_dim}×{max_per_dim} grid: use fewer spheres or a larger \
                 --workgroup-size"
            )));
        }
        Ok(Dispatch {
            num_spheres: count,
            groups_x,
            num_groups: groups,
            _pad: 0,
        })
    }

    /// The (x, y) workgroup counts to dispatch. x × y ≥ m; the spare
    /// groups of the last row find no spheres and do nothing.
    pub fn grid(&self) -> (u32, u32) {
        (
            self.groups_x,
            self.num_groups.div_ceil(self.groups_x).max(1),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_row_until_the_limit_then_two_dimensions() {
        let d = Dispatch::new(1000, 64, 65535).unwrap();
        assert_eq!((d.num_groups, d.grid()), (16, (16, 1)));
        let d = Dispatch::new(1, 256, 65535).unwrap();
        assert_eq!((d.num_groups, d.grid()), (1, (1, 1)));
        // 70000 groups of 8 with a limit of 65535: two rows.
        let d = Dispatch::new(70000 * 8, 8, 65535).unwrap();
        assert_eq!((d.num_groups, d.grid()), (70000, (65535, 2)));
        // A small artificial limit forces a tall grid that still covers m.
        let d = Dispatch::new(1000, 16, 10).unwrap();
        let (x, y) = d.grid();
        assert!(x * y >= d.num_groups && x <= 10 && y <= 10 && (y - 1) * x < d.num_groups);
        assert_eq!(d.grid(), (10, 7));
        assert!(
            Dispatch::new(1000, 8, 10).is_err(),
            "125 groups do not fit 10×10"
        );
    }
}
